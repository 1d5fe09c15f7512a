"""glTF 2.0 node hierarchies: read (``.gltf`` and ``.glb``) and write (``.gltf`` and ``.glb``).

The node graph is read: names, ``children``, ``translation`` / ``rotation`` /
``matrix``, and the references to meshes, cameras and skins (kept in each frame's
metadata; meshes are not a frame tree's business), and one animation's keyframes as
moving frames (``_gltf_animation``). The container is parsed here, with no dependency:
a ``.glb`` is a 12-byte header, a JSON chunk and an optional binary chunk (read only
for an animation's keyframes), a ``.gltf`` is the JSON itself.

Mapping (see also docs/guides/formats.md):

* glTF stores rotations as ``(x, y, z, w)``; they become frametree's ``(w, x, y, z)``.
  ``matrix`` is 16 numbers column by column.
* Every node is a frame. Its name is the node's ``name``; an unnamed node (or one whose
  name is empty or not printable) is ``node_<index>``. A name already taken (the root's,
  or an earlier node's) becomes ``<name>_<index>`` (then ``<name>_<index>_2``, ...); the
  original name is kept in the metadata as ``gltf.name``.
* Every node without a parent (the scenes' root nodes, and nodes no scene lists) hangs
  under one root frame: the name of the file's only scene when it has exactly one named
  scene, else ``"scene"``, unless the caller names it (``root=``).
* A frame's metadata is the node's ``extras`` (when it is an object) plus a ``gltf`` key
  holding ``node`` (its index) and whichever of ``mesh``, ``camera``, ``skin``,
  ``scale``, ``extensions``, ``name`` the node has. The root's ``gltf`` key lists the
  ``scenes``; when there is one scene, its ``extras`` (an object) are the root's metadata.
* A frame tree holds rigid transforms. A positive ``scale`` (or a matrix's) on a node
  without children only scales its mesh: the frame's pose is exact and the scale is kept
  as ``gltf.scale`` in its metadata. A negative or zero one (a mirror, a collapse), or
  any scale on a node with children (it would move them), is refused, every such node
  named, never dropped silently. So are cycles, a node listed as the child of two
  parents, indices out of range and anything malformed on the way.
* A frame's geometry (``tree.geometry``) is written as meshes any viewer draws and as a
  description in its node's ``extras`` that ``load_gltf`` reads back; a node's mesh is read
  as a reference to it (``file#meshes/<index>``), its vertices left in the file
  (``_gltf_geometry``).
* Lengths in glTF are metres. ``load_gltf`` converts them into ``length_unit`` (default:
  the scene's unit a frametree export recorded, else metres); ``dumps_gltf`` converts a
  tree's lengths into metres and records its unit. ``LENGTH_UNITS`` are the units it
  converts; a tree in another is refused on export, naming its unit.
"""

from __future__ import annotations

import base64
import json
import os
import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._errors import FormatError, FrameTreeError, Problem
from .._scene._atomic import atomic_write
from .._transform import Transform
from .._graph import FrameTree
from . import _gltf_animation as animations
from . import _gltf_geometry as shapes
from ._edges import LENGTH_UNITS, edges_of, from_xyzw, in_bulk, metres_per_unit, scale_lengths, scaled
from ._json import Checker, parse_json, read_bytes, type_name
from ._kinds import with_prefix

__all__ = ["LENGTH_UNITS", "dumps_gltf", "load_gltf", "save_gltf"]

_GLB_MAGIC = b"glTF"
_JSON_CHUNK = 0x4E4F534A
_BIN_CHUNK = 0x004E4942
_REFERENCES = (("mesh", "meshes"), ("camera", "cameras"), ("skin", "skins"))
_DEFAULT_ROOT = "scene"


def load_gltf(path: str | os.PathLike[str], *, root: str | None = None,
              animation: int | str | None = 0, length_unit: str | None = None,
              allow_outside: bool = False, prefix: str = "") -> FrameTree:
    """Read a glTF 2.0 file's node hierarchy into a new ``FrameTree``.

    Parameters
    ----------
    path : path-like
        A ``.gltf`` (JSON) or ``.glb`` (binary) file; which one is told by its first
        bytes, not its suffix.
    root : str, optional
        The name of the root frame every parentless node hangs from (default: the name
        of the file's only scene, else ``"scene"``).
    animation : int or str or None, optional
        The animation (its index or name) whose animated nodes become moving frames
        holding its keyframes (default: the first, when the file has any); ``None``
        reads every node at its rest pose. The root's metadata lists the file's
        animations (``gltf.animations``) and which one was read (``gltf.animation``).
    length_unit : str, optional
        The tree's length unit, one of ``LENGTH_UNITS`` (m, km, dm, cm, mm, um, µm,
        nm, in, ft, yd): glTF's metres are converted into it. Default: the scene's
        unit when frametree wrote the file (its ``asset.extras.frametree``), else metres.
    allow_outside : bool
        Also read buffer files outside the glTF file's folder (a ``uri`` with ``../``, an
        absolute path, a link that leads out); refused by default, naming the ``uri``.
    prefix : str
        Put before every frame name (the root's too), to load one file twice.

    Raises
    ------
    FormatError
        The file is not glTF 2.0, or its nodes or scenes are malformed, form a cycle, or
        scale, or the animation read is malformed or cannot be held (a cubic spline), or
        a ``length_unit`` it cannot convert to; one ``Problem`` per place, each naming it
        (``nodes[3] 'wheel': ...``).
    """
    file = os.fspath(path)

    def tree_of() -> FrameTree:
        data = read_bytes(file)
        text, binary = _glb_chunks(data, file) if data[:4] == _GLB_MAGIC else (data, None)
        return _tree_of(parse_json(text, file), file, root, animation, binary, length_unit, allow_outside)

    return with_prefix(tree_of, prefix)


def _glb_chunks(data: bytes, file: str) -> tuple[bytes, bytes | None]:
    """The JSON chunk of a GLB container, and its binary chunk if it has one."""
    def bad(message: str) -> FormatError:
        return FormatError(Problem(f"GLB container: {message}", file=file))

    if len(data) < 20:
        raise bad(f"expected a 12-byte header and an 8-byte chunk header, got {len(data)} bytes")
    _, version, length = struct.unpack_from("<4sII", data)
    if version != 2:
        raise bad(f"expected version 2, got {version}")
    if length != len(data):
        raise bad(f"the header gives a length of {length} bytes, the file has {len(data)}")
    size, kind = struct.unpack_from("<II", data, 12)
    if kind != _JSON_CHUNK:
        raise bad(f"expected the JSON chunk first (type {_JSON_CHUNK:#010x}), got type {kind:#010x}")
    if 20 + size > len(data):
        raise bad(f"the JSON chunk claims {size} bytes, only {len(data) - 20} follow")
    start = 20 + size + (-size % 4)
    if start + 8 > len(data):
        return data[20:20 + size], None
    binary, kind = struct.unpack_from("<II", data, start)
    if kind != _BIN_CHUNK or start + 8 + binary > len(data):
        raise bad(f"expected a binary chunk (type {_BIN_CHUNK:#010x}) of at most {len(data) - start - 8} bytes "
                  f"after the JSON, got type {kind:#010x} of {binary} bytes")
    return data[20:20 + size], data[start + 8:start + 8 + binary]


def _place(i: int, node: Any) -> str:
    name = node.get("name") if isinstance(node, dict) else None
    return f"nodes[{i}]" + (f" {name!r}" if isinstance(name, str) and name else "")


def _tree_of(doc: Any, file: str, root: str | None, animation: int | str | None, binary: bytes | None,
             length_unit: str | None, allow_outside: bool) -> FrameTree:
    if not isinstance(doc, dict):
        raise FormatError(Problem(f"expected a glTF object at the top, got {type_name(doc)}", file=file))
    asset = doc.get("asset")
    version = asset.get("version") if isinstance(asset, dict) else None
    if not isinstance(version, str):
        raise FormatError(Problem('asset: expected an object with a version string ("2.0"), got '
                                  + (type_name(version) if isinstance(asset, dict) else type_name(asset)), file=file))
    if not version.startswith("2."):
        raise FormatError(Problem(f"asset.version: expected glTF 2.x, got {version!r}", file=file))
    c = Checker(file)
    unit, factor = _units(doc, length_unit, c)
    nodes = c.array(doc.get("nodes", []), "nodes", "node objects")
    counts = {plural: len(doc[plural]) if isinstance(doc.get(plural), list) else 0 for _, plural in _REFERENCES}
    parents: list[int | None] = [None] * len(nodes)
    poses: list[_Pose | None] = []
    scales: list[list[float] | None] = []
    for i, node in enumerate(nodes):
        place = _place(i, node)
        if not isinstance(node, dict):
            c.add(place, f"expected a node object, got {type_name(node)}")
            poses.append(None)
            scales.append(None)
            continue
        if "name" in node and not isinstance(node["name"], str):
            c.add(place, f"name: expected a string, got {type_name(node['name'])}")
        for k, child in enumerate(c.array(node.get("children", []), f"{place}.children", "node indices")):
            j = c.index(child, len(nodes), f"{place}.children[{k}]", "nodes")
            if j is None:
                continue
            if j == i:
                c.add(f"{place}.children[{k}]", "a node cannot be its own child")
            elif parents[j] is not None:
                other = parents[j]
                again = "lists it twice" if other == i else f"and {_place(other, nodes[other])} both list it"
                c.add(_place(j, nodes[j]), f"expected one parent, but {place} {again} as a child")
            else:
                parents[j] = i
        for key, plural in _REFERENCES:
            if key in node:
                c.index(node[key], counts[plural], f"{place}.{key}", plural)
        pose, scale = _node_pose(node, place, c)
        poses.append(pose)
        scales.append(scale)
    _check_cycles(nodes, parents, c)
    scenes = _scenes(doc, nodes, parents, c)
    clip = animations.choose(doc, animation, file)
    moving = [] if clip is None else animations.motions(
        doc, clip, animations.Buffers(doc, binary, file, c, allow_outside), poses,
        [not (isinstance(node, dict) and node.get("children")) for node in nodes])
    looks = _looks(doc, nodes, scales, file, factor, c)
    c.raise_if_any()
    edges = _edges(poses, nodes, file)  # type: ignore[arg-type]  # no None is left once no problem is
    if edges is not None and factor != 1.0:
        edges = Transform(scaled(edges.dual_quaternion, factor))
    tree, names = _build(doc, nodes, parents, edges, scales, scenes, root, clip, unit)
    animations.apply(tree, names, moving, factor)
    for i, (geometry, inertial) in looks.items():
        frame = tree.roots()[0] if i is None else names[i]
        tree.set_geometry(frame, geometry)
        tree.set_inertial(frame, inertial)
    return tree


def _looks(doc: dict[str, Any], nodes: Sequence[Any], scales: list[list[float] | None], file: str, factor: float,
           c: Checker) -> dict[int | None, tuple[list[Any], Any]]:
    """The geometry of each node that has some (``None``: the root's, from the one scene), by
    ``_gltf_geometry``'s rules; a description that does not read is a problem at its place."""
    out: dict[int | None, tuple[list[Any], Any]] = {}
    scenes = doc.get("scenes")
    holders: list[tuple[int | None, Any, str]] = [(i, node, _place(i, node)) for i, node in enumerate(nodes)]
    if isinstance(scenes, list) and len(scenes) == 1:
        holders.append((None, scenes[0], "scenes[0]"))
    for i, holder, place in holders:
        if not isinstance(holder, dict):
            continue
        extras = holder.get("extras")
        if isinstance(extras, dict) and shapes.KEY in extras:
            try:
                out[i] = shapes.decode(extras[shapes.KEY], factor)
            except FrameTreeError as exc:
                c.add(f"{place}.extras.{shapes.KEY}", str(exc))
        elif i is not None and isinstance(holder.get("mesh"), int) and 0 <= holder["mesh"] < len(doc.get("meshes", [])):
            out[i] = ([shapes.mesh_reference(doc, os.path.abspath(file), holder["mesh"], scales[i], factor)], None)
    return out


# A node's edge before it is a Transform: a rigid 4x4 matrix, or (translation, rotation xyzw).
_Pose = np.ndarray | tuple[list[float], list[float]]


def _node_pose(node: dict[str, Any], place: str, c: Checker) -> tuple[_Pose | None, list[float] | None]:
    """The node's ``tf_parent_node`` as numbers (``None`` after recording why it has none)
    and its scale when it is not 1 (allowed on a node without children: it only scales a mesh)."""
    leaf = not node.get("children")
    if "matrix" in node:
        both = [key for key in ("translation", "rotation", "scale") if key in node]
        if both:
            c.add(place, f"expected either matrix or translation/rotation/scale, got matrix and {', '.join(both)}")
        values = c.numbers(node["matrix"], 16, f"{place}.matrix", "(a 4x4 matrix, column by column)")
        if values is None:
            return None, None
        m = np.array(values).reshape(4, 4).T  # column-major: the file's first 4 numbers are column 0
        if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], rtol=0.0, atol=1e-9):
            c.add(f"{place}.matrix", f"expected a last row of [0, 0, 0, 1], got {m[3].tolist()}")
            return None, None
        if np.linalg.det(m[:3, :3]) <= 0:
            c.add(f"{place}.matrix", "expected a rotation, got a reflection or a collapse (determinant <= 0)")
            return None, None
        scale = _scale(np.linalg.norm(m[:3, :3], axis=0), f"{place}.matrix", c, leaf)
        if scale is not None:
            m[:3, :3] /= scale
        return m, scale
    t = c.numbers(node.get("translation", [0, 0, 0]), 3, f"{place}.translation", "(x, y, z)")
    r = c.numbers(node.get("rotation", [0, 0, 0, 1]), 4, f"{place}.rotation", "(x, y, z, w, glTF's order)")
    scale = None
    if "scale" in node:
        s = c.numbers(node["scale"], 3, f"{place}.scale", "(x, y, z)")
        if s is not None:
            scale = _scale(np.array(s), f"{place}.scale", c, leaf)
    if t is None or r is None:
        return None, None
    norm = float(np.linalg.norm(r))
    if abs(norm - 1.0) > animations.UNIT_TOL:
        c.add(f"{place}.rotation", f"expected a unit quaternion (x, y, z, w), got {r} (norm {norm:.6g})")
        return None, None
    return (t, r), scale


def _edges(poses: list[_Pose], nodes: list[Any], file: str) -> Transform | None:
    """Every node's edge as one stack, built in two calls (TRS nodes, matrix nodes), not one per node."""
    if not poses:
        return None
    dq = np.empty((len(poses), 8))
    trs = [i for i, pose in enumerate(poses) if isinstance(pose, tuple)]
    matrices = [i for i, pose in enumerate(poses) if not isinstance(pose, tuple)]
    if trs:
        columns = [[poses[i][0] for i in trs], [poses[i][1] for i in trs]]
        places = [_place(i, nodes[i]) for i in trs]
        dq[trs] = in_bulk(from_xyzw, columns, places, file).dual_quaternion
    if matrices:
        places = [f"{_place(i, nodes[i])}.matrix" for i in matrices]
        dq[matrices] = in_bulk(Transform.from_matrix, [[poses[i] for i in matrices]], places, file).dual_quaternion
    return Transform(dq)


def _scale(scale: np.ndarray, place: str, c: Checker, leaf: bool) -> list[float] | None:
    """``None`` for a scale of 1; the scale of a leaf; a recorded problem for anything else."""
    if np.all(np.abs(scale - 1.0) <= animations.SCALE_TOL):
        return None
    shown = [float(f"{v:.9g}") for v in scale]
    if leaf and np.all(scale > 0):
        return scale.tolist()
    if leaf:
        c.add(place, f"expected a scale of positive numbers on a node without children (kept in its metadata, "
              f"for its mesh), got {shown}: a negative one mirrors the node and a zero one collapses it, which "
              "a frame's rigid pose cannot hold")
        return None
    c.add(place, f"expected no scale on a node with children (a frame tree holds rigid transforms, and the "
          f"scale would move them), got a scale of {shown}; bake it into the children's translations and meshes")
    return None


def _check_cycles(nodes: list[Any], parents: list[int | None], c: Checker) -> None:
    """Report each loop of ``children`` once (every node has at most one parent by now)."""
    state = [0] * len(nodes)  # 0 unseen, 1 on the current walk, 2 done
    for start in range(len(nodes)):
        walk = []
        i: int | None = start
        while i is not None and state[i] == 0:
            state[i] = 1
            walk.append(i)
            i = parents[i]
        if i is not None and state[i] == 1:  # came back to this walk: a loop
            loop = walk[walk.index(i):][::-1]  # parent first
            first = loop.index(min(loop))
            loop = loop[first:] + loop[:first]
            shown = " -> ".join(_place(j, nodes[j]) for j in [*loop, loop[0]])
            c.add(_place(loop[0], nodes[loop[0]]), f"the children lists make a cycle: {shown}")
        for j in walk:
            state[j] = 2


def _scenes(doc: dict[str, Any], nodes: list[Any], parents: list[int | None], c: Checker) -> list[dict[str, Any]]:
    scenes = c.array(doc.get("scenes", []), "scenes", "scene objects")
    out = []
    for s, scene in enumerate(scenes):
        if not isinstance(scene, dict):
            c.add(f"scenes[{s}]", f"expected a scene object, got {type_name(scene)}")
            continue
        entry: dict[str, Any] = {"nodes": []}
        if "name" in scene:
            if isinstance(scene["name"], str):
                entry["name"] = scene["name"]
            else:
                c.add(f"scenes[{s}].name", f"expected a string, got {type_name(scene['name'])}")
        for k, value in enumerate(c.array(scene.get("nodes", []), f"scenes[{s}].nodes", "node indices")):
            j = c.index(value, len(nodes), f"scenes[{s}].nodes[{k}]", "nodes")
            if j is not None and parents[j] is not None:
                c.add(f"scenes[{s}].nodes[{k}]", f"expected a root node, got {_place(j, nodes[j])}, "
                      f"a child of {_place(parents[j], nodes[parents[j]])}")
            elif j is not None:
                entry["nodes"].append(j)
        out.append(entry)
    if "scene" in doc:
        c.index(doc["scene"], len(out), "scene", "scenes")
    return out


def _usable(name: Any) -> bool:
    return isinstance(name, str) and bool(name) and name.isprintable()


def _build(doc: dict[str, Any], nodes: list[dict[str, Any]], parents: list[int | None],
           edges: Transform | None, scales: list[list[float] | None],
           scenes: list[dict[str, Any]], root: str | None, clip: int | None, unit: str
           ) -> tuple[FrameTree, list[str]]:
    if root is None:
        only = scenes[0].get("name") if len(scenes) == 1 else None
        root = only if _usable(only) else _DEFAULT_ROOT
    taken = {root}
    names: list[str] = []
    metadata: list[dict[str, Any]] = []
    for i, node in enumerate(nodes):
        base = node["name"] if _usable(node.get("name")) else f"node_{i}"
        name, k = base, 1
        while name in taken:
            name = f"{base}_{i}" + (f"_{k}" if k > 1 else "")
            k += 1
        taken.add(name)
        names.append(name)
        refs: dict[str, Any] = {"node": i}
        refs.update({key: node[key] for key, _ in _REFERENCES if key in node})
        if scales[i] is not None:
            refs["scale"] = scales[i]
        if "extensions" in node:
            refs["extensions"] = node["extensions"]
        if "name" in node and node["name"] != name:
            refs["name"] = node["name"]
        extras = _own_extras(node.get("extras"))
        if isinstance(extras, dict) and "gltf" not in extras:
            metadata.append({**extras, "gltf": refs})
        else:
            if "extras" in node:
                refs["extras"] = extras
            metadata.append({"gltf": refs})
    extras = _own_extras(doc["scenes"][0].get("extras")) if len(scenes) == 1 else None  # an export's root metadata
    root_meta: dict[str, Any] = dict(extras) if isinstance(extras, dict) and "gltf" not in extras else {}
    if scenes:
        listed = [{**s, "nodes": [names[j] for j in s["nodes"]]} for s in scenes]
        root_meta["gltf"] = {"scenes": listed, **({"scene": doc["scene"]} if "scene" in doc else {})}
    clips = doc.get("animations")
    if isinstance(clips, list) and clips:
        listed_clips = [clip_.get("name") if isinstance(clip_, dict) else None for clip_ in clips]
        root_meta.setdefault("gltf", {}).update(animations=listed_clips, animation=clip)
    tree = FrameTree.from_frames(
        [root, *names], [None, *(root if p is None else names[p] for p in parents)],
        Transform.concatenate([Transform.identity(), edges]) if nodes else None,
        metadata=[root_meta, *metadata], length_unit=unit)
    return tree, names


def _own_extras(extras: Any) -> Any:
    """``extras`` less the geometry frametree wrote there (the frame's geometry, not its metadata)."""
    if isinstance(extras, dict) and shapes.KEY in extras:
        return {k: v for k, v in extras.items() if k != shapes.KEY}
    return extras


def _units(doc: dict[str, Any], asked: str | None, c: Checker) -> tuple[str, float]:
    """The tree's length unit and the factor from the file's lengths to it.

    glTF lengths are metres. A frametree export records the scene's unit as
    ``asset.extras.frametree.length_unit``, with ``lengths: "m"``; an export from before
    frametree converted (no ``lengths``) holds its lengths in that unit, so it is read
    as written.
    """
    extras = doc["asset"].get("extras")
    mine = extras.get("frametree") if isinstance(extras, dict) else None
    mine = mine if isinstance(mine, dict) else {}
    recorded = mine.get("length_unit") if _usable(mine.get("length_unit")) else None
    held = "m" if recorded is None or mine.get("lengths") == "m" else recorded  # the unit of the file's numbers
    unit = asked if asked is not None else recorded or "m"
    if unit == held:
        return unit, 1.0
    missing = [u for u in (unit, held) if u not in LENGTH_UNITS]
    if missing:
        c.add("" if asked is None else "length_unit",
              f"expected a length unit frametree converts ({', '.join(LENGTH_UNITS)}) to read lengths in "
              f"{held!r} as {unit!r}, got {missing[0]!r}")
        c.raise_if_any()
    return unit, LENGTH_UNITS[held] / LENGTH_UNITS[unit]


# --------------------------------------------------------------------------- writing
def _document(tree: FrameTree) -> tuple[dict[str, Any], bytes | None]:
    """The glTF JSON of ``tree``, and the bytes of its one buffer (a moving frame's keyframes) if it needs one."""
    metres = metres_per_unit(tree, "glTF")
    edges = edges_of(tree)
    index = {edge.child: i for i, edge in enumerate(edges)}
    nodes = []
    for edge in edges:
        node: dict[str, Any] = {"name": edge.child}
        if any(edge.translation):
            node["translation"] = scale_lengths(np.array(edge.translation), metres).tolist()
        if edge.rotation_xyzw != [0.0, 0.0, 0.0, 1.0]:
            node["rotation"] = edge.rotation_xyzw
        children = [index[child] for child in tree.children(edge.child)]
        if children:
            node["children"] = children
        extras = {key: value for key, value in tree.metadata(edge.child).items() if key != "gltf"}
        if extras:
            node["extras"] = _json_value(extras, edge.child)
        nodes.append(node)
    scenes = []
    for root in tree.roots():
        scene: dict[str, Any] = {"name": root}
        if tree.children(root):
            scene["nodes"] = [index[child] for child in tree.children(root)]
        extras = {key: value for key, value in tree.metadata(root).items() if key != "gltf"}
        if extras:
            scene["extras"] = _json_value(extras, root)
        scenes.append(scene)
    asset: dict[str, Any] = {"version": "2.0", "generator": "frametree"}
    if tree.length_unit != "m":  # the lengths are metres; the scene's unit, for load_gltf to convert back to
        asset["extras"] = {"frametree": {"length_unit": tree.length_unit, "lengths": "m"}}
    doc: dict[str, Any] = {"asset": asset}
    if scenes:
        doc.update(scene=0, scenes=scenes)
    if nodes:
        doc["nodes"] = nodes
    blob = bytearray()
    clip = animations.encode(tree, index, metres)
    if clip is not None:
        keys, data = clip
        doc.update(keys)
        blob += data
    shapes.encode(tree, doc, nodes, scenes, index, metres, blob)
    return doc, bytes(blob) if blob else None


def _json_value(value: dict[str, Any], frame: str) -> dict[str, Any]:
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise FrameTreeError(f"frame {frame!r}: metadata: expected values JSON can hold, got {exc}") from None
    return value


def dumps_gltf(tree: FrameTree) -> str:
    """``tree`` as glTF 2.0 JSON: one node per frame, each root a scene of its children.

    Each node has its frame's name, ``translation`` and ``rotation`` (``x, y, z, w``) and
    ``children``; its frame's metadata, less the ``gltf`` key an import added, goes to
    ``extras`` (a root's to its scene's ``extras``). Lengths are written in metres, as
    glTF says: a tree in another of ``LENGTH_UNITS`` is converted, and records its unit
    in ``asset.extras.frametree`` (``length_unit``, with ``lengths: "m"``), which
    ``load_gltf`` converts back to; a tree in a unit frametree cannot convert is refused
    (``FrameTreeError``, naming the unit). Moving frames' samples become one animation, ``frametree``, its
    keyframes in a base64 ``data:`` buffer (see ``_gltf_animation`` for the mapping).
    """
    doc, blob = _document(tree)
    if blob is not None:
        doc["buffers"] = [{"byteLength": len(blob),
                           "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")}]
    return json.dumps(doc, indent=2) + "\n"


def save_gltf(tree: FrameTree, path: str | os.PathLike[str]) -> None:
    """Write ``tree`` (see ``dumps_gltf``) to ``path`` atomically: a ``.glb`` container
    when the name ends in ``.glb`` (keyframes in its binary chunk), glTF JSON otherwise."""
    if not os.fspath(path).lower().endswith(".glb"):
        atomic_write(path, dumps_gltf(tree).encode("utf-8"))
        return
    doc, blob = _document(tree)
    if blob is not None:
        doc["buffers"] = [{"byteLength": len(blob)}]
    text = (json.dumps(doc, indent=2) + "\n").encode("utf-8")
    text += b" " * (-len(text) % 4)  # chunks are 4-byte aligned, JSON padded with spaces
    data = struct.pack("<II", len(text), _JSON_CHUNK) + text
    if blob is not None:
        blob += b"\0" * (-len(blob) % 4)
        data += struct.pack("<II", len(blob), _BIN_CHUNK) + blob
    atomic_write(path, struct.pack("<4sII", _GLB_MAGIC, 2, 12 + len(data)) + data)
