"""``runs.csv``: the campaign's rows, appended as runs finish, durable across a kill -9.

Format: a header line, then one line per flight (csv module, ``\\n`` line ends).  Cells:
empty = None, ``true``/``false``, integers, floats written with ``repr`` (they read back to
the same bits), strings, lists as JSON.

Durability: every batch of rows that reaches the command is written with one ``write``,
flushed and ``os.fsync``-ed before the next batch is taken, so a run is either wholly in
the file or not at all, except the last line, which a kill during the write can leave cut
short.  :meth:`RunStore.open` drops such a line (the only line without its ``\\n``) by
truncating the file to the end of the last whole line; a malformed line anywhere else is
refused, naming the line, and nothing is changed.  A run is never written twice: the
resumed command flies only the (index, controller) pairs not in the file.

``campaign.json`` beside it records the spec's :meth:`~.spec.CampaignSpec.identity`; a
resume with another spec (other seed, draws, controllers, success bound) is refused
instead of mixing two campaigns in one file (the run count may grow or shrink).
"""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from .spec import CampaignError, CampaignSpec


def encode(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    return " ".join(str(v).splitlines())


def decode(s: str):
    if s == "":
        return None
    if s in ("true", "false"):
        return s == "true"
    if s[0] == "[":
        return json.loads(s)
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    return s


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:      # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, text: str) -> None:
    """Write a whole file so that a reader sees the old or the new text, never a part."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def check_identity(out: Path, spec: CampaignSpec) -> None:
    """Record the spec in ``out/campaign.json``, or refuse a different one found there."""
    path = out / "campaign.json"
    ident = spec.identity()
    if path.exists():
        try:
            old = json.loads(path.read_text())["identity"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise CampaignError(f"{path}: unreadable ({e}); use another --out") from None
        for k in ident:
            if old.get(k) != ident[k]:
                raise CampaignError(f"{out} holds another campaign ({k} was {json.dumps(old.get(k))}, "
                                    f"now {json.dumps(ident[k])}); use another --out")
    doc = {"name": spec.name, "runs": spec.runs, "source": spec.source, "identity": ident}
    write_atomic(path, json.dumps(doc, indent=1) + "\n")


class RunStore:
    """The rows of ``runs.csv``; :meth:`open` reads (and repairs) it, :meth:`append` adds."""

    def __init__(self, path: Path, columns: tuple[str, ...]):
        self.path = Path(path)
        self.columns = tuple(columns)
        self.rows: list[dict] = []
        self.dropped_partial = False

    def open(self) -> "RunStore":
        header = ",".join(self.columns) + "\n"
        if not self.path.exists():
            with open(self.path, "w") as f:
                f.write(header)
                f.flush()
                os.fsync(f.fileno())
            _fsync_dir(self.path.parent)
            return self
        data = self.path.read_bytes()
        cut = data.rfind(b"\n") + 1
        if cut < len(data):
            self.dropped_partial = True
        lines = data[:cut].decode("utf-8", errors="replace").splitlines(keepends=True)
        if not lines or lines[0] != header:
            raise CampaignError(f"{self.path}: its header is not this version's columns; use another --out")
        seen = set()
        for n, line in enumerate(lines[1:], start=2):
            fields = next(csv.reader([line]), [])
            if len(fields) != len(self.columns):
                raise CampaignError(f"{self.path}: line {n} has {len(fields)} fields, expected "
                                    f"{len(self.columns)}; fix or remove the file")
            row = dict(zip(self.columns, (decode(s) for s in fields)))
            key = (row["index"], row["controller"])
            if key in seen:
                raise CampaignError(f"{self.path}: line {n} repeats run {key[0]} ({key[1]})")
            seen.add(key)
            self.rows.append(row)
        if self.dropped_partial:
            with open(self.path, "r+b") as f:
                f.truncate(cut)
                f.flush()
                os.fsync(f.fileno())
        return self

    @property
    def done(self) -> set[tuple[int, str]]:
        return {(r["index"], r["controller"]) for r in self.rows}

    def append(self, rows: list[dict]) -> None:
        """Write rows as one durable append (see the module doc)."""
        if not rows:
            return
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        for r in rows:
            w.writerow([encode(r[c]) for c in self.columns])
        with open(self.path, "a") as f:
            f.write(buf.getvalue())
            f.flush()
            os.fsync(f.fileno())
        self.rows.extend(rows)
