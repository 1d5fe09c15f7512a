"""URDF links' looks and mass: ``<visual>``, ``<collision>``, ``<material>`` and ``<inertial>``,
read into ``Geometry`` and ``Inertial`` (``frametree._geometry``) and written back.

A mesh's file is kept as the absolute path where it is found (``resolve_file``: relative to
the robot's file; ``package://`` in the reader's package folders, then in the folders around
the file), so the tree's meshes open from anywhere; one not found is kept as written, with a
``GeometryWarning``.

Read as pytransform3d's URDF reader reads them, and refused where it refuses (each problem at
its ``FILE:LINE``): a visual or collision without ``<geometry>``, a sphere without
``radius``, a cylinder without ``radius`` or ``length``, a mesh without ``filename``, a
material without a ``name``, with two ``<color>`` or a ``<color>`` without ``rgba``. Beyond
it: a ``<geometry>`` must hold exactly one shape (our model keeps one), and sizes are
finite and not negative, a mesh's scale not 0, colours in 0..1.

A visual's ``<material name="x"/>`` without a colour or texture of its own takes those of
the robot's top-level ``<material name="x">``, or else (as urdfdom reads it) of the first
visual that defines ``x`` with a colour or texture. Writing puts each visual's material in it,
whole (name, colour, texture), so the file needs no top-level materials.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any
from xml.sax.saxutils import quoteattr

from .._errors import FrameTreeError
from .._geometry import SHAPES, Geometry, GeometryWarning, Inertial, Material, resolve_file
from .._transform import Transform
from ._edges import scale_lengths

if TYPE_CHECKING:
    from ._urdf import _Node, _Reader

__all__ = ["geometry_lines", "read_link", "read_materials", "warn_geometry"]


def read_materials(reader: _Reader, robot: _Node) -> dict[str, Material]:
    """The robot's named materials: its top-level ``<material>`` elements, then (as urdfdom has
    it) those a visual defines with a colour or texture under a name not defined before."""
    out: dict[str, Material] = {}
    lines: dict[str, int] = {}
    for node in robot.all("material"):
        material = _material(reader, node, {})
        if material is None or material.name is None:
            continue
        if material.name in out and out[material.name] != material:
            reader.problem(node, f"material {material.name!r}: a second material of that name that says "
                                 f"otherwise (the first is on line {lines[material.name]})")
        out.setdefault(material.name, material)
        lines.setdefault(material.name, node.line)
    for link in robot.all("link"):
        for visual in link.all("visual"):
            for node in visual.all("material"):
                name = node.attrs.get("name")
                if name and name not in out and (node.all("color") or node.all("texture")):
                    material = _material(reader.quiet(), node, {})
                    if material is not None:
                        out[name] = material
    return out


def _material(reader: _Reader, node: _Node, known: dict[str, Material]) -> Material | None:
    name = node.attrs.get("name")
    if not name:
        reader.problem(node, "material: expected a name=..., got " + ("an empty one" if name == "" else "none"))
        return None
    colors = node.all("color")
    rgba = None
    if len(colors) > 1:
        reader.problem(colors[1], f"material {name!r}: a second <color> (the first is on line {colors[0].line}): "
                                  "expected at most one")
    elif colors:
        if "rgba" not in colors[0].attrs:
            reader.problem(colors[0], f"material {name!r}: color: expected an rgba=..., got none")
            return None
        rgba = reader.floats(colors[0], "rgba", 4, (), f"material {name!r} color")
        if not rgba:
            return None
    texture = reader.one(node, "texture", f"material {name!r}")
    file = None if texture is None else texture.attrs.get("filename")
    if texture is not None and not file:
        reader.problem(texture, f"material {name!r}: texture: expected a filename=..., got none")
        return None
    if rgba is None and file is None and name in known:
        return known[name]
    try:
        return Material(name, rgba or None, file)  # type: ignore[arg-type]
    except FrameTreeError as exc:
        reader.problem(node, f"material {name!r}: {exc}")
        return None


def read_link(reader: _Reader, link: str, node: _Node, materials: dict[str, Material]
              ) -> tuple[list[tuple[Geometry, int]], Inertial | None]:
    """``link``'s visuals and collisions (each with its line), in the file's order, and its inertial."""
    out: list[tuple[Geometry, int]] = []
    for element in (c for c in node.children if c.tag in ("visual", "collision")):
        what = f"link {link!r} {element.tag}"
        geometry = _geometry(reader, element, what, materials)
        if geometry is not None:
            out.append((geometry, element.line))
    inertial = None
    held = reader.one(node, "inertial", f"link {link!r}")
    if held is not None:
        inertial = _inertial(reader, held, f"link {link!r} inertial")
    return out, inertial


def _geometry(reader: _Reader, element: _Node, what: str, materials: dict[str, Material]) -> Geometry | None:
    origin = reader.origin(element, what)
    holder = reader.one(element, "geometry", what)
    if holder is None:
        reader.problem(element, f"{what}: expected a <geometry>, got none")
        return None
    shapes = [c for c in holder.children if c.tag in SHAPES]
    if not shapes and holder.children:  # another simulator's shape (pybullet's <plane>, <cdf>, ...)
        reader.notes.append((holder.line, f"{what}: <{holder.children[0].tag}> is not a shape frametree "
                                          "keeps (box, cylinder, sphere, mesh); left out", None))
        return None
    if len(shapes) != 1:
        listed = ", ".join(f"<{c.tag}>" for c in shapes) or "none"
        reader.problem(holder, f"{what}: geometry: expected one of <box>, <cylinder>, <sphere>, <mesh>, got {listed}")
        return None
    shape = shapes[0]
    kind = shape.tag
    size: tuple[float, ...] = ()
    if kind == "box":
        size = reader.floats(shape, "size", 3, (0.0, 0.0, 0.0), f"{what} box")
    elif kind in ("cylinder", "sphere"):
        for key in SHAPES[kind]:
            if key not in shape.attrs:
                reader.problem(shape, f"{what}: {kind}: expected a {key}=..., got none")
                return None
            got = reader.floats(shape, key, 1, (), f"{what} {kind}")
            if not got:
                return None
            size += got
    file = None
    scale: tuple[float, ...] = (1.0, 1.0, 1.0)
    if kind == "mesh":
        file = shape.attrs.get("filename")
        if not file:
            reader.problem(shape, f"{what}: mesh: expected a filename=..., got "
                                  + ("an empty one" if file == "" else "none"))
            return None
        scale = reader.floats(shape, "scale", 3, scale, f"{what} mesh")
        base = os.path.dirname(reader.file)
        where = resolve_file(file, base, reader.package_dirs)
        if where is None:
            hint = (" (give the folders that hold its package with package_dirs= / --package-path)"
                    if file.startswith("package://") else "")
            reader.notes.append((shape.line, f"{what}: mesh {file!r} not found{hint}; kept as written", (file, base)))
        file = where or file
    material = None
    found = reader.one(element, "material", what) if element.tag == "visual" else None
    if found is not None:
        material = _material(reader, found, materials)
        if material is None:
            return None
    try:
        return Geometry(kind, size, file=file, scale=scale, role=element.tag,  # type: ignore[arg-type]
                        name=element.attrs.get("name") or None, origin=origin, material=material)
    except FrameTreeError as exc:
        reader.problem(shape, f"{what}: {exc}")
        return None


_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _inertial(reader: _Reader, element: _Node, what: str) -> Inertial | None:
    origin = reader.origin(element, what)
    mass = reader.floats(reader.one(element, "mass", what), "value", 1, (0.0,), what + " mass")[0]
    tensor = reader.one(element, "inertia", what)
    xx, xy, xz, yy, yz, zz = (reader.floats(tensor, key, 1, (0.0,), what + " inertia")[0] for key in _INERTIA)
    try:
        return Inertial(mass, ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz)), origin)
    except FrameTreeError as exc:
        reader.problem(element, f"{what}: {exc}")
        return None


def warn_geometry(where: str, notes: Sequence[tuple[int, str, tuple[str, str] | None]]) -> None:
    """A ``GeometryWarning`` for each of ``notes`` (line, what, the mesh not found and its folder)
    about file ``where``."""
    for line, note, mesh in notes:
        text = f"{where}:{line}: {note}"
        warnings.warn(GeometryWarning(text) if mesh is None else GeometryWarning.missing(text, *mesh), stacklevel=3)


def _origin_line(origin: Transform, metres: float, pad: str) -> list[str]:
    if origin == Transform.identity():
        return []
    xyz = " ".join(repr(float(v)) for v in scale_lengths(origin.translation, metres))
    rpy = " ".join(repr(float(v)) for v in origin.as_rpy())
    return [f'{pad}<origin xyz="{xyz}" rpy="{rpy}"/>']


def _numbers(values: Any) -> str:
    return " ".join(repr(float(v)) for v in values)


def _material_lines(material: Material, pad: str) -> list[str]:
    head = f"{pad}<material name={quoteattr(material.name or 'material')}"
    inner = ([f'{pad}  <color rgba="{_numbers(material.rgba)}"/>'] if material.rgba is not None else []) + \
        ([f"{pad}  <texture filename={quoteattr(material.texture)}/>"] if material.texture is not None else [])
    return [head + ">", *inner, f"{pad}</material>"] if inner else [head + "/>"]


def _shape_line(geometry: Geometry, metres: float) -> str:
    size = [scale_lengths(v, metres) for v in geometry.size]
    if geometry.shape == "box":
        return f'<box size="{_numbers(size)}"/>'
    if geometry.shape == "cylinder":
        return f'<cylinder radius="{size[0]!r}" length="{size[1]!r}"/>'
    if geometry.shape == "sphere":
        return f'<sphere radius="{size[0]!r}"/>'
    scale = [scale_lengths(v, metres) for v in geometry.scale]
    extra = "" if scale == [1.0, 1.0, 1.0] else f' scale="{_numbers(scale)}"'
    return f"<mesh filename={quoteattr(geometry.file or '')}{extra}/>"


def geometry_lines(geometries: Sequence[Geometry], inertial: Inertial | None, metres: float) -> list[str]:
    """The elements inside a ``<link>`` for ``geometries`` and ``inertial``, lengths in metres
    (``metres``: metres per tree length unit)."""
    lines: list[str] = []
    if inertial is not None:
        m = inertial.inertia
        area = metres * metres
        lines += ["    <inertial>", *_origin_line(inertial.origin, metres, "      "),
                  f'      <mass value="{inertial.mass!r}"/>',
                  "      <inertia " + " ".join(f'{key}="{float(m[i][j]) * area!r}"' for key, (i, j) in
                                               zip(_INERTIA, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))
                  + "/>", "    </inertial>"]
    for g in geometries:
        name = "" if g.name is None else f" name={quoteattr(g.name)}"
        lines += [f"    <{g.role}{name}>", *_origin_line(g.origin, metres, "      "),
                  f"      <geometry>{_shape_line(g, metres)}</geometry>",
                  *(_material_lines(g.material, "      ") if g.material is not None and g.role == "visual" else []),
                  f"    </{g.role}>"]
    return lines
