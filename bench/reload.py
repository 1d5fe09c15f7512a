"""The service taking an outside edit: a 10 000-frame file changed on disk, seen through ``GET``.

A real service (``frametree serve``, a subprocess on a loopback port) serves the file of
``bench/scene.py``. An editor's save is imitated: the whole text, one frame's translation
changed, written in place. From the moment that write returns, the frame is polled with
``GET /frames/{name}`` until it shows the new value. The service waits
``SETTLE_SECONDS`` (0.2 s) of unchanged bytes before it reads a file, on purpose (an
editor saving in pieces is not read half-way); the row is that wait subtracted: the
time from the file settling to the new value being served, which includes the
watcher's polling interval, the parse, the swap and the ``GET`` itself. The edits are
repeated; the row reports the median (best and worst beside it). The info row is the
slowest ``GET`` answered while a reload was under way, against one on an idle service
in the same run: the parse runs in a thread, so reads keep being served.
"""

from __future__ import annotations

import re
import statistics
import tempfile
import time
from pathlib import Path

import httpx

from frametree._service.store import SETTLE_SECONDS

from .report import Row
from .scene import scene_text
from .service_load import free_port, start_server, stop_server
from .sizes import Sizes
from .timing import format_seconds

__all__ = ["rows", "RELOAD_GOAL"]

RELOAD_GOAL = 0.3  # seconds from the file settling to the new value served
FRAMES = 10_000
_TIMEOUT = 20.0  # seconds one edit may take to show before the run gives up


def _edited(text: str, name: str, k: int) -> tuple[str, list[float]]:
    """``text`` with frame ``name``'s translation set to a value unique to edit ``k``."""
    value = [k + 0.5, -1.25, 2.0]
    pattern = re.compile(rf"(^  {re.escape(name)}:\n    parent: [^\n]*\n    translation: )\[[^\]\n]*\]", re.M)
    new, count = pattern.subn(lambda m: m.group(1) + str(value), text)
    if count != 1:
        raise AssertionError(f"expected frame {name!r} once in the bench scene, found it {count} times")
    return new, value


def rows(sizes: Sizes) -> list[Row]:
    """The reload row and the reads-during-reload row."""
    n = min(FRAMES, sizes.scene)
    edits = 3 if sizes.slow_repeat == 1 else 4 * sizes.slow_repeat
    text = scene_text(n)
    name = re.findall(r"^  (\w+):\n    parent: ", text, re.M)[-1]
    with tempfile.TemporaryDirectory(prefix="frametree-reload-") as folder:
        path = Path(folder) / "scene.yaml"
        path.write_text(text)
        port = free_port()
        proc = start_server(path, port)
        try:
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=_TIMEOUT) as client:
                idle = []
                for _ in range(20):
                    start = time.perf_counter()
                    client.get(f"/frames/{name}").raise_for_status()
                    idle.append(time.perf_counter() - start)
                delays, slowest = [], 0.0
                for k in range(edits):
                    new_text, value = _edited(text, name, k)
                    time.sleep(0.3)  # the previous edit long settled, the watcher between two looks
                    with open(path, "w") as f:  # in place, as many editors save
                        f.write(new_text)
                    settled = time.perf_counter()
                    while True:
                        start = time.perf_counter()
                        reply = client.get(f"/frames/{name}")
                        now = time.perf_counter()
                        slowest = max(slowest, now - start)
                        reply.raise_for_status()
                        if reply.json()["transform"]["translation"] == value:
                            break
                        if now - settled > _TIMEOUT:
                            raise AssertionError(f"the outside edit {k} did not show within {_TIMEOUT:g} s")
                        time.sleep(0.002)
                    delays.append(now - settled - SETTLE_SECONDS)
        finally:
            stop_server(proc)
    median = statistics.median(delays)
    idle_best = min(idle)
    return [
        Row(f"service reload of a {n:,}-frame file after an outside edit (in place; edit → new value "
            f"served by `GET`, minus the {SETTLE_SECONDS:g} s settle)", format_seconds(median),
            "the settle wait, subtracted", format_seconds(SETTLE_SECONDS), "", f"≤ {RELOAD_GOAL:g} s",
            median <= RELOAD_GOAL, f"median of {edits} edits (best {format_seconds(min(delays))}, worst "
            f"{format_seconds(max(delays))}); includes the watcher's polling"),
        Row("slowest `GET /frames/{name}` answered while those reloads ran", format_seconds(slowest),
            "the same `GET` on the idle service", format_seconds(idle_best), f"{slowest / idle_best:,.1f}× the baseline",
            "", None, "reads are served while the reload parses (in a thread)"),
    ]
