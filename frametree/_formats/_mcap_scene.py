"""Frames' geometry as Foxglove's ``foxglove.SceneUpdate``: for the MCAP export and the live Foxglove server.

Each frame with shapes is one ``SceneEntity`` (``id`` and ``frame_id`` the frame's name,
``frame_locked``: it moves with its frame; ``lifetime`` 0: it stays), its visual shapes on
the topic ``/scene`` and its collision shapes on ``/scene/collision`` (Foxglove shows or
hides a topic at once, so collision shapes can be hidden):

* a box is a ``CubePrimitive`` (``size``: its edges), a sphere a ``SpherePrimitive``
  (``size``: its diameter three times), a cylinder a ``CylinderPrimitive`` (``size``: its
  diameter twice and its length, about z as frametree's; ``bottom_scale``, ``top_scale``
  1), each posed by its origin (``pose``: ``position``, ``orientation``);
* a mesh file (``.glb``, ``.gltf``, ``.obj``, ``.stl``, ``.dae``) is a ``ModelPrimitive``
  holding the file's bytes (``data``, base64 in JSON, with its ``media_type``), posed by its
  origin and scaled by its scale (metres a file unit); a ``package://`` or ``http(s)://``
  file not found here is sent as its ``url`` (Foxglove finds ROS packages itself); any other
  file not found is a ``GeometryWarning``, left out (``_mesh_files``);
* colours are the material's, else grey (a model keeps its own unless it has a material:
  ``override_color``);
* each entity's ``metadata`` holds frametree's whole description of its frame's geometry
  and inertial, ``frametree.geometry`` (the JSON the glTF export keeps in a node's extras,
  ``_gltf_geometry``), which ``load_mcap`` reads back (``described``).

Lengths are metres. The JSON schema embedded (``SCENE_UPDATE_SCHEMA``) is Foxglove's
published one for every field frametree writes (the primitives it does not write,
arrows, lines, triangle lists and texts, are empty arrays, their items not described).
"""

from __future__ import annotations

import base64
import json
import os
from collections.abc import Iterable, Sequence
from typing import Any

from .._errors import FormatError, FrameTreeError, Problem
from .._geometry import Geometry, Inertial
from .._graph import FrameTree
from .._transform import Transform
from ._edges import metres_per_unit
from ._gltf_geometry import decode, description
from ._shapes import GREY, MEDIA_TYPES, Shape, mesh_file, shapes

__all__ = ["GEOMETRY", "SCENE_UPDATE", "SCENE_UPDATE_SCHEMA", "TOPICS", "deletion", "described", "scene_entities",
           "scene_update"]

SCENE_UPDATE = "foxglove.SceneUpdate"
#: The topic of each role's shapes.
TOPICS = {"visual": "/scene", "collision": "/scene/collision"}
#: The metadata key of frametree's description of a frame's geometry and inertial.
GEOMETRY = "frametree.geometry"
_URLS = ("package://", "http://", "https://")
_VIEWER = "Foxglove"


def _object(title: str, fields: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": fields}


def _numbers(title: str, keys: str) -> dict[str, Any]:
    return _object(title, {k: {"type": "number"} for k in keys})


def _array(items: dict[str, Any] | None = None) -> dict[str, Any]:
    return {"type": "array", **({} if items is None else {"items": items})}


_TIME = _object("time", {"sec": {"type": "integer", "minimum": 0},
                         "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}})
_VECTOR, _COLOR = _numbers("foxglove.Vector3", "xyz"), _numbers("foxglove.Color", "rgba")
_POSE = _object("foxglove.Pose", {"position": _VECTOR, "orientation": _numbers("foxglove.Quaternion", "xyzw")})
_SHAPED = {"pose": _POSE, "size": _VECTOR, "color": _COLOR}
_ENTITY = _object("foxglove.SceneEntity", {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
    "lifetime": {**_TIME, "title": "duration"}, "frame_locked": {"type": "boolean"},
    "metadata": _array(_object("foxglove.KeyValuePair", {"key": {"type": "string"}, "value": {"type": "string"}})),
    "arrows": _array(), "cubes": _array(_object("foxglove.CubePrimitive", _SHAPED)),
    "spheres": _array(_object("foxglove.SpherePrimitive", _SHAPED)),
    "cylinders": _array(_object("foxglove.CylinderPrimitive", {
        **_SHAPED, "bottom_scale": {"type": "number"}, "top_scale": {"type": "number"}})),
    "lines": _array(), "triangles": _array(), "texts": _array(),
    "models": _array(_object("foxglove.ModelPrimitive", {
        "pose": _POSE, "scale": _VECTOR, "color": _COLOR, "override_color": {"type": "boolean"},
        "url": {"type": "string"}, "media_type": {"type": "string"},
        "data": {"type": "string", "contentEncoding": "base64"}}))})
_DELETION = _object("foxglove.SceneEntityDeletion", {
    "timestamp": _TIME, "type": {"title": "foxglove.SceneEntityDeletionType",
                                 "oneOf": [{"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]},
    "id": {"type": "string"}})
#: The JSON schema of ``foxglove.SceneUpdate`` (Foxglove's, without descriptions; see the module's docstring).
SCENE_UPDATE_SCHEMA: dict[str, Any] = _object(SCENE_UPDATE, {"deletions": _array(_DELETION),
                                                             "entities": _array(_ENTITY)})


def _time(stamp_ns: int) -> dict[str, int]:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _pose(origin: Transform, metres: float) -> dict[str, Any]:
    return {"position": dict(zip("xyz", (origin.translation * metres).tolist())),
            "orientation": dict(zip("xyzw", origin.as_quaternion(order="xyzw").tolist()))}


def _color(g: Geometry) -> dict[str, float]:
    rgba = g.material.rgba if g.material is not None and g.material.rgba is not None else GREY
    return dict(zip("rgba", map(float, rgba)))


def _model(shape: Shape, frame: str, metres: float, base: str | os.PathLike[str] | None,
           package_dirs: Sequence[str | os.PathLike[str]]) -> dict[str, Any] | None:
    """A mesh file as a ``ModelPrimitive`` (its bytes, or its URL), ``None`` when left out."""
    g = shape.geometry
    assert g.file is not None  # (a mesh)
    model: dict[str, Any] = {"pose": _pose(g.origin, metres), "scale": dict(zip("xyz", (v * metres for v in g.scale))),
                             "color": _color(g),
                             "override_color": g.material is not None and g.material.rgba is not None}
    if g.file.startswith(_URLS) and "#" not in g.file and g.find_file(base, package_dirs) is None:
        return {**model, "url": g.file, "media_type": "", "data": ""}
    file = mesh_file(shape, frame, base, package_dirs, tuple(MEDIA_TYPES), _VIEWER)
    if file is None:
        return None
    with open(file, "rb") as stream:
        data = base64.b64encode(stream.read()).decode("ascii")
    return {**model, "url": "", "media_type": MEDIA_TYPES[os.path.splitext(file)[1].lower()], "data": data}


def _entity(frame: str, found: list[Shape], record: str, stamp_ns: int, metres: float,
            base: str | os.PathLike[str] | None, package_dirs: Sequence[str | os.PathLike[str]]) -> dict[str, Any]:
    """One ``SceneEntity``: frame ``frame``'s shapes ``found``, with its description ``record``."""
    entity: dict[str, Any] = {"timestamp": _time(stamp_ns), "frame_id": frame, "id": frame,
                              "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True,
                              "metadata": [{"key": GEOMETRY, "value": record}],
                              **{key: [] for key in ("arrows", "cubes", "spheres", "cylinders", "lines",
                                                     "triangles", "texts", "models")}}
    for shape in found:
        g = shape.geometry
        size = [v * metres for v in g.size]
        if g.shape == "mesh":
            model = _model(shape, frame, metres, base, package_dirs)
            if model is not None:
                entity["models"].append(model)
            continue
        primitive: dict[str, Any] = {"pose": _pose(g.origin, metres), "color": _color(g)}
        if g.shape == "box":
            entity["cubes"].append({**primitive, "size": dict(zip("xyz", size))})
        elif g.shape == "sphere":
            entity["spheres"].append({**primitive, "size": dict(zip("xyz", [2 * size[0]] * 3))})
        else:
            entity["cylinders"].append({**primitive, "size": {"x": 2 * size[0], "y": 2 * size[0], "z": size[1]},
                                        "bottom_scale": 1.0, "top_scale": 1.0})
    return entity


def scene_entities(tree: FrameTree, stamp_ns: int, *, frames: Iterable[str] | None = None,
                   mesh_base: str | os.PathLike[str] | None = None,
                   package_dirs: Sequence[str | os.PathLike[str]] = ()) -> dict[str, list[dict[str, Any]]]:
    """The ``SceneEntity`` of each frame with shapes (of those of ``frames`` that have some), stamped
    ``stamp_ns``, by topic (``TOPICS``); mesh files relative to ``mesh_base``, ``package://`` ones in
    ``package_dirs``."""
    metres = metres_per_unit(tree, "Foxglove")
    out: dict[str, list[dict[str, Any]]] = {topic: [] for topic in TOPICS.values()}
    for frame in tree.frames_with_geometry() if frames is None else [f for f in frames if f in tree]:
        found = shapes(tree, frame)
        record = json.dumps(description(tree, frame, metres))
        for role, topic in TOPICS.items():
            mine = [s for s in found if s.role == role]
            if mine:
                out[topic].append(_entity(frame, mine, record, stamp_ns, metres, mesh_base, package_dirs))
    return out


def deletion(stamp_ns: int, frame: str | None = None) -> dict[str, Any]:
    """A ``SceneEntityDeletion``: of frame ``frame``'s entity, or (``None``) of every entity on the topic."""
    return {"timestamp": _time(stamp_ns), "type": 1 if frame is None else 0, "id": frame or ""}


def scene_update(entities: list[dict[str, Any]], deletions: Sequence[dict[str, Any]] = ()) -> dict[str, Any]:
    """A ``foxglove.SceneUpdate`` of ``entities`` (Foxglove deletes ``deletions`` first)."""
    return {"deletions": list(deletions), "entities": entities}


def described(doc: Any, where: str, file: str) -> dict[str, tuple[list[Geometry], Inertial | None]]:
    """The geometries and inertial (lengths in metres) of each frame whose entity in the ``SceneUpdate``
    ``doc`` (parsed JSON) holds frametree's description; ``FormatError`` naming ``where`` for one that
    does not read. Entities without it (not frametree's) are left alone."""
    entities = doc.get("entities") if isinstance(doc, dict) else None
    out = {}
    for k, entity in enumerate(entities if isinstance(entities, list) else []):
        metadata = entity.get("metadata") if isinstance(entity, dict) else None
        for pair in metadata if isinstance(metadata, list) else []:
            if isinstance(pair, dict) and pair.get("key") == GEOMETRY and isinstance(entity.get("frame_id"), str):
                try:
                    out[entity["frame_id"]] = decode(json.loads(pair.get("value", "")), 1.0)
                except (TypeError, ValueError, FrameTreeError) as exc:
                    raise FormatError(Problem(f"{where}: entities[{k}]: metadata {GEOMETRY}: {exc}",
                                              file=file)) from None
    return out
