"""The writers' lock leaves no file beside a scene, and keeps its guarantees where folders cannot be locked.

Oracles: the folder's listing, and a second ``flock`` tried from outside frametree (it
must fail while a writer holds the lock and succeed after).
"""

from __future__ import annotations

import errno
import fcntl
import os
import subprocess
import sys
from pathlib import Path

import pytest

import frametree as ft
from frametree._scene import _lock

ROOM = "frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  room: {}\n  lamp: {parent: room}\n"


def _try_flock(path: Path) -> bool:
    """Whether another open file description gets the exclusive lock of ``path`` now."""
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


def test_every_writer_leaves_only_the_scene_file_in_its_folder(tmp_path: Path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(ROOM)
    with ft.SceneFile.edit(path) as sf:
        sf.tree.add_frame("desk", "room")
        assert not _try_flock(tmp_path)  # held, on the folder itself
    assert _try_flock(tmp_path)
    ft.save_scene(ft.load_scene(path), tmp_path / "copy.yaml")
    proc = subprocess.run([sys.executable, "-m", "frametree", "set", "chair", "--parent", "room", "--scene",
                           str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy.yaml", "scene.yaml"]  # nothing for git status
    assert ft.SceneFile.last_saved_digest(path) == ft.SceneFile.file_digest(path)


def test_a_folder_that_cannot_be_locked_falls_back_to_one_lock_file(tmp_path: Path, monkeypatch) -> None:
    real_flock = fcntl.flock

    def nfs_like(fd: int, how: int) -> None:  # NFS: flock on a folder opened read-only fails
        if os.path.isdir(f"/proc/self/fd/{fd}"):
            raise OSError(errno.EBADF, "Bad file descriptor")
        real_flock(fd, how)

    monkeypatch.setattr(_lock.fcntl, "flock", nfs_like)
    path = tmp_path / "scene.yaml"
    path.write_text(ROOM)
    with ft.SceneFile.edit(path) as sf:
        sf.tree.add_frame("desk", "room")
        assert not _try_flock(tmp_path / ".frametree.lock")
    assert _try_flock(tmp_path / ".frametree.lock")
    assert "desk" in ft.load_scene(path)


def test_the_saved_digest_is_noted_where_no_extended_attribute_can_be_set(tmp_path: Path, monkeypatch) -> None:
    def unsupported(*args: object) -> None:
        raise OSError(errno.ENOTSUP, "Operation not supported")

    monkeypatch.setattr(os, "setxattr", unsupported)
    monkeypatch.setattr(os, "getxattr", unsupported)
    monkeypatch.setenv("XDG_RUNTIME_DIR", str(tmp_path / "run"))
    path = tmp_path / "scenes" / "scene.yaml"
    path.parent.mkdir()
    path.write_text(ROOM)
    with ft.SceneFile.edit(path) as sf:
        sf.tree.add_frame("desk", "room")
    assert ft.SceneFile.last_saved_digest(path) == ft.SceneFile.file_digest(path)
    assert sorted(p.name for p in path.parent.iterdir()) == ["scene.yaml"]
    path.write_text(ROOM)  # an editor's save: not a frametree one
    assert ft.SceneFile.last_saved_digest(path) != ft.SceneFile.file_digest(path)


@pytest.mark.skipif(not hasattr(os, "setxattr"), reason="no extended attributes on this platform")
def test_a_save_by_another_program_is_not_taken_for_a_frametree_save(tmp_path: Path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(ROOM)
    with ft.SceneFile.edit(path) as sf:
        sf.tree.add_frame("desk", "room")
    with open(path, "r+b") as f:  # in place: the same file, the attribute stays, the bytes change
        f.truncate(0)
        f.write(ROOM.encode())
    assert ft.SceneFile.last_saved_digest(path) != ft.SceneFile.file_digest(path)
