"""Atomic file writes: the old file or the new one, never a torn one.

``atomic_write`` writes to a temporary file in the target's own folder (same file
system, so the rename is atomic), flushes and fsyncs it, gives it the old file's
permission bits, ``os.replace``s it over the target and fsyncs the folder so the rename
itself is durable. If anything fails before the rename the temporary file is removed and
the target is untouched. A symlink target is followed: the file it points to is replaced.

The temporary file is named ``.NAME.XXXXXXXX.tmp`` (eight of ``tempfile``'s name
characters) and is only made while the writer holds the file's lock (``_lock``), so a
file of that name found by someone holding the lock is the leftover of a writer that
was killed: ``remove_stale_temps`` deletes those (the service does on start).
"""

from __future__ import annotations

import os
import re
import stat
import tempfile
from collections.abc import Callable

__all__ = ["atomic_write", "remove_stale_temps"]


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_NEW_FILE_MODE = _default_mode()


def atomic_write(path: str | os.PathLike[str], data: bytes, *,
                 before_rename: Callable[[], None] | None = None) -> None:
    """Replace the file at ``path`` with ``data`` atomically and durably.

    ``before_rename`` runs once the new text is written and synced, just before the
    rename (so as little time as possible passes between them); if it raises, nothing
    is replaced and the temporary file is removed.
    """
    target = os.path.realpath(os.fspath(path))
    folder = os.path.dirname(target) or "."
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = _NEW_FILE_MODE
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=_temp_prefix(target), suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        if before_rename is not None:
            before_rename()
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_folder(folder)


def _temp_prefix(target: str) -> str:
    return "." + os.path.basename(target) + "."


def remove_stale_temps(path: str | os.PathLike[str]) -> list[str]:
    """Delete the temporary files that interrupted atomic writes of ``path`` left behind.

    Only regular files named exactly as ``atomic_write`` names them, beside the target
    and owned by this user, are removed. Call it while holding the file's lock, so no
    live writer's temporary file can match. Returns the paths removed.
    """
    target = os.path.realpath(os.fspath(path))
    folder = os.path.dirname(target) or "."
    pattern = re.compile(re.escape(_temp_prefix(target)) + r"[a-z0-9_]{8}\.tmp")
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not pattern.fullmatch(entry.name):
            continue
        try:
            if not entry.is_file(follow_symlinks=False) or entry.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
            os.unlink(entry.path)
        except OSError:
            continue
        removed.append(entry.path)
    return removed


def _fsync_folder(folder: str) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # some platforms cannot open folders
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
