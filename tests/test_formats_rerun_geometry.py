"""Frames' geometry in rerun recordings: rerun's boxes, ellipsoids, cylinders and 3-D assets.

Oracles: rerun's own dataframe API (``ChunkStore.reader``) over the file frametree wrote,
against the numbers of the scene written here converted by hand (centimetres to metres,
colours packed as rerun's 0xRRGGBBAA, the sphere's turn by scipy) and the mesh files'
own bytes; frametree's own reader only for the round trip.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

rr = pytest.importorskip("rerun", reason="rerun-sdk (the 'rerun' extra, in the test extra) is not installed")
pytest.importorskip("datafusion", reason="datafusion (rerun's dataframe API, in the test extra) is not installed")

import frametree as ft  # noqa: E402
from geometry_scene import OBJ, STL, T0_NS, write_scene  # noqa: E402

F32 = 1e-7


def static_columns(path: Path) -> dict[str, Any]:
    """Rerun's static dataframe of ``path``: each column's first row, by name."""
    table = rr.chunk.RrdReader(str(path)).stream().collect().reader(None).to_arrow_table()
    return {name: table.column(name).to_pylist()[0] for name in table.column_names}


def packed(r: float, g: float, b: float, a: float) -> int:
    return int(round(r * 255)) << 24 | int(round(g * 255)) << 16 | int(round(b * 255)) << 8 | int(round(a * 255))


def test_rerun_reads_each_shape_on_its_entity(tmp_path: Path) -> None:
    tree = write_scene(tmp_path)
    with pytest.warns(ft.GeometryWarning, match=r"frame 'table': visual 3: mesh file 'meshes/gone.stl': not found"):
        ft.save_rrd(tree, tmp_path / "scene.rrd", mesh_base=tmp_path)
    c = static_columns(tmp_path / "scene.rrd")
    table = "/frames/table/geometry"
    box = f"{table}/visual/0"
    np.testing.assert_allclose(c[f"{box}:Boxes3D:half_sizes"], [[0.6, 0.4, 0.02]], atol=F32)
    np.testing.assert_allclose(c[f"{box}:Boxes3D:centers"], [[0, 0, 0.72]], atol=F32)
    assert c[f"{box}:Boxes3D:colors"] == [packed(0.6, 0.4, 0.2, 1.0)] == [0x996633FF]
    assert c[f"{box}:Boxes3D:fill_mode"] == [3]  # solid
    sphere = f"{table}/visual/1"
    np.testing.assert_allclose(c[f"{sphere}:Ellipsoids3D:half_sizes"], [[0.05] * 3], atol=F32)
    np.testing.assert_allclose(c[f"{sphere}:Ellipsoids3D:quaternions"],
                               [Rotation.from_euler("z", 90, degrees=True).as_quat()], atol=F32)
    cylinder = f"{table}/collision/0"
    assert c[f"{cylinder}:Cylinders3D:radii"] == pytest.approx([0.03]) and \
        c[f"{cylinder}:Cylinders3D:lengths"] == pytest.approx([0.7])
    np.testing.assert_allclose(c[f"{cylinder}:Cylinders3D:centers"], [[0.55, 0.35, 0.35]], atol=F32)
    assert c[f"{cylinder}:Cylinders3D:fill_mode"] == [1]  # a wireframe
    stl = f"{table}/visual/2"
    assert bytes(c[f"{stl}:Asset3D:blob"][0]) == STL.encode() and c[f"{stl}:Asset3D:media_type"] == ["model/stl"]
    assert c[f"{stl}:Asset3D:albedo_factor"] == [packed(0.8, 0.8, 0.8, 0.5)]
    np.testing.assert_allclose(c[f"{stl}:InstancePoses3D:scales"], [[0.001] * 3], atol=1e-10)  # mm to m
    obj = f"{table}/collision/1"
    assert bytes(c[f"{obj}:Asset3D:blob"][0]) == OBJ.encode() and c[f"{obj}:Asset3D:media_type"] == ["model/obj"]
    np.testing.assert_allclose(c[f"{obj}:InstancePoses3D:scales"], [[0.01] * 3], atol=1e-10)  # cm to m
    glb = f"{table}/visual/4"  # (visual 3, gone.stl, left out)
    assert not any(name.startswith(f"{table}/visual/3:") for name in c)
    assert bytes(c[f"{glb}:Asset3D:blob"][0]) == (tmp_path / "meshes" / "robot.glb").read_bytes()
    assert c[f"{glb}:Asset3D:media_type"] == ["model/gltf-binary"]
    np.testing.assert_allclose(c[f"{glb}:InstancePoses3D:translations"], [[0, 0, 0.1]], atol=F32)
    np.testing.assert_allclose(c["/frames/arm/geometry/collision/0:Boxes3D:half_sizes"], [[0.05, 0.05, 0.25]],
                               atol=F32)
    for entity in (box, sphere, cylinder, stl, obj, glb):  # each in its frame's named frame
        assert c[f"{entity}:CoordinateFrame:frame"] == ["table"]
    assert c["/frames/arm/geometry/collision/0:CoordinateFrame:frame"] == ["arm"]


def test_geometry_round_trips_and_the_frames_still_read(tmp_path: Path) -> None:
    tree = write_scene(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        ft.save_rrd(tree, tmp_path / "scene.rrd", mesh_base=tmp_path)
    back = ft.load_rrd(tmp_path / "scene.rrd")
    assert set(back) == set(tree) and back.parent("arm") == "table"
    for t in (0.0, 0.25, 1.0):
        np.testing.assert_allclose(back.pose("arm", relative_to="world", at=T0_NS / 1e9 + t).translation,
                                   [1.0, 0.2 * t, 0.8], atol=1e-12)
    for frame in ("table", "arm"):  # in metres, every shape (gone.stl too: the description is whole)
        ours, theirs = tree.geometry(frame), back.geometry(frame)
        assert [(g.shape, g.role, g.file, g.material) for g in theirs] == \
            [(g.shape, g.role, g.file, g.material) for g in ours]
        for a, b in zip(ours, theirs):
            assert b.size == pytest.approx([v / 100 for v in a.size], abs=1e-12)
            assert b.scale == pytest.approx([v / 100 for v in a.scale] if a.shape == "mesh" else a.scale, abs=1e-12)
            np.testing.assert_allclose(b.origin.as_matrix()[:3, 3], a.origin.as_matrix()[:3, 3] / 100, atol=1e-12)
    assert back.inertial("table") is not None and back.inertial("table").mass == 20.0  # type: ignore[union-attr]
    assert back.geometry("world") == () and back.inertial("arm") is None


def dae_scene(folder: Path) -> ft.FrameTree:
    write_scene(folder)
    tree = ft.loads_scene("frametree: 1\nframes:\n  w: {}\n  part:\n    parent: w\n"
                          "    geometry: {mesh: {file: meshes/tri.dae, scale: 0.5}, color: [1, 0, 0]}\n")
    return tree


def test_a_collada_file_is_a_mesh_through_trimesh(tmp_path: Path) -> None:
    pytest.importorskip("trimesh")
    pytest.importorskip("collada", reason="pycollada (trimesh's COLLADA reader, in the test extra) is not installed")
    ft.save_rrd(dae_scene(tmp_path), tmp_path / "dae.rrd", mesh_base=tmp_path)
    c = static_columns(tmp_path / "dae.rrd")
    entity = "/frames/part/geometry/visual/0"
    assert sorted(map(tuple, c[f"{entity}:Mesh3D:vertex_positions"])) == [(0, 0, 0), (0, 3, 0), (2, 0, 0)]
    assert len(c[f"{entity}:Mesh3D:triangle_indices"]) == 1
    assert c[f"{entity}:Mesh3D:albedo_factor"] == [0xFF0000FF]
    np.testing.assert_allclose(c[f"{entity}:InstancePoses3D:scales"], [[0.5] * 3])


def test_without_trimesh_a_collada_file_is_a_warning(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    tree = dae_scene(tmp_path)
    monkeypatch.setitem(sys.modules, "trimesh", None)  # import trimesh: ImportError
    with pytest.warns(ft.GeometryWarning, match=r"frame 'part': visual 0: mesh file 'meshes/tri.dae': rerun does "
                                                r"not load COLLADA files; with trimesh and pycollada installed"):
        ft.save_rrd(tree, tmp_path / "dae.rrd", mesh_base=tmp_path)
    c = static_columns(tmp_path / "dae.rrd")
    assert not any(name.startswith("/frames/part/geometry/") for name in c)
    assert "/frames/part:frametree.geometry" in c  # the description is kept


def test_a_part_of_a_file_and_other_kinds_are_left_out(tmp_path: Path) -> None:
    (tmp_path / "a.ply").write_text("ply\n")
    tree = ft.FrameTree()
    tree.add_frame("w")
    tree.set_geometry("w", [ft.Geometry("mesh", file="robot.glb#meshes/3"), ft.Geometry("mesh", file="a.ply")])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ft.save_rrd(tree, tmp_path / "w.rrd", mesh_base=tmp_path)
    assert [str(w.message) for w in caught] == [
        "frame 'w': visual 0: mesh file 'robot.glb#meshes/3': a part of a file (#meshes/3): rerun loads whole "
        "files: left out of the rerun scene",
        "frame 'w': visual 1: mesh file 'a.ply': expected a .glb, .gltf, .obj, .stl, .dae file: left out of the "
        "rerun scene"]


def test_the_cli_export_finds_the_meshes_beside_the_scene(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from frametree._cli import main

    write_scene(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)  # gone.stl
        assert main(["export", "--scene", "../scene.yaml", "-o", "scene.rrd"]) == 0
    c = static_columns(elsewhere / "scene.rrd")
    assert bytes(c["/frames/table/geometry/visual/2:Asset3D:blob"][0]) == STL.encode()


def test_package_files_are_found_in_the_package_dirs(tmp_path: Path) -> None:
    (tmp_path / "ws" / "robot" / "meshes").mkdir(parents=True)
    (tmp_path / "ws" / "robot" / "meshes" / "part.stl").write_text(STL)
    tree = ft.FrameTree()
    tree.add_frame("w")
    tree.set_geometry("w", ft.Geometry("mesh", file="package://robot/meshes/part.stl"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # found: no warning
        ft.save_rrd(tree, tmp_path / "w.rrd", package_dirs=[tmp_path / "ws"])
    assert bytes(static_columns(tmp_path / "w.rrd")["/frames/w/geometry/visual/0:Asset3D:blob"][0]) == STL.encode()
