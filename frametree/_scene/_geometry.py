"""A scene frame's ``geometry:`` and ``inertial:``: their models, their conversion to the tree's
``Geometry`` and ``Inertial`` (``frametree._geometry``), and their canonical text.

In a file, in URDF's vocabulary::

      gripper:
        parent: flange
        geometry: {mesh: {file: parts/gripper.stl, scale: 0.001}, color: [0.8, 0.8, 0.8, 1]}
      table:
        parent: world
        geometry:                               # a list for several
          - {box: [1.2, 0.8, 0.04], translation: [0, 0, 0.72], material: {name: oak, color: [0.6, 0.4, 0.2]}}
          - {cylinder: {radius: 0.03, length: 0.7}, translation: [0.55, 0.35, 0.35], role: collision}
        inertial: {mass: 20, inertia: {ixx: 1.2, iyy: 2.1, izz: 3.0}, translation: [0, 0, 0.5]}

One geometry holds exactly one shape (``box: [x, y, z]``, ``cylinder: {radius, length}``,
``sphere: {radius}``, ``mesh: {file, scale}``; ``scale`` one number or three), and may have a
``role`` (``visual``, the default, or ``collision``), a ``name``, an origin in the shape's frame
as a frame's pose is written (``translation``, ``rotation``, ...: angles in the file's unit),
and a ``color`` (``[r, g, b]`` or ``[r, g, b, a]``, each 0..1) or a whole ``material``
(``name``, ``color``, ``texture``). Lengths are in the file's length unit. A mesh's ``file``
is kept as written (relative to the scene file); one not found there is a ``GeometryWarning``.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import Any

from .._geometry import Geometry, GeometryWarning, Inertial, Material, resolve_file
from .._graph import FrameTree
from .._transform import Transform
from ._convert import ConversionProblem, convert_frames
from ._models import GeometryModel, InertialModel  # (through _models, which _geometry_models builds on)

__all__ = ["apply_geometry", "geometry_lines", "warn_missing_meshes"]


def _items(model: Any) -> list[tuple[tuple[Any, ...], GeometryModel | InertialModel]]:
    """A frame model's geometries and inertial, each with its loc in the frame."""
    geometry = model.geometry
    out: list[tuple[tuple[Any, ...], GeometryModel | InertialModel]] = []
    if isinstance(geometry, list):
        out += [(("geometry", k), g) for k, g in enumerate(geometry)]
    elif geometry is not None:
        out.append((("geometry",), geometry))
    if model.inertial is not None:
        out.append((("inertial",), model.inertial))
    return out


def _material(g: GeometryModel) -> Material | None:
    if g.color is not None:
        return Material(rgba=_rgba(g.color))
    m = g.material
    return None if m is None else Material(m.name, None if m.color is None else _rgba(m.color), m.texture)


def _rgba(color: list[float]) -> tuple[float, float, float, float]:
    return (color[0], color[1], color[2], color[3] if len(color) == 4 else 1.0)


def _geometry(g: GeometryModel, origin: Transform) -> Geometry:
    shape = g.shape
    size: tuple[float, ...] = ()
    file: str | None = None
    scale: Sequence[float] = (1.0, 1.0, 1.0)
    if shape == "box":
        size = tuple(g.box)
    elif shape == "cylinder":
        size = (g.cylinder.radius, g.cylinder.length)
    elif shape == "sphere":
        size = (g.sphere.radius,)
    else:
        file, scale = g.mesh.file, g.mesh.scale if isinstance(g.mesh.scale, list) else [g.mesh.scale] * 3
    return Geometry(shape, size, file=file, scale=tuple(scale), role=g.role, name=g.name,  # type: ignore[arg-type]
                    origin=origin, material=_material(g))


def apply_geometry(tree: FrameTree | None, names: Sequence[str], models: Sequence[Any], angle_unit: str
                   ) -> list[ConversionProblem]:
    """Give the frames of ``models`` their ``geometry:`` and ``inertial:`` (with ``tree``; ``None``:
    only check), or the problems of their origins (``(frame index, loc, message)``), all converted
    in one bulk call."""
    owners = [(i, loc, item) for i, m in enumerate(models) if m.geometry is not None or m.inertial is not None
              for loc, item in _items(m)]
    if not owners:
        return []
    origins, problems = convert_frames([item for _, _, item in owners], angle_unit)
    if origins is None:
        return [(owners[j][0], (*owners[j][1], *loc), message) for j, loc, message in problems]
    if tree is None:
        return []
    per_frame: dict[int, tuple[list[Geometry], list[Inertial]]] = {}
    for k, (i, _, item) in enumerate(owners):
        shapes, inertials = per_frame.setdefault(i, ([], []))
        if isinstance(item, InertialModel):
            t = item.inertia
            inertials.append(Inertial(item.mass, ((t.ixx, t.ixy, t.ixz), (t.ixy, t.iyy, t.iyz),
                                                  (t.ixz, t.iyz, t.izz)), origins[k]))
        else:
            shapes.append(_geometry(item, origins[k]))
    for i, (shapes, inertials) in per_frame.items():
        tree.set_geometry(names[i], shapes)
        tree.set_inertial(names[i], inertials[0] if inertials else None)
    return []


def warn_missing_meshes(tree: FrameTree, source: str) -> None:
    """A ``GeometryWarning`` for each mesh of ``tree`` not found beside ``source`` (the scene file)."""
    if not os.path.isfile(source):  # text from elsewhere: nothing to look beside
        return
    base = os.path.dirname(source)
    for frame in tree.frames_with_geometry():
        for g in tree.geometry(frame):
            if g.file is not None and resolve_file(g.file, base) is None:
                warnings.warn(GeometryWarning.missing(f"{source}: frame {frame!r}: mesh {g.file!r} not found; kept "
                                                      "as written", g.file, base), stacklevel=4)


# ---------------------------------------------------------------- the canonical form
def _numbers(values: Sequence[float], fmt: Any) -> str:
    return "[" + ", ".join(fmt(v) for v in values) + "]"


def _geometry_text(g: Geometry, fmt: Any, name: Any, pose: Any) -> str:
    if g.shape == "box":
        parts = [f"box: {_numbers(g.size, fmt)}"]
    elif g.shape == "cylinder":
        parts = [f"cylinder: {{radius: {fmt(g.size[0])}, length: {fmt(g.size[1])}}}"]
    elif g.shape == "sphere":
        parts = [f"sphere: {{radius: {fmt(g.size[0])}}}"]
    else:
        scale = fmt(g.scale[0]) if len(set(g.scale)) == 1 else _numbers(g.scale, fmt)
        parts = [f"mesh: {{file: {name(g.file)}" + ("" if scale == "1.0" else f", scale: {scale}") + "}"]
    if g.role != "visual":
        parts.append(f"role: {g.role}")
    if g.name is not None:
        parts.append(f"name: {name(g.name)}")
    parts += pose(g.origin)
    m = g.material
    if m is not None and m.name is None and m.texture is None and m.rgba is not None:
        parts.append(f"color: {_numbers(m.rgba, fmt)}")
    elif m is not None:
        inner = ([f"name: {name(m.name)}"] if m.name is not None else []) + \
            ([f"color: {_numbers(m.rgba, fmt)}"] if m.rgba is not None else []) + \
            ([f"texture: {name(m.texture)}"] if m.texture is not None else [])
        parts.append("material: {" + ", ".join(inner) + "}")
    return "{" + ", ".join(parts) + "}"


def geometry_lines(geometries: Sequence[Geometry], inertial: Inertial | None, inner: str, step: str,
                   fmt: Any, name: Any, pose_text: Any) -> list[str]:
    """The canonical ``geometry:`` and ``inertial:`` lines of a frame (``inner``: their indent;
    ``fmt``, ``name``, ``pose_text``: how ``_render`` writes numbers, names and poses)."""
    def pose(origin: Transform) -> list[str]:
        if origin == Transform.identity():
            return []
        translation, rotation = pose_text(origin)
        return [f"translation: {translation}", f"rotation: {rotation}"]

    lines = []
    if len(geometries) == 1:
        lines.append(f"{inner}geometry: {_geometry_text(geometries[0], fmt, name, pose)}")
    elif geometries:
        lines.append(f"{inner}geometry:")
        lines += [f"{inner}{step}- {_geometry_text(g, fmt, name, pose)}" for g in geometries]
    if inertial is not None:
        i = inertial.inertia
        terms = {"ixx": i[0][0], "ixy": i[0][1], "ixz": i[0][2], "iyy": i[1][1], "iyz": i[1][2], "izz": i[2][2]}
        shown = ", ".join(f"{k}: {fmt(v)}" for k, v in terms.items() if v != 0)
        lines.append(f"{inner}inertial: {{mass: {fmt(inertial.mass)}, inertia: {{{shown}}}"
                     + "".join(", " + p for p in pose(inertial.origin)) + "}")
    return lines
