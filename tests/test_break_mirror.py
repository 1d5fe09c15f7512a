"""Mirrors against a real service on loopback, where the stream is hard to follow: moving
frames arriving by a file reload, keyframes edited in the file, packed samples across a
restart (a resync), samples posted while the file is being reloaded and from several
writers at once. After each, the mirror must hold what the service holds, exactly.
"""

from __future__ import annotations

import threading

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess, wait_until

import frametree as ft

PLATTER = """  platter:
    parent: scene
    keyframes:
{keys}"""


def _scene(keys: list[tuple[float, float]]) -> str:
    """The seed scene with a moving frame ``platter`` at ``(t, x)`` keyframes (x in cm)."""
    lines = "".join(f"      - {{t: {t}, translation: [{x}, 0, 0]}}\n" for t, x in keys)
    return SEED_SCENE + PLATTER.format(keys=lines)


@pytest.fixture
def served(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:
        yield srv, client


def _served_frames(srv: ServiceProcess) -> tuple[int, dict[str, tuple]]:
    """The service's ``seq`` and every frame: parent and its edge, exactly as served."""
    snap = httpx.get(srv.url + "/snapshot", timeout=30).json()
    frames = {}
    for f in snap["frames"]:
        if "interpolation" in f:
            frames[f["name"]] = (f["parent"], f["interpolation"], f["stamps"], f["dual_quaternions"])
        else:
            frames[f["name"]] = (f["parent"], None, None, f["dual_quaternion"])
    return snap["seq"], frames


def _mirrored_frames(mirror) -> dict[str, tuple]:
    tree = mirror.tree()
    frames = {}
    for name in tree:
        if tree.is_dynamic(name):
            stamps, samples = tree.samples(name)
            frames[name] = (tree.parent(name), tree.interpolation(name), stamps.tolist(),
                            samples.dual_quaternion.reshape(-1, 8).tolist())
        else:
            frames[name] = (tree.parent(name), None, None, tree.transform(name).dual_quaternion.tolist())
    return frames


def _agree(srv: ServiceProcess, mirror) -> None:
    seq, frames = _served_frames(srv)
    assert mirror.wait(seq, timeout=15)
    wait_until(lambda: _mirrored_frames(mirror) == frames, timeout=10)


def test_a_moving_frame_from_a_reloaded_file_is_moving_in_the_mirror(served):
    srv, client = served
    with client.mirror() as mirror:
        srv.scene.write_text(_scene([(0, 0), (2, 10)]))
        wait_until(lambda: "platter" in mirror, timeout=15)
        _agree(srv, mirror)
        # oracle: halfway between the keyframes, 5 cm along x (the file is in cm: 0.05 m)
        assert mirror.tree().is_dynamic("platter")
        assert np.allclose(mirror.pose("platter", relative_to="scene", at=1.0).translation, [5, 0, 0])


def test_keyframes_edited_in_the_file_reach_the_mirror_even_if_the_newest_stays(served):
    srv, client = served
    srv.scene.write_text(_scene([(0, 0), (2, 10)]))
    wait_until(lambda: _platter_end(client) is not None, timeout=15)
    with client.mirror() as mirror:
        with client.events(timeout=15) as events:
            srv.scene.write_text(_scene([(0, 0), (1, 50), (2, 10)]))  # same newest keyframe
            seen = [next(events) for _ in range(2)]  # bounded: the file's events, then reloaded
        replaced = seen[0]
        assert replaced.frame == "platter" and replaced.data["interpolation"] == "linear"
        _agree(srv, mirror)
        assert np.allclose(mirror.pose("platter", relative_to="scene", at=1.0).translation, [50, 0, 0])


def _platter_end(client: ft.Client) -> list[float] | None:
    """The served ``platter``'s newest dual quaternion, ``None`` before it is there."""
    return next((f["dual_quaternions"][-1] for f in client.snapshot()["frames"] if f["name"] == "platter"), None)


def _turn(n: int, t0: float) -> tuple[np.ndarray, ft.Transform]:
    stamps = t0 + np.arange(n) / 100
    return stamps, ft.Transform.from_axis_angle([0, 0, 1], stamps * 20, degrees=True)


def test_a_mirror_fed_packed_samples_agrees_across_a_restart(served):
    srv, client = served
    client.add_samples(declare=[{"frame": "arm", "parent": "prop", "interpolation": "sclerp"}])
    with client.mirror() as mirror:
        for k in range(3):
            client.add_samples(client.sample_list("arm", *_turn(50, k)[::-1]))
        _agree(srv, mirror)
        srv.stop()
        srv.start()
        client.add_samples(client.sample_list("arm2", *_turn(30, 7)[::-1]),
                           declare=[{"frame": "arm2", "parent": "container", "interpolation": "step"}])
        wait_until(lambda: "arm2" in mirror and "arm" not in mirror, timeout=15)
        _agree(srv, mirror)
        assert mirror.snapshots >= 2


def test_samples_posted_while_the_file_reloads_are_all_kept(served):
    """Writers post packed batches while the file is rewritten under the service (each
    rewrite a reload): every accepted sample is served, and the mirror agrees."""
    srv, client = served
    client.add_samples(declare=[{"frame": f"w{i}", "parent": "prop"} for i in range(3)])
    accepted: dict[str, list[float]] = {f"w{i}": [] for i in range(3)}
    failures: list[BaseException] = []

    def write(i: int) -> None:
        try:
            with ft.Client(srv.url) as own:
                for k in range(40):
                    stamps, turn = _turn(10, k / 10 + i / 1000)
                    own.add_samples(own.sample_list(f"w{i}", turn, stamps))
                    accepted[f"w{i}"] += stamps.tolist()
        except BaseException as exc:  # noqa: BLE001 (reported below)
            failures.append(exc)

    with client.mirror() as mirror:
        threads = [threading.Thread(target=write, args=(i,)) for i in range(3)]
        for t in threads:
            t.start()
        end = None
        for k in range(6):  # rewrite the file under the service, each a reload
            srv.scene.write_text(_scene([(0, 0), (2, 10 + k)]))
            end = wait_until(lambda end=end: _platter_end(client) not in (None, end) and _platter_end(client),
                             timeout=15)
        for t in threads:
            t.join(120)
        assert not failures, failures
        _, frames = _served_frames(srv)
        for name, stamps in accepted.items():
            assert frames[name][2] == sorted(set(stamps))
        _agree(srv, mirror)
