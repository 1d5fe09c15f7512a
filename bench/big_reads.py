"""Big reads beside small ones: ``python -m bench.big_reads`` (``--quick`` for a smoke run).

Starts a real service (a subprocess, as ``frametree serve`` runs) on a free loopback
port, fills it with live frames (packed ``POST /samples``), then measures ``GET /health``
round trips (one keep-alive connection, one after the other) in three phases:

* **idle**: nothing else running (the floor in the same run);
* **during POST /poses**: while one ``POST /poses`` of FRAMES frames at TIMES times each
  (the issue's 20 000 x 5) is computed and sent;
* **during GET /snapshot**: while one ``GET /snapshot`` of every sample (about a million)
  is read and sent.

Goal (issue 19, item 11): a big read delays a small one by no more than a few
milliseconds. Also printed: how long each big read took. The big replies are read as
bytes, not parsed (the client's JSON decoding would compete for this process's GIL).
Client and server share this machine's cores.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

import frametree as ft
from frametree import _packed

from .machine import header_lines
from .service_load import free_port, start_server, stop_server

#: (frames for /poses, times each, frames of a million samples, samples each) per run size.
SIZES = {"full": (20_000, 5, 10, 100_000), "quick": (2000, 5, 2, 50_000)}
#: Samples one POST carries (under ``POST /samples``'s limit).
CHUNK = 100_000


def _fill(url: str, frames: int, times: int, heavy: int, each: int) -> None:
    """``frames`` live frames of ``times`` samples, and ``heavy`` more of ``each`` samples."""
    stamps = 0.1 * np.arange(times)
    stacks = [(f"f{k}", stamps, ft.Transform.from_translation(
        np.column_stack([np.full(times, float(k)), stamps, np.zeros(times)])).dual_quaternion) for k in range(frames)]
    declare = [{"frame": name, "parent": "scene"} for name, _, _ in stacks]
    per_post = max(1, CHUNK // times)
    for at in range(0, frames, per_post):
        _post(url, stacks[at:at + per_post], declare[at:at + per_post])
    for h in range(heavy):
        t = 1e-4 * np.arange(each)
        dq = ft.Transform.from_translation(np.column_stack([t, t, t])).dual_quaternion
        for at in range(0, each, CHUNK):
            _post(url, [(f"heavy{h}", t[at:at + CHUNK], dq[at:at + CHUNK])],
                  [{"frame": f"heavy{h}", "parent": "scene"}])


def _post(url: str, stacks: list, declare: list) -> None:
    r = httpx.post(url + "/samples", content=_packed.pack(stacks, declare), timeout=600,
                   headers={"Content-Type": _packed.MEDIA_TYPE})
    if r.status_code != 200:
        raise SystemExit(f"POST /samples: {r.status_code} {r.text[:200]}")


def _health_during(http: httpx.Client, big: dict | None, probes: int = 200) -> tuple[list[float], float]:
    """``/health`` round trips (ms) while ``big`` (httpx.request arguments) runs, or ``probes`` of
    them with nothing else; the big request's own duration (s)."""
    if big is None:
        lat = []
        for _ in range(probes):
            t0 = time.perf_counter()
            http.get("/health")
            lat.append(1000 * (time.perf_counter() - t0))
        return lat, 0.0
    done = threading.Event()
    took: list[float] = []
    failed: list[str] = []

    def send() -> None:
        t0 = time.perf_counter()
        try:
            with httpx.stream(timeout=600, **big) as r:
                body = b"".join(r.iter_bytes())
            if r.status_code != 200:
                failed.append(f"{big['method']} {big['url']}: {r.status_code} {body[:200]!r}")
        finally:
            took.append(time.perf_counter() - t0)
            done.set()

    thread = threading.Thread(target=send)
    thread.start()
    lat = []
    while not done.is_set():
        t0 = time.perf_counter()
        http.get("/health")
        lat.append(1000 * (time.perf_counter() - t0))
    thread.join()
    if failed:
        raise SystemExit(failed[0])
    return lat, took[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.big_reads", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run)")
    args = parser.parse_args(argv)
    frames, times, heavy, each = SIZES["quick" if args.quick else "full"]
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "scene.yaml"
        scene.write_text("frametree: 1\nframes:\n  scene: {}\n  prop: {parent: scene, translation: [0, 0, 1]}\n")
        port = free_port()
        proc = start_server(scene, port, ("--history", "1000000"))
        url = f"http://127.0.0.1:{port}"
        try:
            _fill(url, frames, times, heavy, each)
            at = (0.1 * np.arange(times) - 0.05).clip(0).tolist()  # within every frame's samples
            phases = [("idle", None),
                      (f"during POST /poses ({frames} frames x {times} times)",
                       {"method": "POST", "url": url + "/poses",
                        "json": {"frames": [f"f{k}" for k in range(frames)], "relative_to": "prop", "at": at}}),
                      (f"during GET /snapshot ({frames * times + heavy * each} samples)",
                       {"method": "GET", "url": url + "/snapshot"})]
            rows = []
            with httpx.Client(base_url=url, timeout=600) as http:
                for what, big in phases:
                    lat, took = _health_during(http, big)
                    rows.append([what, f"{took:.2f}" if big else "", str(len(lat)), f"{np.percentile(lat, 50):.1f}",
                                 f"{np.percentile(lat, 99):.1f}", f"{max(lat):.1f}"])
        finally:
            stop_server(proc)
    print("## Big reads beside small ones (loopback)\n")
    print("  \n".join(header_lines()) + "\n")
    head = ["phase", "big read s", "/health asked", "p50 ms", "p99 ms", "max ms"]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print("\nGoal: a big read delays `/health` by a few milliseconds at most (p99 near the idle one).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
