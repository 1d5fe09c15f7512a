"""Frames' geometry in rerun recordings: rerun's primitives and meshes, and frametree's own record of it.

Each of a frame's shapes is a child entity of the frame's, ``/frames/NAME/geometry/ROLE/K``
(``ROLE`` ``visual`` or ``collision``, ``K`` counting within it: collision shapes can be
hidden as one entity), in the frame's named frame (``CoordinateFrame(NAME)``), static:

* a box is ``Boxes3D`` (``half_sizes``: half its edges), a sphere ``Ellipsoids3D``
  (``half_sizes``: its radius three times), a cylinder ``Cylinders3D`` (about z, as
  frametree's), each posed by its origin (``centers``, ``quaternions``), visuals drawn solid,
  collision shapes as wireframes;
* a mesh file is ``Asset3D`` (the file's bytes and media type: ``.glb``, ``.gltf``,
  ``.obj``, ``.stl``), posed and scaled by ``InstancePoses3D`` (its origin; its scale, in
  metres a file unit); a COLLADA file (``.dae``, which rerun does not load) is read with
  ``trimesh`` into a ``Mesh3D`` where ``trimesh`` (and ``pycollada``) are installed. A file
  not found, or one left out, is a ``GeometryWarning`` (``_mesh_files``), not a failure;
* a material's colour is the shape's ``colors`` (a mesh's ``albedo_factor``); without one,
  rerun's own colour.

Lengths are metres, as the transforms. The frame's entity also holds frametree's whole
description of its geometry and inertial as ``AnyValues`` ``frametree.geometry`` (the
JSON the glTF export keeps in a node's extras, ``_gltf_geometry``), which ``load_rrd``
reads back: geometry round-trips through a recording exactly.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._errors import FormatError, FrameTreeError, Problem
from .._geometry import Geometry, GeometryWarning, Inertial
from .._graph import FrameTree
from ._gltf_geometry import decode, description
from ._shapes import MEDIA_TYPES, Shape, mesh_file, shapes

__all__ = ["GEOMETRY", "geometry_chunks", "geometry_entities", "described"]

#: The ``AnyValues`` key of frametree's description of a frame's geometry and inertial.
GEOMETRY = "frametree.geometry"
_ASSETS = (".glb", ".gltf", ".obj", ".stl")  # what rerun's Asset3D loads
_VIEWER = "rerun"


def _rgba(g: Geometry) -> list[list[int]] | None:
    """The material's colour as rerun's 8-bit RGBA, ``None`` without one."""
    if g.material is None or g.material.rgba is None:
        return None
    return [[round(v * 255) for v in g.material.rgba]]


def _primitive(rr: Any, g: Geometry, metres: float) -> list[Any]:
    """A box, sphere or cylinder as its rerun archetype's columns, posed by its origin."""
    size = [v * metres for v in g.size]
    pose: dict[str, Any] = {"centers": [(g.origin.translation * metres).tolist()],
                            "quaternions": [g.origin.as_quaternion(order="xyzw").tolist()],
                            "fill_mode": [rr.components.FillMode.Solid if g.role == "visual"
                                          else rr.components.FillMode.MajorWireframe]}
    colour = _rgba(g)
    if colour is not None:
        pose["colors"] = colour
    if g.shape == "box":
        return list(rr.Boxes3D.columns(half_sizes=[[v / 2 for v in size]], **pose))
    if g.shape == "sphere":
        return list(rr.Ellipsoids3D.columns(half_sizes=[[size[0]] * 3], **pose))
    return list(rr.Cylinders3D.columns(radii=[size[0]], lengths=[size[1]], **pose))


def _collada(rr: Any, shape: Shape, frame: str, file: str) -> list[Any] | None:
    """A COLLADA file as ``Mesh3D`` columns through ``trimesh``; ``None`` after a warning without it."""
    try:
        import trimesh
    except ImportError:
        problem = ("rerun does not load COLLADA files; with trimesh and pycollada installed it is drawn: "
                   "pip install 'frametree[meshes]'")
    else:
        try:
            mesh: Any = trimesh.load(file, force="mesh")
        except Exception as exc:  # trimesh raises what its loaders raise (pycollada missing among them)
            problem = f"trimesh could not read it ({type(exc).__name__}: {exc})"
        else:
            vertices = rr.Mesh3D.columns(vertex_positions=np.asarray(mesh.vertices, dtype=float),
                                         vertex_normals=np.asarray(mesh.vertex_normals, dtype=float))
            faces = rr.Mesh3D.columns(triangle_indices=np.asarray(mesh.faces, dtype=np.uint32))
            return [*vertices.partition([len(mesh.vertices)]), *faces.partition([len(mesh.faces)])]
    warnings.warn(f"frame {frame!r}: {shape.role} {shape.number}: mesh file {shape.geometry.file!r}: {problem}: "
                  "left out of the rerun scene", GeometryWarning, stacklevel=5)
    return None


def _mesh(rr: Any, shape: Shape, frame: str, metres: float, base: str | os.PathLike[str] | None,
          package_dirs: Sequence[str | os.PathLike[str]]) -> list[Any] | None:
    """A mesh file as ``Asset3D`` (or ``Mesh3D``) columns with its ``InstancePoses3D``; ``None`` when left out."""
    g = shape.geometry
    file = mesh_file(shape, frame, base, package_dirs, (*_ASSETS, ".dae"), _VIEWER)
    if file is None:
        return None
    colour = _rgba(g)
    suffix = os.path.splitext(file)[1].lower()
    if suffix == ".dae":
        columns = _collada(rr, shape, frame, file)
        if columns is None:
            return None
        if colour is not None:
            columns += list(rr.Mesh3D.columns(albedo_factor=colour))
    else:
        with open(file, "rb") as stream:
            blob = np.frombuffer(stream.read(), dtype=np.uint8)
        columns = list(rr.Asset3D.columns(blob=[blob], media_type=[MEDIA_TYPES[suffix]],
                                          **({} if colour is None else {"albedo_factor": colour})))
    return columns + list(rr.InstancePoses3D.columns(
        translations=[(g.origin.translation * metres).tolist()],
        quaternions=[g.origin.as_quaternion(order="xyzw").tolist()], scales=[[v * metres for v in g.scale]]))


def _entity(entity: str, shape: Shape) -> str:
    return f"{entity}/geometry/{shape.role}/{shape.number}"


def geometry_entities(entity: str, tree: FrameTree, frame: str) -> set[str]:
    """The entities ``geometry_chunks`` may log ``frame``'s shapes on (its entity ``entity``)."""
    return {_entity(entity, shape) for shape in shapes(tree, frame)}


def geometry_chunks(rr: Any, entity: str, tree: FrameTree, frame: str, metres: float,
                    base: str | os.PathLike[str] | None, package_dirs: Sequence[str | os.PathLike[str]]
                    ) -> list[Any]:
    """The static chunks of ``frame``'s geometry (its entity ``entity``), as the module's docstring says;
    none for a frame without geometry or inertial."""
    record = description(tree, frame, metres)
    if record is None:
        return []
    chunks = [rr.chunk.Chunk.from_columns(entity, [], rr.AnyValues.columns(**{GEOMETRY: [json.dumps(record)]}))]
    for shape in shapes(tree, frame):
        columns = (_primitive(rr, shape.geometry, metres) if shape.geometry.shape != "mesh"
                   else _mesh(rr, shape, frame, metres, base, package_dirs))
        if columns is not None:
            chunks.append(rr.chunk.Chunk.from_columns(_entity(entity, shape), [], [
                *rr.CoordinateFrame.columns(frame=[frame]), *columns]))
    return chunks


def described(value: str, entity: str, file: str) -> tuple[list[Geometry], Inertial | None]:
    """The geometries and inertial of a ``frametree.geometry`` record (lengths in metres), else
    ``FormatError`` naming the entity."""
    try:
        return decode(json.loads(value), 1.0)
    except (ValueError, FrameTreeError) as exc:
        raise FormatError(Problem(f"entity {entity}: {GEOMETRY}: {exc}", file=file)) from None
