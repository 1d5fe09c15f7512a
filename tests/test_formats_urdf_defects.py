"""URDF defects of issue 19 (items 4, 7, 13, 15): joint positions kept through export, loops of
links refused, deep nesting and lenient numbers refused located. Oracles: pytransform3d's
``UrdfTransformManager`` on the robot's original file, and pybullet's parser."""

from __future__ import annotations

import os

import numpy as np
import pytest

import frametree as ft

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
DATA = pybullet_data.getDataPath()


def write(tmp_path, text: str) -> str:
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    return str(path)


def two_links(joint_body: str = "", robot: str = ' name="r"') -> str:
    return (f'<robot{robot}>\n<link name="a"/>\n<link name="b"/>\n<joint name="j" type="revolute">\n'
            f'  <parent link="a"/><child link="b"/>\n{joint_body}</joint>\n</robot>\n')


@pytest.mark.parametrize("robot", ["franka_panda/panda.urdf", "kuka_iiwa/model.urdf"])
def test_export_keeps_joint_positions_against_pytransform3d(robot, tmp_path):
    """A robot exported with its joints set comes back at the same positions: every link where
    pytransform3d puts it, from the original file, at those positions (on main the Panda's hand
    came back 0.6 m away, at the zero configuration)."""
    urdf = pytest.importorskip("pytransform3d.urdf")
    path = os.path.join(DATA, robot)
    tree = ft.load_urdf(path)
    rng = np.random.default_rng(19)
    positions = {}
    for name, frame in tree.joints().items():
        joint = tree.joint(frame)
        if joint.type != "fixed" and joint.mimic is None:
            lower, upper = joint.limits
            positions[name] = float(rng.uniform(max(lower, -2.5), min(upper, 2.5)))
    assert all(abs(v) > 1e-3 for v in positions.values())
    tree.set_joint_positions(positions)
    ft.save_urdf(tree, tmp_path / "out.urdf")
    again = ft.load_urdf(tmp_path / "out.urdf")  # positions not set again: read from the file
    assert again.joint_positions() == tree.joint_positions()
    tm = urdf.UrdfTransformManager()
    with open(path) as f:
        tm.load_urdf(f.read())
    for name, value in tree.joint_positions().items():
        tm.set_joint(name, value)
    root = again.roots()[0]
    for link in again:
        np.testing.assert_allclose(again.pose(link, relative_to=root).as_matrix(), tm.get_transform(link, root),
                                   atol=1e-9, err_msg=link)
    # other readers take the file as a plain URDF (the element is in its own namespace) at the zero configuration
    other = urdf.UrdfTransformManager()
    other.load_urdf((tmp_path / "out.urdf").read_text())
    again.set_joint_positions({name: 0.0 for name in positions})
    for link in again:
        np.testing.assert_allclose(again.pose(link, relative_to=root).as_matrix(), other.get_transform(link, root),
                                   atol=1e-9, err_msg=link)
    pb = pytest.importorskip("pybullet")
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(tmp_path / "out.urdf"), physicsClientId=cid)
        assert pb.getNumJoints(body, physicsClientId=cid) == len(again) - 1
    finally:
        pb.disconnect(physicsClientId=cid)


def test_position_element_checked(tmp_path):
    limit = '  <limit lower="-1" upper="1"/>\n'
    tree = ft.load_urdf(write(tmp_path, two_links(limit + '  <frametree:position value="0.25"/>\n')))
    assert tree.joint_positions() == {"j": 0.25}
    with pytest.raises(ft.FormatError, match=r"robot.urdf:4: joint 'j': position: expected a position within"):
        ft.load_urdf(write(tmp_path, two_links(limit + '  <frametree:position value="2"/>\n')))
    with pytest.raises(ft.FormatError, match=r":7: joint 'j' frametree:position: value: expected 1 finite number"):
        ft.load_urdf(write(tmp_path, two_links(limit + '  <frametree:position value="nan"/>\n')))


def test_a_loop_detached_from_the_root_is_refused_naming_its_links(tmp_path):
    text = ('<robot name="r">\n<link name="r"/>\n<link name="a"/>\n<link name="b"/>\n<link name="c"/>\n'
            '<link name="d"/>\n'
            '<joint name="j1" type="fixed"><parent link="r"/><child link="a"/></joint>\n'
            '<joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>\n'
            '<joint name="j3" type="fixed"><parent link="c"/><child link="b"/></joint>\n'
            '<joint name="j4" type="fixed"><parent link="c"/><child link="d"/></joint>\n</robot>\n')
    path = write(tmp_path, text)
    with pytest.raises(ft.FormatError) as info:
        ft.load_urdf(path)  # on main: loaded as ['r', 'a'], b, c and d dropped
    assert str(info.value) == (f"{path}:4: links 'b', 'c' hang from no root: joints 'j2', 'j3' make a loop "
                               "'b' -> 'c' -> 'b' (a URDF is a tree); so do 'd', below the loop")
    # every link in the loop, none a root: named too
    with pytest.raises(ft.FormatError, match=r":2: links 'a', 'b' hang from no root: joints 'j', 'k' make a loop"):
        ft.load_urdf(write(tmp_path, '<robot name="r">\n<link name="a"/>\n<link name="b"/>\n'
                                     '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>\n'
                                     '<joint name="k" type="fixed"><parent link="b"/><child link="a"/></joint>\n'
                                     '</robot>\n'))


def test_deep_nesting_is_a_located_format_error(tmp_path):
    deep = "<a>" * 1000 + "</a>" * 1000
    path = write(tmp_path, f'<robot name="r">\n<link name="a">\n{deep}\n</link>\n</robot>\n')
    with pytest.raises(ft.FormatError, match=r"robot.urdf:3:\d+: <a>: nested too deeply: expected at most 100 "):
        ft.load_urdf(path)  # on main: RecursionError
    from frametree._cli import main
    assert main(["import", path]) == 3


@pytest.mark.parametrize(("body", "message"), [
    ('  <origin xyz="1_0 0 0"/>\n', r":6: joint 'j' origin: xyz: expected 3 finite numbers, got '1_0 0 0'"),
    ('  <origin xyz="\u0661 0 0"/>\n', r":6: joint 'j' origin: xyz: expected 3 finite numbers"),  # an Arabic-Indic 1
    ('  <origin xyz="1 0 0"/>\n  <origin xyz="2 0 0"/>\n',
     r":7: joint 'j': a second <origin> \(the first is on line 6\): expected one"),
    ('  <axis xyz="0 0 1"/>\n  <axis xyz="0 1 0"/>\n', r":7: joint 'j': a second <axis>"),
])
def test_lenient_urdf_refused_located(body, message, tmp_path):
    path = write(tmp_path, two_links(body))
    with pytest.raises(ft.FormatError, match=message) as info:
        ft.load_urdf(path)
    assert str(info.value).startswith(path + ":")


def test_accepted_numbers_and_a_repeat_that_says_the_same(tmp_path):
    body = '  <origin xyz="+1. .5 -2e-1" rpy="0\t0\n1E0"/>\n  <axis xyz="0 0 1"/>\n  <axis xyz="0 0 1"/>\n'
    tree = ft.load_urdf(write(tmp_path, two_links(body)))
    np.testing.assert_allclose(tree.joint_origin("b").translation, [1, 0.5, -0.2])
    assert tree.joint("b").axis == (0.0, 0.0, 1.0)


def test_a_robot_without_a_name_is_refused(tmp_path):
    path = write(tmp_path, two_links(robot=""))
    with pytest.raises(ft.FormatError, match=r"robot.urdf:1: robot: expected a name=\.\.\. .* got none"):
        ft.load_urdf(path)
    with pytest.raises(ft.FormatError, match=r"robot.urdf:1: robot: expected a name=\.\.\. .* got an empty one"):
        ft.load_urdf(write(tmp_path, two_links(robot=' name=""')))


def test_a_moving_joint_is_written_at_its_present_position(tmp_path):
    tree = ft.FrameTree()
    tree.add_frame("a")
    tree.add_frame("b", "a", ft.Transform.from_translation([1, 0, 0]), joint=ft.Joint("continuous", axis=[0, 0, 1]))
    tree.make_dynamic("b")
    tree.set_joint_positions({"b": [0.3, 0.7]}, stamp=[1.0, 2.0])
    ft.save_urdf(tree, tmp_path / "out.urdf")
    assert ft.load_urdf(tmp_path / "out.urdf").joint_positions() == {"b": 0.7}  # the newest sample's
