"""A frame's shapes as viewers take them: numbered by role, and their mesh files found on disk.

Shared by the rerun export (``_rerun_geometry``) and Foxglove's scene (``_mcap_scene``), each
live server included. A frame's geometries are numbered within their role (``visual 0``,
``visual 1``, ``collision 0``), in the order the tree holds them. A mesh's file is looked
for with ``Geometry.find_file`` (relative to ``base``, the folder of the scene file that
names it; ``package://`` in ``package_dirs``); one not found, a part of a file
(``robot.glb#meshes/3``: viewers load whole files) or a kind the viewer does not load is a
``GeometryWarning`` naming the frame, the shape and the file, and is left out.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import NamedTuple

from .._geometry import Geometry, GeometryWarning
from .._graph import FrameTree

__all__ = ["GREY", "MEDIA_TYPES", "Shape", "mesh_file", "shapes"]

#: The media type of each mesh file's suffix (what rerun's ``Asset3D`` and Foxglove's
#: ``ModelPrimitive`` are told the bytes are).
MEDIA_TYPES = {".glb": "model/gltf-binary", ".gltf": "model/gltf+json", ".obj": "model/obj", ".stl": "model/stl",
               ".dae": "model/vnd.collada+xml"}
#: The colour of a shape with none (as the glTF export draws it).
GREY = (0.7, 0.7, 0.7, 1.0)


class Shape(NamedTuple):
    """One of a frame's geometries, ``number`` counting within its ``role``."""

    role: str
    number: int
    geometry: Geometry


def shapes(tree: FrameTree, frame: str) -> list[Shape]:
    """``frame``'s geometries, numbered within their role."""
    counts: dict[str, int] = {}
    out = []
    for g in tree.geometry(frame):
        out.append(Shape(g.role, counts.get(g.role, 0), g))
        counts[g.role] = counts.get(g.role, 0) + 1
    return out


def mesh_file(shape: Shape, frame: str, base: str | os.PathLike[str] | None,
              package_dirs: Sequence[str | os.PathLike[str]], suffixes: Sequence[str], viewer: str) -> str | None:
    """Where ``shape``'s mesh file is on disk, if it is one of ``suffixes``; else ``None`` after a
    ``GeometryWarning`` saying why it is left out of what is written for ``viewer``."""
    g = shape.geometry
    assert g.file is not None  # (a mesh)
    place = f"frame {frame!r}: {shape.role} {shape.number}: mesh file {g.file!r}"
    if "#" in g.file:
        problem = f"a part of a file ({'#' + g.file.partition('#')[2]}): {viewer} loads whole files"
    elif os.path.splitext(g.file)[1].lower() not in suffixes:
        problem = f"expected a {', '.join(suffixes)} file"
    else:
        found = g.find_file(base, package_dirs)
        if found is not None:
            return found
        problem = f"not found (relative to {os.path.abspath(base) if base is not None else os.getcwd()})"
    warnings.warn(f"{place}: {problem}: left out of the {viewer} scene", GeometryWarning, stacklevel=4)
    return None
