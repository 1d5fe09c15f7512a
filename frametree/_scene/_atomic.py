"""Atomic file writes: the old file or the new one, never a torn one.

``atomic_write`` writes to a temporary file in the target's own folder (same file
system, so the rename is atomic), flushes and fsyncs it, gives it the old file's
permission bits, ``os.replace``s it over the target and fsyncs the folder so the rename
itself is durable. If anything fails before the rename the temporary file is removed and
the target is untouched. A symlink target is followed: the file it points to is replaced.

When the caller checks the old file (``check``, to refuse overwriting someone else's
edit), the check runs twice: once just before the swap, and once after it on the very
file the swap took out of place. On Linux (``renameat2(RENAME_EXCHANGE)``) and macOS
(``renamex_np(RENAME_SWAP)``) the new file and the old one trade places atomically, so
the old one is never unlinked before it has been checked: if an editor's own rename
landed between the first check and the swap, the second check sees their file, the
two are swapped back and nothing is lost. Elsewhere (or on a file system without the
exchange) it is a plain ``os.replace`` after the first check.

The temporary file is named ``.NAME.XXXXXXXX.tmp`` (eight of ``tempfile``'s name
characters) and is only made while the writer holds the file's lock (``_lock``), so a
file of that name found by someone holding the lock is the leftover of a writer that
was killed: ``remove_stale_temps`` deletes those (the service does on start).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import errno
import functools
import os
import re
import stat
import sys
import tempfile
from collections.abc import Callable

__all__ = ["atomic_write", "remove_stale_temps"]


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_NEW_FILE_MODE = _default_mode()


def atomic_write(path: str | os.PathLike[str], data: bytes, *,
                 check: Callable[[str], None] | None = None) -> None:
    """Replace the file at ``path`` with ``data`` atomically and durably.

    ``check(old)`` is given the path of the file about to be replaced and raises to
    refuse replacing it. It runs once the new text is written and synced, just before
    the swap, and (where the platform can exchange two files atomically) again after
    it, on the file the swap took out of place; if it raises either time, the file at
    ``path`` is the one that was there, the temporary file is removed and the error
    propagates.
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
        if check is not None:
            check(target)
        if check is None or not _exchange_checked(tmp, target, check):
            os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_folder(folder)


def _exchange_checked(tmp: str, target: str, check: Callable[[str], None]) -> bool:
    """Swap ``tmp`` and ``target``, check the old file (now at ``tmp``) and delete it;
    if the check refuses it, swap back. ``False`` when no atomic exchange is possible
    here (no such call, no old file, or a file system that refuses), having done nothing."""
    exchange = _exchanger()
    if exchange is None or not exchange(tmp, target):
        return False
    try:
        check(tmp)
    except BaseException:
        os.replace(tmp, target)  # theirs back in place of ours, which was never acknowledged
        raise
    os.unlink(tmp)
    return True


@functools.cache
def _exchanger() -> Callable[[str, str], bool] | None:
    """``exchange(a, b)``: swap two paths atomically, ``False`` if this file system cannot."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    except OSError:
        return None
    if sys.platform.startswith("linux") and hasattr(libc, "renameat2"):
        call = libc.renameat2
        call.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]

        def swap(a: bytes, b: bytes) -> int:
            return call(-100, a, -100, b, 2)  # AT_FDCWD, RENAME_EXCHANGE
    elif sys.platform == "darwin" and hasattr(libc, "renamex_np"):
        call = libc.renamex_np
        call.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_uint]

        def swap(a: bytes, b: bytes) -> int:
            return call(a, b, 2)  # RENAME_SWAP
    else:
        return None

    def exchange(a: str, b: str) -> bool:
        if swap(os.fsencode(a), os.fsencode(b)) == 0:
            return True
        code = ctypes.get_errno()
        if code in (errno.ENOENT, errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EXDEV):
            return False
        raise OSError(code, os.strerror(code), b)

    return exchange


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
