"""Static live frames (``{"frame", "parent", "static": true}`` in ``POST /samples``'s declare): one
pose each, in memory only, the last sample wins, no history window; seen in ``GET /frames``,
``/pose``, ``/snapshot``, events and a mirror of the service, never in the scene file.
Checked against 4x4 matrix products (tests/oracles.py)."""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest
from oracles import homogeneous, rx, ry, rz
from service_helpers import SEED_SCENE, ServiceProcess, wait_until

import frametree as ft

CONTAINER = homogeneous(ry(math.radians(30)), np.zeros(3))  # the seed's container in its scene (cm)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    path = tmp_path_factory.mktemp("static-live") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path, extra=["--history", "5"]) as srv, ft.Client(srv.url) as client:
        yield srv, client, path


def _pose(frame: str, stamp: float, xyz: list[float], wxyz: list[float]) -> dict:
    return {"frame": frame, "stamp": stamp, "translation": xyz, "rotation": {"wxyz": wxyz}}


def _quat(axis: str, angle: float) -> list[float]:
    half = angle / 2
    return [math.cos(half), *(math.sin(half) if a == axis else 0.0 for a in "xyz")]


def test_a_static_live_frame_holds_its_last_pose_in_memory_and_mirrors_follow(served):
    srv, client, path = served
    before = path.read_text()
    with client.mirror() as mirror, client.events(timeout=20) as events:
        # two poses in one batch, the later-stamped first: the last one in the batch wins, stamps aside
        reply = client.add_samples([_pose("laser", 500.0, [0, 0, 0], [1, 0, 0, 0]),
                                    _pose("laser", 3.0, [20, 0, 10], _quat("x", math.pi / 2))],
                                   declare=[{"frame": "laser", "parent": "container", "static": True}])
        assert reply["accepted"] == 2
        laser = homogeneous(rx(math.pi / 2), np.array([20.0, 0, 10]))
        want = CONTAINER @ laser
        assert np.allclose(client.pose("laser", "scene").as_matrix(), want, atol=1e-12)
        assert np.allclose(client.pose("laser", "scene", at=-1e6).as_matrix(), want, atol=1e-12)  # every time
        assert client.frames()["laser"] == "container" and "laser" not in ft.SceneFile.open(path).tree
        snap = client.snapshot()
        item = next(f for f in snap["frames"] if f["name"] == "laser")
        assert "laser" in snap["live"] and "stamps" not in item
        assert np.allclose(ft.Transform.from_dual_quaternion(item["dual_quaternion"]).as_matrix(), laser, atol=1e-12)
        created = next(iter(events))
        assert (created.kind, created.frame, created.parent, created.data["live"]) == ("created", "laser",
                                                                                       "container", True)

        # a new pose replaces it (a moving live frame below it, declared in the same batch, too)
        client.add_samples([_pose("laser", 1.0, [0, 5, 0], _quat("z", 0.5)),
                            _pose("beam", 1.0, [1, 0, 0], [1, 0, 0, 0])],
                           declare=[{"frame": "beam", "parent": "laser"}])
        kinds = [next(iter(events)).kind for _ in range(2)]
        assert kinds == ["replaced", "samples"]
        laser = homogeneous(rz(0.5), np.array([0, 5.0, 0]))
        beam = CONTAINER @ laser @ homogeneous(np.eye(3), np.array([1.0, 0, 0]))
        assert np.allclose(client.pose("beam", "scene", at=1.0).as_matrix(), beam, atol=1e-12)
        assert wait_until(lambda: "beam" in mirror.tree(), 20)
        assert mirror.tree().parent("laser") == "container" and not mirror.tree().is_dynamic("laser")
        assert np.allclose(mirror.pose("laser", relative_to="scene").as_matrix(), CONTAINER @ laser, atol=1e-12)
        assert np.allclose(mirror.pose("beam", relative_to="scene", at=1.0).as_matrix(), beam, atol=1e-12)
        assert path.read_text() == before  # nothing of it went into the file

        # a write to the file keeps it; it clears no samples; deleting it takes its live children
        client.set_frame("prop", "container", ft.Transform.from_translation([0, 0, 90]))
        assert client.frames()["laser"] == "container"
        with pytest.raises(ft.FrameTreeError, match="static live frame"):
            client.clear_samples("laser")
        assert client.clear_samples()["cleared"] == ["beam"]
        client.remove_frame("laser", children="delete")
        assert "laser" not in client.frames() and "beam" not in client.frames()
        assert wait_until(lambda: "laser" not in mirror.tree(), 20)


@pytest.mark.parametrize("declare, status, word", [
    ([{"frame": "s", "parent": "scene", "static": True, "interpolation": "step"}], 422, "no interpolation"),
    ([{"frame": "s", "parent": "scene", "static": 1}], 422, "expected true or false"),
    ([{"frame": "m", "parent": "scene"}, {"frame": "s", "parent": "m", "static": True}], 422, "earlier request"),
])
def test_bad_static_declarations_are_refused_changing_nothing(served, declare, status, word):
    srv, client, _ = served
    reply = httpx.post(f"{srv.url}/samples", json={"declare": declare})
    assert reply.status_code == status and word in reply.json()["detail"]
    assert "s" not in client.frames() and "m" not in client.frames()


def test_a_static_live_frame_is_not_redeclared_as_a_moving_one(served):
    srv, client, _ = served
    client.add_samples([], declare=[{"frame": "mast", "parent": "scene", "static": True}])
    assert np.allclose(client.pose("mast", "scene").as_matrix(), np.eye(4))  # declared without a pose: identity
    reply = httpx.post(f"{srv.url}/samples", json={"declare": [{"frame": "mast", "parent": "scene"}]})
    assert reply.status_code == 409 and "static, got 'scene', linear interpolation" in reply.json()["detail"]
    stats = httpx.get(f"{srv.url}/stats").json()
    assert "mast" not in [row["frame"] for row in stats["frames"]]  # it holds no samples to rate
