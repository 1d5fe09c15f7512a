"""One writer at a time per scene file, and what "the same file" means.

Every frametree writer of a scene file (``SceneFile.save``, ``save_scene``, the CLI's
``set``/``rm``, the service) takes an advisory ``fcntl.flock`` lock on the folder that
holds the file (symlinks followed, like the atomic write): no lock file is left beside
the scene, so nothing shows in ``git status``. One lock per folder serialises the writers
of every scene file in it; a writer holds it only from its read (or check) to its rename.
Where a folder cannot be locked (NFS emulates ``flock`` with ``fcntl`` locks, which need a
file open for writing; a folder that cannot be read), the lock is taken on
``.frametree.lock`` in the folder instead, created on first use and never removed
(removing it would let two writers lock two different files). Programs that do not know
about the lock (an editor, ``cp``) are not stopped by it; for them the content check
below is the defence.

The lock is re-entrant within a process: a thread already holding it may take it again
(the CLI holds it from read to rename and ``save()`` takes it once more inside); other
threads of the same process wait for it like other processes do.

A file's identity is the hash of its bytes (``file_digest``), not its size and mtime,
which ``cp -p`` and an edit of the same length keep. After each save, still holding the
lock, a writer notes the hash of what it wrote (``note_saved``) in the file's extended
attribute ``user.frametree.saved``, or, where the file system or platform keeps none,
in a file named by the hash of the scene's real path under a per-user folder
(``$XDG_RUNTIME_DIR/frametree``, else ``~/.cache/frametree``); a file whose bytes have
that hash (``last_saved``) is a whole frametree save, not a file some other program is
still writing.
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
#: The extended attribute holding the digest of the last frametree save.
_ATTRIBUTE = "user.frametree.saved"
#: The lock file of a folder that cannot be locked itself.
_FALLBACK = ".frametree.lock"
#: ``flock`` on a folder fails with these where the file system cannot lock folders.
_CANNOT_LOCK_FOLDER = {errno.EBADF, errno.ENOLCK, errno.EINVAL, errno.EOPNOTSUPP, errno.EACCES, errno.EPERM}


def lock_path(path: str | os.PathLike[str]) -> str:
    """What the writers of the scene file at ``path`` lock: the real folder holding it."""
    return os.path.dirname(os.path.realpath(os.fspath(path))) or "."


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


def _open_lock(folder: str) -> int:
    """A descriptor to ``flock``: the folder's own, or its ``.frametree.lock`` where folders cannot be locked."""
    cloexec = getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | cloexec)
    except PermissionError:  # a folder we may write in but not list
        fd = -1
    if fd >= 0:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # can this file system lock a folder at all?
            return fd  # (and it is ours already)
        except BlockingIOError:  # another writer holds it: it can
            return fd
        except OSError as exc:
            os.close(fd)
            if exc.errno not in _CANNOT_LOCK_FOLDER:
                raise
    name = os.path.join(folder, _FALLBACK)
    try:
        return os.open(name, os.O_RDWR | os.O_CREAT | cloexec, 0o666)
    except PermissionError:  # someone else's lock file: flock works on a read-only descriptor too
        return os.open(name, os.O_RDONLY | cloexec)


def _flock(folder: str, timeout: float) -> int:
    fd = _open_lock(folder)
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
                                   "(expected it to be released)", folder)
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


def _note_file(path: str | os.PathLike[str]) -> str:
    """Where ``note_saved`` keeps a digest the file system cannot hold as an attribute."""
    base = (os.environ.get("XDG_RUNTIME_DIR") or os.environ.get("XDG_CACHE_HOME")
            or os.path.join(os.path.expanduser("~"), ".cache"))
    key = hashlib.blake2b(os.fsencode(os.path.realpath(os.fspath(path))), digest_size=16).hexdigest()
    return os.path.join(base, "frametree", "saved", key)


def note_saved(path: str | os.PathLike[str], digest: str) -> None:
    """Record that ``digest`` is what this thread, holding the lock, just saved to ``path``."""
    held = _HELD.get(lock_path(path))
    if held is None or held.depth == 0:
        return
    data = digest.encode("ascii")
    try:
        os.setxattr(os.path.realpath(os.fspath(path)), _ATTRIBUTE, data)
        return
    except (AttributeError, OSError):  # no extended attributes here (macOS' os, tmpfs before Linux 6.6)
        pass
    note = _note_file(path)
    try:
        os.makedirs(os.path.dirname(note), mode=0o700, exist_ok=True)
        with open(note, "wb") as f:
            f.write(data)
    except OSError:  # nowhere to note it: readers of the file just wait for it to settle
        pass


def last_saved(path: str | os.PathLike[str]) -> str | None:
    """The digest a frametree writer last recorded for ``path`` (``note_saved``), if any."""
    target = os.path.realpath(os.fspath(path))
    try:
        return os.getxattr(target, _ATTRIBUTE)[:64].decode("ascii", "replace") or None
    except (AttributeError, OSError):
        pass
    try:
        with open(_note_file(target), "rb") as f:
            return f.read(64).decode("ascii", "replace") or None
    except OSError:
        return None
