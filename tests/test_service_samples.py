"""Live frames over the network: batches of samples into a real service on loopback,
queries at times, resumable events, and mirrors that follow them."""

from __future__ import annotations

import threading

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp
from service_helpers import SEED_SCENE, ServiceProcess, wait_until

import frametree as ft

HISTORY = 5.0


@pytest.fixture
def served(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path, extra=["--history", str(HISTORY)]) as srv, ft.Client(srv.url) as client:
        yield srv, client


@pytest.fixture(scope="module")
def served_arm(tmp_path_factory):
    """One server for the module's refused requests, with a live frame ``arm`` holding one sample
    at t=0: a request that is refused changes nothing, so they can share it."""
    path = tmp_path_factory.mktemp("refused") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path, extra=["--history", str(HISTORY)]) as srv, ft.Client(srv.url) as client:
        client.add_samples([{"frame": "arm", "stamp": 0.0}], declare=[_declare("arm")])
        yield srv, client


def _declare(name: str, parent: str = "scene", interpolation: str = "linear") -> dict:
    return {"frame": name, "parent": parent, "interpolation": interpolation}


def _turning(n: int, t0: float = 0.0, dt: float = 0.01, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` stamps, translations and wxyz quaternions of a frame that wanders and turns."""
    rng = np.random.default_rng(seed)
    stamps = t0 + dt * np.arange(n)
    xyz = np.cumsum(rng.normal(0, 0.01, (n, 3)), axis=0)
    angles = np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0)
    xyzw = Rotation.from_rotvec(angles).as_quat()
    return stamps, xyz, np.column_stack([xyzw[:, 3], xyzw[:, :3]])


def _samples(frame: str, stamps, xyz, wxyz) -> list[dict]:
    return [{"frame": frame, "stamp": float(t), "translation": p.tolist(), "rotation": {"wxyz": q.tolist()}}
            for t, p, q in zip(stamps, xyz, wxyz)]


def _oracle(stamps, xyz, wxyz, at):
    """Linear interpolation by hand: lerp of the translation, scipy's Slerp of the rotation."""
    rot = Rotation.from_quat(np.column_stack([wxyz[:, 1:], wxyz[:, 0]]))
    pos = np.column_stack([np.interp(at, stamps, xyz[:, k]) for k in range(3)])
    return pos, Slerp(stamps, rot)(at).as_matrix()


# --------------------------------------------------------------------------- ingest
def test_a_batch_declares_and_adds_then_queries_interpolate_like_an_oracle(served):
    srv, client = served
    stamps, xyz, wxyz = _turning(200)
    reply = client.add_samples(_samples("arm", stamps, xyz, wxyz), declare=[_declare("arm", "prop")])
    assert reply["accepted"] == 200
    at = np.random.default_rng(1).uniform(stamps[0], stamps[-1], 20)
    pos, rot = _oracle(stamps, xyz, wxyz, at)
    got = client.pose("arm", "prop", at=at)
    assert np.allclose(got.translation, pos, atol=1e-9)
    assert np.allclose(got.as_matrix()[:, :3, :3], rot, atol=1e-9)
    one = client.pose("arm", "prop", at=float(at[3]))  # GET /pose?at=
    assert np.allclose(one.translation, pos[3], atol=1e-9)
    # the prop is 1 m up in the container: arm in container = prop's pose * arm's
    arm, prop = client.poses(["arm", "prop"], "container", at=at[:2])
    assert np.allclose(arm.translation, pos[:2] + [0, 0, 100], atol=1e-9)
    assert len(prop) == 2
    with pytest.raises(ft.ExtrapolationError) as err:
        client.pose("arm", "prop", at=stamps[-1] + 1)
    assert err.value.kind == "future" and err.value.status == 409


@pytest.mark.parametrize("bad, expect", [
    ([{"frame": "arm", "stamp": 1, "rotation": {"wxyz": [0, 0, 0, 0]}}], "samples[1].rotation.wxyz"),
    ([{"frame": "arm", "stamp": "soon"}], "samples[1].stamp"),
    ([{"frame": "nobody", "stamp": 1}], "unknown frame 'nobody'"),
    ([{"frame": "prop", "stamp": 1}], "not a live frame"),
    ([{"frame": "arm", "stamp": 1, "translation": [0, 0, 0], "matrix": np.eye(4).tolist()}], "samples[1]"),
    ([{"frame": "arm", "stamps": [1, 2], "dual_quaternions": [[1, 0, 0, 0, 0, 0, 0, 0]]}],
     "samples[1].dual_quaternions: expected one dual quaternion per stamp"),
    ([{"frame": "arm", "stamp": 2.0}, {"frame": "arm", "stamps": [1], "dual_quaternions": [[0] * 8]}],
     "samples[2].dual_quaternions"),
])
def test_a_bad_batch_changes_nothing(served_arm, bad, expect):
    srv, client = served_arm
    before_file, before = srv.scene.read_text(), client.snapshot()
    good = {"frame": "arm", "stamp": 0.5, "translation": [1, 2, 3]}
    with pytest.raises(ft.FrameTreeError) as err:
        client.add_samples([good, *bad], declare=[_declare("other")])
    assert expect in str(err.value)
    after = client.snapshot()
    assert after["frames"] == before["frames"] and after["seq"] == before["seq"]
    assert srv.scene.read_text() == before_file


def test_the_stacked_form_is_the_per_sample_form(served):
    srv, client = served
    stamps, xyz, wxyz = _turning(50)
    tf = ft.Transform.from_quaternion(wxyz, translation=xyz)
    mixed = [*_samples("a", stamps[:10], xyz[:10], wxyz[:10]), *client.sample_list("b", tf, stamps)]
    client.add_samples(mixed, declare=[_declare("a"), _declare("b")])
    client.add_samples(_samples("a", stamps[10:], xyz[10:], wxyz[10:]))
    at = np.linspace(stamps[0], stamps[-1], 30)
    assert np.all(client.pose("a", "b", at=at).approx_equal(ft.Transform.identity(30)))


def test_bad_bodies_get_the_error_table(served_arm):
    srv, client = served_arm
    cases = [
        (b"not json", 400, "malformed_json"),
        (b'{"samples": [], "extra": 1}', 422, "invalid_request"),
        (b'{"declare": [{"frame": "a", "parent": "nowhere"}]}', 404, "unknown_frame"),
        (b'{"declare": [{"frame": "prop", "parent": "scene"}]}', 409, "duplicate_frame"),
        (b'{"declare": [{"frame": "a", "parent": "scene", "interpolation": "cubic"}]}', 422, "invalid_request"),
        (b'{"samples": [{"frame": "a", "stamp": 1e400}]}', 422, "invalid_frame"),
    ]
    for body, status, code in cases:
        r = httpx.post(srv.url + "/samples", content=body, headers={"Content-Type": "application/json"})
        assert (r.status_code, r.json()["error"]) == (status, code), body
        assert r.json()["detail"]


def test_samples_stay_in_memory_and_the_file_keeps_its_frames(served):
    srv, client = served
    text = srv.scene.read_text()
    client.add_samples([{"frame": "arm", "stamp": 0.0}], declare=[_declare("arm")])
    assert srv.scene.read_text() == text  # not written to the file
    client.set_frame("tool", parent="prop", translation=[0, 0, 1])  # a durable write beside them
    assert "tool" in srv.scene.read_text() and "arm" not in srv.scene.read_text()
    assert "arm" in client.snapshot()["live"]
    with pytest.raises(ft.DuplicateFrameError):
        client.set_frame("arm", parent="scene")
    with pytest.raises(ft.UnknownFrameError):  # a file frame cannot hang below a live one
        client.set_frame("tip", parent="arm")
    client.add_samples(declare=[_declare("hand", "tool")])
    client.remove_frame("tool")  # its live frames go with it
    assert "hand" not in client.frames() and "arm" in client.frames()


def test_the_history_window_is_kept_under_load(served):
    srv, client = served
    client.add_samples(declare=[_declare("arm")])
    for k in range(40):  # 40 batches of 100 samples, 0.01 s apart: 40 s of data
        stamps = 1.0 * k + 0.01 * np.arange(100)
        client.add_samples(client.sample_list("arm", ft.Transform.from_translation(np.ones((100, 3))), stamps))
    first, last = client.snapshot()["frames"][-1]["stamps"][0], 39.99
    assert client.pose_report("arm", "scene")["stamp"] == last
    assert last - HISTORY <= first <= last - HISTORY + 0.011
    with pytest.raises(ft.ExtrapolationError):
        client.pose("arm", "scene", at=last - HISTORY - 0.5)
    with pytest.raises(ft.FrameTreeError, match="older than the history window"):
        client.add_samples([{"frame": "arm", "stamp": 1.0}])


def test_queries_during_ingest_see_whole_batches(served):
    srv, client = served
    client.add_samples([{"frame": "arm", "stamp": 0.0, "translation": [0, 0, 0]}], declare=[_declare("arm")])
    done = threading.Event()
    problems = []

    def write():
        with ft.Client(srv.url) as writer:
            for k in range(1, 41):  # batch k: x = k over (k - 1, k] / 10 (all within the window)
                stamps = (k - 1 + 0.01 * np.arange(1, 101)) / 10
                writer.add_samples(writer.sample_list(
                    "arm", ft.Transform.from_translation(np.column_stack([np.full(100, k), np.zeros((100, 2))])), stamps))
        done.set()

    thread = threading.Thread(target=write)
    thread.start()
    try:
        while not done.is_set():
            report = client.pose_report("arm", "scene")
            stamp, x = report["stamp"], report["translation"][0]
            if not abs(stamp * 10 - x) < 1e-9:  # a batch is seen whole (its last stamp) or not at all
                problems.append((stamp, x))
            assert np.isclose(client.pose("arm", "scene", at=0.0).translation[0], 0.0)
    finally:
        thread.join()
    assert problems == []


# --------------------------------------------------------------------------- events
def _stream_ids(stream, n):
    return [(e.seq, e.id) for e in stream.take(n)]


def test_events_resume_by_last_event_id_without_loss_or_repeat(served):
    srv, client = served
    client.add_samples(declare=[_declare("arm")])
    with client.events(timeout=10) as stream:
        for k in range(3):
            client.add_samples([{"frame": "arm", "stamp": float(k)}])
        seen = stream.take(3)
    assert all(e.kind == "samples" and e.data["stamp"] == k for k, e in enumerate(seen))
    # dropped after the second: resume from its id
    client.add_samples([{"frame": "arm", "stamp": 3.0}])
    client.set_frame("tool", parent="prop")
    with client.events(timeout=10, last_event_id=seen[1].id) as stream:
        again = stream.take(3)
    assert [e.seq for e in again] == [seen[2].seq, seen[2].seq + 1, seen[2].seq + 2]
    assert [e.kind for e in again] == ["samples", "samples", "created"]
    # an id from before the backlog or from another run of the service: told to resync
    for stale in ("0-1", "nothing", f"{seen[0].id.split('-')[0]}-999999"):
        with client.events(timeout=10, last_event_id=stale) as stream:
            assert next(stream).kind == "resync"


def test_a_reader_that_never_reads_does_not_stall_writers(served):
    srv, client = served
    client.add_samples(declare=[_declare("arm")])
    # a raw socket that subscribes and then never reads a byte
    import socket
    host, port = srv.url.split("//")[1].split(":")
    lazy = socket.create_connection((host, int(port)))
    lazy.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    lazy.sendall(f"GET /events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
    try:
        block = ft.Transform.from_translation(np.ones((2000, 3)))
        for k in range(60):  # 120 000 samples, more than the lazy reader's socket holds
            client.add_samples(client.sample_list("arm", block, 2.0 * k + 0.001 * np.arange(2000)))
        assert client.health()["status"] == "ok"
        assert client.pose_report("arm", "scene")["stamp"] == pytest.approx(2.0 * 59 + 1.999)
    finally:
        lazy.close()


def test_the_broker_bounds_a_lazy_stream_by_samples_and_resumes_from_its_backlog():
    import asyncio

    from frametree._service.events import Broker

    def batch(count: int) -> dict:
        return {"kind": "samples", "frame": None, "parent": None, "source": "api", "count": count}

    async def run() -> tuple[list[dict], list[dict], list[dict], list[dict]]:
        broker = Broker(queue_samples=1000, backlog_events=4, backlog_samples=10_000)
        lazy = broker.subscribe()
        for _ in range(6):  # 6 x 300 samples: the lazy stream overflows at the fourth
            broker.publish([batch(300)])
        held = [lazy.get_nowait() for _ in range(lazy.qsize())]
        resumed = broker.subscribe(broker.event_id(3))  # events 4..6 are kept: exactly those
        again = [resumed.get_nowait() for _ in range(resumed.qsize())]
        too_old = broker.subscribe(broker.event_id(1))  # event 2 is no longer kept
        stale = [too_old.get_nowait() for _ in range(too_old.qsize())]
        other_run = broker.subscribe("abcdef-5")
        return held, again, stale, [other_run.get_nowait() for _ in range(other_run.qsize())]

    held, again, stale, other = asyncio.run(run())
    assert [e["kind"] for e in held] == ["resync", "samples", "samples"] and held[0]["seq"] == 4
    assert [e["seq"] for e in again] == [4, 5, 6]
    assert [e["kind"] for e in stale] == ["resync"] and [e["kind"] for e in other] == ["resync"]


# --------------------------------------------------------------------------- mirrors
def test_a_mirror_follows_1e5_samples_and_answers_as_the_service(served):
    srv, client = served
    frames = ["wheel_l", "wheel_r", "base", "camera"]
    declare = [_declare("base"), _declare("wheel_l", "base"), _declare("wheel_r", "base"),
               _declare("camera", "base", "sclerp")]
    with client.mirror() as mirror:
        n, per = 100_000, 25_000
        tracks = {f: _turning(per, dt=HISTORY / per, seed=i) for i, f in enumerate(frames)}
        reply = None
        for k in range(0, per, 5000):  # 20 batches of 5000 samples
            batch = [s for f in frames for s in _samples(f, *(a[k:k + 5000] for a in tracks[f]))]
            reply = client.add_samples(batch, declare=declare if k == 0 else ())
        assert len(frames) * per == n
        assert mirror.wait(reply["seq"], timeout=30)
        rng = np.random.default_rng(7)
        at = rng.uniform(0.001, HISTORY * 0.999, 100)
        for frame, ref in [("camera", "scene"), ("wheel_l", "wheel_r"), ("prop", "camera")]:
            there = client.pose(frame, ref, at=at)
            here = mirror.pose(frame, relative_to=ref, at=at)
            assert np.allclose(there.dual_quaternion * np.sign(there.dual_quaternion[:, :1]),
                               here.dual_quaternion * np.sign(here.dual_quaternion[:, :1]), atol=1e-12)
        # and against an oracle for a frame straight below the root
        pos, rot = _oracle(*tracks["base"], at)
        assert np.allclose(mirror.pose("base", relative_to="scene", at=at).translation, pos, atol=1e-9)
        assert mirror.snapshots == 1  # no gap: one snapshot, then only events


def test_a_mirror_resumes_across_a_service_restart(served):
    srv, client = served
    client.add_samples([{"frame": "arm", "stamp": 0.0, "translation": [1, 0, 0]}], declare=[_declare("arm")])
    with client.mirror() as mirror:
        assert "arm" in mirror
        srv.stop()
        srv.start()
        # samples are not durable: the restarted service has none; a file frame is there
        client.set_frame("tool", parent="prop", translation=[0, 0, 2])
        reply = client.add_samples([{"frame": "arm2", "stamp": 5.0, "translation": [0, 3, 0]}],
                                   declare=[_declare("arm2")])
        wait_until(lambda: "arm2" in mirror and "tool" in mirror, timeout=15)
        assert mirror.wait(reply["seq"], timeout=10)
        assert "arm" not in mirror and mirror.snapshots >= 2
        assert np.allclose(mirror.pose("arm2", relative_to="scene", at=5.0).translation, [0, 3, 0])
        assert np.allclose(mirror.pose("tool", relative_to="prop").translation, [0, 0, 2])
        # and it keeps following
        reply = client.add_samples([{"frame": "arm2", "stamp": 6.0, "translation": [0, 4, 0]}])
        assert mirror.wait(reply["seq"])
        assert np.allclose(mirror.pose("arm2", relative_to="scene", at=5.5).translation, [0, 3.5, 0])


def test_a_mirror_keeps_a_scene_files_keyframes_wider_apart_than_the_window(tmp_path):
    # The window trims live frames' samples; the file's keyframes are the scene's, kept
    # whole by the service, and so by its mirrors (they were trimmed to the last one).
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE + "  slider:\n    parent: scene\n    keyframes:\n"
                    "      - {t: 0, translation: [0, 0, 0]}\n      - {t: 12, translation: [12, 0, 0]}\n"
                    "      - {t: 30, translation: [30, 0, 0]}\n")
    with ServiceProcess(path, extra=["--history", str(HISTORY)]) as srv, ft.Client(srv.url) as client, \
            client.mirror() as mirror:
        for t in (0.0, 6.0, 12.0, 21.0, 30.0):  # the translation is t along x: linear between keyframes
            assert np.allclose(mirror.pose("slider", relative_to="scene", at=t).translation, [t, 0, 0])
            assert np.allclose(client.pose("slider", "scene", at=t).translation, [t, 0, 0])
        assert mirror.tree().samples("slider")[0].tolist() == [0.0, 12.0, 30.0]


@pytest.mark.parametrize("value", ["0", "-1", "nan", "soon"])
def test_serve_refuses_a_history_that_is_not_a_positive_time(tmp_path, value):
    import subprocess
    import sys

    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    done = subprocess.run([sys.executable, "-m", "frametree", "serve", "--scene", str(scene), "--history", value],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "--history: expected a positive number of seconds" in done.stderr
