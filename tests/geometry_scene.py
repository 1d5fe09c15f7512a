"""A scene with every kind of geometry and its mesh files, for the rerun and Foxglove geometry tests.

A table (centimetres) with a coloured box, a turned sphere, a collision cylinder, an STL in
millimetres with a translucent colour, a collision OBJ, a mesh file that is not there and a
.glb (a one-box glTF export), its inertial; a moving arm with a collision box; a COLLADA
triangle for the ``trimesh`` path.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import frametree as ft

T0_NS = 1_700_000_000 * 1_000_000_000  # the arm's first keyframe
SCENE = """\
frametree: 1
units: {angle: deg, length: cm}
frames:
  world: {}
  table:
    parent: world
    translation: [100, 0, 0]
    geometry:
      - {box: [120, 80, 4], translation: [0, 0, 72], color: [0.6, 0.4, 0.2]}
      - {sphere: {radius: 5}, rotation: {rpy: [0, 0, 90]}}
      - {cylinder: {radius: 3, length: 70}, translation: [55, 35, 35], role: collision}
      - {mesh: {file: meshes/part.stl, scale: 0.1}, color: [0.8, 0.8, 0.8, 0.5]}
      - {mesh: {file: meshes/part.obj}, role: collision}
      - {mesh: {file: meshes/gone.stl}}
      - {mesh: {file: meshes/robot.glb}, translation: [0, 0, 10]}
    inertial: {mass: 20, inertia: {ixx: 1.2, iyy: 2.1, izz: 3.0}}
  arm:
    parent: table
    keyframes:
      - {t: 1700000000, translation: [0, 0, 80]}
      - {t: 1700000001, translation: [0, 20, 80]}
    geometry: {box: [10, 10, 50], role: collision}
"""
STL = ("solid part\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\n"
       "endfacet\nendsolid part\n")
OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="tri"><mesh>
    <source id="tri-pos"><float_array id="tri-pos-array" count="9">0 0 0 2 0 0 0 3 0</float_array>
      <technique_common><accessor source="#tri-pos-array" count="3" stride="3"><param name="X" type="float"/>
        <param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
    <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#tri"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def write_scene(folder: Path) -> ft.FrameTree:
    """The scene and its mesh files in ``folder`` (the .glb a one-box glTF export), loaded (from
    ``folder/scene.yaml``)."""
    (folder / "meshes").mkdir()
    (folder / "meshes" / "part.stl").write_text(STL)
    (folder / "meshes" / "part.obj").write_text(OBJ)
    (folder / "meshes" / "tri.dae").write_text(DAE)
    box = ft.FrameTree()
    box.add_frame("w")
    box.add_frame("b", "w")
    box.set_geometry("b", ft.Geometry("box", (1, 1, 1)))
    ft.save_gltf(box, folder / "meshes" / "robot.glb")
    (folder / "scene.yaml").write_text(SCENE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)  # gone.stl
        return ft.load_scene(folder / "scene.yaml")
