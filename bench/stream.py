"""Live frames over the network: ``python -m bench.stream`` (``--quick`` for a smoke run).

Starts a real service (a subprocess, as ``frametree serve`` runs) on a free loopback
port with a 10-frame scene and 10 live frames below it, then measures:

* **ingest**: samples per second into the service from one client, posting batches
  (``POST /samples``, 1000 samples a request over 10 frames) one after the other, in
  the packed form (``application/x-frametree-samples``: a JSON header and raw float64
  stacks, what ``Client.add_samples`` sends for stacks), and, in the same run, in the
  JSON stacked form (``{"frame", "stamps", "dual_quaternions"}``) and the per-sample
  form (``translation`` + ``rotation: {wxyz}`` each); bodies are encoded before the
  clock starts, the client's encoding cost is shown apart. Goal: at least 50 000
  samples/s.
* **pose query p99 during ingest**: another process asks ``GET /pose`` of a live frame
  as fast as it can while the ingest runs (a process of its own, so that its
  latencies are the service's, not a wait for this process's GIL), and, first, with
  nothing else running (the same query's floor in the same run). Goal: under 5 ms.
* **mirror latency**: a ``client.mirror()`` in this process; a publisher posts one
  small batch at a time; the time from sending it to the mirror holding it (the
  reply's ``seq`` reached), against a ``GET /pose`` round trip. Goal: p99 under 10 ms.
* **mirror query**: ``mirror.pose(..., at=)`` against the same call on a local
  ``FrameTree`` holding the same samples (the library's speed), timed in alternating
  blocks so that both see the same machine (the 2 cores are shared), best block kept.

Client and server share this machine's cores. Every phase is bounded in count and time.
``rows(sizes)`` gives the same measures as rows of ``python -m bench``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import numpy as np

import frametree as ft
from frametree import _packed

from .machine import header_lines
from .report import Row
from .service_load import free_port, start_server, write_scene
from .sizes import Sizes

FRAMES = 10
BATCH = 1000
#: Goals of the issue.
INGEST_GOAL = 50_000
POSE_P99_GOAL_MS = 5.0
MIRROR_P99_GOAL_MS = 10.0
FORMS = ("packed", "stacked", "per-sample")
#: Calls in one timed block of the mirror-query comparison.
QUERY_BLOCK = 100


@dataclass(frozen=True)
class Plan:
    """How long each phase runs: seconds of packed ingest, of each JSON form, mirror probes."""

    packed_seconds: float
    json_seconds: float
    probes: int
    query_blocks: int

    @classmethod
    def of(cls, sizes: Sizes) -> Plan:
        return {"full": cls(6.0, 3.0, 1000, 60), "quick": cls(2.0, 1.0, 200, 20)}.get(sizes.name, cls(0.5, 0.3, 30, 2))


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def _bodies(batches: int, form: str, t0: float = 0.0) -> tuple[list[bytes], float]:
    """``batches`` request bodies of ``BATCH`` samples over ``FRAMES`` live frames (and the
    encoding time per sample)."""
    rng = np.random.default_rng(3)
    per = BATCH // FRAMES
    bodies = []
    start = time.perf_counter()
    for b in range(batches):
        declare = [{"frame": f"live{f}", "parent": "world"} for f in range(FRAMES)] if b == 0 else []
        stacks, samples = [], []
        for f in range(FRAMES):
            stamps = t0 + (b * per + np.arange(per)) * 1e-3
            xyz = rng.normal(size=(per, 3)).round(6)
            q = rng.normal(size=(per, 4))
            q /= np.linalg.norm(q, axis=1, keepdims=True)
            if form == "per-sample":
                samples += [{"frame": f"live{f}", "stamp": float(t), "translation": p, "rotation": {"wxyz": r}}
                            for t, p, r in zip(stamps, xyz.tolist(), q.tolist())]
            else:
                tf = ft.Transform.from_quaternion(q, translation=xyz)
                stacks.append((f"live{f}", stamps, tf.dual_quaternion))
        if form == "packed":
            bodies.append(_packed.pack(stacks, declare))
        else:
            if form == "stacked":
                samples = [{"frame": name, "stamps": t.tolist(), "dual_quaternions": dq.tolist()}
                           for name, t, dq in stacks]
            bodies.append(json.dumps({"declare": declare, "samples": samples}).encode())
    return bodies, (time.perf_counter() - start) / (batches * BATCH)


def _query_loop(url: str, seconds: float) -> list[float]:
    """(In its own process) ``GET /pose`` of a live frame for ``seconds``: the latencies."""
    latencies: list[float] = []
    with httpx.Client(base_url=url, timeout=10) as reader:
        end = time.perf_counter() + seconds
        while time.perf_counter() < end and len(latencies) < 200_000:
            t = time.perf_counter()
            r = reader.get("/pose", params={"frame": "live3", "relative_to": "world"})
            latencies.append(time.perf_counter() - t)
            r.raise_for_status()
    return latencies


_QUERIER = """import json, sys
from bench.stream import _query_loop
print("ready", flush=True)
json.dump(_query_loop(sys.argv[1], float(sys.argv[2])), sys.stdout)
"""


@contextmanager
def _querier(url: str, seconds: float) -> Iterator[list[float]]:
    """A process querying ``url`` for ``seconds`` while the body runs; its latencies after."""
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.Popen([sys.executable, "-c", _QUERIER, url, repr(seconds)], stdout=subprocess.PIPE, env=env)
    latencies: list[float] = []
    try:
        assert proc.stdout is not None
        proc.stdout.readline()  # imported: it asks from now on
        yield latencies
    finally:
        out, _ = proc.communicate(timeout=seconds + 60)
        latencies += json.loads(out or b"[]")


def pose_floor(url: str, seconds: float) -> dict[str, float]:
    """``GET /pose`` latencies with nothing else running (the floor for the ingest's)."""
    with _querier(url, seconds) as latencies:
        time.sleep(seconds)
    return {"queries": len(latencies), "pose_p50_ms": _percentile(latencies, 50) * 1e3,
            "pose_p99_ms": _percentile(latencies, 99) * 1e3}


def ingest(url: str, seconds: float, form: str, t0: float, rate: float | None = None) -> dict[str, float]:
    """Samples/s from one client (at most ``rate`` a second if given), with another process's
    pose latencies meanwhile."""
    ceiling = 200_000 if form == "packed" else 60_000  # samples/s: more than this machine reaches
    batches = 2 + int(seconds * ceiling / BATCH)
    bodies, encode = _bodies(batches, form, t0)
    headers = {"Content-Type": _packed.MEDIA_TYPE if form == "packed" else "application/json"}
    with httpx.Client(base_url=url, timeout=60) as writer:
        writer.post("/samples", content=bodies[0], headers=headers).raise_for_status()
        with _querier(url, seconds) as latencies:
            sent = 0
            start = time.perf_counter()
            for body in bodies[1:]:
                writer.post("/samples", content=body, headers=headers).raise_for_status()
                sent += BATCH
                now = time.perf_counter()
                if now - start > seconds:
                    break
                if rate is not None and sent / rate > now - start:
                    time.sleep(sent / rate - (now - start))
            elapsed = time.perf_counter() - start
    return {"samples_per_s": sent / elapsed, "encode_us": encode * 1e6, "queries": len(latencies),
            "pose_p50_ms": _percentile(latencies, 50) * 1e3, "pose_p99_ms": _percentile(latencies, 99) * 1e3}


def mirror_latency(url: str, count: int, blocks: int) -> dict[str, float]:
    """Time from sending a small batch to a mirror in this process holding it; a round trip's;
    a mirror query against the library's."""
    with ft.Client(url) as client, client.mirror() as mirror:
        client.add_samples(declare=[{"frame": "probe", "parent": "world"}])
        latencies, trips = [], []
        for k in range(count):
            stack = client.sample_list("probe", ft.Transform.from_translation([k, 0, 0]), 10_000.0 + 0.005 * k)
            t = time.perf_counter()
            seq = client.add_samples(stack)["seq"]
            if not mirror.wait(seq, timeout=5):
                raise SystemExit("the mirror fell behind by more than 5 s")
            latencies.append(time.perf_counter() - t)
            t = time.perf_counter()
            client.pose_report("probe", "world")
            trips.append(time.perf_counter() - t)
            time.sleep(0.002)
        local = mirror.tree()
        at = local.latest_time("live3", relative_to="live7") - 0.1
        best = {"mirror": np.inf, "library": np.inf}
        n = QUERY_BLOCK
        for _ in range(blocks):  # alternate, so that both see the same load
            for name, query in (("mirror", mirror.pose), ("library", local.pose)):
                t = time.perf_counter()
                for _ in range(n):
                    query("live3", relative_to="live7", at=at)
                best[name] = min(best[name], (time.perf_counter() - t) / n)
    return {"p50_ms": _percentile(latencies, 50) * 1e3, "p99_ms": _percentile(latencies, 99) * 1e3,
            "trip_p99_ms": _percentile(trips, 99) * 1e3,
            "mirror_us": best["mirror"] * 1e6, "library_us": best["library"] * 1e6}


def measure(plan: Plan, per_sample: bool = True) -> dict[str, dict[str, float]]:
    """Every phase against one fresh service (the per-sample JSON form's ingest if ``per_sample``)."""
    with tempfile.TemporaryDirectory() as folder:
        scene = Path(folder) / "scene.yaml"
        write_scene(scene, FRAMES)
        port = free_port()
        proc = start_server(scene, port)
        url = f"http://127.0.0.1:{port}"
        try:
            out = {"packed": ingest(url, plan.packed_seconds, "packed", 0.0)}
            out["paced"] = ingest(url, plan.json_seconds, "packed", 1000.0, rate=INGEST_GOAL)
            out["floor"] = pose_floor(url, plan.json_seconds)
            out["stacked"] = ingest(url, plan.json_seconds, "stacked", 2000.0)
            if per_sample:
                out["per-sample"] = ingest(url, plan.json_seconds, "per-sample", 3000.0)
            out["mirror"] = mirror_latency(url, plan.probes, plan.query_blocks)
        finally:
            proc.terminate()
            proc.wait(10)
    return out


def rows(sizes: Sizes) -> list[Row]:
    """The stream measures as rows of ``python -m bench`` (a fresh service, a few seconds a row)."""
    got = measure(Plan.of(sizes), per_sample=False)
    packed, paced, stacked, floor, lag = got["packed"], got["paced"], got["stacked"], got["floor"], got["mirror"]
    how = "one client, 1000-sample batches over 10 live frames, loopback, client and service on this machine"
    queries = "`GET /pose` of a live frame from a process of its own, as fast as answered"
    return [
        Row("ingest into the service, packed samples (`Client.add_samples` of stacks)",
            f"{packed['samples_per_s']:,.0f} samples/s", "the JSON stacked form",
            f"{stacked['samples_per_s']:,.0f} samples/s", f"{packed['samples_per_s'] / stacked['samples_per_s']:.1f}×",
            f"≥ {INGEST_GOAL:,} samples/s", packed["samples_per_s"] >= INGEST_GOAL, how),
        Row(f"`GET /pose` p99 during a packed ingest of {INGEST_GOAL:,} samples/s",
            f"{paced['pose_p99_ms']:.2f} ms", "the same query, no ingest", f"{floor['pose_p99_ms']:.2f} ms",
            f"{paced['pose_p99_ms'] / floor['pose_p99_ms']:.1f}×", f"< {POSE_P99_GOAL_MS:g} ms",
            paced["pose_p99_ms"] < POSE_P99_GOAL_MS, f"{queries}; {paced['queries']} queries"),
        Row("`GET /pose` p99 during the flat-out packed ingest", f"{packed['pose_p99_ms']:.2f} ms",
            "the same query, no ingest", f"{floor['pose_p99_ms']:.2f} ms",
            f"{packed['pose_p99_ms'] / floor['pose_p99_ms']:.1f}×", "", None, f"{queries}; {packed['queries']} queries"),
        Row("a change visible in a `client.mirror()`, p99", f"{lag['p99_ms']:.2f} ms (p50 {lag['p50_ms']:.2f})",
            "a `GET /pose` round trip, p99", f"{lag['trip_p99_ms']:.2f} ms",
            f"{lag['p99_ms'] / lag['trip_p99_ms']:.1f}×", f"< {MIRROR_P99_GOAL_MS:g} ms",
            lag["p99_ms"] < MIRROR_P99_GOAL_MS, "post one sample, wait for the mirror to hold its seq"),
        Row("`mirror.pose(at=)` vs the library's `pose(at=)`", f"{lag['mirror_us']:.1f} µs",
            "`FrameTree.pose(at=)` on a copy", f"{lag['library_us']:.1f} µs",
            f"{lag['mirror_us'] / lag['library_us']:.2f}× the baseline", "≤ 1.1×",
            lag["mirror_us"] <= 1.1 * lag["library_us"], f"alternating blocks of {QUERY_BLOCK} calls, best block"),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.stream", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short phases (a smoke run)")
    args = parser.parse_args(argv)
    from .sizes import FULL, QUICK
    got = measure(Plan.of(QUICK if args.quick else FULL))
    print("## frametree live frames over the network (loopback)\n")
    print("  \n".join(header_lines()) + "\n")
    print("| measure | value | goal |")
    print("|---|---:|---:|")
    floor, lag = got["floor"], got["mirror"]
    print(f"| `GET /pose` with no ingest, p50 / p99 ({floor['queries']} queries) | "
          f"{floor['pose_p50_ms']:.2f} / {floor['pose_p99_ms']:.2f} ms | |")
    paced = got["paced"]
    print(f"| `GET /pose` during a packed ingest paced at {INGEST_GOAL:,} samples/s ({paced['samples_per_s']:,.0f} "
          f"reached), p50 / p99 ({paced['queries']} queries) | {paced['pose_p50_ms']:.2f} / "
          f"{paced['pose_p99_ms']:.2f} ms | p99 < 5 |")
    for form in FORMS:
        row = got[form]
        print(f"| ingest, one client, {BATCH}-sample batches, {form} form | {row['samples_per_s']:,.0f} samples/s "
              f"(client encoding {row['encode_us']:.2f} us/sample, not counted) | >= 50 000 |")
        print(f"| `GET /pose` during that ingest, p50 / p99 ({row['queries']} queries) | "
              f"{row['pose_p50_ms']:.2f} / {row['pose_p99_ms']:.2f} ms | p99 < 5 |")
    print(f"| mirror latency (send to visible in the mirror), p50 / p99 | {lag['p50_ms']:.2f} / {lag['p99_ms']:.2f} ms "
          f"(a round trip: p99 {lag['trip_p99_ms']:.2f} ms) | p99 < 10 |")
    print(f"| mirror pose(at=) vs library pose(at=) | {lag['mirror_us']:.1f} vs {lag['library_us']:.1f} us "
          f"({lag['mirror_us'] / lag['library_us']:.2f}x) | ~1x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
