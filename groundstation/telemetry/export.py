"""Export a .tlog to CSV: one file per message type.

Each ``<out_dir>/<TYPE>.csv`` has the columns ``time_s`` (the record stamp in seconds
since the Unix epoch, exact to the microsecond) then the message's fields in the
order of the MAVLink XML (extensions included). Numeric arrays are flattened as
``name_0, name_1, ...``; char arrays are one text column. NaN is written ``nan``.

Usage: ``python -m groundstation.telemetry.export LOG.tlog OUT_DIR [--types A,B]``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Iterable

from .tlog import mavlink2, read_tlog

_SKIPPED_TYPES = {"BAD_DATA"}


def field_columns(msg: mavlink2.MAVLink_message) -> list[tuple[str, list[str]]]:
    """``[(field_name, [column names])]`` for a message (class or instance).

    A numeric array field ``controls[16]`` gives ``controls_0 .. controls_15``; other
    fields (char arrays included) give one column of their own name.
    """
    lengths = dict(zip(msg.ordered_fieldnames, msg.array_lengths))
    types = dict(zip(msg.fieldnames, msg.fieldtypes))
    out = []
    for name in msg.fieldnames:
        n = lengths.get(name, 0)
        if n and types.get(name) != "char":
            out.append((name, [f"{name}_{i}" for i in range(n)]))
        else:
            out.append((name, [name]))
    return out


def header(msg: mavlink2.MAVLink_message) -> list[str]:
    """CSV header row for a message type: ``time_s`` then the flattened fields."""
    return ["time_s"] + [col for _, cols in field_columns(msg) for col in cols]


def row(t_us: int, msg: mavlink2.MAVLink_message) -> list[str]:
    """CSV row for one record, matching ``header(msg)``."""
    out = [format_time_s(t_us)]
    for name, cols in field_columns(msg):
        value = getattr(msg, name)
        if len(cols) > 1 or isinstance(value, (list, tuple)):
            values = list(value) if isinstance(value, (list, tuple, bytes, bytearray)) else [value]
            values += [""] * (len(cols) - len(values))
            out.extend(_cell(v) for v in values[: len(cols)])
        else:
            out.append(_cell(value))
    return out


def format_time_s(t_us: int) -> str:
    """Microseconds -> seconds text with 6 decimals, exact (no float rounding)."""
    sign = "-" if t_us < 0 else ""
    q, r = divmod(abs(int(t_us)), 1_000_000)
    return f"{sign}{q}.{r:06d}"


def _cell(value) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).rstrip(b"\0").decode("utf-8", "replace")
    return str(value)


def export_csv(
    tlog_path: str | Path,
    out_dir: str | Path,
    *,
    types: Iterable[str] | None = None,
    dialect=mavlink2,
) -> dict[str, Path]:
    """Write one CSV per message type found in ``tlog_path`` into ``out_dir``.

    ``types`` limits the export to those message names (e.g. ``{"ATTITUDE"}``).
    Messages unknown to the dialect and BAD_DATA are skipped. Existing files of the
    same names are overwritten. Returns ``{type: csv_path}``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    wanted = None if types is None else {t.upper() for t in types}
    files: dict[str, tuple[object, csv.writer]] = {}
    paths: dict[str, Path] = {}
    try:
        for t_us, msg in read_tlog(tlog_path, dialect=dialect):
            mtype = msg.get_type()
            if mtype in _SKIPPED_TYPES or isinstance(msg, dialect.MAVLink_unknown):
                continue
            if wanted is not None and mtype not in wanted:
                continue
            if mtype not in files:
                path = out_dir / f"{mtype}.csv"
                f = open(path, "w", newline="", encoding="utf-8")
                writer = csv.writer(f)
                writer.writerow(header(msg))
                files[mtype] = (f, writer)
                paths[mtype] = path
            files[mtype][1].writerow(row(t_us, msg))
    finally:
        for f, _ in files.values():
            f.close()
    return paths


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; returns the process exit code."""
    parser = argparse.ArgumentParser(description="Export a .tlog to one CSV per message type.")
    parser.add_argument("tlog", type=Path)
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--types", default=None, help="comma-separated message names")
    args = parser.parse_args(argv)
    types = None if args.types is None else [t for t in args.types.split(",") if t]
    paths = export_csv(args.tlog, args.out_dir, types=types)
    for mtype, path in sorted(paths.items()):
        print(f"{mtype}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
