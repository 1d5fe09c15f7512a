"""Notice when someone else edits the scene file, and have the store reload it.

The watcher polls the file's mtime, size and inode every ``POLL_SECONDS`` (no extra
dependency, works on every filesystem). When they differ from what the store last saw,
it asks the store to reload (``LiveScene.reload``), which waits until the file has
stopped changing (the same bytes ``SETTLE_SECONDS`` apart: an editor saving in place,
in pieces, is not read half-way), reads and parses it in a thread (the bytes first
seen are parsed during that wait, and kept if they are still the file's after it),
and has the writer task swap the trees only if the file still holds those bytes. A file that holds what the
service itself last wrote (compared by content hash) is not reloaded. Valid files
replace the tree and emit events; invalid ones are logged and the last good tree stays.
A stamp change the watcher misses (an edit that keeps mtime and size) is still caught
by the content check at the next save, which takes the edit first.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .store import LiveScene

__all__ = ["POLL_SECONDS", "file_stamp", "start", "stop", "watch"]

log = logging.getLogger("frametree.service")

#: Seconds between two looks at the file (a ``stat``: cheap; part of the delay before an outside
#: edit is served).
POLL_SECONDS = 0.05


def file_stamp(path: str) -> tuple[int, int, int] | None:
    """What the watcher compares of a file: its mtime (ns), size and inode; ``None`` if it is gone."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size, st.st_ino)


async def watch(store: LiveScene, poll_seconds: float = POLL_SECONDS) -> None:
    """Poll forever (until cancelled), asking ``store`` to reload after outside edits."""
    while True:
        await asyncio.sleep(poll_seconds)
        try:
            if store.file_changed():
                await store.reload()
        except asyncio.CancelledError:
            raise
        except Exception:  # never let the watcher die silently
            log.exception("file watcher: reload failed")


def start(store: LiveScene, poll_seconds: float = POLL_SECONDS) -> asyncio.Task[None]:
    """Start :func:`watch` as a task on the running loop."""
    return asyncio.get_running_loop().create_task(watch(store, poll_seconds), name="frametree-watcher")


async def stop(task: asyncio.Task[None]) -> None:
    """Cancel and await a watcher task."""
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
