"""The zenoh bus: ``python -m bench.bus`` (``--quick`` for a smoke run).

Two measures, each against a peer measured in the same run, probes of the two
alternating so that both see the same machine (the 2 cores are shared):

* **bus to a bus mirror in another process**: this process publishes one sample at a
  time (``Bus.publish``); a follower process holds a ``BusMirror`` and notes when each
  sample is visible in it (``wait_for`` returns). The peer: a raw zenoh ``put`` of a few
  bytes from this process's session to a subscriber callback in the follower's. Both
  processes read the same clock (``CLOCK_MONOTONIC``, system-wide), so the latency is
  the follower's clock at arrival less the publisher's at sending.
* **``serve --zenoh``**: ``POST /samples`` of one sample to a bridged service, until it
  is visible in a ``BusMirror`` in this process, against the same post until a
  ``client.mirror()`` (the HTTP event stream) holds it.

Goal for both (the issue's mirror goal): p99 under 10 ms on loopback. Sessions listen
on ``tcp/127.0.0.1`` ports only, multicast scouting off. Every phase is bounded in
count and time. ``rows(sizes)`` gives the rows of ``python -m bench``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import frametree as ft

from .report import Row, section_main, skipped
from .service_load import free_port, start_server, write_scene
from .sizes import Sizes

#: The issue's mirror goal.
P99_GOAL_MS = 10.0
#: Seconds between two probes (a probe is not sent before the last one arrived).
GAP = 0.002
#: The first probe's stamp (warm-up samples come before it).
T0 = 1000.0
#: Seconds a probe may take before the run gives up.
PATIENCE = 10.0
RAW_KEY = "bench/raw"
ACK_KEY = "bench/ack"
_WHAT_BUS = "a sample on the bus visible in a `BusMirror` in another process, p99"
_WHAT_SERVE = "`POST /samples` to `serve --zenoh` visible in a bus mirror, p99"


@dataclass(frozen=True)
class Plan:
    """Probes per path."""

    probes: int

    @classmethod
    def of(cls, sizes: Sizes) -> Plan:
        return {"full": cls(600), "quick": cls(200)}.get(sizes.name, cls(20))


def _now() -> float:
    return time.clock_gettime(time.CLOCK_MONOTONIC)


def _endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


def _ms(latencies: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(latencies), q)) * 1e3


# --------------------------------------------------------------------------- across two processes
def follow(hub: str, count: int) -> None:
    """(The follower process) a bus mirror and a raw subscriber; print when each probe arrived."""
    raw: dict[int, float] = {}
    with ft.Bus(listen=[_endpoint()], connect=[hub]) as bus:
        bus.session.declare_subscriber(RAW_KEY, lambda s: raw.setdefault(int(s.payload.to_bytes()), _now()))
        mirror = bus.mirror()
        deadline = time.monotonic() + 60
        while not (mirror.wait_for("probe", 0.0, 0.05) and -1 in raw):  # the publisher's warm-up reached us
            if time.monotonic() > deadline:
                raise SystemExit("no warm-up sample reached the follower")
        bus.session.put(ACK_KEY, b"ready")
        seen = []
        for k in range(count):
            if not mirror.wait_for("probe", T0 + k * GAP, PATIENCE):
                raise SystemExit(f"probe {k} did not reach the bus mirror")
            seen.append(_now())
        while len(raw) <= count and time.monotonic() < deadline + 60:
            time.sleep(0.01)
        json.dump({"bus": seen, "raw": [raw.get(k) for k in range(count)]}, sys.stdout)


_FOLLOWER = """import sys
from bench.bus import follow
follow(sys.argv[1], int(sys.argv[2]))
"""


def across(count: int) -> dict[str, list[float]]:
    """Latencies (s) of ``count`` bus probes and ``count`` raw zenoh probes to another process."""
    hub = _endpoint()
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    with ft.Bus(listen=[hub]) as bus:
        ready = threading.Event()
        bus.session.declare_subscriber(ACK_KEY, lambda _: ready.set())
        proc = subprocess.Popen([sys.executable, "-c", _FOLLOWER, hub, str(count)], stdout=subprocess.PIPE, env=env)
        try:
            one = ft.Transform.identity()
            deadline = time.monotonic() + 60
            warm = 0
            while not ready.wait(0.1):  # until the follower's subscriptions reached this session
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise SystemExit("the follower did not start")
                bus.publish("probe", one, warm * GAP, parent="world")
                bus.session.put(RAW_KEY, b"-1")
                warm += 1
            sent: dict[str, list[float]] = {"bus": [], "raw": []}
            for k in range(count):
                sent["raw"].append(_now())
                bus.session.put(RAW_KEY, str(k).encode())
                time.sleep(GAP)
                sent["bus"].append(_now())
                bus.publish("probe", one, T0 + k * GAP)
                time.sleep(GAP)
            out, _ = proc.communicate(timeout=PATIENCE + 120)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    if proc.returncode:
        raise RuntimeError(f"the follower exited with {proc.returncode}")
    got = json.loads(out)
    return {path: [r - s for r, s in zip(got[path], sent[path]) if r is not None] for path in ("bus", "raw")}


# --------------------------------------------------------------------------- serve --zenoh
def bridged(count: int) -> dict[str, list[float]]:
    """Latencies (s) from ``POST /samples`` to a bus mirror and to an HTTP mirror, ``count`` each."""
    with tempfile.TemporaryDirectory() as folder:
        scene = Path(folder) / "scene.yaml"
        write_scene(scene, 10)
        port, here = free_port(), _endpoint()
        proc = start_server(scene, port, ("--zenoh-listen", here))
        try:
            with ft.Client(f"http://127.0.0.1:{port}") as client, client.mirror() as http_mirror, \
                    ft.Bus(listen=[_endpoint()], connect=[here]) as bus:
                bus_mirror = bus.mirror()
                client.add_samples(declare=[{"frame": "probe", "parent": "world"}])
                one = ft.Transform.identity()
                deadline, warm = time.monotonic() + 60, 0
                while True:  # until the service's publications reach this session
                    client.add_samples(client.sample_list("probe", one, warm * GAP))
                    if bus_mirror.wait_for("probe", warm * GAP, 0.1):
                        break
                    if time.monotonic() > deadline:
                        raise SystemExit("the bridged service's samples did not reach the bus mirror")
                    warm += 1
                lags: dict[str, list[float]] = {"bus": [], "http": []}
                for k in range(2 * count):
                    stamp = T0 + k * GAP
                    measured = "bus" if k % 2 == 0 else "http"
                    start = _now()
                    seq = client.add_samples(client.sample_list("probe", one, stamp))["seq"]
                    waits = {"bus": lambda: bus_mirror.wait_for("probe", stamp, PATIENCE),
                             "http": lambda: http_mirror.wait(seq, PATIENCE)}
                    if not waits[measured]():
                        raise SystemExit(f"probe {k} did not reach the {measured} mirror")
                    lags[measured].append(_now() - start)
                    waits["http" if measured == "bus" else "bus"]()  # both settled before the next
                    time.sleep(GAP)
                bus_mirror.close()
        finally:
            proc.terminate()
            proc.wait(10)
    return lags


def rows(sizes: Sizes) -> list[Row]:
    """The bus rows of ``python -m bench`` (skipped, saying why, without the zenoh extra)."""
    goal = f"< {P99_GOAL_MS:g} ms"
    try:
        import zenoh  # noqa: F401
    except ImportError:
        why = "the zenoh extra is not installed (pip install 'frametree[zenoh]')"
        return [skipped(_WHAT_BUS, why, goal), skipped(_WHAT_SERVE, why, goal)]
    count = Plan.of(sizes).probes
    two, served = across(count), bridged(count)
    return [_row(_WHAT_BUS, two["bus"], "raw zenoh `put` to a subscriber, same two processes", two["raw"], goal,
                 f"{count} probes each, alternating, {GAP * 1e3:g} ms apart; publisher and follower processes "
                 "on this machine, one clock"),
            _row(_WHAT_SERVE, served["bus"], "the same post until a `client.mirror()` holds it", served["http"], goal,
                 f"{count} probes each, alternating, one sample a post; service, client and mirrors on this machine")]


def _row(what: str, ours: list[float], peer: str, base: list[float], goal: str, how: str) -> Row:
    p99, base_p99 = _ms(ours, 99), _ms(base, 99)
    return Row(what, f"{p99:.2f} ms (p50 {_ms(ours, 50):.2f})", peer, f"{base_p99:.2f} ms (p50 {_ms(base, 50):.2f})",
               f"{p99 / base_p99:.1f}×", goal, p99 < P99_GOAL_MS, how)


def main(argv: list[str] | None = None) -> int:
    """``python -m bench.bus [--quick]``: this section alone, as a table."""
    return section_main("bus", __doc__, rows, argv, quick="fewer probes (a smoke run)")


if __name__ == "__main__":
    sys.exit(main())
