"""Numba's on-disk cache, keyed to the sources of this project.

numba's ``cache=True`` checks only the source file of the function it compiles: a kernel
that calls a kernel in another module, or reads a parameter index constant from
``autopilot/params.py``, keeps its stale machine code after those change (a shifted
parameter index then reads the wrong gain, silently).  Every package of the project
calls :func:`configure` before it defines a kernel: the cache directory becomes
``$XDG_CACHE_HOME/ftsitl/numba/<hash of all project sources>``, so any edit gives a
fresh cache and an unchanged tree (and every process started from it: the plant node,
the autopilot node, the tests) shares one.  ``FTSITL_NUMBA_CACHE=off`` leaves numba's
default alone; ``FTSITL_NUMBA_CACHE=/some/dir`` sets the parent directory.
"""
from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

_PACKAGES = ("autopilot", "sitl_plant", "groundstation")
_KEEP = 8
_configured = False


def source_hash(root: Path | None = None) -> str:
    """sha1 of the project's Python sources (paths and contents), first 16 hex digits."""
    root = root or Path(__file__).resolve().parent
    h = hashlib.sha1()
    for pkg in _PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> None:
    global _configured
    if _configured:
        return
    _configured = True
    setting = os.environ.get("FTSITL_NUMBA_CACHE", "")
    if setting.lower() == "off":
        return
    base = Path(setting) if setting else (
        Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ftsitl" / "numba")
    target = base / source_hash()
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # read-only home: numba's default (next to the sources) stays in force
    from numba.core import config

    config.CACHE_DIR = str(target)
    # keep the newest few trees' caches, drop older ones
    try:
        olds = sorted((p for p in base.iterdir() if p.is_dir() and p != target),
                      key=lambda p: p.stat().st_mtime, reverse=True)
        for p in olds[_KEEP - 1:]:
            shutil.rmtree(p, ignore_errors=True)
    except OSError:
        pass
