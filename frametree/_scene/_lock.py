"""One writer at a time per scene file, and what "the same file" means.

Every frametree writer of a scene file (``SceneFile.save``, ``save_scene``, the CLI's
``set``/``rm``, the service) takes an advisory ``fcntl.flock`` lock on a lock file
beside it: ``.NAME.lock`` in the folder of the file (symlinks followed, like the atomic
write). The lock file is created on first use and never removed (removing it would let
two writers lock two different files). Programs that do not know about it (an editor,
``cp``) are not stopped by it; for them the content check below is the defence.

The lock is re-entrant within a process: a thread already holding it may take it again
(the CLI holds it from read to rename and ``save()`` takes it once more inside); other
threads of the same process wait for it like other processes do.

A file's identity is the hash of its bytes (``file_digest``), not its size and mtime,
which ``cp -p`` and an edit of the same length keep. After each save, still holding the
lock, a writer notes the hash of what it wrote in the lock file (``note_saved``); a file
whose bytes have that hash (``last_saved``) is a whole frametree save, not a file some
other program is still writing.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import os
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

__all__ = ["LOCK_TIMEOUT", "file_digest", "file_lock", "last_saved", "lock_path", "note_saved", "text_digest"]

#: Seconds a writer waits for the lock before giving up with ``TimeoutError``.
LOCK_TIMEOUT = 30.0


def lock_path(path: str | os.PathLike[str]) -> str:
    """The lock file of the scene file at ``path``: ``.NAME.lock`` beside it."""
    target = os.path.realpath(os.fspath(path))
    folder, name = os.path.split(target)
    return os.path.join(folder, f".{name}.lock")


def text_digest(data: bytes) -> str:
    """The identity of a file holding exactly ``data``."""
    return hashlib.blake2b(data, digest_size=20).hexdigest()


def file_digest(path: str | os.PathLike[str]) -> str | None:
    """The identity of the file at ``path`` now, or ``None`` if there is no such file."""
    try:
        with open(path, "rb") as f:
            return text_digest(f.read())
    except (FileNotFoundError, NotADirectoryError):
        return None


@dataclass
class _Held:
    guard: threading.RLock = field(default_factory=threading.RLock)
    depth: int = 0
    fd: int = -1


_HELD: dict[str, _Held] = {}
_HELD_GUARD = threading.Lock()


def _flock(name: str, timeout: float) -> int:
    cloexec = getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(name, os.O_RDWR | os.O_CREAT | cloexec, 0o666)
    except PermissionError:  # someone else's lock file: flock works on a read-only descriptor too
        fd = os.open(name, os.O_RDONLY | cloexec)
    deadline = time.monotonic() + timeout
    pause = 0.001
    try:
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return fd
            except BlockingIOError:
                pass
            if time.monotonic() >= deadline:
                raise TimeoutError(errno.ETIMEDOUT, f"another writer held the lock for over {timeout:g} s "
                                   "(expected it to be released)", name)
            time.sleep(pause)
            pause = min(pause * 2, 0.02)
    except BaseException:
        os.close(fd)
        raise


@contextmanager
def file_lock(path: str | os.PathLike[str], timeout: float = LOCK_TIMEOUT) -> Iterator[None]:
    """Hold the writers' lock of the scene file at ``path`` (see the module doc)."""
    name = lock_path(path)
    with _HELD_GUARD:
        held = _HELD.setdefault(name, _Held())
    if not held.guard.acquire(timeout=timeout):
        raise TimeoutError(errno.ETIMEDOUT, f"another thread held the lock for over {timeout:g} s", name)
    try:
        if held.depth == 0:
            try:
                held.fd = _flock(name, timeout)
            except FileNotFoundError:  # no folder: no file to guard, and any write fails on its own
                held.fd = -1
        held.depth += 1
        try:
            yield
        finally:
            held.depth -= 1
            if held.depth == 0 and held.fd >= 0:
                os.close(held.fd)  # closing the only descriptor releases the flock
                held.fd = -1
    finally:
        held.guard.release()


def note_saved(path: str | os.PathLike[str], digest: str) -> None:
    """Record, in the lock file this thread holds, that ``digest`` is what was just saved to ``path``."""
    held = _HELD.get(lock_path(path))
    if held is None or held.fd < 0:
        return
    data = digest.encode("ascii")
    try:
        os.pwrite(held.fd, data, 0)
        os.ftruncate(held.fd, len(data))
    except OSError:  # a read-only lock file: readers of the file just wait for it to settle
        pass


def last_saved(path: str | os.PathLike[str]) -> str | None:
    """The digest a frametree writer last recorded for ``path`` (``note_saved``), if any."""
    try:
        with open(lock_path(path), "rb") as f:
            return f.read(64).decode("ascii", "replace") or None
    except OSError:
        return None
