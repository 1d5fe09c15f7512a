"""A write to a file frame is not a delete of the live frames below it (a real server).

``PUT /frames/{name}`` of a file frame with live frames below it keeps them, samples and
all, whether the pose changes or not, as the same edit made by ``frametree set`` (which
the service takes as a reload) does; their poses then follow the new edge, checked
against a 4x4 matrix product. Deleting the file frame still takes them with it.
"""

from __future__ import annotations

import subprocess
import sys

import httpx
import numpy as np
from scipy.spatial.transform import Rotation
from service_helpers import wait_until
from test_service_samples import served  # noqa: F401 (served: the fixture)

import frametree as ft

STAMPS = [0.0, 0.5, 1.0]


def _declare_live(client: ft.Client) -> None:
    """``arm`` (live) below the file frame ``container``, ``hand`` (live) below ``arm``."""
    arm = ft.Transform.from_translation([[0, 0, 1], [0, 0, 2], [0, 0, 3]])
    hand = ft.Transform.from_axis_angle([0, 0, 1], [0, 45, 90], degrees=True, translation=[1, 0, 0])
    client.add_samples(client.sample_list("arm", arm, STAMPS) + client.sample_list("hand", hand, STAMPS),
                       declare=[{"frame": "arm", "parent": "container"}, {"frame": "hand", "parent": "arm"}])


def _live_samples(client: ft.Client) -> dict[str, tuple[list, list]]:
    return {f["name"]: (f["stamps"], f["dual_quaternions"]) for f in client.snapshot()["frames"]
            if f["name"] in ("arm", "hand")}


def _matrix(rotation: Rotation, translation: list[float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rotation.as_matrix(), translation
    return m


def test_a_put_of_a_file_frame_keeps_the_live_frames_below_it(served):
    srv, client = served
    _declare_live(client)
    before = _live_samples(client)
    assert set(before) == {"arm", "hand"}
    with client.events(timeout=10) as stream:
        same = httpx.put(srv.url + "/frames/container", timeout=30,
                         json={"parent": "scene", "rotation": {"axis": [0, 1, 0], "angle": 30}})
        assert same.status_code == 200, same.text
        (event,) = stream.take(1)  # the write's own event, and no "deleted"
        assert event.kind == "replaced" and event.frame == "container"
        moved = httpx.put(srv.url + "/frames/container", timeout=30,
                          json={"parent": "scene", "translation": [5, 0, 0], "rotation": {"axis": [0, 0, 1],
                                                                                          "angle": 90}})
        assert moved.status_code == 200, moved.text
        (event,) = stream.take(1)
        assert event.kind == "replaced" and event.frame == "container"
    assert _live_samples(client) == before
    assert set(client.snapshot()["live"]) == {"arm", "hand"}
    # the live frames follow the new edge: scene <- container <- arm <- hand, as 4x4 products
    oracle = (_matrix(Rotation.from_euler("z", 90, degrees=True), [5, 0, 0])
              @ _matrix(Rotation.identity(), [0, 0, 2]) @ _matrix(Rotation.from_euler("z", 45, degrees=True), [1, 0, 0]))
    got = client.pose("hand", relative_to="scene", at=0.5).as_matrix()
    assert np.allclose(got, oracle, atol=1e-12)


def test_the_same_edit_by_frametree_set_keeps_them_too(served):
    srv, client = served
    _declare_live(client)
    before = _live_samples(client)
    proc = subprocess.run([sys.executable, "-m", "frametree", "set", str(srv.scene), "container",
                           "--translation", "5", "0", "0"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    wait_until(lambda: np.allclose(client.pose("container", relative_to="scene").translation, [5, 0, 0]), 10)
    assert _live_samples(client) == before


def test_deleting_the_file_frame_still_deletes_the_live_frames_below_it(served):
    srv, client = served
    _declare_live(client)
    r = httpx.delete(srv.url + "/frames/container", params={"children": "delete"}, timeout=30)
    assert r.status_code in (200, 204), r.text
    assert "arm" not in client and "hand" not in client and client.snapshot()["live"] == []
