"""Frames' geometry in glTF: written as meshes other viewers draw, and as a description frametree
reads back; a node's mesh read as a reference to it.

Writing: each frame's geometries and inertial go whole into its node's ``extras`` (a root's:
its scene's) under ``frametree_geometry`` (``{"geometry": [...], "inertial": {...}}``, the
JSON form of ``_geometry``, lengths in metres). Its visual boxes, cylinders and spheres are
also triangulated into one glTF mesh on its node (one primitive each, posed by its origin,
coloured by its material's ``baseColorFactor``), so any glTF viewer shows them; a mesh file
stays a reference in the description (glTF cannot point at an STL).

Reading: a node whose ``extras`` hold ``frametree_geometry`` gets exactly that (its own
triangulation is not read again); another node with a ``mesh`` gets one mesh geometry that
refers to it, ``<the .gltf/.glb file>#meshes/<index>`` (the vertices stay in the file, not in
a scene file), scaled by the node's ``scale`` and the unit conversion, coloured by its first
primitive's material.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import FrameTreeError
from .._geometry import Geometry, Inertial, Material, _matrix3
from .._tessellate import triangles
from .._graph import FrameTree
from .._transform import Transform

__all__ = ["KEY", "decode", "description", "encode", "mesh_reference"]

#: The ``extras`` key that holds a frame's geometry and inertial.
KEY = "frametree_geometry"
_FLOAT, _UINT = 5126, 5125
_GREY = [0.7, 0.7, 0.7, 1.0]


def _origin_dict(origin: Transform, metres: float) -> dict[str, Any]:
    return {"translation": (origin.translation * metres).tolist(), "wxyz": origin.real.tolist()}


def _geometry_dict(g: Geometry, metres: float) -> dict[str, Any]:
    out: dict[str, Any] = {"shape": g.shape, "size": [v * metres for v in g.size], "role": g.role,
                           "origin": _origin_dict(g.origin, metres)}
    if g.file is not None:
        out.update(file=g.file, scale=[v * metres for v in g.scale])
    if g.name is not None:
        out["name"] = g.name
    if g.material is not None:
        m = g.material
        out["material"] = {k: v for k, v in (("name", m.name), ("rgba", None if m.rgba is None else list(m.rgba)),
                                             ("texture", m.texture)) if v is not None}
    return out


def description(tree: FrameTree, frame: str, metres: float) -> dict[str, Any] | None:
    """``frame``'s geometries and inertial as JSON (``{"geometry": [...], "inertial": {...}}``, lengths
    times ``metres``), ``None`` when it has neither."""
    geometry, inertial = tree.geometry(frame), tree.inertial(frame)
    if not geometry and inertial is None:
        return None
    out: dict[str, Any] = {"geometry": [_geometry_dict(g, metres) for g in geometry]}
    if inertial is not None:
        out["inertial"] = {"mass": inertial.mass, "inertia": [[v * metres * metres for v in row]
                                                             for row in inertial.inertia],
                           "origin": _origin_dict(inertial.origin, metres)}
    return out


def encode(tree: FrameTree, doc: dict[str, Any], nodes: list[dict[str, Any]], scenes: list[dict[str, Any]],
           index: dict[str, int], metres: float, blob: bytearray) -> None:
    """Add every frame's geometry to ``doc`` (its nodes and scenes, ``index`` numbering the
    nodes by frame), the triangles' bytes to ``blob`` (buffer 0), lengths times ``metres``."""
    roots = {scene["name"]: scene for scene in scenes}
    for frame in tree.frames_with_geometry():
        extras = description(tree, frame, metres)
        if extras is None:
            continue
        holder = roots[frame] if frame in roots else nodes[index[frame]]
        holder.setdefault("extras", {})[KEY] = extras
        shown = [g for g in tree.geometry(frame) if g.role == "visual" and g.shape != "mesh"]
        if frame in roots or not shown:
            continue
        primitives = []
        for g in shown:
            points, normals, faces = triangles(g, metres)
            position = _add(doc, blob, points, "VEC3", bounds=True)
            normal = _add(doc, blob, normals, "VEC3")
            indices = _add(doc, blob, faces.ravel(), "SCALAR", kind=_UINT)
            rgba = list(g.material.rgba) if g.material is not None and g.material.rgba is not None else _GREY
            material: dict[str, Any] = {"pbrMetallicRoughness": {"baseColorFactor": rgba, "metallicFactor": 0.0}}
            if g.material is not None and g.material.name is not None:
                material["name"] = g.material.name
            if rgba[3] < 1:
                material["alphaMode"] = "BLEND"
            doc.setdefault("materials", []).append(material)
            primitives.append({"attributes": {"POSITION": position, "NORMAL": normal}, "indices": indices,
                               "material": len(doc["materials"]) - 1})
        doc.setdefault("meshes", []).append({"name": frame, "primitives": primitives})
        nodes[index[frame]]["mesh"] = len(doc["meshes"]) - 1


def _add(doc: dict[str, Any], blob: bytearray, values: np.ndarray, shape: str, *, kind: int = _FLOAT,
         bounds: bool = False) -> int:
    data = np.ascontiguousarray(values, dtype="<f4" if kind == _FLOAT else "<u4")
    views = doc.setdefault("bufferViews", [])
    views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": data.nbytes})
    blob.extend(data.tobytes())
    accessor: dict[str, Any] = {"bufferView": len(views) - 1, "componentType": kind, "type": shape,
                                "count": len(data)}
    if bounds:
        accessor.update(min=data.min(axis=0).tolist(), max=data.max(axis=0).tolist())
    accessors = doc.setdefault("accessors", [])
    accessors.append(accessor)
    return len(accessors) - 1


def _origin(value: Any, factor: float) -> Transform:
    return Transform.from_quaternion(value["wxyz"], translation=np.array(value["translation"], dtype=float) * factor)


def decode(value: Any, factor: float) -> tuple[list[Geometry], Inertial | None]:
    """The geometries and inertial of an ``extras[KEY]`` (lengths times ``factor``), or
    ``FrameTreeError`` saying what is wrong with it."""
    try:
        geometries = []
        for g in value.get("geometry", []):
            m = g.get("material")
            material = None if m is None else Material(m.get("name"), None if m.get("rgba") is None
                                                       else tuple(m["rgba"]), m.get("texture"))
            geometries.append(Geometry(g["shape"], tuple(v * factor for v in g.get("size", ())), file=g.get("file"),
                                       scale=tuple(v * factor for v in g.get("scale", (1.0, 1.0, 1.0))),
                                       role=g.get("role", "visual"), name=g.get("name"),
                                       origin=_origin(g["origin"], factor), material=material))
        i = value.get("inertial")
        inertial = None if i is None else Inertial(
            i["mass"], _matrix3([[v * factor * factor for v in row] for row in i["inertia"]]), _origin(i["origin"], factor))
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise FrameTreeError(f"expected frametree's geometry description, got one that does not read ({exc!r})"
                             ) from None
    return geometries, inertial


def mesh_reference(doc: dict[str, Any], file: str, mesh: int, scale: list[float] | None, factor: float
                   ) -> Geometry:
    """The geometry of a node that shows ``doc``'s mesh ``mesh``: a reference to it in ``file``."""
    entry = doc["meshes"][mesh] if isinstance(doc.get("meshes"), list) else {}
    entry = entry if isinstance(entry, dict) else {}
    name = entry.get("name") if isinstance(entry.get("name"), str) and entry.get("name") else None
    material = None
    primitives = entry.get("primitives")
    first = primitives[0] if isinstance(primitives, list) and primitives and isinstance(primitives[0], dict) else {}
    materials = doc.get("materials")
    k = first.get("material")
    if isinstance(k, int) and isinstance(materials, list) and 0 <= k < len(materials) and \
            isinstance(materials[k], dict):
        pbr = materials[k].get("pbrMetallicRoughness")
        rgba = pbr.get("baseColorFactor") if isinstance(pbr, dict) else None
        named = materials[k].get("name") if isinstance(materials[k].get("name"), str) else None
        try:
            material = Material(named or None, None if rgba is None else tuple(rgba))
        except FrameTreeError:
            material = None  # a colour out of range: the reference is what matters
    scale3 = [v * factor for v in (scale or [1.0, 1.0, 1.0])]
    return Geometry("mesh", file=f"{file}#meshes/{mesh}", scale=tuple(scale3), name=name,  # type: ignore[arg-type]
                    material=material)
