"""Requests a second of the HTTP service: ``python -m bench.service_rps`` (``--quick`` for a smoke run).

``wrk`` (an HTTP load generator in C) drives ``GET /pose`` of the seed scene
(``scenes/prop_in_container.yaml``: the prop in the scene) over 16 keep-alive connections,
against three servers started side by side, each on the same uvicorn configuration as
``frametree serve`` (``frametree._service.server.server_config``: the same HTTP parser,
event loop and bounds):

* **ours**: the real ``frametree serve`` (a subprocess, as the CLI runs);
* **bare**: a bare ASGI app that answers every request with the same bytes (status,
  ``content-type``, body), the floor of the server itself;
* **FastAPI trivial**: a FastAPI app whose one route returns those bytes, what any
  FastAPI route costs before it does anything.

They are measured in turn (ours, bare, FastAPI), ``pairs`` times, and the medians are
reported: the machine's load moves all three alike, so the ratio to the bare app in the
same run is the measure to read. So is each server's CPU time a request (from
``/proc``, where there is one), which other processes on the cores do not inflate much. Where the machine has two cores or more and ``taskset``
is installed, ``wrk`` runs on one core and the servers on another, so the load generator
does not take the core it measures (the output says which). Without ``wrk`` the rows say
so and nothing runs. ``rows(sizes)`` gives the same measures as rows of ``python -m bench``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

from .machine import header_lines
from .report import Row, skipped
from .service_load import free_port, stop_server
from .sizes import Sizes

ROOT = Path(__file__).resolve().parents[1]
SEED = ROOT / "scenes" / "prop_in_container.yaml"
QUERY = "/pose?frame=prop&relative_to=scene"
CONNECTIONS = 16
#: Goals of the issue.
RPS_GOAL = 10_000
RATIO_GOAL = 0.7
P99_GOAL_MS = 5.0
SERVERS = ("ours", "bare", "FastAPI trivial")


@dataclass(frozen=True)
class Plan:
    """Seconds of one ``wrk`` run, and how many rounds of the three servers."""

    seconds: int
    pairs: int

    @classmethod
    def of(cls, sizes: Sizes) -> Plan:
        return {"full": cls(5, 5), "quick": cls(3, 3)}.get(sizes.name, cls(1, 1))


@dataclass(frozen=True)
class Pinning:
    """Command prefixes putting ``wrk`` and the servers on different cores, and what was done."""

    client: tuple[str, ...]
    server: tuple[str, ...]
    note: str

    @classmethod
    def here(cls) -> Pinning:
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        if len(cpus) >= 2 and shutil.which("taskset"):
            client, server = str(cpus[0]), ",".join(map(str, cpus[1:]))
            return cls(("taskset", "-c", client), ("taskset", "-c", server),
                       f"wrk pinned to core {client}, the servers to core(s) {server} (taskset)")
        return cls((), (), "wrk and the servers share the cores (no taskset, or one core)")


def _peer_app(kind: str, body: bytes, content_type: bytes) -> object:
    """The bare ASGI app answering ``body`` to everything, or the trivial FastAPI app."""
    if kind == "bare":
        start = {"type": "http.response.start", "status": 200,
                 "headers": [(b"content-length", str(len(body)).encode()), (b"content-type", content_type)]}
        reply = {"type": "http.response.body", "body": body}

        async def bare(scope: dict[str, object], receive: object, send: object) -> None:
            if scope["type"] == "http":
                await send(start)  # type: ignore[operator]
                await send(reply)  # type: ignore[operator]
            elif scope["type"] == "lifespan":  # (lifespan="on" waits for the startup to be acknowledged)
                while True:
                    message = await receive()  # type: ignore[operator]
                    await send({"type": f"{message['type']}.complete"})  # type: ignore[operator]
                    if message["type"] == "lifespan.shutdown":
                        return
        return bare
    from fastapi import FastAPI
    from fastapi.responses import Response

    app = FastAPI()

    @app.get("/pose")
    async def pose() -> Response:
        return Response(body, media_type=content_type.decode())

    return app


def _serve_peer(kind: str, body_file: str, content_type: str, port: int) -> None:
    """Serve a peer app on the configuration ``frametree serve`` uses (the subprocess's job)."""
    import uvicorn

    from frametree._service.server import server_config

    app = _peer_app(kind, Path(body_file).read_bytes(), content_type.encode())
    uvicorn.Server(server_config(app, host="127.0.0.1", port=port, log_level="warning")).run()


def _start(command: list[str], port: int, env: dict[str, str]) -> subprocess.Popen[bytes]:
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            env=env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            httpx.get(f"http://127.0.0.1:{port}/pose", timeout=1)
            return proc
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise RuntimeError(f"{' '.join(command)} exited with {proc.returncode}")
        time.sleep(0.05)
    stop_server(proc)
    raise RuntimeError(f"{' '.join(command)} did not start")


_UNITS = {"us": 1e-3, "ms": 1.0, "s": 1e3}


def _cpu_seconds(pid: int) -> float:
    """CPU time (user and system) process ``pid`` has used; NaN where ``/proc`` cannot say."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wrk(url: str, seconds: int, prefix: tuple[str, ...], pid: int) -> tuple[float, float, float]:
    """Requests a second, the p99 latency (ms) and the server's CPU time a request (µs) of one
    ``wrk`` run against ``url`` served by process ``pid``."""
    before = _cpu_seconds(pid)
    out = subprocess.run([*prefix, "wrk", "-t1", f"-c{CONNECTIONS}", f"-d{seconds}s", "--latency", url],
                         capture_output=True, text=True, timeout=seconds + 60, check=True).stdout
    cpu = _cpu_seconds(pid) - before
    if "Non-2xx" in out or "Socket errors" in out:
        raise RuntimeError(f"wrk saw errors against {url}:\n{out}")
    rate = re.search(r"Requests/sec:\s*([\d.]+)", out)
    count = re.search(r"(\d+) requests in", out)
    p99 = re.search(r"^\s*99%\s+([\d.]+)(us|ms|s)\s*$", out, re.MULTILINE)
    if rate is None or p99 is None or count is None:
        raise RuntimeError(f"unexpected wrk output:\n{out}")
    return float(rate.group(1)), float(p99.group(1)) * _UNITS[p99.group(2)], cpu / int(count.group(1)) * 1e6


def measure(plan: Plan) -> dict[str, dict[str, float]]:
    """Median requests/s and p99 (ms) of each of ``SERVERS``, measured in turn ``plan.pairs`` times."""
    pin = Pinning.here()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    procs: list[subprocess.Popen[bytes]] = []
    with tempfile.TemporaryDirectory(prefix="frametree-rps-") as tmp:
        try:
            scene = Path(tmp) / "scene.yaml"
            shutil.copyfile(SEED, scene)
            ports = {name: free_port() for name in SERVERS}
            procs.append(_start([*pin.server, sys.executable, "-m", "frametree", "serve", "--scene", str(scene),
                                 "--port", str(ports["ours"])], ports["ours"], env))
            reply = httpx.get(f"http://127.0.0.1:{ports['ours']}{QUERY}", timeout=30)
            reply.raise_for_status()
            body_file = Path(tmp) / "pose.json"
            body_file.write_bytes(reply.content)
            for kind, name in (("bare", "bare"), ("fastapi", "FastAPI trivial")):
                procs.append(_start([*pin.server, sys.executable, "-m", "bench.service_rps", "--serve", kind,
                                     str(body_file), reply.headers["content-type"], str(ports[name])],
                                    ports[name], env))
                assert httpx.get(f"http://127.0.0.1:{ports[name]}{QUERY}", timeout=30).content == reply.content
            runs: dict[str, list[tuple[float, float, float]]] = {name: [] for name in SERVERS}
            for _ in range(plan.pairs):
                for name, proc in zip(SERVERS, procs):
                    runs[name].append(_wrk(f"http://127.0.0.1:{ports[name]}{QUERY}", plan.seconds, pin.client,
                                           proc.pid))
        finally:
            for proc in procs:
                stop_server(proc)
    got = {name: {key: statistics.median(run[i] for run in got) for i, key in enumerate(("rps", "p99_ms", "cpu_us"))}
           for name, got in runs.items()}
    got["run"] = {"pairs": plan.pairs, "seconds": plan.seconds, "load": os.getloadavg()[0]}
    got["pinning"] = {"note": pin.note}  # type: ignore[dict-item]
    return got


def rows(sizes: Sizes) -> list[Row]:
    """The measures as rows of ``python -m bench`` (three fresh servers, a few seconds a run)."""
    what = f"`GET /pose` requests/s, {CONNECTIONS} keep-alive connections (wrk)"
    if shutil.which("wrk") is None:
        why = "wrk is not installed (apt install wrk, brew install wrk)"
        return [skipped(what, why, f"≥ {RPS_GOAL:,}/s, ≥ {RATIO_GOAL:g}× bare"),
                skipped("`GET /pose` p99 under that load", why, f"< {P99_GOAL_MS:g} ms")]
    got = measure(Plan.of(sizes))
    ours, bare, fast, run = got["ours"], got["bare"], got["FastAPI trivial"], got["run"]
    how = (f"median of {run['pairs']:.0f} rounds of `wrk -t1 -c{CONNECTIONS} -d{run['seconds']:.0f}s` against each "
           f"server in turn, the same uvicorn configuration; {got['pinning']['note']}; load average "
           f"{run['load']:.2f} at the end; server CPU a request {ours['cpu_us']:.1f} µs (bare {bare['cpu_us']:.1f}); "
           f"FastAPI's trivial route: {fast['rps']:,.0f}/s, p99 {fast['p99_ms']:.2f} ms, {fast['cpu_us']:.1f} µs")
    ratio = ours["rps"] / bare["rps"]
    return [
        Row(what, f"{ours['rps']:,.0f}/s", "a bare ASGI app returning the same bytes", f"{bare['rps']:,.0f}/s",
            f"{ratio:.2f}× the bare app", f"≥ {RPS_GOAL:,}/s and ≥ {RATIO_GOAL:g}×",
            ours["rps"] >= RPS_GOAL and ratio >= RATIO_GOAL, how),
        Row("`GET /pose` p99 under that load", f"{ours['p99_ms']:.2f} ms", "the bare app's p99",
            f"{bare['p99_ms']:.2f} ms", f"{ours['p99_ms'] / bare['p99_ms']:.2f}× the baseline",
            f"< {P99_GOAL_MS:g} ms", ours["p99_ms"] < P99_GOAL_MS, how),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.service_rps", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs (a smoke run)")
    parser.add_argument("--serve", nargs=4, metavar=("KIND", "BODY", "TYPE", "PORT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.serve:  # (a peer server, started by measure)
        kind, body, content_type, port = args.serve
        _serve_peer(kind, body, content_type, int(port))
        return 0
    if shutil.which("wrk") is None:
        print("skipped: wrk is not installed (apt install wrk, brew install wrk)")
        return 0
    from .sizes import FULL, QUICK
    got = measure(Plan.of(QUICK if args.quick else FULL))
    run = got["run"]
    print(f"## `GET /pose` requests/s, {CONNECTIONS} keep-alive connections\n")
    print("  \n".join(header_lines()) + "\n")
    print(f"Median of {run['pairs']:.0f} rounds of `wrk -t1 -c{CONNECTIONS} -d{run['seconds']:.0f}s --latency` against "
          f"each server in turn, every server on `frametree serve`'s uvicorn configuration; "
          f"{got['pinning']['note']}; load average {run['load']:.2f} at the end.\n")
    print("| server | requests/s | p99 | × bare | server CPU a request | × bare's |")
    print("|---|---:|---:|---:|---:|---:|")
    for name in SERVERS:
        print(f"| {name} | {got[name]['rps']:,.0f} | {got[name]['p99_ms']:.2f} ms | "
              f"{got[name]['rps'] / got['bare']['rps']:.2f} | {got[name]['cpu_us']:.1f} µs | "
              f"{got[name]['cpu_us'] / got['bare']['cpu_us']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
