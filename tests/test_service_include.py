"""A served scene made of parts, on a real service over loopback: it reloads on an edit of an
included file (events, a mirror following), refuses edits of included frames (409
included_frame) and writes PUT /joints on an included robot into the including file."""

from __future__ import annotations

import math
import os
import shutil

import httpx
import numpy as np
import pytest

import frametree as ft
from service_helpers import ServiceProcess, wait_until

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
KUKA = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")

CELL = """\
frametree: 1
frames:
  world: {}
  arm_mount:
    parent: world
    translation: [0, 0.4, 0]
    include: {file: kuka.urdf, prefix: left/}
  tool_mount:   # the gripper
    parent: world
    translation: [1, 0, 0]
    include: {file: gripper.yaml, prefix: g/}
"""
GRIPPER = "frametree: 1\nframes:\n  palm: {}\n  finger:\n    parent: palm\n    translation: [0, 0, 0.05]\n"


@pytest.fixture
def served(tmp_path):
    shutil.copy(KUKA, tmp_path / "kuka.urdf")
    (tmp_path / "gripper.yaml").write_text(GRIPPER)
    path = tmp_path / "cell.yaml"
    path.write_text(CELL)
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:
        yield srv, client, tmp_path


def _edit(path, text: str) -> None:
    tmp = path.with_name(path.name + ".edit")  # as editors save: a new file renamed over the old
    tmp.write_text(text)
    os.replace(tmp, path)


def test_an_edit_of_an_included_file_is_reloaded_and_mirrored(served):
    srv, client, folder = served
    with client.mirror() as mirror, client.events(timeout=10) as stream:
        assert np.allclose(mirror.pose("g/finger", relative_to="world").translation, [1, 0, 0.05])
        _edit(folder / "gripper.yaml", GRIPPER.replace("[0, 0, 0.05]", "[0, 0, 0.08]"))
        wait_until(lambda: np.allclose(client.pose("g/finger", "world").translation, [1, 0, 0.08]), timeout=10)
        got = [next(stream) for _ in range(2)]
        assert {(e.kind, e.frame, e.source) for e in got} == {("replaced", "g/finger", "file"),
                                                             ("reloaded", None, "file")}
        wait_until(lambda: np.allclose(mirror.pose("g/finger", relative_to="world").translation, [1, 0, 0.08]),
                   timeout=10)
        # the URDF too: a joint origin moved by hand
        urdf = (folder / "kuka.urdf").read_text()
        _edit(folder / "kuka.urdf", urdf.replace('xyz="0 0 0.2025"', 'xyz="0 0 0.3025"', 1))
        robot = ft.load_urdf(folder / "kuka.urdf")
        expected = robot.pose("lbr_iiwa_link_7", relative_to="lbr_iiwa_link_0").translation + [0, 0.4, 0]
        wait_until(lambda: np.allclose(client.pose("left/lbr_iiwa_link_7", "world").translation, expected,
                                       atol=1e-12), timeout=10)
        wait_until(lambda: np.allclose(mirror.pose("left/lbr_iiwa_link_7", relative_to="world").translation,
                                       expected, atol=1e-12), timeout=10)
    assert srv.scene.read_text() == CELL  # a reload writes nothing
    # a broken included file keeps the last good tree and holds writes, as a broken scene file does
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        _edit(folder / "gripper.yaml", GRIPPER.replace("parent: palm", "parent: nowhere"))
        wait_until(lambda: not http.get("/health").json()["file_ok"], timeout=10)
        assert "nowhere" in http.get("/health").json()["file_problem"]
        assert np.allclose(client.pose("g/finger", "world").translation, [1, 0, 0.08])
        _edit(folder / "gripper.yaml", GRIPPER)
        wait_until(lambda: http.get("/health").json()["file_ok"], timeout=10)
        wait_until(lambda: np.allclose(client.pose("g/finger", "world").translation, [1, 0, 0.05]), timeout=10)


def test_included_frames_are_refused_and_joints_are_overridden(served):
    srv, client, folder = served
    urdf = (folder / "kuka.urdf").read_bytes()
    with httpx.Client(base_url=srv.url, timeout=30) as http:
        for reply in (http.put("/frames/left/lbr_iiwa_link_3", json={"parent": "world"}),
                      http.delete("/frames/g/finger")):
            assert reply.status_code == 409, reply.text
            body = reply.json()
            assert body["error"] == "included_frame" and body["owner"].endswith(("kuka.urdf", "gripper.yaml"))
            assert "belongs to" in body["detail"] and str(srv.scene) in body["detail"]
        assert srv.scene.read_text() == CELL
        reply = http.put("/frames/tool", json={"parent": "g/finger", "translation": [0, 0, 0.02]})
        assert reply.status_code == 201, reply.text  # a frame of the scene file, below an included one
        assert ft.load_scene(srv.scene).parent("tool") == "g/finger"
        np.testing.assert_allclose(http.get("/pose", params={"frame": "tool", "relative_to": "world"}).json()
                                   ["translation"], [1, 0, 0.07], atol=1e-12)
        assert http.delete("/frames/tool").status_code == 204
        assert srv.scene.read_text() == CELL
        reply = http.put("/joints", json={"positions": {"left/lbr_iiwa_joint_2": 30}})
        assert reply.status_code == 200, reply.text
    text = srv.scene.read_text()
    assert "include: {file: kuka.urdf, prefix: left/, joints: {lbr_iiwa_joint_2: 29.999999999999996}}" in text
    assert text.endswith(CELL[CELL.index("  tool_mount:"):])  # the other frames as written
    assert (folder / "kuka.urdf").read_bytes() == urdf
    assert ft.load_scene(srv.scene).joint_positions()["left/lbr_iiwa_joint_2"] == pytest.approx(math.radians(30))
