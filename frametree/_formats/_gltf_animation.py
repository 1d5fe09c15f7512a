"""glTF 2.0 animations: one clip's translation and rotation channels as moving frames, and back.

Reading (``load_gltf(..., animation=)``): every node a clip's channels target becomes a
moving frame whose samples are the clip's keyframes. A node whose translation and
rotation keyframes fall at different times gets a sample at each time of either, the
other channel interpolated there as glTF does, so the motion is the same. Mapping:

* ``LINEAR`` is frametree's ``"linear"`` (lerp of the translation, SLERP of the
  rotation: glTF's own rule), ``STEP`` is ``"step"``; a sampler written by frametree
  with ``extras.frametree.interpolation: "sclerp"`` is ``"sclerp"``. ``CUBICSPLINE``
  has tangents a frame tree does not hold, so it is refused, naming the sampler.
* Times are seconds from the clip's start, plus ``extras.frametree.t0`` of the
  animation when a frametree export recorded one (glTF times are float32: an absolute
  Unix time would keep a resolution of minutes). float32 values are read as the
  shortest decimal that gives them (``0.383``, not ``0.38299998``).
* ``weights`` channels (morph targets) are not a pose and are skipped; so is a
  ``scale`` channel on a node without children (it scales a mesh); on a node with
  children a scale other than 1 would move them and is refused, as a static one is.
* Accessors are read from ``data:`` URIs, files in the glTF file's folder (or, with
  ``allow_outside``, anywhere a relative or absolute path leads), or a GLB's binary
  chunk, and checked on the way: bounds, strides, component types, counts,
  strictly increasing times, finite numbers, unit quaternions (to float32 rounding).

Writing: every moving frame's samples go into one clip named ``frametree``, times
counted from the earliest sample (kept as ``extras.frametree.t0``), values as float32,
so a round trip keeps poses to about 1e-7 relative and times to about 1e-7 of the
clip's length. ``"sclerp"`` is written as ``LINEAR`` (glTF has no screw motion) with
``extras.frametree.interpolation``: other readers interpolate linearly between the
same samples; ``load_gltf`` gives back ``"sclerp"``.
"""

from __future__ import annotations

import base64
import binascii
import os
import sys
import urllib.parse
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import FormatError, Problem
from .._interpolate import sample
from .._quaternion import dq_from_rt, dq_translation
from .._transform import Transform
from .._graph import FrameTree
from ._edges import pose_samples, scale_lengths, scaled
from ._json import Checker, read_bytes, type_name

__all__ = ["SCALE_TOL", "UNIT_TOL", "Motion", "Buffers", "encode", "motions", "apply", "choose"]

_FLOAT = 5126
_COMPONENTS = {5120: ("<i1", 127.0), 5121: ("<u1", 255.0), 5122: ("<i2", 32767.0), 5123: ("<u2", 65535.0),
               _FLOAT: ("<f4", None)}
_WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}
_METHODS = {"LINEAR": "linear", "STEP": "step"}
#: glTF stores float32: its rounding of 1.0 and of a unit column stays far inside this.
SCALE_TOL = 1e-6
#: |‖q‖ − 1| beyond this is not a float32-rounded unit quaternion.
UNIT_TOL = 1e-3


@dataclass
class Motion:
    """A node's keyframes: ``stamps (N,)`` and ``tf_parent_node (N, 8)``, interpolated by ``method``."""

    node: int
    stamps: np.ndarray
    dq: np.ndarray
    method: str


class Buffers:
    """A glTF document's buffers and accessors, each read once, on first use."""

    def __init__(self, doc: dict[str, Any], binary: bytes | None, file: str, c: Checker,
                 allow_outside: bool = False) -> None:
        self.doc, self.binary, self.file, self.c = doc, binary, file, c
        self.allow_outside = allow_outside
        self._buffers: dict[int, bytes | None] = {}

    def _list(self, key: str) -> list[Any]:
        value = self.doc.get(key, [])
        return value if isinstance(value, list) else []

    def _buffer(self, i: int, place: str) -> bytes | None:
        if i not in self._buffers:
            self._buffers[i] = self._read_buffer(i, place)
        return self._buffers[i]

    def _read_buffer(self, i: int, place: str) -> bytes | None:
        buffer = self._list("buffers")[i]
        where = f"buffers[{i}]"
        if not isinstance(buffer, dict):
            self.c.add(where, f"expected a buffer object, got {type_name(buffer)}")
            return None
        uri = buffer.get("uri")
        if uri is None:
            if i != 0 or self.binary is None:
                self.c.add(where, "expected a uri (only a .glb's first buffer may be its binary chunk)")
                return None
            data = self.binary
        elif not isinstance(uri, str):
            self.c.add(f"{where}.uri", f"expected a string, got {type_name(uri)}")
            return None
        elif uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                self.c.add(f"{where}.uri", "expected a base64 data URI (data:...;base64,...)")
                return None
            try:
                data = base64.b64decode(payload, validate=True)
            except (binascii.Error, ValueError):
                self.c.add(f"{where}.uri", "expected base64 data after the comma, got characters that are not")
                return None
        else:
            path = self._path(uri, where)
            if path is None:
                return None
            try:
                data = read_bytes(path)
            except FormatError as exc:
                self.c.add(f"{where}.uri", str(exc))
                return None
        length = buffer.get("byteLength")
        if not isinstance(length, int) or isinstance(length, bool) or not 0 < length <= len(data):
            self.c.add(f"{where}.byteLength", f"expected a whole number from 1 to the {len(data)} bytes the "
                       f"buffer holds, got {length!r}")
            return None
        return data[:length]

    def _path(self, uri: str, where: str) -> str | None:
        """The file a buffer's relative ``uri`` names; ``None`` after recording why not.

        Unless ``allow_outside``, the file must be inside the glTF file's folder once links
        are followed: a ``../`` or an absolute path would let a file downloaded from
        anywhere read any file its reader can.
        """
        if "://" in uri:
            self.c.add(f"{where}.uri", f"expected a data URI or a path relative to the glTF file, got {uri!r}")
            return None
        folder = os.path.dirname(os.path.abspath(self.file))
        path = os.path.join(folder, urllib.parse.unquote(uri))
        if "\0" in path:
            self.c.add(f"{where}.uri", f"expected a path, got {uri!r}, which holds a NUL character")
            return None
        inside = os.path.realpath(folder)
        if not self.allow_outside and os.path.commonpath([inside, os.path.realpath(path)]) != inside:
            self.c.add(f"{where}.uri", f"expected a path inside the glTF file's folder ({folder}), got {uri!r}, "
                       "which leaves it (allow_outside=True, frametree import --allow-outside, reads it)")
            return None
        return path

    def accessor(self, value: Any, place: str, kind: str, floats_only: bool) -> np.ndarray | None:
        """Accessor ``value`` as float64 ``(count, width)``; ``None`` after recording why not."""
        c = self.c
        accessors = self._list("accessors")
        i = c.index(value, len(accessors), place, "accessors")
        if i is None:
            return None
        acc, where = accessors[i], f"accessors[{i}]"
        if not isinstance(acc, dict):
            c.add(where, f"expected an accessor object, got {type_name(acc)}")
            return None
        if "sparse" in acc:
            c.add(where, "expected a dense accessor, got a sparse one (not read here)")
            return None
        if acc.get("type") != kind:
            c.add(f"{where}.type", f"expected {kind!r} for {place}, got {acc.get('type')!r}")
            return None
        component = acc.get("componentType")
        if not isinstance(component, int) or component not in _COMPONENTS or (floats_only and component != _FLOAT) or (
                component != _FLOAT and not acc.get("normalized")):
            want = "5126 (float)" if floats_only else "5126 (float) or a normalized 5120-5123"
            c.add(f"{where}.componentType", f"expected {want} for {place}, got {component!r}")
            return None
        count = acc.get("count")
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            c.add(f"{where}.count", f"expected a whole number >= 1, got {count!r}")
            return None
        views = self._list("bufferViews")
        v = c.index(acc.get("bufferView"), len(views), f"{where}.bufferView", "bufferViews")
        if v is None:
            return None
        view = views[v]
        if not isinstance(view, dict):
            c.add(f"bufferViews[{v}]", f"expected a bufferView object, got {type_name(view)}")
            return None
        b = c.index(view.get("buffer"), len(self._list("buffers")), f"bufferViews[{v}].buffer", "buffers")
        data = None if b is None else self._buffer(b, f"bufferViews[{v}]")
        if data is None:
            return None
        dtype, scale = _COMPONENTS[component]
        size = np.dtype(dtype).itemsize
        width = _WIDTH[kind]
        stride = view.get("byteStride", width * size)
        numbers = [view.get("byteOffset", 0), view.get("byteLength"), acc.get("byteOffset", 0), stride]
        if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in numbers):
            c.add(f"bufferViews[{v}]", f"expected whole numbers >= 0 for byteOffset, byteLength, byteStride and "
                  f"{where}.byteOffset, got {numbers}")
            return None
        view_start, view_length, offset, stride = numbers
        end = offset + stride * (count - 1) + width * size
        if stride < width * size or view_start + view_length > len(data) or end > view_length or (
                (view_start + offset) % size or stride % size):
            c.add(where, f"expected {count} aligned {kind} of {size}-byte numbers inside bufferViews[{v}] "
                  f"({view_length} bytes at {view_start}, stride {stride}), got an accessor reaching byte {end}")
            return None
        raw = np.ndarray((count, width), dtype=dtype, buffer=data, offset=view_start + offset, strides=(stride, size))
        if scale is not None:
            return np.maximum(raw / scale, -1.0)
        if not np.all(np.isfinite(raw)):
            c.add(where, f"expected finite numbers for {place}, got NaN or infinity")
            return None
        return raw.astype(str).astype(float)  # the shortest decimals of the float32s


def choose(doc: dict[str, Any], animation: int | str | None, file: str) -> int | None:
    """The index of the clip ``animation`` names (an index or a name; ``None``: none)."""
    clips = doc.get("animations", [])
    if animation is None or not isinstance(clips, list) or (animation == 0 and not clips):
        return None
    names = [clip.get("name") if isinstance(clip, dict) else None for clip in clips]
    if isinstance(animation, int) and not isinstance(animation, bool) and 0 <= animation < len(clips):
        return animation
    if isinstance(animation, str) and animation in names:
        return names.index(animation)
    shown = ", ".join(f"{k} {name!r}" if isinstance(name, str) else str(k) for k, name in enumerate(names)) or "none"
    raise FormatError(Problem(f"animation: expected the index or name of one of the file's animations "
                              f"({shown}), got {animation!r}", file=file))


def motions(doc: dict[str, Any], clip: int, buffers: Buffers, rest: list[Any], leaves: list[bool]) -> list[Motion]:
    """The moving nodes of animation ``clip``; ``rest[i]`` is node ``i``'s ``(t, xyzw)`` or matrix."""
    c = buffers.c
    anim, where = doc["animations"][clip], f"animations[{clip}]"
    if not isinstance(anim, dict):
        c.add(where, f"expected an animation object, got {type_name(anim)}")
        return []
    samplers = c.array(anim.get("samplers", []), f"{where}.samplers", "sampler objects")
    keys: dict[int, dict[str, tuple[np.ndarray, np.ndarray, str]]] = {}
    for k, channel in enumerate(c.array(anim.get("channels", []), f"{where}.channels", "channel objects")):
        place = f"{where}.channels[{k}]"
        target = channel.get("target") if isinstance(channel, dict) else None
        if not isinstance(target, dict):
            c.add(place, "expected a channel object with a target object")
            continue
        path = target.get("path")
        if path == "weights" or "node" not in target:  # morph weights, or a target only an extension knows
            continue
        node = c.index(target.get("node"), len(rest), f"{place}.target.node", "nodes")
        s = c.index(channel.get("sampler"), len(samplers), f"{place}.sampler", "samplers")
        if node is None or s is None:
            continue
        if path not in ("translation", "rotation", "scale"):
            c.add(f"{place}.target.path", f"expected translation, rotation, scale or weights, got {path!r}")
            continue
        if rest[node] is None:  # its own pose is wrong, and said so already
            continue
        if not isinstance(rest[node], tuple):
            c.add(place, f"nodes[{node}] has a matrix, and glTF animates only nodes with translation/rotation/scale")
            continue
        read = _sampler(samplers[s], f"{where}.samplers[{s}]", path, buffers)
        if read is None:
            continue
        if path == "scale":
            if not leaves[node] and np.any(np.abs(read[1] - 1.0) > SCALE_TOL):
                c.add(place, f"expected no scale on nodes[{node}], which has children (the scale would move "
                      "them), got a scale channel that scales")
            continue
        if path in keys.setdefault(node, {}):
            c.add(place, f"expected one {path} channel for nodes[{node}], got another")
            continue
        keys[node][path] = read
    offset = _t0(anim)
    out = []
    for node, channels in keys.items():
        methods = {method for _, _, method in channels.values()}
        if len(methods) > 1:
            c.add(f"{where}: nodes[{node}]", f"expected one interpolation for a frame's translation and rotation, "
                  f"got {' and '.join(sorted(methods))}")
            continue
        stamps, dq = _combine(channels, rest[node])
        if np.any(np.diff(stamps + offset) <= 0):  # a t0 so large that float64 merges keys
            c.add(f"{where}.extras.frametree.t0", f"expected a start time that keeps nodes[{node}]'s "
                  f"{len(stamps)} key times apart, got {offset!r}")
            continue
        out.append(Motion(node, stamps + offset, dq, methods.pop()))
    return out


def _sampler(sampler: Any, place: str, path: str, buffers: Buffers) -> tuple[np.ndarray, np.ndarray, str] | None:
    c = buffers.c
    if not isinstance(sampler, dict):
        c.add(place, f"expected a sampler object, got {type_name(sampler)}")
        return None
    mode = sampler.get("interpolation", "LINEAR")
    if not isinstance(mode, str) or mode not in _METHODS:
        c.add(f"{place}.interpolation", f"expected LINEAR or STEP (frametree interpolates linear, sclerp or "
              f"step; a cubic spline's tangents have no place in a frame tree), got {mode!r}")
        return None
    extras = sampler.get("extras")
    mine = extras.get("frametree") if isinstance(extras, dict) else None
    method = "sclerp" if mode == "LINEAR" and isinstance(mine, dict) and mine.get("interpolation") == "sclerp" \
        else _METHODS[mode]
    times = buffers.accessor(sampler.get("input"), f"{place}.input", "SCALAR", True)
    values = buffers.accessor(sampler.get("output"), f"{place}.output", "VEC4" if path == "rotation" else "VEC3",
                              path != "rotation")
    if times is None or values is None:
        return None
    times = times[:, 0]
    if len(values) != len(times):
        c.add(f"{place}.output", f"expected one value per time ({len(times)}), got {len(values)}")
        return None
    if np.any(np.diff(times) <= 0):
        c.add(f"{place}.input", f"expected strictly increasing times, got {times.tolist()[:8]}")
        return None
    if path == "rotation":
        norms = np.linalg.norm(values, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > UNIT_TOL)
        if bad.size:
            c.add(f"{place}.output", f"expected unit quaternions (x, y, z, w), got {values[bad[0]].tolist()} "
                  f"(norm {norms[bad[0]]:.6g}) at key {bad[0]}")
            return None
    return times, values, method


def _t0(anim: dict[str, Any]) -> float:
    extras = anim.get("extras")
    mine = extras.get("frametree") if isinstance(extras, dict) else None
    t0 = mine.get("t0") if isinstance(mine, dict) else None
    finite = isinstance(t0, (int, float)) and not isinstance(t0, bool) and abs(t0) <= sys.float_info.max
    return float(t0) if finite else 0.0  # (compared before converting: a huge int has no float)


def _combine(channels: dict[str, tuple[np.ndarray, np.ndarray, str]], rest: tuple[list[float], list[float]]
             ) -> tuple[np.ndarray, np.ndarray]:
    """One stack of samples at every time of either channel, each channel interpolated there
    (held at its ends outside its own times, as glTF does); the rest pose where there is none."""
    stamps = np.unique(np.concatenate([times for times, _, _ in channels.values()]))
    t_rest = np.array(rest[0], dtype=float)
    r_rest = Transform.from_quaternion(rest[1], order="xyzw").dual_quaternion[:4]
    t = np.broadcast_to(t_rest, (len(stamps), 3))
    r = np.broadcast_to(r_rest, (len(stamps), 4))
    if "translation" in channels:
        times, values, method = channels["translation"]
        keys = dq_from_rt(np.broadcast_to([1.0, 0, 0, 0], (len(times), 4)), values)
        t = dq_translation(sample(times, keys, stamps, "step" if method == "step" else "linear"))
    if "rotation" in channels:
        times, values, method = channels["rotation"]
        keys = Transform.from_quaternion(values, order="xyzw").dual_quaternion
        r = sample(times, keys, stamps, "step" if method == "step" else "linear")[:, :4]
    return stamps, dq_from_rt(np.ascontiguousarray(r), np.ascontiguousarray(t))


def apply(tree: FrameTree, names: list[str], found: list[Motion], scale: float = 1.0) -> None:
    """Make each moving node's frame dynamic, holding its keyframes, translations times ``scale``."""
    for motion in found:
        name = names[motion.node]
        tree.make_dynamic(name, interpolation=motion.method)
        tree.set_transform(name, Transform(scaled(motion.dq, scale)), stamp=motion.stamps)


def encode(tree: FrameTree, index: dict[str, int], metres: float = 1.0) -> tuple[dict[str, Any], bytes] | None:
    """The clip of ``tree``'s moving frames (nodes numbered by ``index``), translations times
    ``metres`` (per tree length unit): the glTF keys ``animations``, ``accessors``,
    ``bufferViews`` and the buffer's bytes; ``None`` if none."""
    moving = [name for name in index if tree.is_dynamic(name) and tree.time_range(name) is not None]
    if not moving:
        return None
    held = {name: pose_samples(tree, name) for name in moving}
    t0 = min(float(stamps[0]) for stamps, _ in held.values())
    blob = bytearray()
    accessors: list[dict[str, Any]] = []
    views: list[dict[str, Any]] = []
    channels: list[dict[str, Any]] = []
    samplers: list[dict[str, Any]] = []

    def add(values: np.ndarray, kind: str, bounds: bool = False) -> int:
        data = np.ascontiguousarray(values, dtype="<f4")
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": data.nbytes})
        blob.extend(data.tobytes())
        accessor: dict[str, Any] = {"bufferView": len(views) - 1, "componentType": _FLOAT, "count": len(data),
                                    "type": kind}
        if bounds:
            accessor.update(min=[float(data.min())], max=[float(data.max())])
        accessors.append(accessor)
        return len(accessors) - 1

    for name in moving:
        stamps, samples = held[name]
        method = tree.interpolation(name)
        times = add(stamps - t0, "SCALAR", bounds=True)
        extras = {"extras": {"frametree": {"interpolation": "sclerp"}}} if method == "sclerp" else {}
        for path, values in (("translation", scale_lengths(samples.translation, metres)),
                             ("rotation", samples.as_quaternion(order="xyzw"))):
            output = add(values, "VEC3" if path == "translation" else "VEC4")
            samplers.append({"input": times, "output": output,
                             "interpolation": "STEP" if method == "step" else "LINEAR", **extras})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": index[name], "path": path}})
    clip = {"name": "frametree", "channels": channels, "samplers": samplers, "extras": {"frametree": {"t0": t0}}}
    return {"animations": [clip], "accessors": accessors, "bufferViews": views}, bytes(blob)
