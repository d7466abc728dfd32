"""numba's on-disk cache, keyed to the sources the compiled kernels are built from.

numba's ``cache=True`` checks only the source file of the function it compiles: a kernel
that calls a kernel of another module, or reads an index constant of ``autopilot/params.py``,
keeps its stale machine code after those change (a shifted index then reads the wrong gain,
silently). So the cache directory (numba's documented ``NUMBA_CACHE_DIR``, set here through
``numba.core.config.CACHE_DIR`` before any kernel is defined) is::

    $NUMBA_CACHE_DIR or $XDG_CACHE_HOME/ftsitl/numba  /  <hash of the kernel sources>

The kernel sources are the project's modules that define numba kernels (``@njit``,
``@numba.njit``...), plus every project module they import, transitively
(:func:`kernel_sources`). An edit anywhere else (the CLI, the ground station, a node, a
docstring in a test) leaves the hash, and so the compiled kernels, as they are. The hash is
remembered per state of the tree (``sources/`` in the cache base), so a process start-up
does not parse every module again.

Directories of other hashes are left alone unless unused for ``PRUNE_DAYS`` days (another
checkout of another version may be using one right now). ``FTSITL_NUMBA_CACHE=off`` leaves
numba's default in force.
"""
from __future__ import annotations

import ast
import hashlib
import os
import shutil
import time
from functools import lru_cache
from pathlib import Path

PACKAGES = ("autopilot", "sitl_plant", "groundstation", "ftsitl")
PRUNE_DAYS = 30.0
_configured = False


def project_root() -> Path:
    return Path(__file__).resolve().parents[1]


def _module_file(root: Path, dotted: str) -> Path | None:
    parts = dotted.split(".")
    if parts[0] not in PACKAGES:
        return None
    base = root.joinpath(*parts)
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _imports(root: Path, path: Path) -> set[Path]:
    """Project modules imported by ``path`` (absolute and relative imports)."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    pkg = list(path.relative_to(root).parts[:-1])
    out: set[Path] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [mod] + [f"{mod}.{a.name}" for a in node.names]
        for name in names:
            f = _module_file(root, name)
            # a package's __init__ reached by "from pkg import module" is not a dependency
            if f is not None and f != path and f.name != "__init__.py":
                out.add(f)
    return out


_KERNEL_DECORATORS = {"njit", "jit", "vectorize", "guvectorize", "cfunc", "stencil"}


def _decorator_name(node: ast.expr) -> str:
    if isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else ""


def _defines_kernels(path: Path) -> bool:
    """True if a function of the module is decorated as a numba kernel."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    return any(isinstance(n, ast.FunctionDef) and any(_decorator_name(d) in _KERNEL_DECORATORS
                                                       for d in n.decorator_list)
               for n in ast.walk(tree))


def kernel_sources(root: Path | None = None) -> list[Path]:
    """The modules whose text the compiled kernels depend on, sorted."""
    root = root or project_root()
    todo = [p for pkg in PACKAGES for p in sorted((root / pkg).rglob("*.py")) if _defines_kernels(p)]
    seen: set[Path] = set()
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        todo.extend(_imports(root, p) - seen)
    return sorted(seen)


def _hash_sources(root: Path) -> str:
    h = hashlib.sha1()
    for path in kernel_sources(root):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _tree_signature(root: Path) -> str:
    """sha1 of the root and of every module's path, size, inode, mtime and ctime: any write
    to a module changes its ctime (which no tool can set back), so an equal signature means
    the same texts, and so the same :func:`source_hash`."""
    h = hashlib.sha1(str(root.resolve()).encode())
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            st = path.stat()
            h.update(f"{path.relative_to(root)}\0{st.st_size}\0{st.st_ino}\0{st.st_mtime_ns}\0"
                     f"{st.st_ctime_ns}\n".encode())
    return h.hexdigest()


@lru_cache(maxsize=4)
def source_hash(root: Path | None = None) -> str:
    """sha1 of the kernel sources (relative paths and contents), first 16 hex digits.

    Finding the kernel sources parses every module (about 0.4 s, paid by every process at
    start-up), so the result is kept in ``cache_base()/sources/<tree signature>`` and read
    back while no module of the tree was written to (:func:`_tree_signature`)."""
    root = root or project_root()
    try:
        memo = cache_base() / "sources" / _tree_signature(root)
    except OSError:
        memo = None                 # a module vanished while we looked: no memo this time
    try:
        known = memo.read_text().strip() if memo is not None else ""
    except OSError:
        known = ""
    if len(known) == 16 and all(c in "0123456789abcdef" for c in known):
        return known
    value = _hash_sources(root)
    if memo is not None:
        try:
            memo.parent.mkdir(parents=True, exist_ok=True)
            tmp = memo.with_name(f"{memo.name}.{os.getpid()}.tmp")
            tmp.write_text(value + "\n")
            os.replace(tmp, memo)
        except OSError:
            pass                    # a read-only cache: computed again next time
    return value


def cache_base() -> Path:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ftsitl" / "numba"


def cache_dir() -> Path:
    return cache_base() / source_hash()


# The kernels each SITL process calls first (the autopilot's control step, the plant's world
# step): compiled, they pull in the kernels they call. Paths relative to the project root.
WARM_PROBES = ("autopilot/core/step.py", "sitl_plant/world.py")


def numba_subdir(source: Path) -> str:
    """The subdirectory of the cache directory where numba keeps the kernels of ``source``.

    numba keeps one per *directory path* of the source: ``<dir name>_<sha1 of the path>``
    (``numba.core.caching.UserProvidedCacheLocator.get_suitable_cache_subpath``), so two
    checkouts of the same sources share the :func:`source_hash` directory but not these
    subdirectories. Computed here as numba does, since importing numba to ask it would add
    0.6 s to a ground station's start; ``tests/ftsitl/test_kernel_cache.py`` checks the two
    agree and finds a real kernel's index there."""
    directory = os.path.dirname(os.path.abspath(source))
    return f"{os.path.basename(directory)}_{hashlib.sha1(directory.encode()).hexdigest()}"


def is_warm(root: Path | None = None) -> bool:
    """Whether the kernels of this checkout's sources were compiled before: numba's index of
    each of :data:`WARM_PROBES` is in this checkout's subdirectory of :func:`cache_dir`, so a
    process start loads machine code instead of compiling for 20-60 s.

    Another checkout of the same sources (a CI clone) does not count: numba compiles again
    for each checkout's paths (round 10: the fleet read warm and 16 processes compiled)."""
    if os.environ.get("FTSITL_NUMBA_CACHE", "").lower() == "off":
        return False
    root = root or project_root()
    try:
        base = cache_dir()
        for probe in WARM_PROBES:
            source = root / probe
            if not any((base / numba_subdir(source)).glob(f"{source.stem}.*.nbi")):
                return False
        return True
    except OSError:
        return False


COLD_COMPILE_S = 135.0
"""Measured (2026-12-18): an autopilot process compiling its kernels from an empty cache, alone on
the project's 2-core reference machine, heard its first heartbeat after 134 s; the harness's
in-process loop (plant and autopilot in one kernel) compiles in 137 s. What a first run of a
version costs; said to the user by the commands that start one (demo, sitl)."""
COLD_STARTUP_S = 600.0
"""How long a start waits for a process that is compiling (a slower or busier machine, or
several compiling at once), instead of a warm start's timeout; a process that exits ends
the wait at once (``Sitl.wait_heartbeat``)."""


def startup_timeout(warm_s: float) -> float:
    """``warm_s`` [s] when this checkout's kernels are compiled (:func:`is_warm`), else at least
    :data:`COLD_STARTUP_S`: a first run compiles for about :data:`COLD_COMPILE_S`."""
    return float(warm_s) if is_warm() else max(float(warm_s), COLD_STARTUP_S)


def cold_note() -> str:
    """How long a first run compiles, for the user (e.g. "about 2-3 min on 2 cores")."""
    return f"about {COLD_COMPILE_S / 60:.0f}-{COLD_COMPILE_S / 60 + 1:.0f} min on 2 cores"


def configure() -> None:
    """Point numba's cache at :func:`cache_dir` (once per process; before kernels are defined)."""
    global _configured
    if _configured:
        return
    _configured = True
    if os.environ.get("FTSITL_NUMBA_CACHE", "").lower() == "off":
        return
    target = cache_dir()
    try:
        target.mkdir(parents=True, exist_ok=True)
        os.utime(target)        # marks it used, for the pruning of other checkouts' caches
    except OSError:
        return                  # read-only home: numba's default (next to the sources) stays
    from numba.core import config

    config.CACHE_DIR = str(target)
    _prune(target)


def _prune(keep: Path) -> None:
    cutoff = time.time() - PRUNE_DAYS * 86400.0
    try:
        for p in keep.parent.iterdir():
            if p != keep and p.is_dir() and p.stat().st_mtime < cutoff:
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        pass
