"""The numba cache is keyed to the kernel sources only: an edit elsewhere keeps the compiled
kernels, an edit of a kernel or of a module a kernel imports gives a fresh cache."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

from ftsitl import kernel_cache as kc

ROOT = Path(__file__).resolve().parents[2]


def _copy_tree(tmp: Path) -> Path:
    dst = tmp / "tree"
    for pkg in kc.PACKAGES:
        shutil.copytree(ROOT / pkg, dst / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def _append(path: Path, text: str) -> None:
    path.write_text(path.read_text() + text)


def test_kernel_sources_are_the_kernels_and_what_they_import():
    rel = {str(p.relative_to(ROOT)) for p in kc.kernel_sources(ROOT)}
    assert {"autopilot/core/step.py", "autopilot/core/layout.py", "autopilot/params.py",
            "autopilot/model.py", "sitl_plant/world.py", "sitl_plant/airframe.py",
            "groundstation/harness/scenario/fastloop.py"} <= rel
    for not_kernel in ("groundstation/cli.py", "groundstation/link/connection.py", "autopilot/node/process.py",
                       "sitl_plant/node/process.py", "autopilot/gcs/commands.py", "ftsitl/kernel_cache.py"):
        assert not_kernel not in rel


def test_an_edit_outside_the_kernels_keeps_the_hash(tmp_path):
    tree = _copy_tree(tmp_path)
    h0 = kc.source_hash(tree)
    assert h0 == kc.source_hash(ROOT)
    _append(tree / "groundstation" / "cli.py", '\n"""a docstring edit in the CLI"""\n')
    _append(tree / "autopilot" / "gcs" / "commands.py", "\n# a comment in a node module\n")
    kc.source_hash.cache_clear()
    assert kc.source_hash(tree) == h0
    _append(tree / "autopilot" / "params.py", "\n# index constants are read by the kernels\n")
    kc.source_hash.cache_clear()
    h1 = kc.source_hash(tree)
    assert h1 != h0
    _append(tree / "autopilot" / "laws" / "odd.py", "\n# a kernel module\n")
    kc.source_hash.cache_clear()
    assert kc.source_hash(tree) not in (h0, h1)


def test_the_remembered_hash_is_used_until_a_module_is_written(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    tree = _copy_tree(tmp_path)
    kc.source_hash.cache_clear()
    h0 = kc.source_hash(tree)
    memo = tmp_path / "cache" / "sources" / kc._tree_signature(tree)
    assert memo.read_text().strip() == h0
    memo.write_text("0123456789abcdef\n")           # what is remembered is what is used...
    kc.source_hash.cache_clear()
    assert kc.source_hash(tree) == "0123456789abcdef"
    params = tree / "autopilot" / "params.py"       # ...until a module is written, even with its
    st = params.stat()                               # size and mtime put back as they were
    params.write_text(params.read_text().replace("_p(", "_q(", 1))
    os.utime(params, ns=(st.st_atime_ns, st.st_mtime_ns))
    kc.source_hash.cache_clear()
    h1 = kc.source_hash(tree)
    assert h1 not in (h0, "0123456789abcdef") and h1 == kc._hash_sources(tree)
    kc.source_hash.cache_clear()


def test_a_warm_process_loads_every_kernel_from_the_cache():
    code = ("import numpy as np; from autopilot.core import ControlCore, control_step; "
            "from autopilot.params import ParamStore; c = ControlCore(ParamStore()); c.step(np.zeros(16)); "
            "s = control_step.stats; print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for _ in range(2):   # the first run may compile (a fresh cache); the second must not
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                             cwd=ROOT, timeout=300)
        assert out.returncode == 0, out.stderr
    hits, misses = map(int, out.stdout.split())
    assert hits >= 1 and misses == 0


def test_other_caches_are_pruned_only_when_old(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    keep = tmp_path / "aaaa"
    fresh = tmp_path / "bbbb"
    old = tmp_path / "cccc"
    for d in (keep, fresh, old):
        d.mkdir()
    past = 1_000_000.0
    os.utime(old, (past, past))
    kc._prune(keep)
    assert keep.exists() and fresh.exists() and not old.exists()


def _index(directory, stem):
    directory.mkdir(parents=True, exist_ok=True)
    (directory / f"{stem}.kernel-10.py311.nbi").write_bytes(b"")


def test_is_warm_once_this_checkouts_kernels_of_this_version_hold_their_indexes(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    root = kc.project_root()
    probes = [root / p for p in kc.WARM_PROBES]
    assert not kc.is_warm()                                   # nothing compiled for this hash
    for probe in probes:                                      # another version's cache
        _index(tmp_path / "0123456789abcdef" / kc.numba_subdir(probe), probe.stem)
    assert not kc.is_warm()
    here = tmp_path / kc.source_hash()
    for probe in probes:                                      # another checkout of this version
        other = tmp_path / "clone" / probe.relative_to(root)
        _index(here / kc.numba_subdir(other), probe.stem)
    assert not kc.is_warm()
    _index(here / kc.numba_subdir(probes[0]), probes[0].stem)  # this checkout's autopilot only
    assert not kc.is_warm()
    _index(here / kc.numba_subdir(probes[1]), probes[1].stem)
    assert kc.is_warm()
    monkeypatch.setenv("FTSITL_NUMBA_CACHE", "off")
    assert not kc.is_warm()


def test_a_start_waits_for_a_compile_only_while_the_kernels_are_cold(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))      # empty: cold
    assert not kc.is_warm()
    assert kc.startup_timeout(120.0) == kc.COLD_STARTUP_S > 4 * kc.COLD_COMPILE_S
    assert kc.startup_timeout(900.0) == 900.0                 # a longer wait asked for is kept
    here = tmp_path / kc.source_hash()
    root = kc.project_root()
    for probe in (root / p for p in kc.WARM_PROBES):
        _index(here / kc.numba_subdir(probe), probe.stem)
    assert kc.is_warm() and kc.startup_timeout(120.0) == 120.0
    assert kc.cold_note() == "about 2-3 min on 2 cores"


def test_numba_subdir_is_where_numba_caches_a_kernel_of_that_file(tmp_path):
    """Compiles a tiny cached kernel in a fresh module and finds its index where
    :func:`kc.numba_subdir` says (numba's own layout, not a copy of it)."""
    import subprocess
    import sys

    src = tmp_path / "pkg" / "tinykernel.py"
    src.parent.mkdir()
    src.write_text("import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    cache = tmp_path / "cache"
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(cache)}
    subprocess.run([sys.executable, "-c", "import tinykernel; assert tinykernel.twice(2) == 4"],
                   cwd=src.parent, env=env, check=True, timeout=120)
    assert list((cache / kc.numba_subdir(src)).glob("tinykernel.twice-*.nbi"))
    from numba.core.caching import UserProvidedCacheLocator

    for probe in [src] + [kc.project_root() / p for p in kc.WARM_PROBES]:
        assert kc.numba_subdir(probe) == UserProvidedCacheLocator.get_suitable_cache_subpath(str(probe))
