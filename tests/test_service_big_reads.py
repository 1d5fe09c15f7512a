"""A big read does not hold the event loop: while a ``POST /poses`` of 5000 frames or a
``GET /snapshot`` of 100 000 samples is being computed, ``GET /health`` is answered (a
real server on loopback). Asserted as the longest wait between replies while the big one
is in flight, as a share of its whole time (``LONGEST_SHARE``), not as a duration (how
long each takes is in ``bench/big_reads.py``); replies merely arriving before the big one
prove nothing (on the loop, a dozen come in once it is free again). The big replies are
checked against a 4x4 oracle, so the work off the loop answers right.
"""

from __future__ import annotations

import threading
import time

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess

import frametree as ft
from frametree import _packed

FRAMES, TIMES = 5000, 20  # 100 000 poses: the most one request takes


@pytest.fixture(scope="module")
def crowded(tmp_path_factory):
    """A service whose scene has FRAMES live frames below ``scene``, TIMES samples each."""
    path = tmp_path_factory.mktemp("big") / "scene.yaml"
    path.write_text(SEED_SCENE)
    stamps = 0.1 * np.arange(TIMES)
    with ServiceProcess(path) as srv:
        stacks, declare = [], []
        for k in range(FRAMES):
            t = np.column_stack([np.full(TIMES, float(k)), stamps, np.zeros(TIMES)])
            stacks.append((f"f{k}", stamps, ft.Transform.from_translation(t).dual_quaternion))
            declare.append({"frame": f"f{k}", "parent": "scene"})
        r = httpx.post(srv.url + "/samples", content=_packed.pack(stacks, declare), timeout=300,
                       headers={"Content-Type": _packed.MEDIA_TYPE})
        assert r.status_code == 200, r.text
        yield srv


#: Longest wait between two replies (or the big request's sending and the first) while the
#: big read is in flight, as a share of the whole time it is in flight. On the event loop,
#: the big read's computation lets no /health through, so one wait spans most of it; off
#: it, /health is answered all along (each wait a GIL switch or two). A ratio of two times
#: in the same run, so it holds on a slow or loaded machine as on a fast one.
LONGEST_SHARE = 0.5


def _answered_during(srv: ServiceProcess, big: dict) -> tuple[list[str], float]:
    """Send ``big`` (httpx.request keyword arguments) and ask ``/health`` again and again,
    each once the one before it is in, until the big reply is in: the order the replies
    came in, and the longest wait between two of them as a share of the big one's time."""
    order: list[str] = []
    done, started = threading.Event(), threading.Event()
    span: list[float] = []  # the big one's sending and its reply

    def send_big() -> None:
        with httpx.Client(timeout=600) as http:
            request = http.build_request(**big)
            span.append(time.perf_counter())
            started.set()
            r = http.send(request)
        span.append(time.perf_counter())
        assert r.status_code == 200, r.text[:300]
        big["reply"] = r
        order.append("big")
        done.set()

    small: list[float] = []  # when each /health reply came in
    with httpx.Client(base_url=srv.url, timeout=600) as http:
        assert http.get("/health").status_code == 200  # the connection is open before the big one goes
        thread = threading.Thread(target=send_big)
        thread.start()
        started.wait()
        while not done.is_set():
            assert http.get("/health").status_code == 200
            small.append(time.perf_counter())
            if not done.is_set():
                order.append("health")
    thread.join()
    times = [span[0], *(t for t in small if t < span[1]), span[1]]
    longest = max(later - sooner for sooner, later in zip(times, times[1:]))
    return order, longest / (span[1] - span[0])


def test_health_is_answered_while_a_big_post_poses_is_computed(crowded):
    big = {"method": "POST", "url": crowded.url + "/poses",  # 5000 poses, a small reply: the work is the poses
           "json": {"frames": [f"f{k}" for k in range(FRAMES)], "relative_to": "prop", "at": 1.05}}
    order, longest = _answered_during(crowded, big)
    assert order[-1] == "big" and order.count("health") >= 3 and longest < LONGEST_SHARE, (order.count("health"), longest)
    poses = big["reply"].json()["poses"]
    assert len(poses) == FRAMES
    # oracle: tf_prop_f = (tf_scene_container tf_container_prop)^-1 tf_scene_f, as 4x4 matrices
    container = np.eye(4)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    container[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    prop = np.eye(4)
    prop[2, 3] = 100
    for k in (0, 1234, FRAMES - 1):
        frame = np.eye(4)
        frame[:3, 3] = [k, 1.05, 0]  # linear between the samples at 1.0 and 1.1: (k, 1.0, 0) and (k, 1.1, 0)
        want = np.linalg.inv(container @ prop) @ frame
        assert np.allclose(ft.Transform.from_dual_quaternion(poses[k]["dual_quaternion"]).as_matrix(), want,
                           atol=1e-9)


def test_health_is_answered_while_a_big_snapshot_is_read(crowded):
    big = {"method": "GET", "url": crowded.url + "/snapshot"}
    order, longest = _answered_during(crowded, big)
    assert order[-1] == "big" and order.count("health") >= 3 and longest < LONGEST_SHARE, (order.count("health"), longest)
    body = big["reply"].json()
    frames = {f["name"]: f for f in body["frames"]}
    assert len(body["live"]) == FRAMES and len(frames) == FRAMES + 3
    item = frames["f4321"]
    assert item["stamps"] == (0.1 * np.arange(TIMES)).tolist()
    held = ft.Transform.from_dual_quaternion(item["dual_quaternions"]).translation
    assert np.array_equal(held, np.column_stack([np.full(TIMES, 4321.0), 0.1 * np.arange(TIMES), np.zeros(TIMES)]))
