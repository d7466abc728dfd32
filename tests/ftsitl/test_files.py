"""Atomic file replacement (ftsitl/files.py): readers see the old or the new contents, and no
temporary file is left behind, also when the writer dies half way."""
import os

import pytest

from ftsitl import files
from ftsitl.files import remove_stale, temp_path, write_atomic


def test_replace_keeps_only_the_target(tmp_path):
    p = tmp_path / "params.json"
    write_atomic(p, b"one")
    write_atomic(p, b"two", fsync=False)
    assert p.read_bytes() == b"two" and sorted(os.listdir(tmp_path)) == ["params.json"]
    assert oct(p.stat().st_mode & 0o777) == "0o600"


@pytest.mark.parametrize("anonymous", [True, False])
def test_a_writer_that_dies_leaves_the_old_contents_and_no_temp_file(tmp_path, monkeypatch, anonymous):
    p = tmp_path / "params.json"
    write_atomic(p, b"old")
    if not anonymous:
        monkeypatch.setattr(files, "_anonymous_file", lambda d: None)   # no O_TMPFILE: the fixed name

    def killed(*a, **k):
        raise KeyboardInterrupt("killed while writing")
    monkeypatch.setattr(files, "_write_all", killed)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(p, b"new")
    assert p.read_bytes() == b"old" and sorted(os.listdir(tmp_path)) == ["params.json"]


def test_a_stale_temp_file_is_removed_and_only_ever_has_one_name(tmp_path):
    p = tmp_path / "params.json"
    assert temp_path(p).name == ".params.json.tmp"
    temp_path(p).write_bytes(b"left by a kill between link and rename")
    assert remove_stale(p) and not remove_stale(p)
    temp_path(p).write_bytes(b"again")
    write_atomic(p, b"x")                                   # a write replaces it as well
    assert sorted(os.listdir(tmp_path)) == ["params.json"]


@pytest.mark.parametrize("libc", [True, False])
def test_link_and_rename_with_and_without_libc_and_their_errors(tmp_path, monkeypatch, libc):
    if not libc:
        monkeypatch.setattr(files, "_LIBC", None)          # os.link + os.replace
    p = tmp_path / "params.json"
    write_atomic(p, b"one")
    write_atomic(p, b"two")
    assert p.read_bytes() == b"two" and sorted(os.listdir(tmp_path)) == ["params.json"]
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "inside").write_text("a directory where the file should be")
    with pytest.raises(OSError):
        write_atomic(tmp_path / "dir", b"x")               # rename over a non-empty directory
    assert sorted(os.listdir(tmp_path)) == ["dir", "params.json"]
