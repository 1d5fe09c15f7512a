"""Geometry through glTF: a node's mesh read as a reference (Debian's assimp sample files, their
nodes read by json and pygltflib), frames' primitives written as triangles any glTF reader sees
(pygltflib's reading of the .glb, the vertices decoded here with numpy, against the box corners
worked out from the URDF with ``oracles``), and geometry read back whole. (On main a node's mesh
was only an index in the metadata, and a frame had no geometry to write.)"""

from __future__ import annotations

import json
import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import frametree as ft
from oracles import homogeneous, rx, ry, rz
from test_formats_gltf import needs_samples, oracle_nodes, sample_files

pybullet_data = pytest.importorskip("pybullet_data", reason="pybullet (a test dependency) is not installed")
R2D2 = os.path.join(pybullet_data.getDataPath(), "r2d2.urdf")


def quiet(load, *args, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        return load(*args, **options)


@needs_samples
@pytest.mark.parametrize("path", [p for p in sample_files() if "Box" in p.name or "Cylinder" in p.name][:8],
                         ids=lambda p: p.name)
def test_a_nodes_mesh_stays_in_the_file_referred_to(path, tmp_path):
    try:
        tree = ft.load_gltf(path)
    except ft.FormatError:
        pytest.skip("a sample frametree refuses (a scale on a parent, ...)")
    nodes = oracle_nodes(path)
    mesh_of = mesh_indices(path)
    with_mesh = 0
    for frame in tree:
        meta = tree.metadata(frame).get("gltf", {})
        if "node" not in meta:
            continue
        i = meta["node"]
        if mesh_of[i] is None:
            assert tree.geometry(frame) == ()
            continue
        (g,) = tree.geometry(frame)
        assert (g.shape, g.file) == ("mesh", f"{os.path.abspath(path)}#meshes/{mesh_of[i]}")
        assert g.scale == tuple(float(v) for v in nodes[i].get("scale", [1.0, 1.0, 1.0]))
        with_mesh += 1
    assert with_mesh >= 1
    scene = tmp_path / "scene.yaml"
    quiet(ft.save_scene, tree, scene)
    text = scene.read_text()
    assert text.count("mesh: {file: ") == text.count("#meshes/") == with_mesh  # a reference, not the vertices
    again = ft.load_scene(scene)
    assert all(again.geometry(f) == tree.geometry(f) for f in tree)


def mesh_indices(path: Path) -> list[int | None]:
    """Each node's mesh index, read by pygltflib (.glb) or json (.gltf)."""
    if path.suffix == ".gltf":
        return [node.get("mesh") for node in json.loads(path.read_text(encoding="utf-8")).get("nodes", [])]
    pygltflib = pytest.importorskip("pygltflib")
    return [node.mesh for node in pygltflib.GLTF2().load(str(path)).nodes]


def decoded(gltf, blob: bytes, accessor: int) -> np.ndarray:
    """An accessor's numbers, read from the buffer with numpy (float32 or uint32)."""
    a = gltf.accessors[accessor]
    view = gltf.bufferViews[a.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a.type]
    dtype = "<f4" if a.componentType == 5126 else "<u4"
    data = np.frombuffer(blob, dtype=dtype, count=a.count * width, offset=view.byteOffset + (a.byteOffset or 0))
    return data.reshape(-1, width) if width > 1 else data


def test_primitives_are_written_as_triangles_any_reader_sees(tmp_path):
    pygltflib = pytest.importorskip("pygltflib")
    tree = quiet(ft.load_urdf, R2D2)
    ft.save_gltf(tree, tmp_path / "r2d2.glb")
    gltf = pygltflib.GLTF2().load(str(tmp_path / "r2d2.glb"))
    blob = gltf.binary_blob()
    root = ET.parse(R2D2).getroot()
    by_name = {n.name: n for n in gltf.nodes}
    checked = 0
    for link in root.findall("link"):
        visuals = [v for v in link.findall("visual") if v.find("geometry/mesh") is None]
        node = by_name.get(link.get("name"))
        if node is None:  # the root: a scene, which holds the description only
            assert gltf.scenes[0].extras["frametree_geometry"]["geometry"]
            continue
        if not visuals:
            assert node.mesh is None
            continue
        primitives = gltf.meshes[node.mesh].primitives
        assert len(primitives) == len(visuals)
        for visual, primitive in zip(visuals, primitives):
            points = decoded(gltf, blob, primitive.attributes.POSITION)
            normals = decoded(gltf, blob, primitive.attributes.NORMAL)
            faces = decoded(gltf, blob, primitive.indices).reshape(-1, 3)
            origin = visual.find("origin")
            xyz = [float(v) for v in origin.get("xyz").split()] if origin is not None else [0, 0, 0]
            r, p, y = [float(v) for v in origin.get("rpy", "0 0 0").split()] if origin is not None else [0, 0, 0]
            m = homogeneous(rz(y) @ ry(p) @ rx(r), np.array(xyz))
            np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
            centre = m[:3, 3]
            a, b, c = (points[faces[:, k]] for k in range(3))
            outward = np.einsum("ij,ij->i", np.cross(b - a, c - a), (a + b + c) / 3 - centre)
            assert np.all(outward >= -1e-9)  # counter-clockwise seen from outside (convex shapes)
            box = visual.find("geometry/box")
            if box is not None:
                size = np.array([float(v) for v in box.get("size").split()])
                corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size / 2
                expected = corners @ m[:3, :3].T + centre
                distance = np.linalg.norm(points[:, None] - expected[None], axis=2)
                assert distance.min(axis=0).max() < 1e-6 and distance.min(axis=1).max() < 1e-6  # the 8 corners
            color = visual.find("material/color")
            material = gltf.materials[primitive.material]
            if color is not None:
                np.testing.assert_allclose(material.pbrMetallicRoughness.baseColorFactor,
                                           [float(v) for v in color.get("rgba").split()])
            checked += 1
    assert checked >= 8


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_geometry_comes_back_whole(tmp_path, suffix):
    tree = quiet(ft.load_urdf, R2D2)
    out = tmp_path / f"r2d2{suffix}"
    ft.save_gltf(tree, out)
    again = ft.load_gltf(out)
    for frame in tree:
        for a, b in zip(tree.geometry(frame), again.geometry(frame), strict=True):
            assert (a.shape, a.file, a.role, a.name, a.material) == (b.shape, b.file, b.role, b.name, b.material)
            np.testing.assert_allclose(a.size, b.size, rtol=1e-15)
            np.testing.assert_allclose(a.scale, b.scale, rtol=1e-15)
            assert a.origin.approx_equal(b.origin, atol=1e-12)
        assert (tree.inertial(frame) is None) == (again.inertial(frame) is None)
        assert "frametree_geometry" not in again.metadata(frame)


def test_a_tree_in_millimetres_is_written_in_metres_and_read_back(tmp_path):
    pygltflib = pytest.importorskip("pygltflib")
    tree = ft.FrameTree(length_unit="mm")
    tree.add_frame("base")
    tree.add_frame("part", "base", ft.Transform.from_translation([0, 0, 100]))
    tree.set_geometry("part", ft.Geometry("box", (100, 200, 300), origin=ft.Transform.from_translation([0, 0, 50]),
                                          material=ft.Material(rgba=(1, 0, 0, 1))))
    tree.set_inertial("part", ft.Inertial(2.0, ((1e6, 0, 0), (0, 1e6, 0), (0, 0, 1e6))))
    ft.save_gltf(tree, tmp_path / "mm.glb")
    gltf = pygltflib.GLTF2().load(str(tmp_path / "mm.glb"))
    points = decoded(gltf, gltf.binary_blob(), gltf.meshes[0].primitives[0].attributes.POSITION)
    np.testing.assert_allclose(points.min(axis=0), [-0.05, -0.1, -0.1], atol=1e-7)
    np.testing.assert_allclose(points.max(axis=0), [0.05, 0.1, 0.2], atol=1e-7)
    again = ft.load_gltf(tmp_path / "mm.glb")
    assert again.length_unit == "mm"
    (g,) = again.geometry("part")
    np.testing.assert_allclose(g.size, (100, 200, 300), rtol=1e-12)
    np.testing.assert_allclose(again.inertial("part").inertia, tree.inertial("part").inertia, rtol=1e-12)


def test_a_description_that_does_not_read_is_a_located_error(tmp_path):
    path = tmp_path / "bad.gltf"
    path.write_text('{"asset": {"version": "2.0"}, "nodes": [{"name": "a", "extras": '
                    '{"frametree_geometry": {"geometry": [{"shape": "cone"}]}}}]}')
    with pytest.raises(ft.FormatError, match=r"nodes\[0\] 'a'.extras.frametree_geometry: expected frametree's"):
        ft.load_gltf(path)
