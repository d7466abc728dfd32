"""Files the nodes rewrite while they run (the autopilot's parameter file, the plant's
checkpoint): replaced atomically, and no temporary file left behind, even by kill -9.

:func:`write_atomic` writes the new contents into an anonymous file (Linux ``O_TMPFILE``: it
has no name, so a kill while writing leaves nothing), optionally fsyncs it, gives it the one
fixed temporary name :func:`temp_path` and renames that over the target. A kill can leave
the temporary name only between that link and the rename (or, where ``O_TMPFILE`` is not
supported, while writing). The two system calls are made back to back without releasing
Python's GIL (libc through :class:`ctypes.PyDLL`): released, another thread of the writer
could hold it for milliseconds in between, and 1 kill in 20 during PARAM_SET bursts left the
file. It is always the same name, so at most one such file exists, and :func:`remove_stale`
(called before every read of the target) deletes it. Readers see the old contents or the
new, never a mix.
"""
from __future__ import annotations

import ctypes
import errno
import os
from pathlib import Path

AT_FDCWD = -100
AT_SYMLINK_FOLLOW = 0x400
try:
    _LIBC = ctypes.PyDLL(None, use_errno=True)     # PyDLL: calls keep the GIL
    _LIBC.linkat.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_int)
    _LIBC.rename.argtypes = (ctypes.c_char_p, ctypes.c_char_p)
except (OSError, AttributeError):
    _LIBC = None


def temp_path(path: str | os.PathLike) -> Path:
    """The fixed temporary name of ``path``: ``.NAME.tmp`` in the same directory."""
    p = Path(path)
    return p.with_name(f".{p.name}.tmp")


def remove_stale(path: str | os.PathLike) -> bool:
    """Delete a temporary file a killed writer of ``path`` left; returns whether there was one."""
    try:
        os.unlink(temp_path(path))
        return True
    except FileNotFoundError:
        return False


def _anonymous_file(directory: Path) -> int | None:
    flag = getattr(os, "O_TMPFILE", 0)
    if not flag:
        return None
    try:
        return os.open(directory, flag | os.O_WRONLY, 0o600)
    except OSError as e:
        if e.errno in (errno.EOPNOTSUPP, errno.EISDIR, errno.EINVAL, errno.ENOENT):
            return None
        raise


def _write_all(fd: int, data: bytes, fsync: bool) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]
    if fsync:
        os.fsync(fd)


def _link_and_replace(fd: int, tmp: Path, path: Path) -> None:
    """Give the anonymous file ``fd`` the name ``tmp`` (linkat with AT_SYMLINK_FOLLOW on its
    /proc/self/fd entry) and rename that over ``path``, with no other Python thread between."""
    src, t, p = f"/proc/self/fd/{fd}".encode(), os.fsencode(tmp), os.fsencode(path)
    if _LIBC is None:
        dir_fd = os.open(tmp.parent, os.O_RDONLY | os.O_DIRECTORY)
        try:     # a directory fd makes CPython call linkat instead of link
            os.link(src, tmp.name, dst_dir_fd=dir_fd, follow_symlinks=True)
        finally:
            os.close(dir_fd)
        os.replace(tmp, path)
        return
    if _LIBC.linkat(AT_FDCWD, src, AT_FDCWD, t, AT_SYMLINK_FOLLOW) != 0:
        e = ctypes.get_errno()
        raise OSError(e, os.strerror(e), str(tmp))
    if _LIBC.rename(t, p) != 0:
        e = ctypes.get_errno()
        raise OSError(e, os.strerror(e), str(path))


def write_atomic(path: str | os.PathLike, data: bytes, *, fsync: bool = True, mode: int = 0o600) -> None:
    """Replace ``path`` by ``data`` atomically (see the module doc). ``fsync`` also makes it
    survive a power loss (a process kill needs no fsync: the kernel has the data)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path(path)
    fd = _anonymous_file(path.parent)
    try:
        if fd is not None:
            _write_all(fd, data, fsync)
            os.fchmod(fd, mode)
            remove_stale(path)
            _link_and_replace(fd, tmp, path)
            os.close(fd)
            fd = None
            return
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, mode)
        _write_all(fd, data, fsync)
        os.close(fd)
        fd = None
        os.replace(tmp, path)
    except BaseException:
        if fd is not None:
            os.close(fd)
        remove_stale(path)
        raise


__all__ = ["write_atomic", "remove_stale", "temp_path"]
