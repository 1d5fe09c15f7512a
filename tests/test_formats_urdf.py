"""URDF import and export against robots no one here wrote: the URDF files inside the pybullet
wheel, with pytransform3d's ``UrdfTransformManager`` (double precision, to 1e-9) and pybullet's
own forward kinematics (``getLinkState`` on a DIRECT connection; its single-precision parts
agree to about 1e-7, so to 1e-6) as oracles; and broken URDFs, with located errors."""

from __future__ import annotations

import collections
import dataclasses
import glob
import os

import numpy as np
import pytest

import frametree as ft

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
DATA = pybullet_data.getDataPath()
ROBOTS = ["kuka_iiwa/model.urdf", "franka_panda/panda.urdf", "r2d2.urdf", "quadruped/minitaur.urdf"]


def random_positions(tree: ft.FrameTree, rng: np.random.Generator) -> dict[str, float]:
    positions = {}
    for name, frame in tree.joints().items():
        joint = tree.joint(frame)
        if joint.type == "fixed" or joint.mimic is not None:
            continue
        lower, upper = joint.limits if joint.limits else (-np.pi, np.pi)
        positions[name] = float(rng.uniform(lower, upper))
    return positions


def oracle_and_robot(oracle: str, robot: str):
    """The oracle's module (skipping when it is not installed), the robot's path and its tree."""
    module = pytest.importorskip(oracle)
    path = os.path.join(DATA, robot)
    return module, path, ft.load_urdf(path)


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_link_against_pytransform3d(robot):
    urdf, path, tree = oracle_and_robot("pytransform3d.urdf", robot)
    tm = urdf.UrdfTransformManager()
    with open(path) as f:
        tm.load_urdf(f.read())
    root = tree.roots()[0]
    assert set(tree) == {link for link in tm.nodes if link in tree}  # every link is a frame
    rng = np.random.default_rng(12)
    for trial in range(4):
        if trial:
            positions = random_positions(tree, rng)
            # pytransform3d clamps a continuous joint to a <limit> in the file too (r2d2's head_swivel),
            # which URDF says a continuous joint ignores: draw those within it here
            tree.set_joint_positions({name: float(np.clip(value, *tm._joints[name][4]))
                                      for name, value in positions.items()})
        for name, position in tree.joint_positions().items():
            tm.set_joint(name, position)
        for link in tree:
            np.testing.assert_allclose(tree.pose(link, relative_to=root).as_matrix(),
                                       tm.get_transform(link, root), atol=1e-9, err_msg=f"{robot} {link}")


def _matrix(position, xyzw):
    from scipy.spatial.transform import Rotation
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(xyzw).as_matrix()
    m[:3, 3] = position
    return m


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_link_against_pybullet(robot):
    pb, path, tree = oracle_and_robot("pybullet", robot)
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(path, physicsClientId=cid)
        # the base's reported pose is its inertial frame; its URDF link frame is that times inv(inertial)
        position, xyzw = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        local_position, local_xyzw = pb.getDynamicsInfo(body, -1, physicsClientId=cid)[3:5]
        tf_world_base = _matrix(position, xyzw) @ np.linalg.inv(_matrix(local_position, local_xyzw))
        rng = np.random.default_rng(7)
        joints = [pb.getJointInfo(body, j, physicsClientId=cid) for j in range(pb.getNumJoints(body, physicsClientId=cid))]
        for trial in range(3):
            if trial:
                tree.set_joint_positions(random_positions(tree, rng))
            positions = tree.joint_positions()
            for j, info in enumerate(joints):
                if info[1].decode() in positions:
                    pb.resetJointState(body, j, positions[info[1].decode()], physicsClientId=cid)
            for j, info in enumerate(joints):
                link = info[12].decode()
                state = pb.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=cid)
                expected = np.linalg.inv(tf_world_base) @ _matrix(state[4], state[5])  # the URDF link frame
                np.testing.assert_allclose(tree.pose(link, relative_to=tree.roots()[0]).as_matrix(), expected,
                                           atol=1e-6, err_msg=f"{robot} {link}")
    finally:
        pb.disconnect(physicsClientId=cid)


def test_joints_kept_exactly():
    tree = ft.load_urdf(os.path.join(DATA, "kuka_iiwa/model.urdf"))
    assert list(tree.joints())[:2] == ["lbr_iiwa_joint_1", "lbr_iiwa_joint_2"]
    joint = tree.joint("lbr_iiwa_link_2")
    assert (joint.name, joint.type, joint.axis, joint.limits) == (
        "lbr_iiwa_joint_2", "revolute", (0.0, 0.0, 1.0), (-2.09439510239, 2.09439510239))
    # <origin rpy="1.57079632679 0 3.14159265359" xyz="0 0 0.1575"/>: R = Rz(y) Ry(p) Rx(r), as 4x4s here
    r, y = 1.57079632679, 3.14159265359
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    expected = np.eye(4)
    expected[:3, :3] = rz @ rx
    expected[:3, 3] = [0, 0, 0.2025]
    np.testing.assert_allclose(tree.joint_origin("lbr_iiwa_link_2").as_matrix(), expected, atol=1e-15)


def test_panda_fingers_mimic():
    tree = ft.load_urdf(os.path.join(DATA, "franka_panda/panda.urdf"))
    finger = tree.joint(tree.joints()["panda_finger_joint2"])
    assert finger.mimic == ft.Mimic("panda_finger_joint1", 1.0, 0.0)
    tree.set_joint_positions({"panda_finger_joint1": 0.03})
    assert tree.joint_positions()["panda_finger_joint2"] == 0.03


@pytest.mark.parametrize("robot", ROBOTS)
def test_export_and_reimport_same_kinematics(robot, tmp_path):
    tree = ft.load_urdf(os.path.join(DATA, robot))
    tree.set_joint_positions(random_positions(tree, np.random.default_rng(3)))
    ft.save_urdf(tree, tmp_path / "out.urdf")
    again = ft.load_urdf(tmp_path / "out.urdf")
    assert list(again) == list(tree)
    assert again.joints() == tree.joints()
    for frame in tree:
        joint = tree.joint(frame)
        assert again.joint(frame) == (None if joint is None else
                                      dataclasses.replace(joint, position=again.joint(frame).position))
        assert again.joint_origin(frame).approx_equal(tree.joint_origin(frame), atol=1e-12)
    again.set_joint_positions({k: v for k, v in tree.joint_positions().items()
                               if again.joint(again.joints()[k]).mimic is None})
    root = tree.roots()[0]
    assert again.poses(list(tree), relative_to=root).approx_equal(tree.poses(list(tree), relative_to=root),
                                                                   atol=1e-12).all()


def test_visuals_on_request():
    path = os.path.join(DATA, "r2d2.urdf")
    assert not any("/visual_" in f for f in ft.load_urdf(path))
    tree = ft.load_urdf(path, visuals=True)
    assert "head/visual_0" in tree and "head/collision_0" in tree
    assert tree.metadata("head/visual_0") == {"urdf": {"visual": 0, "geometry": {"sphere": {"radius": "0.16"}}}}
    assert tree.parent("head/visual_0") == "head"


def test_sweep_over_pybullet_data():
    """Every .urdf in pybullet_data loads, or gives a located error (FILE:LINE: ...)."""
    files = sorted(glob.glob(os.path.join(DATA, "**", "*.urdf"), recursive=True))
    assert len(files) > 1000
    failed = collections.Counter()
    for path in files:
        try:
            ft.load_urdf(path)
        except ft.FormatError as exc:
            first = str(exc).splitlines()[0]
            assert first.startswith(f"{path}:") and first[len(path) + 1].isdigit(), first
            failed[os.path.relpath(path, DATA)] += 1
    # broken on purpose or by accident: a text declaration not at the start (2), a stray token,
    # commas between numbers, 4 rpy numbers, lower > upper, leftover xacro, a 'spherical' joint,
    # a deformable body with no link
    assert len(failed) <= 12, sorted(failed)


def write(tmp_path, text: str) -> str:
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    return str(path)


BROKEN = {
    "typo": ('<robot name="r">\n<link name="a"/>\n<link name="b"/>\n<joint name="j" type="revolute">\n'
             '  <origin xyz="0 0 O.1"/>\n  <parent link="a"/><child link="b"/>\n</joint>\n</robot>\n',
             r":5: joint 'j' origin: xyz: expected 3 finite numbers, got '0 0 O.1'"),
    "missing parent": ('<robot name="r">\n<link name="b"/>\n<joint name="j" type="fixed">\n'
                       '  <parent link="a"/>\n  <child link="b"/>\n</joint>\n</robot>\n',
                       r":4: joint 'j': parent link 'a': no such link"),
    "two roots": ('<robot name="r">\n<link name="a"/>\n<link name="b"/>\n</robot>\n',
                  r":3: expected one root link .* got 2: 'a' \(line 2\), 'b' \(line 3\)"),
    "xacro": ('<robot name="r">\n<link name="a"/>\n<link name="b"/>\n<joint name="j" type="fixed">\n'
              '  <origin xyz="$(arg x) 0 0"/>\n  <parent link="a"/><child link="b"/>\n</joint>\n</robot>\n',
              r":5: origin xyz: leftover xacro"),
    "entity": ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaa">]>\n<robot name="r"/>\n',
               r":2: a document type declaration"),
    "not xml": ('<robot name="r">\n<link name="a">\n</robot>\n', r":3:3: not well-formed XML"),
    "mimic": ('<robot name="r">\n<link name="a"/>\n<link name="b"/>\n<joint name="j" type="continuous">\n'
              '  <mimic joint="k"/>\n  <parent link="a"/><child link="b"/>\n</joint>\n</robot>\n',
              r":4: joint 'j': mimic: no joint named 'k'"),
    "floating": ('<robot name="r">\n<link name="a"/>\n<link name="b"/>\n<joint name="j" type="floating">\n'
                 '  <parent link="a"/><child link="b"/>\n</joint>\n</robot>\n', r":4: joint 'j': type 'floating'"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_urdf_located(case, tmp_path):
    text, message = BROKEN[case]
    path = write(tmp_path, text)
    with pytest.raises(ft.FormatError, match=message) as info:
        ft.load_urdf(path)
    assert str(info.value).startswith(path + ":")


def test_cli_import_tree_set_and_export(tmp_path, capsys):
    from frametree._cli import main

    scene = tmp_path / "iiwa.yaml"
    assert main(["import", os.path.join(DATA, "kuka_iiwa/model.urdf"), "-o", str(scene)]) == 0
    assert "units: {angle: rad, length: m}" in scene.read_text()  # limits as the URDF writes them
    assert "limits: [-2.09439510239, 2.09439510239], name: lbr_iiwa_joint_2}" in scene.read_text()
    capsys.readouterr()
    assert main(["tree", str(scene)]) == 0
    assert "lbr_iiwa_link_4  [revolute 'lbr_iiwa_joint_4' at 0 rad, -2.0944 to 2.0944]" \
        in capsys.readouterr().out
    assert main(["set", str(scene), "lbr_iiwa_link_4", "--joint-position", "1.5"]) == 0
    assert ft.load_scene(scene).joint_positions()["lbr_iiwa_joint_4"] == 1.5
    assert main(["set", str(scene), "lbr_iiwa_link_4", "--joint-position", "3"]) == 4  # outside the limits
    assert ft.load_scene(scene).joint_positions()["lbr_iiwa_joint_4"] == 1.5  # nothing lost
    assert main(["set", str(scene), "lbr_iiwa_link_4", "--joint-position", "3", "--clamp"]) == 0
    assert ft.load_scene(scene).joint_positions()["lbr_iiwa_joint_4"] == 2.09439510239
    assert main(["set", str(scene), "lbr_iiwa_link_0", "--joint-position", "1"]) == 4  # no joint
    out = tmp_path / "back.urdf"
    assert main(["export", str(scene), "-o", str(out)]) == 0
    again, tree = ft.load_urdf(out), ft.load_scene(scene)
    assert again.joint_positions() == tree.joint_positions()  # kept in <frametree:position>
    assert again.poses(relative_to="lbr_iiwa_link_0").approx_equal(
        tree.poses(relative_to="lbr_iiwa_link_0"), atol=1e-12).all()
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="r">\n<link name="a"/>\n<link name="b"/>\n</robot>\n')
    capsys.readouterr()
    assert main(["import", str(broken)]) == 3
    assert f"{broken}:3: expected one root link" in capsys.readouterr().err
