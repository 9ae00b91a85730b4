"""mocon.fileio.atomic_path: all or nothing, with the permissions of a plain write."""

import os

import pytest

from mocon.fileio import atomic_path


def test_atomic_write_replaces_whole_file_with_plain_permissions(tmp_path):
    target = tmp_path / "out" / "a.txt"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".txt" and tmp.parent == target.parent
        tmp.write_text("one")
    mask = os.umask(0)
    os.umask(mask)
    assert target.read_text() == "one" and (target.stat().st_mode & 0o777) == 0o666 & ~mask
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "one" and sorted(p.name for p in target.parent.iterdir()) == ["a.txt"]
