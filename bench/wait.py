"""Wake-up latency of waits: ``python -m bench.wait`` (``--quick`` for a smoke run).

Starts a real service (a subprocess) with one live frame; each round a waiter asks for
the frame at a time the data does not reach yet, then this process posts the batch that
makes it answerable (``POST /samples``, one client). The latency is from the batch's
reply arriving here to the waiter's return (negative when the waiter was answered before
the reply came back), for:

* **mirror, sync**: ``mirror.wait_for_transform`` in a thread of its own;
* **mirror, asyncio**: ``await mirror.wait_for_transform_async`` on an event loop in a
  thread of its own;
* **HTTP wait=**: ``GET /pose?wait=`` from a thread of its own (the service answers it
  when the batch is in: the same process as the batch's reply).

Goal of the issue: p99 under 5 ms on this machine (2 cores shared with the service).
"""

from __future__ import annotations

import argparse
import asyncio
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import numpy as np

import frametree as ft

from .service_load import free_port, start_server, write_scene

GOAL_MS = 5.0
STEP = 0.01  # seconds of data per round


def _rounds(client: ft.Client, frame: str, rounds: int, wait: Callable[[float], None],
            ready: Callable[[], None]) -> list[float]:
    """Latencies (ms): each round, ``wait(t)`` runs in the waiter's thread; the batch reaching
    ``t`` is posted once ``ready()`` says the waiter is waiting."""
    done: list[float] = []
    start, finished = threading.Semaphore(0), threading.Semaphore(0)
    times = [(k + 1) * STEP for k in range(rounds)]

    def waiter() -> None:
        for t in times:
            start.acquire()
            wait(t)
            done.append(time.perf_counter())
            finished.release()

    thread = threading.Thread(target=waiter, daemon=True)
    thread.start()
    out = []
    for k, t in enumerate(times):
        start.release()
        ready()
        stamps = np.linspace(k * STEP + STEP / 10, t, 10)
        client.add_samples(client.sample_list(frame, ft.Transform.from_translation(
            np.stack([stamps, 0 * stamps, 0 * stamps], axis=1)), stamps))
        replied = time.perf_counter()
        finished.acquire()
        out.append(1000 * (done[-1] - replied))
    thread.join()
    return out


def _settle() -> None:
    time.sleep(0.005)  # the waiter is inside its wait by then


def run(rounds: int) -> dict[str, list[float]]:
    folder = Path(tempfile.mkdtemp(prefix="frametree-bench-wait-"))
    scene = folder / "scene.yaml"
    write_scene(scene, 10)
    port = free_port()
    proc = start_server(scene, port)
    url = f"http://127.0.0.1:{port}"
    results: dict[str, list[float]] = {}
    try:
        with ft.Client(url) as client:
            for k, kind in enumerate(("mirror, sync", "mirror, asyncio", "HTTP wait=")):
                frame = f"live{k}"
                client.add_samples(declare=[{"frame": frame, "parent": "world", "interpolation": "linear"}])
                client.add_samples(client.sample_list(frame, ft.Transform.identity(1), [0.0]))
                with client.mirror() as mirror:
                    if kind == "mirror, sync":
                        def wait(t: float, frame: str = frame, mirror: ft.Mirror = mirror) -> None:
                            mirror.wait_for_transform(frame, relative_to="world", at=t, timeout=30)
                        results[kind] = _rounds(client, frame, rounds, wait, _settle)
                    elif kind == "mirror, asyncio":
                        loop = asyncio.new_event_loop()
                        looper = threading.Thread(target=loop.run_forever, daemon=True)
                        looper.start()

                        def wait(t: float, frame: str = frame, mirror: ft.Mirror = mirror) -> None:
                            asyncio.run_coroutine_threadsafe(mirror.wait_for_transform_async(
                                frame, relative_to="world", at=t, timeout=30), loop).result()
                        results[kind] = _rounds(client, frame, rounds, wait, _settle)
                        loop.call_soon_threadsafe(loop.stop)
                        looper.join()
                        loop.close()
                    else:
                        http = httpx.Client(base_url=url, timeout=60)

                        def wait(t: float, frame: str = frame) -> None:
                            http.get("/pose", params={"frame": frame, "relative_to": "world", "at": repr(t),
                                                      "wait": "30"}).raise_for_status()
                        results[kind] = _rounds(client, frame, rounds, wait, lambda: time.sleep(0.01))
                        http.close()
    finally:
        proc.terminate()
        proc.wait(30)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.wait", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="30 rounds each (a smoke run)")
    parser.add_argument("--rounds", type=int, default=300)
    args = parser.parse_args()
    rounds = 30 if args.quick else args.rounds
    print(f"wake-up latency, batch reply -> waiter's return, {rounds} rounds each (goal: p99 < {GOAL_MS:g} ms)")
    for kind, values in run(rounds).items():
        v = np.asarray(values)
        verdict = "ok" if np.percentile(v, 99) < GOAL_MS else "over the goal"
        print(f"  {kind:<16} p50 {np.percentile(v, 50):6.2f} ms   p99 {np.percentile(v, 99):6.2f} ms   "
              f"max {v.max():6.2f} ms   {verdict}")


if __name__ == "__main__":
    main()
