"""PUT /joints and GET /joints on a real service over loopback: atomic batches, on disk."""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest

import frametree as ft
from service_helpers import ServiceProcess
from test_joints import SCENE  # base, shoulder (joint j1, degrees), slide (prismatic, [0, 0.5]), tool


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    path = tmp_path_factory.mktemp("joints") / "arm.yaml"
    path.write_text(SCENE)
    with ServiceProcess(path) as proc, httpx.Client(base_url=proc.url, timeout=30) as http:
        yield path, http


def test_put_joints_moves_all_at_once_and_saves(served):
    path, http = served
    reply = http.put("/joints", json={"positions": {"j1": 0, "slide": 0.4}})
    assert reply.status_code == 200, reply.text
    assert sorted(reply.json()["moved"]) == ["shoulder", "slide"]
    assert reply.json()["joints"]["j1"]["position"] == 0 and reply.json()["units"] == "deg"
    pose = http.get("/pose", params={"frame": "tool", "relative_to": "base"}).json()
    np.testing.assert_allclose(pose["translation"], [1.4, 0, 0.3], atol=1e-12)
    on_disk = ft.load_scene(path)
    assert on_disk.joint_positions() == {"j1": 0.0, "slide": 0.4}
    assert "  # the shoulder turns\n" in path.read_text()


def test_put_joints_refuses_the_whole_batch(served):
    path, http = served
    before = path.read_text()
    reply = http.put("/joints", json={"positions": {"j1": 10, "slide": 0.6}})
    assert reply.status_code == 422
    assert "joint 'slide': position: expected a position within [0.0, 0.5]" in reply.text
    reply = http.put("/joints", json={"positions": {"j1": 10, "wrist": 0}})
    assert reply.status_code == 404 and "unknown joint 'wrist'" in reply.text
    for body in ({"positions": {"j1": "ten"}}, {"positions": [1]}, {"speed": 1, "positions": {}},
                 {"positions": {}, "clamp": "yes"}):
        assert http.put("/joints", json=body).status_code == 422, body
    assert path.read_text() == before  # nothing moved
    assert http.get("/joints").json()["joints"]["j1"]["position"] == 0
    reply = http.put("/joints", json={"positions": {"j1": 200}, "clamp": True})
    assert reply.status_code == 200 and reply.json()["joints"]["j1"]["position"] == pytest.approx(170)
    assert ft.load_scene(path).joint_positions()["j1"] == pytest.approx(math.radians(170))


def test_frame_view_shows_the_joint_and_its_origin(served):
    _, http = served
    view = http.get("/frames/slide").json()
    assert view["joint"]["name"] == "slide" and view["joint"]["type"] == "prismatic"
    np.testing.assert_allclose(view["joint"]["origin"]["translation"], [0, 0, 0], atol=1e-15)
    # a PUT sets the origin and keeps the joint where it is
    position = view["joint"]["position"]
    reply = http.put("/frames/slide", json={"parent": "shoulder", "translation": [0.1, 0, 0]})
    assert reply.status_code == 200, reply.text
    assert reply.json()["joint"]["position"] == position
    assert http.put("/frames/slide", json={"parent": "shoulder", "joint": {"type": "fixed"}}).status_code == 422


def test_client_moves_joints(served):
    path, http = served
    with ft.Client(str(http.base_url)) as client:
        reply = client.set_joints({"slide": 0.25})
        assert reply["moved"] == ["slide"]
        assert client.joints()["joints"]["slide"]["position"] == 0.25
        with pytest.raises(ft.FrameTreeError, match="joint 'slide'"):
            client.set_joints({"slide": 2.0})
    assert ft.load_scene(path).joint_positions()["slide"] == 0.25
