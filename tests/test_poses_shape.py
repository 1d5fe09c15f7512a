"""``poses`` answers in one shape from the library, a service's client and a mirror.

At one time (or none) it is one stacked ``Transform``, ``out[k]`` being ``frames[k]``; at
an array of N times a list with one stack of N per frame. The oracle for the numbers is
a product of 4x4 matrices written out here: the seed's container turned 30 degrees about
y, the prop 100 up in it, and a live frame turning about z at 9 degrees a second.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from service_helpers import ServiceProcess

import frametree as ft


def _turn(axis: int, degrees: float) -> np.ndarray:
    """A 4x4 rotation about coordinate axis 0, 1 or 2, by hand."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(4)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def _shift(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = x, y, z
    return m


M_SCENE_CONTAINER = _turn(1, 30)
M_CONTAINER_PROP = _shift(0, 0, 100)
STAMPS = np.arange(11.0)
TIMES = np.array([2.5, 5.0, 7.25])


def _m_container_arm(t: float) -> np.ndarray:
    return _turn(2, 9 * t)


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[ft.Client, int]]:
    """A service of the seed with a live frame ``arm``, its client, and the samples' ``seq``."""
    path = tmp_path_factory.mktemp("poses") / "scene.yaml"
    path.write_text("frametree: 1\nunits: {angle: deg, length: cm}\nframes:\n  scene: {}\n"
                    "  container: {parent: scene, rotation: {axis: [0, 1, 0], angle: 30}}\n"
                    "  prop: {parent: container, translation: [0, 0, 100]}\n")
    with ServiceProcess(path) as srv, ft.Client(srv.url) as client:
        turn = ft.Transform.from_axis_angle([0, 0, 1], STAMPS * 9, degrees=True)
        reply = client.add_samples(client.sample_list("arm", turn, STAMPS),
                                   declare=[{"frame": "arm", "parent": "container"}])
        yield client, reply["seq"]


def _library() -> ft.FrameTree:
    tree = ft.FrameTree()
    tree.add_frame("scene")
    tree.add_frame("container", "scene", ft.Transform.from_matrix(M_SCENE_CONTAINER))
    tree.add_frame("prop", "container", ft.Transform.from_matrix(M_CONTAINER_PROP))
    tree.add_frame("arm", "container", ft.Transform.from_axis_angle([0, 0, 1], STAMPS * 9, degrees=True),
                   stamp=STAMPS)
    return tree


def _answers(served: tuple[ft.Client, int], frames: list[str], at: object) -> dict[str, object]:
    client, seq = served
    with client.mirror() as mirror:
        assert mirror.wait(seq)
        mirrored = mirror.poses(frames, relative_to="scene", at=at)
    return {"library": _library().poses(frames, relative_to="scene", at=at),
            "client": client.poses(frames, "scene", at=at),
            "mirror": mirrored}


def test_at_one_time_every_poses_is_one_stack_in_the_frames_order(served: tuple[ft.Client, int]) -> None:
    expected = [M_SCENE_CONTAINER @ M_CONTAINER_PROP, M_SCENE_CONTAINER @ _m_container_arm(5.0)]
    for where, out in _answers(served, ["prop", "arm"], 5.0).items():
        assert isinstance(out, ft.Transform) and len(out) == 2, where
        assert np.allclose(out.as_matrix(), expected, atol=1e-9), where


def test_at_many_times_every_poses_is_a_list_of_one_stack_per_frame(served: tuple[ft.Client, int]) -> None:
    for where, out in _answers(served, ["prop", "arm"], TIMES).items():
        assert isinstance(out, list) and [len(stack) for stack in out] == [3, 3], where
        prop, arm = (stack.as_matrix() for stack in out)
        assert np.allclose(prop, [M_SCENE_CONTAINER @ M_CONTAINER_PROP] * 3, atol=1e-9), where
        assert np.allclose(arm, [M_SCENE_CONTAINER @ _m_container_arm(t) for t in TIMES], atol=1e-9), where


def test_no_frames_is_an_empty_answer_of_the_same_shape(served: tuple[ft.Client, int]) -> None:
    client = served[0]
    one = client.poses([], "scene", at=5.0)
    assert isinstance(one, ft.Transform) and len(one) == 0
    assert client.poses([], "scene", at=TIMES) == []
