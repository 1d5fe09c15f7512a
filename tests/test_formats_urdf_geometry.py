"""URDF visuals, collisions, materials and inertials kept in the tree: real robots (pybullet's data)
against an independent parse of the same file (``xml.etree``, rotations from ``oracles``) and
against pytransform3d's ``UrdfTransformManager`` (origins and sizes); each refusal pytransform3d's
own URDF tests make, located; package:// meshes; round trips through URDF and scene files.
(On main all of this was read and dropped: ``tree.geometry`` did not exist.)"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import frametree as ft
from oracles import homogeneous, rx, ry, rz

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
DATA = pybullet_data.getDataPath()
ROBOTS = ["kuka_iiwa/model.urdf", "franka_panda/panda.urdf", "r2d2.urdf", "quadruped/minitaur.urdf"]


def load(path, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        return ft.load_urdf(path, **options)


def numbers(text, default):
    return [float(v) for v in text.split()] if text is not None else default


def origin_matrix(element):
    origin = element.find("origin")
    xyz = numbers(None if origin is None else origin.get("xyz"), [0.0, 0.0, 0.0])
    r, p, y = numbers(None if origin is None else origin.get("rpy"), [0.0, 0.0, 0.0])
    return homogeneous(rz(y) @ ry(p) @ rx(r), np.array(xyz))


def etree_materials(root):
    """urdfdom's named materials: the top-level ones, then the first a visual defines with a colour."""
    out = {}
    for m in root.findall("material"):
        color = m.find("color")
        out[m.get("name")] = None if color is None else numbers(color.get("rgba"), None)
    for m in root.findall("link/visual/material"):
        color = m.find("color")
        if m.get("name") not in out and color is not None:
            out[m.get("name")] = numbers(color.get("rgba"), None)
    return out


def etree_link(element, folder, materials):
    """What the file says of one link: (role, shape, size, file, scale, rgba, origin) per visual and
    collision in order, and (mass, inertia, origin) of its inertial."""
    shapes = []
    for child in element:
        if child.tag not in ("visual", "collision"):
            continue
        shape = next(iter(child.find("geometry")))
        size = {"box": lambda s: numbers(s.get("size"), [0.0] * 3),
                "cylinder": lambda s: [float(s.get("radius")), float(s.get("length"))],
                "sphere": lambda s: [float(s.get("radius"))], "mesh": lambda s: []}[shape.tag](shape)
        file = shape.get("filename")
        if file is not None:
            plain = file.removeprefix("package://")
            file = os.path.abspath(os.path.join(folder, plain))  # pybullet's data: beside the file
        rgba = None
        material = child.find("material")
        if child.tag == "visual" and material is not None:
            color = material.find("color")
            rgba = numbers(color.get("rgba"), None) if color is not None else materials.get(material.get("name"))
        shapes.append((child.tag, shape.tag, size, file, numbers(shape.get("scale"), [1.0] * 3),
                       rgba, origin_matrix(child)))
    inertial = element.find("inertial")
    mass = None
    if inertial is not None:
        i = inertial.find("inertia")
        get = (lambda k: float(i.get(k, 0.0))) if i is not None else (lambda k: 0.0)
        tensor = np.array([[get("ixx"), get("ixy"), get("ixz")], [get("ixy"), get("iyy"), get("iyz")],
                           [get("ixz"), get("iyz"), get("izz")]])
        mass = (float(inertial.find("mass").get("value")), tensor, origin_matrix(inertial))
    return shapes, mass


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_visual_collision_and_inertial_against_the_file(robot):
    path = os.path.join(DATA, robot)
    tree = load(path)
    root = ET.parse(path).getroot()
    materials = etree_materials(root)
    seen = 0
    for element in root.findall("link"):
        shapes, inertial = etree_link(element, os.path.dirname(path), materials)
        got = tree.geometry(element.get("name"))
        assert len(got) == len(shapes), element.get("name")
        for g, (role, shape, size, file, scale, rgba, origin) in zip(got, shapes):
            assert (g.role, g.shape) == (role, shape)
            np.testing.assert_allclose(g.size, size, rtol=0, atol=0)
            assert g.file == (file if file is None or os.path.isfile(file) else g.file)
            if file is not None:
                np.testing.assert_allclose(g.scale, scale, rtol=0, atol=0)
            assert (None if g.material is None or g.material.rgba is None else list(g.material.rgba)) == rgba
            np.testing.assert_allclose(g.origin.as_matrix(), origin, atol=1e-12)
            seen += 1
        held = tree.inertial(element.get("name"))
        assert (held is None) == (inertial is None)
        if inertial is not None:
            assert held.mass == inertial[0]
            np.testing.assert_array_equal(np.array(held.inertia), inertial[1])
            np.testing.assert_allclose(held.origin.as_matrix(), inertial[2], atol=1e-12)
    assert seen >= 4


@pytest.mark.parametrize("robot", ["r2d2.urdf", "kuka_iiwa/model.urdf"])
def test_visual_origins_and_sizes_against_pytransform3d(robot):
    urdf = pytest.importorskip("pytransform3d.urdf")
    path = os.path.join(DATA, robot)
    tree = load(path)
    tm = urdf.UrdfTransformManager()
    with open(path) as f:
        tm.load_urdf(f.read(), mesh_path=os.path.dirname(path))
    for shapes, role in ((tm.visuals, "visual"), (tm.collision_objects, "collision")):
        assert len(shapes) == sum(1 for f in tree for g in tree.geometry(f) if g.role == role)
        for shape in shapes:  # frame "visual:<link>/<name or index>"
            link, _, key = shape.frame.split(":", 1)[1].rpartition("/")
            ours = [g for g in tree.geometry(link) if g.role == role]
            g = next(g for g in ours if g.name == key) if not key.isdigit() else ours[int(key)]
            np.testing.assert_allclose(g.origin.as_matrix(), tm.get_transform(shape.frame, link), atol=1e-12)
            if g.shape == "box":
                np.testing.assert_allclose(g.size, shape.size)
            elif g.shape == "mesh":
                assert os.path.samefile(g.file, shape.filename)
            else:
                assert g.size[0] == shape.radius


ROBOT = """<?xml version="1.0"?>
<robot name="r">
  <material name="black"><color rgba="0 0 0 1"/></material>
  <link name="base">
    {body}
  </link>
</robot>
"""


def write(tmp_path, body: str, name: str = "robot.urdf") -> str:
    path = tmp_path / name
    path.write_text(ROBOT.format(body=body))
    return str(path)


# every refusal in pytransform3d's test_urdf.py about looks (and one each of ours), with its line
REFUSED = [
    ("<visual><origin xyz='0 0 1'/></visual>", 5, "expected a <geometry>, got none"),
    ("<collision><geometry><sphere/></geometry></collision>", 5, "sphere: expected a radius=..., got none"),
    ("<collision><geometry><cylinder length='1'/></geometry></collision>", 5, "expected a radius="),
    ("<collision><geometry><cylinder radius='1'/></geometry></collision>", 5, "expected a length="),
    ("<visual><geometry><mesh/></geometry></visual>", 5, "mesh: expected a filename=..., got none"),
    ("<visual><geometry><box size='1 1 1'/></geometry><material/></visual>", 5, "material: expected a name="),
    ("<visual><geometry><box size='1 1 1'/></geometry>\n<material name='m'><color/></material></visual>", 6,
     "color: expected an rgba=..., got none"),
    ("<visual><geometry><box size='1 1 1'/></geometry>\n<material name='m'><color rgba='0 0 0 1'/>"
     "<color rgba='0 0 0 1'/></material></visual>", 6, "a second <color>"),
    ("<visual><geometry><box size='1 -1 1'/></geometry></visual>", 5, "expected numbers >= 0, got -1.0"),
    ("<visual><geometry><box size='1 1'/></geometry></visual>", 5, "box: size: expected 3 finite numbers"),
    ("<visual><geometry><box size='1 1 1'/><sphere radius='1'/></geometry></visual>", 5,
     "expected one of <box>, <cylinder>, <sphere>, <mesh>, got <box>, <sphere>"),
    ("<visual><geometry><box size='1 1 1'/></geometry>\n<material name='m'><color rgba='0 0 2 1'/>"
     "</material></visual>", 6, "expected numbers in 0..1, got 2.0"),
    ("<visual><geometry><mesh filename='a.stl' scale='1 0 1'/></geometry></visual>", 5,
     "expected numbers other than 0"),
    ("<inertial><mass value='-1'/></inertial>", 5, "mass: expected a number >= 0"),
]


@pytest.mark.parametrize(("body", "line", "message"), REFUSED)
def test_each_refusal_is_located(tmp_path, body, line, message):
    path = write(tmp_path, body)
    with pytest.raises(ft.FormatError) as info:
        load(path)
    first = str(info.value).splitlines()[0]
    assert first.startswith(f"{path}:{line}: "), first
    assert message in first, first


def test_pytransform3ds_acceptances_are_kept(tmp_path):
    """What pytransform3d's tests accept: a box without size (0), an inertial without mass or
    matrix (0), a material without a colour (none), a named one taken from the top level."""
    path = write(tmp_path, """<visual><geometry><box/></geometry><material name="black"/></visual>
    <visual name="v"><geometry><box size="1 2 3"/></geometry><material name="plain"/></visual>
    <inertial><inertia ixx="1" iyy="2" izz="3" ixy="4"/></inertial>""")
    tree = load(path)
    first, second = tree.geometry("base")
    assert first.size == (0.0, 0.0, 0.0) and first.material == ft.Material("black", (0.0, 0.0, 0.0, 1.0))
    assert second.name == "v" and second.material == ft.Material("plain")
    assert tree.inertial("base") == ft.Inertial(0.0, ((1.0, 4.0, 0.0), (4.0, 2.0, 0.0), (0.0, 0.0, 3.0)))


def test_package_meshes_found_in_package_dirs_else_a_warning_naming_them(tmp_path):
    package = tmp_path / "share" / "arm_description"
    (package / "meshes").mkdir(parents=True)
    (package / "meshes" / "base.stl").write_bytes(b"solid x\nendsolid x\n")
    robot = tmp_path / "elsewhere"
    robot.mkdir()
    body = ('<visual><geometry><mesh filename="package://arm_description/meshes/base.stl" scale="0.001 0.001 '
            '0.001"/></geometry></visual>\n    <collision><geometry><mesh filename="package://arm_description/'
            'meshes/missing.stl"/></geometry></collision>')
    path = write(robot, body)
    with pytest.warns(ft.GeometryWarning) as caught:
        tree = ft.load_urdf(path, package_dirs=[tmp_path / "share"])
    messages = [str(w.message) for w in caught]
    assert messages == [f"{path}:6: link 'base' collision: mesh 'package://arm_description/meshes/missing.stl' "
                        "not found (give the folders that hold its package with package_dirs= / --package-path); "
                        "kept as written"]
    found, missing = tree.geometry("base")
    assert found.file == str(package / "meshes" / "base.stl") and found.scale == (0.001,) * 3
    assert missing.file == "package://arm_description/meshes/missing.stl"
    again = load(path, package_dirs=[package])  # a folder that is the package itself
    assert again.geometry("base")[0].file == found.file
    with pytest.warns(ft.GeometryWarning) as caught:
        ft.load_urdf(path)  # nowhere to look
    assert ["base.stl' not found" in str(w.message) for w in caught] == [True, False]


def test_cli_package_path_and_warning_lines(tmp_path, capsys):
    from frametree._cli import main

    package = tmp_path / "pkgs" / "arm"
    package.mkdir(parents=True)
    (package / "m.stl").write_bytes(b"solid x\nendsolid x\n")
    path = write(tmp_path, '<visual><geometry><mesh filename="package://arm/m.stl"/></geometry></visual>'
                           '<visual><geometry><mesh filename="package://arm/gone.stl"/></geometry></visual>')
    assert main(["import", path, "--package-path", f"/nowhere{os.pathsep}{tmp_path / 'pkgs'}"]) == 0
    out, err = capsys.readouterr()
    assert f'mesh: {{file: "{package / "m.stl"}"}}' in out
    assert err == (f"frametree: warning: {path}:5: link 'base' visual: mesh 'package://arm/gone.stl' not found "
                   "(give the folders that hold its package with package_dirs= / --package-path); kept as written\n")
    assert main(["import", path, "--package-path", "x", "--format", "tf-json"]) == 2


def geometry_of(tree):
    return {f: (tree.geometry(f), tree.inertial(f)) for f in tree}


@pytest.mark.parametrize("robot", ROBOTS)
def test_urdf_to_urdf_and_through_a_scene_keeps_geometry(robot, tmp_path):
    path = os.path.join(DATA, robot)
    tree = load(path)
    ft.save_urdf(tree, tmp_path / "out.urdf")
    again = load(tmp_path / "out.urdf")
    assert geometry_of(again).keys() == geometry_of(tree).keys()
    for frame in tree:
        for a, b in zip(tree.geometry(frame), again.geometry(frame), strict=True):
            assert (a.shape, a.size, a.file, a.scale, a.role, a.name, a.material) == \
                (b.shape, b.size, b.file, b.scale, b.role, b.name, b.material)
            assert a.origin.approx_equal(b.origin, atol=1e-12)
        x, y = tree.inertial(frame), again.inertial(frame)
        assert (x is None) == (y is None)
        if x is not None:
            assert (x.mass, x.inertia) == (y.mass, y.inertia) and x.origin.approx_equal(y.origin, atol=1e-12)
    scene = tmp_path / "robot.yaml"
    ft.save_scene(tree, scene, angle_unit="rad")
    through = ft.load_scene(scene)
    ft.save_urdf(through, tmp_path / "back.urdf")
    back = load(tmp_path / "back.urdf")
    for frame in tree:
        for a, b in zip(tree.geometry(frame), back.geometry(frame), strict=True):
            assert (a.shape, a.size, a.file, a.scale, a.role, a.material) == (b.shape, b.size, b.file, b.scale,
                                                                               b.role, b.material)
            assert a.origin.approx_equal(b.origin, atol=1e-12)
    # and other readers take our file: pybullet loads it with its visuals
    pb = pytest.importorskip("pybullet")
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(tmp_path / "back.urdf"), physicsClientId=cid)
        expected = sum(1 for f in tree for g in tree.geometry(f) if g.role == "visual")
        assert len(pb.getVisualShapeData(body, physicsClientId=cid)) == expected
    finally:
        pb.disconnect(cid)


def test_export_converts_lengths_of_a_tree_in_millimetres():
    tree = ft.FrameTree(length_unit="mm")
    tree.add_frame("base")
    tree.set_geometry("base", [ft.Geometry("box", (100, 200, 300), origin=ft.Transform.from_translation([0, 0, 50])),
                               ft.Geometry("mesh", file="/m.stl", scale=1.0, role="collision")])
    tree.set_inertial("base", ft.Inertial(2.0, ((1e6, 0, 0), (0, 2e6, 0), (0, 0, 3e6))))
    root = ET.fromstring(ft.dumps_urdf(tree))
    assert numbers(root.find("link/visual/geometry/box").get("size"), None) == [0.1, 0.2, 0.3]
    assert numbers(root.find("link/visual/origin").get("xyz"), None) == [0.0, 0.0, 0.05]
    assert numbers(root.find("link/collision/geometry/mesh").get("scale"), None) == [0.001] * 3
    assert float(root.find("link/inertial/inertia").get("iyy")) == pytest.approx(2.0, abs=1e-12)
