"""The groundstation CLI run in process, as a user types it (each run its own socket), for the
integration tests: :func:`gs` gives (exit code, its output), :func:`ok` the output of a run
that must succeed."""
from __future__ import annotations

from groundstation.cli import main


def gs(capsys, *argv) -> tuple[int, str]:
    """``groundstation ARGV``: (exit code, stdout + stderr)."""
    capsys.readouterr()
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out + err


def ok(capsys, *argv) -> str:
    rc, text = gs(capsys, *argv)
    assert rc == 0, f"groundstation {' '.join(map(str, argv))}: {text}"
    return text
