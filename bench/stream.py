"""Live frames over the network: ``python -m bench.stream`` (``--quick`` for a smoke run).

Starts a real service (a subprocess, as ``frametree serve`` runs) on a free loopback
port with a 10-frame scene and 10 live frames below it, then measures:

* **ingest**: samples per second into the service from one client, posting batches
  (``POST /samples``, 1000 samples a request over 10 frames, so that no
  one request holds the GIL long: ``json.loads`` of a body is one C call) one after the other, in
  the stacked form (``{"frame", "stamps", "dual_quaternions"}``, what
  ``Client.sample_list`` sends) and in the per-sample form (``translation`` + ``rotation:
  {wxyz}`` each); bodies are encoded before the clock starts, the client's encoding
  cost is shown apart. Goal: at least 50 000 samples/s.
* **pose query p99 during ingest**: a second client asks ``GET /pose?at=`` of a live
  frame as fast as it can while the ingest runs. Goal: under 5 ms.
* **mirror latency**: a ``client.mirror()`` in this process; a publisher posts one
  small batch at a time; the time from sending it to the mirror holding it (the
  reply's ``seq`` reached). Goal: p99 under 10 ms.
* **mirror query**: ``mirror.pose(..., at=)`` against the same call on a local
  ``FrameTree`` holding the same samples (the library's speed), as a ratio.

Client and server share this machine's cores. Every phase is bounded in count and time.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

import frametree as ft

from .machine import header_lines
from .service_load import free_port, start_server, write_scene

FRAMES = 10
BATCH = 1000


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def _bodies(batches: int, stacked: bool, t0: float = 0.0) -> tuple[list[bytes], float]:
    """``batches`` request bodies of ``BATCH`` samples over ``FRAMES`` live frames (and the
    encoding time per sample)."""
    rng = np.random.default_rng(3)
    per = BATCH // FRAMES
    bodies = []
    start = time.perf_counter()
    for b in range(batches):
        samples = []
        for f in range(FRAMES):
            stamps = t0 + (b * per + np.arange(per)) * 1e-3
            xyz = rng.normal(size=(per, 3)).round(6).tolist()
            q = rng.normal(size=(per, 4))
            q = (q / np.linalg.norm(q, axis=1, keepdims=True)).tolist()
            if stacked:
                tf = ft.Transform.from_quaternion(q, translation=xyz)
                samples += ft.Client.sample_list(f"live{f}", tf, stamps)
            else:
                samples += [{"frame": f"live{f}", "stamp": float(t), "translation": p, "rotation": {"wxyz": r}}
                            for t, p, r in zip(stamps, xyz, q)]
        body = {"samples": samples}
        if b == 0:
            body["declare"] = [{"frame": f"live{f}", "parent": "world"} for f in range(FRAMES)]
        bodies.append(json.dumps(body).encode())
    return bodies, (time.perf_counter() - start) / (batches * BATCH)


def ingest(url: str, batches: int, seconds: float, stacked: bool, t0: float) -> dict[str, float]:
    """Samples/s from one client, with a second client's pose latencies meanwhile."""
    bodies, encode = _bodies(batches, stacked, t0)
    headers = {"Content-Type": "application/json"}
    with httpx.Client(base_url=url, timeout=60) as writer:
        writer.post("/samples", content=bodies[0], headers=headers).raise_for_status()
        done = threading.Event()
        latencies: list[float] = []

        def query() -> None:
            with httpx.Client(base_url=url, timeout=10) as reader:
                while not done.is_set() and len(latencies) < 200_000:
                    t = time.perf_counter()
                    r = reader.get("/pose", params={"frame": "live3", "relative_to": "world"})
                    latencies.append(time.perf_counter() - t)
                    r.raise_for_status()

        thread = threading.Thread(target=query)
        thread.start()
        sent = 0
        start = time.perf_counter()
        try:
            for body in bodies[1:]:
                writer.post("/samples", content=body, headers=headers).raise_for_status()
                sent += BATCH
                if time.perf_counter() - start > seconds:
                    break
            elapsed = time.perf_counter() - start
        finally:
            done.set()
            thread.join()
    return {"samples_per_s": sent / elapsed, "encode_us": encode * 1e6, "queries": len(latencies),
            "pose_p50_ms": _percentile(latencies, 50) * 1e3, "pose_p99_ms": _percentile(latencies, 99) * 1e3}


def mirror_latency(url: str, count: int) -> dict[str, float]:
    """Time from sending a small batch to a mirror in this process holding it."""
    with ft.Client(url) as client, client.mirror() as mirror:
        client.add_samples(declare=[{"frame": "probe", "parent": "world"}])
        latencies = []
        for k in range(count):
            sample = [{"frame": "probe", "stamp": 1000.0 + 0.005 * k, "translation": [k, 0, 0]}]
            t = time.perf_counter()
            seq = client.add_samples(sample)["seq"]
            if not mirror.wait(seq, timeout=5):
                raise SystemExit("the mirror fell behind by more than 5 s")
            latencies.append(time.perf_counter() - t)
            time.sleep(0.002)
        local = mirror.tree()
        at = local.latest_time("live3", relative_to="live7") - 0.1
        n = 20_000
        t = time.perf_counter()
        for _ in range(n):
            mirror.pose("live3", relative_to="live7", at=at)
        mirror_us = (time.perf_counter() - t) / n * 1e6
        t = time.perf_counter()
        for _ in range(n):
            local.pose("live3", relative_to="live7", at=at)
        library_us = (time.perf_counter() - t) / n * 1e6
    return {"p50_ms": _percentile(latencies, 50) * 1e3, "p99_ms": _percentile(latencies, 99) * 1e3,
            "mirror_us": mirror_us, "library_us": library_us}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.stream", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short phases (a smoke run)")
    args = parser.parse_args(argv)
    batches, seconds, probes = (12, 2.0, 100) if args.quick else (120, 8.0, 1000)
    with tempfile.TemporaryDirectory() as folder:
        scene = Path(folder) / "scene.yaml"
        write_scene(scene, FRAMES)
        port = free_port()
        proc = start_server(scene, port)
        url = f"http://127.0.0.1:{port}"
        try:
            got = ingest(url, batches, seconds, True, 0.0)
            single = ingest(url, batches // 4, seconds / 2, False, 100.0)
            lag = mirror_latency(url, probes)
        finally:
            proc.terminate()
            proc.wait(10)
    print("## frametree live frames over the network (loopback)\n")
    print("  \n".join(header_lines()) + "\n")
    print("| measure | value | goal |")
    print("|---|---:|---:|")
    for form, row in (("stacked", got), ("per-sample", single)):
        print(f"| ingest, one client, {BATCH}-sample batches, {form} form | {row['samples_per_s']:,.0f} samples/s "
              f"(client encoding {row['encode_us']:.1f} us/sample, not counted) | >= 50 000 |")
        print(f"| pose query during that ingest, p50 / p99 ({row['queries']} queries) | "
              f"{row['pose_p50_ms']:.2f} / {row['pose_p99_ms']:.2f} ms | p99 < 5 |")
    print(f"| mirror latency (send to visible in the mirror), p50 / p99 | {lag['p50_ms']:.2f} / {lag['p99_ms']:.2f} ms "
          "| p99 < 10 |")
    print(f"| mirror pose(at=) vs library pose(at=) | {lag['mirror_us']:.1f} vs {lag['library_us']:.1f} us "
          f"({lag['mirror_us'] / lag['library_us']:.2f}x) | ~1x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
