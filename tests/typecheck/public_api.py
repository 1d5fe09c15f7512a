"""Typed use of frametree's public API, checked by ``mypy --strict`` (tests/test_typing.py).

Never run: it is read by the type checker only. Each function uses one part of the API
the way a user's strictly typed code would, with the types the documentation promises
spelled out, so an annotation that goes missing or says ``Any`` where a type is promised
fails the check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import frametree
from frametree import (
    Bus,
    BusMirror,
    Ros2Mirror,
    Ros2Publisher,
    Client,
    ExtrapolationError,
    FrameTree,
    FrameTreeError,
    Geometry,
    Inertial,
    Joint,
    Material,
    Mimic,
    Mirror,
    Problem,
    SceneError,
    SceneFile,
    TfSample,
    Transform,
    Twist,
    UncertainPose,
)

Array = NDArray[np.float64]


def transforms() -> tuple[Transform, Array, Array, bool]:
    tf_scene_container: Transform = Transform.from_axis_angle([0, 1, 0], 30, degrees=True)
    tf_container_prop: Transform = Transform.from_translation([0, 0, 100])
    tf_scene_prop: Transform = tf_scene_container * tf_container_prop
    stack: Transform = Transform.concatenate([tf_scene_prop, Transform.identity()])
    halfway: Transform = Transform.identity().interpolate(tf_scene_prop, 0.5)
    axis, angle = tf_scene_prop.as_axis_angle(degrees=True)
    rpy: Array = tf_scene_prop.as_rpy(degrees=True)
    matrix: Array = Transform.from_matrix(tf_scene_prop.as_matrix()).inv().as_matrix()
    quaternion: Array = Transform.from_quaternion([1, 0, 0, 0], order="wxyz").as_quaternion(order="xyzw")
    points: Array = stack.apply([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    size: int = len(stack) + len(axis) + len(angle) + len(rpy) + len(quaternion) + len(points)
    return halfway, tf_scene_prop.translation, matrix, bool(halfway.approx_equal(halfway)) and size > 0


def trees() -> tuple[list[str], Transform | list[Transform], dict[str, float]]:
    tree = FrameTree(length_unit="m")
    tree.add_frame("base")
    tree.add_frame("arm", "base", Transform.from_translation([0, 0, 0.1]),
                   joint=Joint("revolute", axis=[0, 0, 1], limits=(-2.9, 2.9), name="shoulder"))
    tree.add_frame("hand", "arm", Transform.identity(),
                   joint=Joint("revolute", axis=[0, 0, 1], mimic=Mimic("shoulder", 1.0, 0.0)))
    tree.set_joint_positions({"shoulder": 0.5})
    pose: Transform = tree.pose("hand", relative_to="base")
    path: list[str] = tree.path("hand", relative_to="base")
    parent: str | None = tree.parent("hand")
    points: Array = tree.transform_points([1.0, 0.0, 0.0], "hand", "base")
    latest: float | None = tree.latest_time("hand", relative_to="base")
    assert pose.single and parent and points.size and latest is None
    return path, tree.poses(["arm", "hand"], relative_to="base"), tree.joint_positions()


def moving() -> Transform | list[Transform]:
    tree = FrameTree(history=10.0)
    tree.add_frame("room")
    tree.add_frame("platter", "room", Transform.identity(), stamp=0.0)
    tree.set_transform("platter", Transform.from_axis_angle([0, 0, 1], 90, degrees=True), stamp=2.0)
    try:
        tree.pose("platter", relative_to="room", at=5.0)
    except ExtrapolationError as exc:
        kind: str = exc.kind
        print(kind)
    return tree.poses(["platter"], relative_to="room", at=np.array([0.0, 1.0]))


def scenes(path: Path) -> tuple[FrameTree, str, list[Problem]]:
    tree: FrameTree = frametree.load_scene(path)
    again: FrameTree = frametree.loads_scene(frametree.dumps_scene(tree))
    frametree.save_scene(again, path)
    scene: SceneFile = SceneFile.open(path)
    scene.tree.set_metadata(next(iter(scene.tree)), {"mesh": "prop.obj"})
    scene.save()
    text: str = scene.dumps()
    problems: list[Problem] = []
    try:
        frametree.loads_scene("frametree: 2\n")
    except SceneError as exc:
        problems = exc.problems
    return tree, text, problems


def formats(folder: Path) -> tuple[FrameTree, FrameTree, list[TfSample], str]:
    robot: FrameTree = frametree.load_urdf(folder / "robot.urdf", visuals=True)
    frametree.save_gltf(robot, folder / "robot.glb")
    nodes: FrameTree = frametree.load_gltf(folder / "robot.glb")
    samples: list[TfSample] = frametree.read_tf_json(folder / "tf.json")
    return robot, nodes, samples, frametree.dumps_urdf(robot)


def viewers(tree: FrameTree, folder: Path) -> tuple[int, int, FrameTree, FrameTree, list[TfSample]]:
    transforms: int = frametree.save_mcap(tree, folder / "scene.mcap", stamp_ns=None)
    rows: int = frametree.save_rrd(tree, folder / "scene.rrd", rate=None, axis_length=0.2)
    foxglove: FrameTree = frametree.load_mcap(folder / "scene.mcap", latest_only=True, prefix="a/")
    rerun: FrameTree = frametree.load_rrd(folder / "scene.rrd", timeline="time")
    samples: list[TfSample] = list(frametree.read_mcap(folder / "scene.mcap")) + list(
        frametree.read_rrd(folder / "scene.rrd"))
    return transforms, rows, foxglove, rerun, samples


def service(url: str) -> tuple[Transform, Transform | list[Transform], dict[str, str | None]]:
    with Client(url) as client:
        pose: Transform = client.pose("prop", "scene")
        many = client.poses(["prop", "container"], "scene", at=[0.0, 1.0])
        frames: dict[str, str | None] = client.frames()
        with client.mirror() as mirror:
            local: Mirror = mirror
            assert local.wait(client.add_samples(client.sample_list("arm", pose, [1.0]))["seq"])
            return local.pose("prop", relative_to="scene"), many, frames


def bus() -> bool:
    with Bus(listen=["tcp/127.0.0.1:0"]) as peer:
        peer.publish_static("base", Transform.identity(), parent=None)
        with peer.mirror() as mirror:
            follower: BusMirror = mirror
            return follower.wait_for("base", timeout=5)


def velocities_and_covariances(tree: FrameTree) -> tuple[Array, Array, dict[str, float], Transform, Array]:
    twist: Twist = tree.velocity("hand", relative_to="base", at=1.0, expressed_in="hand")
    speeds: dict[str, float] = tree.joint_velocities(at=1.0)
    tree.set_transform("hand", Transform.identity(), covariance=np.eye(6) * 1e-4)
    uncertain: UncertainPose = tree.pose("hand", relative_to="base", covariance=True)
    fourth: UncertainPose = tree.pose("hand", relative_to="base", covariance="fourth")
    plain: Transform = tree.pose("hand", relative_to="base", covariance=False)
    edge: Array | None = tree.covariance("hand")
    fused: UncertainPose = frametree.pose_fusion(Transform.identity(2), np.stack([np.eye(6), np.eye(6)]))
    tree.set_transform("wrist", Transform.identity(2), stamp=np.array([1.0, 2.0]), covariance=np.eye(6))
    by_stamp: dict[float, Array] = tree.sample_covariances("wrist")
    names, stamps, transforms, covs = frametree.parse_samples([{"frame": "wrist", "stamp": 3.0}], covariances=True)
    poses_only: tuple[list[str], Array, Transform] = frametree.parse_samples([{"frame": "wrist", "stamp": 3.0}])
    assert fused.pose.single and by_stamp and names and len(stamps) == len(transforms) and covs is None
    assert poses_only
    assert edge is not None and plain.single and fourth.pose.single
    return twist.linear, twist.angular, speeds, uncertain.pose, uncertain.covariance


def ros2(tree: FrameTree) -> tuple[int, Transform, bool]:
    with Ros2Publisher("tcp/127.0.0.1:7447", domain=0, namespace="/robot1") as publisher:
        count: int = publisher.publish_static(tree, stamp=1.0)
        publisher.publish("base", Transform.identity(), parent="odom", stamp=2.0)
        with Ros2Mirror("tcp/127.0.0.1:7447", namespace="/robot1", history=10.0, jump_back=1.0) as mirror:
            seen: bool = mirror.wait_for("base", timeout=5)
        with Ros2Mirror("tcp/127.0.0.1:7447", namespace={"/robot1": "robot1/", "": ""}) as fleet:
            prefixes: dict[str, str] = fleet.namespaces
            seen = seen and fleet.wait_for("robot1/base", timeout=5) and bool(prefixes)
        with Ros2Mirror(namespace=["", "/robot2"]):
            return count, mirror.pose("base", relative_to="odom"), seen


def errors(tree: FrameTree) -> str:
    try:
        tree.pose("nowhere", relative_to="base")
    except FrameTreeError as exc:
        return str(exc)
    return ""


def geometry(tree: FrameTree) -> tuple[tuple[Geometry, ...], Inertial | None, float]:
    box = Geometry("box", (0.4, 0.3, 0.1), origin=Transform.from_translation([0, 0, 0.05]),
                   material=Material("red", (1.0, 0.0, 0.0, 1.0)))
    mesh = Geometry("mesh", file="parts/gripper.stl", scale=(0.001, 0.001, 0.001), role="collision")
    tree.set_geometry("base", [box, mesh])
    tree.set_inertial("base", Inertial(2.0, ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))))
    loaded: FrameTree = frametree.load_urdf("robot.urdf", package_dirs=["/opt/ros/share"])
    held: tuple[Geometry, ...] = loaded.geometry("base_link")
    inertial: Inertial | None = tree.inertial("base")
    radius: float = held[0].size[0] if held else 0.0
    return held, inertial, radius
