"""The fast path for valid scene files of the common shapes, with no YAML library.

Most scene files use a small part of YAML: block mappings of plain keys, and values
that are plain words, decimal numbers or flow collections (``[0, 1, 0]``,
``{axis: [0, 1, 0], angle: 30}``) written on one line, plus comments. For such text,
YAML 1.2 and JSON agree once the words are quoted, so this module

1. refuses (returns ``None``) any text that uses anything else: quotes, anchors and
   aliases (``&``, ``*``), tags, block scalars, block sequences, ``%`` directives,
   ``---``, tabs, ``\\r``, ``true``/``false``, a ``:`` not followed by a space, a value
   that spans lines, a word with spaces, or numbers JSON would read differently
   (``010``, ``+1``, ``.5``, ``0x1F``, ``.inf``: their JSON reading fails);
2. reads the block structure line by line and every one-line value with one
   ``json.loads`` call (words quoted by one regular expression; duplicate keys refused);
3. converts the frames in bulk, without pydantic, for the common pose forms (translation,
   ``wxyz``, ``xyzw``, ``axis``/``angle``, ``rpy``), refusing every other shape.

Whatever it refuses, or anything that goes wrong after (a zero quaternion, a cycle, an
unknown parent, bad metadata), goes to the careful path (``_load``), which re-reads the
file with ruamel and reports every problem as ``FILE:LINE:COLUMN``. So this path never
reports an error of its own and never decides what a file means differently: the tests
check that it gives exactly what the careful path gives, or refuses.

Nothing here imports pydantic or ruamel, so ``frametree where`` on a plain file never
loads them.
"""

from __future__ import annotations

import gc
import json
import re
from typing import Any

import numpy as np

from .._errors import FrameTreeError, TransformError
from .._graph import FrameTree
from .._transform import Transform
from ._text import SCENE_VERSION

__all__ = ["fast_frames", "parse_subset"]

# Everything a value may hold (ASCII words, numbers, flow punctuation; ':' only before a space).
_OUTSIDE = re.compile(r"[^A-Za-z0-9_./\- :,\[\]{}]|:(?! )")
_CONSTANTS = ("true", "True", "TRUE", "false", "False", "FALSE", "Null", "NULL")
_CONSTANT_KEYS = frozenset(_CONSTANTS + ("null",))
_CONSTANT = re.compile(r"(?<![\w./-])(?:true|True|TRUE|false|False|FALSE|Null|NULL)(?![\w./-])", re.ASCII)
# A 'key: value' line (value and comment optional), or a blank or comment-only line.
_LINES = re.compile(r"^(?:( *)([A-Za-z_/][\w./-]*):(?:[ ]+([^#\n]*))?(?:[ ]+#[^\n]*)?| *(?:#[^\n]*)?)$",
                    re.MULTILINE | re.ASCII)
_SCALAR = re.compile(r"[\w./-]+", re.ASCII)
_WORD = re.compile(r"(?<![\w./-])((?!null(?![\w./-]))[A-Za-z_/][\w./-]*)", re.ASCII)
_MAX_DEPTH = 32  # levels of block mappings, and openings per flow value: far below _nesting's limit


class _Refuse(Exception):
    """Not the subset: the careful path reads this text."""


def _refuse_constant(name: str) -> Any:
    raise _Refuse(name)  # JSON's NaN, Infinity, -Infinity are words in YAML


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise _Refuse("duplicate key in a flow mapping")
    return out


def parse_subset(text: str) -> Any:
    """The data of ``text`` if it is in the subset (the same data ruamel's safe load gives),
    else ``None``."""
    try:
        return _parse(text)
    except (_Refuse, ValueError, IndexError, RecursionError):
        return None


def _parse(text: str) -> Any:
    lines = text.count("\n") + 1  # each must match _LINES, or the text is refused
    root: dict[str, Any] = {}
    stack: list[tuple[int, dict[str, Any]]] = [(-1, root)]  # (indent of its keys, mapping)
    slot_maps: list[dict[str, Any]] = []  # where each one-line value goes: mapping, key
    slot_keys: list[str] = []
    flows: list[str] = []
    count = 0
    opened: tuple[dict[str, Any], str] | None = None  # a key whose value is a block below, or null
    scalar = _SCALAR.fullmatch
    indent_now, mapping = stack[-1]
    for row in _LINES.finditer(text):
        spaces, key, rest = row.groups()
        count += 1
        if key is None:
            continue  # blank, or a comment
        indent = len(spaces)
        if opened is not None:
            if indent > indent_now:
                mapping = opened[0][opened[1]] = {}
                indent_now = indent
                stack.append((indent, mapping))
                if len(stack) > _MAX_DEPTH:
                    raise _Refuse("nested deeply")
            opened = None
        if indent != indent_now:
            while indent < stack[-1][0]:
                stack.pop()
            indent_now, mapping = stack[-1]
            if indent != indent_now:
                if mapping is root and not root:  # the first key sets the top level's indent
                    stack[-1] = (indent, root)
                    indent_now = indent
                else:
                    raise _Refuse("indentation")
        if key in mapping or key in _CONSTANT_KEYS:
            raise _Refuse("duplicate key, or a key that is not a string")
        mapping[key] = None
        if rest and rest[-1] == " ":
            rest = rest.rstrip(" ")
        if not rest:
            opened = (mapping, key)
        else:
            if rest[0] in "[{":  # one flow collection, closed on this line (json checks the rest)
                opens = rest.count("[")
                braces = rest.count("{")
                if (rest[-1] not in "]}" or opens != rest.count("]") or braces != rest.count("}")
                        or opens + braces > _MAX_DEPTH):
                    raise _Refuse("not one flow collection on one line")
            elif scalar(rest) is None:
                raise _Refuse("not one plain scalar")
            slot_maps.append(mapping)
            slot_keys.append(key)
            flows.append(rest)
    if not root or count != lines:
        raise _Refuse("empty, or not 'key: value' lines")
    if flows:
        joined = ",".join(flows)
        del flows
        if _OUTSIDE.search(joined) or (any(c in joined for c in _CONSTANTS) and _CONSTANT.search(joined)):
            raise _Refuse("outside the subset")
        joined = '"'.join(_WORD.split(joined))  # words quoted: a, "w", b, "w2", c
        values = json.loads("[" + joined + "]", object_pairs_hook=_pairs, parse_constant=_refuse_constant)
        del joined
        if len(values) != len(slot_keys):  # a value held a comma outside brackets: not one value
            raise _Refuse("not one value per line")
        for mapping, key, value in zip(slot_maps, slot_keys, values):
            mapping[key] = value
    return root


# ---------------------------------------------------------------- bulk conversion
_FRAME_KEYS = frozenset(("parent", "translation", "rotation", "metadata"))
_ROTATIONS = {"wxyz": 4, "xyzw": 4, "rpy": 3}


def _floats(rows: list[Any], width: int) -> np.ndarray:
    """Rows of ``width`` numbers (never bools, never strings) as a float array, or refuse."""
    # The parse gives int, float, str, None, list or dict (true and false are refused there):
    # None, containers and most words fail here; the words float() reads (nan, inf,
    # infinity) are not finite, so they are refused below.
    out = np.array(rows, dtype=float)
    if out.shape != (len(rows), width) or not np.isfinite(out).all():
        raise _Refuse("not finite")
    return out


def fast_frames(text: str) -> tuple[FrameTree, str, list[str], list[str | None], Transform,
                                    list[dict[str, Any] | None]] | None:
    """The tree of ``text`` and what saving needs, or ``None`` to take the careful path.

    Returns ``(tree, angle_unit, names, parents, transforms, metadata)``.
    """
    was_enabled = gc.isenabled()
    gc.disable()  # millions of small objects, none of them cyclic: collecting is wasted time
    try:
        data = parse_subset(text)
        return None if data is None else _frames(data)
    except (_Refuse, FrameTreeError, TransformError, ValueError, TypeError):
        return None
    finally:
        if was_enabled:
            gc.enable()


def _frames(data: dict[str, Any]) -> tuple[FrameTree, str, list[str], list[str | None], Transform,
                                           list[dict[str, Any] | None]]:
    if not data.keys() <= {"frametree", "units", "frames"} or "frames" not in data:
        raise _Refuse("top-level keys")
    if type(data.get("frametree")) is not int or data["frametree"] != SCENE_VERSION:
        raise _Refuse("version")
    units = data.get("units", {})
    if type(units) is not dict or not units.keys() <= {"angle", "length"}:
        raise _Refuse("units")
    angle_unit = units.get("angle", "deg")
    length_unit = units.get("length", "m")
    if angle_unit not in ("deg", "rad") or type(length_unit) is not str or not length_unit:
        raise _Refuse("units")
    frames = data["frames"] or {}
    if type(frames) is not dict:
        raise _Refuse("frames")
    n = len(frames)
    names = list(frames)
    parents: list[str | None] = [None] * n
    metadata: list[dict[str, Any] | None] = [None] * n
    has_t: list[int] = []
    t_rows: list[Any] = []
    forms: dict[str, tuple[list[int], list[Any], list[Any]]] = {}
    for i, body in enumerate(frames.values()):
        if body is None:
            continue
        if type(body) is not dict or not body.keys() <= _FRAME_KEYS:
            raise _Refuse("frame keys")
        parent = body.get("parent")
        if parent is None:
            if len(body) > ("metadata" in body) + ("parent" in body):
                raise _Refuse("a root with a pose")
        elif type(parent) is not str:  # (empty names cannot be written in the subset)
            raise _Refuse("parent")
        parents[i] = parent
        if "metadata" in body:
            meta = body["metadata"]
            if meta is not None and type(meta) is not dict:
                raise _Refuse("metadata")
            metadata[i] = meta
        if "translation" in body:
            has_t.append(i)
            t_rows.append(body["translation"])
        if "rotation" in body:
            rotation = body["rotation"]
            if type(rotation) is not dict:
                raise _Refuse("rotation")
            if len(rotation) == 1:
                ((form, value),) = rotation.items()
                if form not in _ROTATIONS:
                    raise _Refuse("rotation form")
                extra = None
            elif len(rotation) == 2 and "axis" in rotation and "angle" in rotation:
                form, value, extra = "axis", rotation["axis"], rotation["angle"]
            else:
                raise _Refuse("rotation form")
            group = forms.setdefault(form, ([], [], []))
            group[0].append(i)
            group[1].append(value)
            group[2].append(extra)
    translations = np.zeros((n, 3))
    if has_t:
        translations[has_t] = _floats(t_rows, 3)
    dq = np.tile(np.array([1.0, 0, 0, 0, 0, 0, 0, 0]), (n, 1))
    moved = np.zeros(n, dtype=bool)
    moved[has_t] = True
    degrees = angle_unit == "deg"
    for form, (idx, values, extras) in forms.items():
        t = translations[idx]
        if form == "axis":
            angles = _floats([[a] for a in extras], 1)[:, 0]
            tf = Transform.from_axis_angle(_floats(values, 3), angles, degrees=degrees, translation=t)
        elif form == "rpy":
            tf = Transform.from_rpy(_floats(values, 3), degrees=degrees, translation=t)
        else:
            tf = Transform.from_quaternion(_floats(values, 4), order=form, translation=t)
        dq[idx] = tf._dq
        moved[idx] = False
    if moved.any():
        dq[moved] = Transform.from_translation(translations[moved])._dq
    transforms = Transform._wrap(dq)  # unit rows, each from a checking constructor
    tree = FrameTree.from_frames(names, parents, transforms, metadata=metadata, length_unit=length_unit)
    return tree, angle_unit, names, parents, transforms, metadata
