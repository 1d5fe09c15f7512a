"""FrameTree: structure, edits, poses and errors, on small hand-built trees.

Expected poses come from 4×4 homogeneous matrices multiplied here with numpy
(``tf_c_a = tf_c_b @ tf_b_a``; an edge walked child-to-parent is inverted).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from oracles import homogeneous

import frametree
from frametree import (
    CycleError,
    DuplicateFrameError,
    FrameHasChildrenError,
    FrameTree,
    FrameTreeError,
    NoPathError,
    Transform,
    UnknownFrameError,
)


def matrix_of(tf: Transform) -> np.ndarray:
    return homogeneous(Rotation.from_quat(tf.rotation, scalar_first=True).as_matrix(), tf.translation)


def edge(rotvec, t):
    """A Transform and its 4x4 oracle, both from scipy numbers."""
    rot = Rotation.from_rotvec(rotvec)
    return (
        Transform.from_components(translation=t, rotation=rot.as_quat(scalar_first=True)),
        homogeneous(rot.as_matrix(), t),
    )


def assert_pose(tree, frame, ref, expected_matrix, atol=1e-10):
    got = tree.pose(frame, relative_to=ref)
    assert got.single
    np.testing.assert_allclose(matrix_of(got), expected_matrix, atol=atol)


@pytest.fixture
def robot():
    """world ─ base ─ arm ─ hand
                │      └─ camera
                └─ wheel
       other (a second root) ─ dock
    """
    tree = FrameTree()
    M = {}
    tree.add_frame("world")
    spec = {
        "base": ("world", [0, 0, 0.3], [1, 2, 0]),
        "arm": ("base", [0.1, -0.2, 0.5], [0, 0, 0.5]),
        "hand": ("arm", [-0.4, 0.3, 0.2], [0.3, 0, 0]),
        "camera": ("arm", [0.0, 0.7, 0.0], [0, 0.1, 0.2]),
        "wheel": ("base", [math.pi / 2, 0, 0], [0.5, 0.5, 0]),
    }
    for name, (parent, rv, t) in spec.items():
        tf, m = edge(rv, t)
        tree.add_frame(name, parent, tf)
        M[name] = (parent, m)
    tree.add_frame("other")
    tf, m = edge([0, 0, 1.0], [10, 0, 0])
    tree.add_frame("dock", "other", tf)
    M["dock"] = ("other", m)
    return tree, M


# --- structure -------------------------------------------------------------------------


def test_structure(robot):
    tree, _ = robot
    assert len(tree) == 8
    assert list(tree) == ["world", "base", "arm", "hand", "camera", "wheel", "other", "dock"]
    assert "hand" in tree
    assert "nope" not in tree
    assert 3 not in tree
    assert tree.parent("world") is None
    assert tree.parent("hand") == "arm"
    assert sorted(tree.children("arm")) == ["camera", "hand"]
    assert sorted(tree.children("base")) == ["arm", "wheel"]
    assert tree.children("hand") == []
    assert sorted(tree.roots()) == ["other", "world"]


def test_empty_tree():
    tree = FrameTree()
    assert len(tree) == 0
    assert list(tree) == []
    assert tree.roots() == []
    assert "a" not in tree
    assert tree.length_unit == "m"
    assert FrameTree(length_unit="mm").length_unit == "mm"


def test_add_frame_defaults():
    tree = FrameTree()
    tree.add_frame("a")
    tree.add_frame("b", "a")
    np.testing.assert_allclose(tree.transform("b").as_matrix(), np.eye(4))
    np.testing.assert_allclose(tree.transform("a").as_matrix(), np.eye(4))  # a root: identity
    assert tree.metadata("a") == {}


def test_transform_is_the_edge_as_stored(robot):
    tree, M = robot
    for name in ("base", "arm", "hand", "camera", "wheel", "dock"):
        np.testing.assert_allclose(matrix_of(tree.transform(name)), M[name][1], atol=1e-12)


# --- poses ------------------------------------------------------------------------------


def test_pose_parent_first_composition(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    world_hand = m["base"] @ m["arm"] @ m["hand"]
    assert_pose(tree, "hand", "world", world_hand)
    assert_pose(tree, "world", "hand", np.linalg.inv(world_hand))
    # siblings: up from camera to arm (inverted), down to hand
    assert_pose(tree, "hand", "camera", np.linalg.inv(m["camera"]) @ m["hand"])
    # across branches through base
    assert_pose(
        tree, "hand", "wheel", np.linalg.inv(m["wheel"]) @ m["arm"] @ m["hand"]
    )
    assert_pose(
        tree, "wheel", "camera", np.linalg.inv(m["arm"] @ m["camera"]) @ m["wheel"]
    )
    assert_pose(tree, "arm", "base", m["arm"])
    assert_pose(tree, "base", "arm", np.linalg.inv(m["arm"]))
    assert_pose(tree, "dock", "other", m["dock"])


def test_pose_translation_is_where_the_origin_is(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    world_hand = m["base"] @ m["arm"] @ m["hand"]
    np.testing.assert_allclose(
        tree.pose("hand", relative_to="world").translation, world_hand[:3, 3], atol=1e-12
    )


def test_pose_relative_to_itself_is_identity(robot):
    tree, _ = robot
    for name in tree:
        got = tree.pose(name, relative_to=name)
        np.testing.assert_allclose(got.as_matrix(), np.eye(4), atol=1e-15)
        assert got.approx_equal(Transform.identity(), atol=1e-15)


def test_pose_of_unknown_frames(robot):
    tree, _ = robot
    with pytest.raises(UnknownFrameError) as exc_info:
        tree.pose("ghost", relative_to="world")
    assert "ghost" in str(exc_info.value)
    with pytest.raises(UnknownFrameError) as exc_info:
        tree.pose("hand", relative_to="ghost")
    assert "ghost" in str(exc_info.value)
    with pytest.raises(UnknownFrameError):
        tree.pose("ghost", relative_to="ghost")


def test_no_path_between_roots(robot):
    tree, _ = robot
    with pytest.raises(NoPathError) as exc_info:
        tree.pose("hand", relative_to="dock")
    msg = str(exc_info.value)
    assert "hand" in msg and "dock" in msg
    assert isinstance(exc_info.value, FrameTreeError)
    with pytest.raises(NoPathError):
        tree.pose("world", relative_to="other")
    with pytest.raises(NoPathError):
        tree.path("world", relative_to="other")
    with pytest.raises(NoPathError):
        tree.poses(["hand", "arm"], relative_to="other")
    with pytest.raises(NoPathError):
        tree.transform_points([0, 0, 0], "hand", "dock")


def test_path(robot):
    tree, _ = robot
    p = tree.path("hand", relative_to="wheel")
    assert {p[0], p[-1]} == {"hand", "wheel"}
    assert set(p) == {"hand", "arm", "base", "wheel"}
    assert len(p) == 4
    for a, b in zip(p, p[1:]):
        assert tree.parent(a) == b or tree.parent(b) == a
    same = tree.path("arm", relative_to="arm")
    assert same == ["arm"]


def test_poses_batch(robot):
    tree, _ = robot
    frames = ["hand", "camera", "world", "arm", "hand"]
    batch = tree.poses(frames, relative_to="wheel")
    assert not batch.single and len(batch) == len(frames)
    for i, f in enumerate(frames):
        np.testing.assert_allclose(
            matrix_of(batch[i]), matrix_of(tree.pose(f, relative_to="wheel")), atol=1e-12
        )
    ours = [f for f in tree if f not in ("other", "dock")]
    with pytest.raises(NoPathError):
        tree.poses(relative_to="world")  # None means every frame, and dock has no path
    batch = tree.poses(ours, relative_to="world")
    assert len(batch) == len(ours)
    with pytest.raises(UnknownFrameError):
        tree.poses(["hand", "ghost"], relative_to="world")


def test_poses_of_every_frame_in_iteration_order():
    tree = FrameTree()
    tree.add_frame("r")
    tree.add_frame("a", "r", Transform.from_translation([1, 0, 0]))
    tree.add_frame("b", "a", Transform.from_translation([0, 2, 0]))
    batch = tree.poses(relative_to="r")
    assert len(batch) == 3
    np.testing.assert_allclose(batch.translation, [[0, 0, 0], [1, 0, 0], [1, 2, 0]], atol=1e-15)


def test_transform_points(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    pts = np.array([[0.0, 0, 0], [1, 2, 3], [-1, 0.5, 2]])
    world_hand = m["base"] @ m["arm"] @ m["hand"]
    got = tree.transform_points(pts, "hand", "world")
    np.testing.assert_allclose(got, (world_hand @ np.c_[pts, np.ones(3)].T).T[:, :3], atol=1e-12)
    one = tree.transform_points(pts[1], "hand", "world")
    assert one.shape == (3,)
    np.testing.assert_allclose(one, (world_hand @ np.r_[pts[1], 1])[:3], atol=1e-12)
    back = tree.transform_points(got, "world", "hand")
    np.testing.assert_allclose(back, pts, atol=1e-12)


# --- edits --------------------------------------------------------------------------------


def test_set_transform(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    before = tree.pose("hand", relative_to="world")  # warm any cache
    tf, new = edge([0.2, 0.2, 0.2], [3, 3, 3])
    tree.set_transform("arm", tf)
    np.testing.assert_allclose(matrix_of(tree.transform("arm")), new, atol=1e-12)
    assert_pose(tree, "hand", "world", m["base"] @ new @ m["hand"])
    assert_pose(tree, "camera", "wheel", np.linalg.inv(m["wheel"]) @ new @ m["camera"])
    assert not tree.pose("hand", relative_to="world").approx_equal(before)
    with pytest.raises(UnknownFrameError):
        tree.set_transform("ghost", tf)


def test_add_frame_errors(robot):
    tree, _ = robot
    with pytest.raises(DuplicateFrameError) as exc_info:
        tree.add_frame("arm", "world")
    assert "arm" in str(exc_info.value)
    assert isinstance(exc_info.value, FrameTreeError)
    with pytest.raises(DuplicateFrameError):
        tree.add_frame("world")
    with pytest.raises(UnknownFrameError) as exc_info:
        tree.add_frame("new", "ghost")
    assert "ghost" in str(exc_info.value)
    assert "new" not in tree
    assert len(tree) == 8


def test_stack_is_not_an_edge():
    tree = FrameTree()
    tree.add_frame("a")
    with pytest.raises((ValueError, TypeError)):
        tree.add_frame("b", "a", Transform.identity(2))
    assert "b" not in tree
    tree.add_frame("b", "a")
    with pytest.raises((ValueError, TypeError)):
        tree.set_transform("b", Transform.identity(2))


def test_remove_leaf(robot):
    tree, _ = robot
    tree.remove_frame("hand")
    assert "hand" not in tree
    assert tree.children("arm") == ["camera"]
    assert len(tree) == 7
    with pytest.raises(UnknownFrameError):
        tree.pose("hand", relative_to="world")
    with pytest.raises(UnknownFrameError):
        tree.remove_frame("hand")


def test_remove_refuses_with_children(robot):
    tree, _ = robot
    with pytest.raises(FrameHasChildrenError) as exc_info:
        tree.remove_frame("arm")
    msg = str(exc_info.value)
    assert "arm" in msg and "hand" in msg and "camera" in msg
    assert isinstance(exc_info.value, FrameTreeError)
    assert "arm" in tree and len(tree) == 8
    with pytest.raises(FrameHasChildrenError):
        tree.remove_frame("arm", children="refuse")


def test_remove_with_delete(robot):
    tree, _ = robot
    tree.remove_frame("base", children="delete")
    assert set(tree) == {"world", "other", "dock"}
    assert tree.children("world") == []
    for gone in ("base", "arm", "hand", "camera", "wheel"):
        assert gone not in tree


def test_remove_with_reparent_keeps_poses(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    tree.remove_frame("arm", children="reparent")
    assert "arm" not in tree
    assert tree.parent("hand") == "base"
    assert tree.parent("camera") == "base"
    assert sorted(tree.children("base")) == ["camera", "hand", "wheel"]
    assert_pose(tree, "hand", "world", m["base"] @ m["arm"] @ m["hand"])
    assert_pose(tree, "camera", "base", m["arm"] @ m["camera"])
    np.testing.assert_allclose(matrix_of(tree.transform("hand")), m["arm"] @ m["hand"], atol=1e-12)


def test_remove_root_with_reparent_makes_roots(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    tree.remove_frame("world", children="reparent")
    assert tree.parent("base") is None
    assert "base" in tree.roots()
    assert_pose(tree, "hand", "base", m["arm"] @ m["hand"])


def test_remove_bad_children_option(robot):
    tree, _ = robot
    with pytest.raises((ValueError, FrameTreeError)) as exc_info:
        tree.remove_frame("arm", children="orphan")
    assert "orphan" in str(exc_info.value)
    assert "arm" in tree


def test_reparent_keeps_pose_in_the_world(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    world_hand = m["base"] @ m["arm"] @ m["hand"]
    world_wheel = m["base"] @ m["wheel"]
    tree.pose("hand", relative_to="wheel")  # warm any cache
    tree.reparent("arm", "wheel")
    assert tree.parent("arm") == "wheel"
    assert "arm" in tree.children("wheel")
    assert "arm" not in tree.children("base")
    # arm and its subtree stay where they are in the world
    assert_pose(tree, "arm", "world", m["base"] @ m["arm"])
    assert_pose(tree, "hand", "world", world_hand)
    assert_pose(tree, "camera", "world", m["base"] @ m["arm"] @ m["camera"])
    # its new edge is its pose in the new parent
    np.testing.assert_allclose(
        matrix_of(tree.transform("arm")), np.linalg.inv(world_wheel) @ m["base"] @ m["arm"], atol=1e-12
    )
    # the path now goes through wheel
    assert "wheel" in tree.path("hand", relative_to="world")


def test_reparent_to_the_same_parent_changes_nothing(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    tree.reparent("arm", "base")
    assert tree.parent("arm") == "base"
    np.testing.assert_allclose(matrix_of(tree.transform("arm")), m["arm"], atol=1e-12)
    assert_pose(tree, "hand", "world", m["base"] @ m["arm"] @ m["hand"])


def test_a_removed_name_added_again_is_a_new_frame(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    tree.pose("hand", relative_to="world")  # warm any cache
    tree.pose("world", relative_to="hand")
    tree.remove_frame("hand")
    tf, new = edge([0, 0.4, 0], [0, 0, 9])
    tree.add_frame("hand", "wheel", tf)
    assert tree.parent("hand") == "wheel"
    assert sorted(tree.children("arm")) == ["camera"]
    assert_pose(tree, "hand", "world", m["base"] @ m["wheel"] @ new)
    assert_pose(tree, "world", "hand", np.linalg.inv(m["base"] @ m["wheel"] @ new))
    assert list(tree)[-1] == "hand"


def test_poses_returned_do_not_alias_the_tree(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    got = tree.pose("hand", relative_to="world")
    for arr in (got.dual_quaternion, got.real, got.dual, got.translation):
        try:
            arr[...] = 0.0
        except (ValueError, TypeError):
            pass
    edge_tf = tree.transform("arm")
    try:
        edge_tf.dual_quaternion[...] = 0.0
    except (ValueError, TypeError):
        pass
    assert_pose(tree, "hand", "world", m["base"] @ m["arm"] @ m["hand"])
    np.testing.assert_allclose(matrix_of(tree.transform("arm")), m["arm"], atol=1e-12)


def test_reparent_keep_transform(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    tree.reparent("arm", "wheel", keep="transform")
    np.testing.assert_allclose(matrix_of(tree.transform("arm")), m["arm"], atol=1e-12)
    assert_pose(tree, "hand", "world", m["base"] @ m["wheel"] @ m["arm"] @ m["hand"])


def test_reparent_to_none_makes_a_root(robot):
    tree, M = robot
    m = {k: v[1] for k, v in M.items()}
    tree.reparent("arm", None)
    assert tree.parent("arm") is None
    assert "arm" in tree.roots()
    assert_pose(tree, "hand", "arm", m["hand"])
    with pytest.raises(NoPathError):
        tree.pose("hand", relative_to="world")


def test_reparent_refuses_cycles(robot):
    tree, _ = robot
    with pytest.raises(CycleError) as exc_info:
        tree.reparent("base", "hand")
    msg = str(exc_info.value)
    assert "base" in msg and "hand" in msg
    assert isinstance(exc_info.value, FrameTreeError)
    with pytest.raises(CycleError) as exc_info:
        tree.reparent("arm", "arm")
    assert "arm" in str(exc_info.value)
    # nothing changed
    assert tree.parent("base") == "world"
    assert tree.parent("arm") == "base"
    assert set(tree.graph.edges) == {
        ("world", "base"), ("base", "arm"), ("arm", "hand"), ("arm", "camera"),
        ("base", "wheel"), ("other", "dock"),
    }


def test_reparent_across_roots_keeping_pose_is_refused(robot):
    tree, _ = robot
    with pytest.raises(NoPathError):
        tree.reparent("arm", "dock")
    assert tree.parent("arm") == "base"
    tree.reparent("arm", "dock", keep="transform")
    assert tree.parent("arm") == "dock"


def test_reparent_unknown(robot):
    tree, _ = robot
    with pytest.raises(UnknownFrameError):
        tree.reparent("ghost", "world")
    with pytest.raises(UnknownFrameError):
        tree.reparent("arm", "ghost")


def test_metadata(robot):
    tree, _ = robot
    tree.add_frame("tag", "world", metadata={"color": "red", "n": 3})
    assert tree.metadata("tag") == {"color": "red", "n": 3}
    tree.set_metadata("tag", {"color": "blue"})
    assert tree.metadata("tag") == {"color": "blue"}
    with pytest.raises(UnknownFrameError):
        tree.metadata("ghost")


def test_version_and_changes(robot):
    tree, _ = robot
    v0 = tree.version
    tree.add_frame("tag", "world")
    v1 = tree.version
    assert v1 > v0
    tree.set_transform("hand", Transform.from_translation([1, 1, 1]))
    v2 = tree.version
    assert v2 > v1
    tree.remove_frame("wheel")
    v3 = tree.version
    assert v3 > v2
    tree.reparent("camera", "base")
    v4 = tree.version
    assert v4 > v3
    tree.set_metadata("arm", {"a": 1})
    assert tree.version > v4
    changed, removed = tree.changed_since(v0)
    assert {"tag", "hand", "camera", "arm"} <= changed
    assert removed == {"wheel"}
    changed, removed = tree.changed_since(v2)
    assert "tag" not in changed and "hand" not in changed
    assert removed == {"wheel"}
    assert tree.changed_since(tree.version) == (set(), set())
    v = tree.version
    tree.pose("hand", relative_to="world")
    assert tree.version == v  # queries are not changes


# --- errors ---------------------------------------------------------------------------


def test_error_hierarchy():
    for cls in (
        frametree.TransformError,
        UnknownFrameError,
        DuplicateFrameError,
        NoPathError,
        CycleError,
        FrameHasChildrenError,
        frametree.SceneError,
    ):
        assert issubclass(cls, FrameTreeError)
    assert issubclass(UnknownFrameError, KeyError)
    assert issubclass(frametree.TransformError, ValueError)


def test_unknown_frame_error_is_a_key_error_naming_the_frame():
    tree = FrameTree()
    with pytest.raises(KeyError) as exc_info:
        tree.parent("ghost")
    err = exc_info.value
    assert isinstance(err, UnknownFrameError)
    assert "ghost" in str(err)
    assert err.frame == "ghost"
    for call in (
        lambda: tree.children("ghost"),
        lambda: tree.transform("ghost"),
        lambda: tree.remove_frame("ghost"),
        lambda: tree.set_transform("ghost", Transform.identity()),
    ):
        with pytest.raises(UnknownFrameError) as exc_info:
            call()
        assert "ghost" in str(exc_info.value)


# --- the networkx graph --------------------------------------------------------------


def test_graph_agrees_and_is_read_only(robot):
    tree, _ = robot
    g = tree.graph
    assert isinstance(g, nx.DiGraph)
    assert set(g.nodes) == set(tree)
    for name in tree:
        parent = tree.parent(name)
        preds = list(g.predecessors(name))
        assert preds == ([] if parent is None else [parent])
        assert sorted(g.successors(name)) == sorted(tree.children(name))
    assert nx.is_forest(g)
    assert sorted(nx.descendants(g, "base")) == ["arm", "camera", "hand", "wheel"]
    with pytest.raises(Exception):
        g.add_edge("hand", "world")
    with pytest.raises(Exception):
        g.remove_node("arm")
    assert tree.parent("world") is None and "arm" in tree
    tree.add_frame("late", "hand")
    assert ("hand", "late") in tree.graph.edges
