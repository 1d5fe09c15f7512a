"""Load on the HTTP service: ``python -m bench.service_load`` (``--quick`` for a smoke run).

For a 10-frame and a 10 000-frame scene it starts a real service on a free loopback
port (a subprocess, as ``frametree serve`` runs) and measures, with 1, 8 and 32
concurrent clients (each its own keep-alive HTTP/1.1 connection, driven by a lean
asyncio client so the load generator does not eat the cores the service needs):

* pose queries per second (``GET /pose`` between random frames), their latency and
  the service's CPU time per query;
* write latency (``PUT /frames/{name}`` replacing a random leaf's pose): every reply
  comes after the change is fsynced, so this is the durable-write latency, and
  "writes per save" shows how many writes group commit put into one fsync.

Every phase is bounded in count and time. Client and server share this machine's
cores, so the figures are for the pair, on loopback. Prints one Markdown table.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote, urlencode

import httpx

from .machine import header_lines

SIZES = (10, 10_000)
CLIENTS = (1, 8, 32)


@dataclass
class Phase:
    """One measured phase: operations done, seconds taken, latencies (s)."""

    count: int
    seconds: float
    latencies: list[float]

    @property
    def rate(self) -> float:
        return self.count / self.seconds if self.seconds else 0.0

    def pct(self, p: float) -> float:
        lat = sorted(self.latencies)
        return lat[min(len(lat) - 1, int(p / 100 * len(lat)))] if lat else float("nan")


def write_scene(path: Path, n: int, seed: int = 7) -> list[str]:
    """A random recursive tree of ``n`` frames: each frame's parent drawn uniformly among the
    earlier ones (depth grows like ln n: about 10 at 10 000 frames)."""
    rng = random.Random(seed)
    names = ["world"] + [f"f{i}" for i in range(1, n)]
    lines = ["# service load benchmark scene", "frametree: 1", "units: {angle: deg, length: m}", "frames:",
             "  world: {}"]
    for i in range(1, n):
        parent = names[rng.randrange(0, i)]
        t = [round(rng.uniform(-1, 1), 6) for _ in range(3)]
        axis = [round(rng.uniform(-1, 1), 6) for _ in range(3)]
        lines.append(f"  {names[i]}: {{parent: {parent}, translation: {t}, "
                     f"rotation: {{axis: {axis}, angle: {round(rng.uniform(0, 180), 4)}}}}}")
    path.write_text("\n".join(lines) + "\n")
    return names


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(scene: Path, port: int, extra: tuple[str, ...] = ()) -> subprocess.Popen[bytes]:
    """``frametree serve`` on ``port`` (with ``extra`` arguments), once it answers ``/health``."""
    proc = subprocess.Popen([sys.executable, "-m", "frametree", "serve", "--scene", str(scene), "--port", str(port),
                             *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise SystemExit(f"service exited with {proc.returncode}")
        time.sleep(0.05)
    proc.kill()
    raise SystemExit("service did not start")


def stop_server(proc: subprocess.Popen[bytes]) -> None:
    """Stop a service ``start_server`` started (killed if it does not stop within 10 s)."""
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


class Connection:
    """One keep-alive HTTP/1.1 connection with just enough of the protocol for this load.

    A lean client on purpose: httpx spends more CPU per request than the service does,
    and client and server share the cores, so httpx would measure mostly itself.
    """

    def __init__(self, port: int) -> None:
        self.port = port
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def open(self) -> None:
        self.reader, self.writer = await asyncio.open_connection("127.0.0.1", self.port)

    async def request(self, method: str, path: str, body: bytes = b"") -> tuple[int, bytes]:
        assert self.reader is not None and self.writer is not None
        head = (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {len(body)}\r\n"
                "Content-Type: application/json\r\n\r\n").encode()
        self.writer.write(head + body)
        await self.writer.drain()
        status_line = await self.reader.readline()
        length = 0
        while True:
            line = await self.reader.readline()
            if line in (b"\r\n", b""):
                break
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                length = int(value)
        payload = await self.reader.readexactly(length) if length else b""
        return int(status_line.split()[1]), payload

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            await self.writer.wait_closed()


def server_cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far (Linux /proc; 0 elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


async def run_phase(port: int, clients: int, max_ops: int, max_seconds: float, make_request) -> Phase:
    """``clients`` connections issuing requests until ``max_ops`` are done or time is up."""
    latencies: list[float] = []
    done = 0
    conns = [Connection(port) for _ in range(clients)]
    await asyncio.gather(*(c.open() for c in conns))
    for c in conns:  # warm up (not timed)
        await c.request("GET", "/health")

    async def worker(k: int) -> None:
        nonlocal done
        rng = random.Random(k)
        conn = conns[k]
        while done < max_ops and time.perf_counter() < deadline:
            done += 1
            method, path, body = make_request(rng)
            t0 = time.perf_counter()
            status, payload = await conn.request(method, path, body)
            latencies.append(time.perf_counter() - t0)
            if status >= 300:
                raise SystemExit(f"{method} {path}: {status} {payload[:200]!r}")

    start = time.perf_counter()
    deadline = start + max_seconds
    await asyncio.gather(*(worker(k) for k in range(clients)))
    elapsed = time.perf_counter() - start
    await asyncio.gather(*(c.close() for c in conns))
    return Phase(len(latencies), elapsed, latencies)


def bench_size(n: int, clients_list: tuple[int, ...], seconds: float, max_ops: int) -> list[list[str]]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="frametree-load-") as folder:
        scene = Path(folder) / "scene.yaml"
        names = write_scene(scene, n)
        leaves = names[max(1, n - max(5, n // 10)):]  # replace late frames (mostly leaves)
        port = free_port()
        url = f"http://127.0.0.1:{port}"
        proc = start_server(scene, port)
        try:
            parents = {f["name"]: f["parent"] for f in httpx.get(url + "/frames").json()["frames"]}
            for clients in clients_list:
                def pose(rng: random.Random):
                    query = urlencode({"frame": rng.choice(names), "relative_to": rng.choice(names)})
                    return "GET", f"/pose?{query}", b""

                cpu0 = server_cpu_seconds(proc.pid)
                reads = asyncio.run(run_phase(port, clients, max_ops, seconds, pose))
                cpu_per_pose = (server_cpu_seconds(proc.pid) - cpu0) / max(reads.count, 1)
                commits0 = httpx.get(url + "/health").json()["commits"]

                def put(rng: random.Random):
                    name = rng.choice(leaves)
                    body = {"parent": parents[name], "translation": [rng.random(), rng.random(), rng.random()],
                            "rotation": {"rpy": [rng.random(), rng.random(), rng.random()]}}
                    return "PUT", f"/frames/{quote(name, safe='')}", json.dumps(body).encode()

                writes = asyncio.run(run_phase(port, clients, max_ops // 4, seconds, put))
                commits = httpx.get(url + "/health").json()["commits"] - commits0
                rows.append([f"{n:,}", str(clients), f"{reads.rate:,.0f}", f"{reads.pct(50) * 1e3:.2f}",
                             f"{reads.pct(99) * 1e3:.2f}", f"{cpu_per_pose * 1e3:.2f}", f"{writes.rate:,.0f}", f"{writes.pct(50) * 1e3:.2f}",
                             f"{writes.pct(99) * 1e3:.2f}", f"{writes.count / max(commits, 1):.1f}"])
                print(f"  {n} frames, {clients} clients: {reads.count} poses in {reads.seconds:.1f} s, "
                      f"{writes.count} writes in {writes.seconds:.1f} s", file=sys.stderr)
        finally:
            stop_server(proc)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.service_load", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short phases (a smoke run)")
    parser.add_argument("--seconds", type=float, default=None, help="longest time per phase (default 3)")
    args = parser.parse_args(argv)
    seconds = args.seconds or (0.5 if args.quick else 3.0)
    max_ops = 500 if args.quick else 20_000
    rows = []
    for n in SIZES:
        rows += bench_size(n, CLIENTS, seconds, max_ops)
    print("## frametree service under load (loopback)\n")
    print("  \n".join(header_lines()) + f"  \nTemp folder: {tempfile.gettempdir()}\n")
    head = ["frames", "clients", "pose q/s", "pose p50 ms", "pose p99 ms", "server CPU ms/pose", "writes/s", "write p50 ms",
            "write p99 ms", "writes per save"]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---:" for _ in head) + "|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print("\nEvery write reply comes after its change is fsynced; group commit batches concurrent writes "
          "into one save. Client and server share the machine's cores.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
