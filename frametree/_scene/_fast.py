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
2. turns the whole text into one JSON document and reads it with one ``json.loads``
   call: the lines are cut by one regular expression, the block structure is taken
   from the indentation in bulk (numpy; line by line only where the indentation is
   not the same at every depth), and the one-line values are checked and their words
   quoted in bulk (duplicate keys refused);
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

__all__ = ["KeyRow", "fast_frames", "key_rows", "parse_subset"]

_CONSTANTS = ("true", "True", "TRUE", "false", "False", "FALSE", "Null", "NULL")
_CONSTANT_KEYS = frozenset(_CONSTANTS + ("null",))
_CONSTANT = re.compile(r"(?<![\w./-])(?:true|True|TRUE|false|False|FALSE|Null|NULL)(?![\w./-])", re.ASCII)
# A 'key: value' line (value and comment optional), or a blank or comment-only line.
# Groups: indentation, key, the spaces after the colon, the value (with any spaces after it).
_LINES = re.compile(r"^(?:( *)([A-Za-z_/][\w./-]*):(?:([ ]+)([^#\n]*))?(?:[ ]+#[^\n]*)?| *(?:#[^\n]*)?)$",
                    re.MULTILINE | re.ASCII)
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
    """Turn the block structure into one flow document and read that with one ``json.loads``.

    Every line must match ``_LINES`` (one ``findall``); the indentation says where block
    mappings open and close (``_tails``). The one-line values are checked and their words
    quoted in bulk (``_quoted``), so no line can reach into another.
    """
    rows = _LINES.findall(text)
    if len(rows) != text.count("\n") + 1:
        raise _Refuse("not 'key: value' lines")
    keyed = [row for row in rows if row[1]]
    if not keyed:
        raise _Refuse("empty")
    del rows
    spaces, keys, gaps, raw = zip(*keyed)
    del keyed, gaps  # (every name let go as soon as it is used: big files hold millions of strings)
    if not _CONSTANT_KEYS.isdisjoint(keys):
        raise _Refuse("a key that is not a string")
    indents = np.fromiter(map(len, spaces), dtype=np.int64, count=len(spaces))
    del spaces
    # a value keeps spaces after it only before a comment after two spaces, or at a line's end
    values = [v.rstrip(" ") for v in raw] if "  #" in text or " \n" in text or text[-1:] == " " else raw
    del raw
    lengths = np.fromiter(map(len, values), dtype=np.int64, count=len(values))
    joined = "\n".join(values)
    del values
    values = _quoted(joined, lengths)
    del joined
    tails = _tails(indents, lengths > 0)
    doc = '{"' + "".join([k + '": ' + v + tail for k, v, tail in zip(keys, values, tails)])
    del keys, values, tails
    return json.loads(doc, object_pairs_hook=_pairs, parse_constant=_refuse_constant)


# What follows a key's value in the flow document: the braces that close, then the next key's quote.
_CLOSING = ["}" * k + ', "' for k in range(_MAX_DEPTH + 1)]
_NULL_CLOSING = ["null" + c for c in _CLOSING]


def _tails(indents: np.ndarray, valued: np.ndarray) -> list[str]:
    """For each key line (``indents``; ``valued``: it has a value), what follows the key's
    value in the flow document: ``{"`` if the next line is deeper (a block mapping opens),
    else ``null`` for a key without a value, then the braces of the blocks that close."""
    n = len(indents)
    levels, index = np.unique(indents, return_inverse=True)
    rank = index.reshape(-1)
    step = np.diff(rank)
    deeper = np.flatnonzero(step > 0)
    if rank[0] == 0 and (step[deeper] == 1).all() and rank.max() < _MAX_DEPTH:
        # every block at one depth is indented alike (the usual file): the depth is the rank
        if valued[deeper].any():
            raise _Refuse("a deeper line under a key with a value")
        closing = np.append(np.maximum(-step, 0), 0)
        tails = [(_CLOSING if v else _NULL_CLOSING)[c] for v, c in zip(valued.tolist(), closing.tolist())]
        depth_at_end = int(rank[-1]) + 1
    else:  # follow the open blocks' indentation line by line where it changes
        tails = [_CLOSING[0] if v else _NULL_CLOSING[0] for v in valued.tolist()]
        stack = [int(indents[0])]  # indentation of each open block mapping, the top level first
        deeper = []
        for i in (np.flatnonzero(indents[1:] != indents[:-1]) + 1).tolist():
            indent = int(indents[i])
            if indent > stack[-1]:  # line i opens the block mapping of the key above it
                if valued[i - 1]:
                    raise _Refuse("a deeper line under a key with a value")
                deeper.append(i - 1)
                stack.append(indent)
                if len(stack) > _MAX_DEPTH:
                    raise _Refuse("nested deeply")
            else:
                closed = 0
                while indent < stack[-1]:
                    stack.pop()
                    closed += 1
                    if not stack:
                        raise _Refuse("indentation")
                if indent != stack[-1]:
                    raise _Refuse("indentation")
                tails[i - 1] = (_CLOSING if valued[i - 1] else _NULL_CLOSING)[closed]
        depth_at_end = len(stack)
    for i in np.asarray(deeper).tolist():
        tails[i] = '{"'
    tails[n - 1] = tails[n - 1][:-3] + "}" * depth_at_end
    return tails


def _table(chars: str) -> np.ndarray:
    out = np.zeros(256, dtype=bool)
    out[[ord(c) for c in chars]] = True
    return out


_LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
_ALLOWED = _table(_LETTERS + "0123456789_./- :,[]{}\n")  # what values may hold ("\n" between them)
_WORD_START = _table(_LETTERS + "_/")
_IN_WORD = _table(_LETTERS + "0123456789_./-")
_OPEN, _CLOSE = _table("[{"), _table("]}")
_NOT_IN_WORD = _table("[]{} ,:")
_NULL = np.frombuffer(b"null", dtype=np.uint8)


def _quoted(joined: str, lengths: np.ndarray) -> list[str]:
    """The values joined by ``"\\n"`` in ``joined`` (of ``lengths``), their words quoted (JSON),
    refusing unless each is empty, one plain word or one flow collection in the subset.

    All over their joined text at once: only the characters of ``_ALLOWED``, a colon only
    before a space, no ``true``/``false``/``Null`` (YAML's spellings JSON does not share);
    the bracket depth never goes below zero nor past ``_MAX_DEPTH``, is zero at the end of
    every value, and comes back to zero once per collection (at its end); a word holds no
    bracket, space, comma or colon. A word is a run of word characters that starts with a
    letter, ``_`` or ``/`` (so numbers stay numbers), except ``null``.
    """
    if not joined.isascii() or (any(c in joined for c in _CONSTANTS) and _CONSTANT.search(joined)):
        raise _Refuse("outside the subset")
    b = np.frombuffer(joined.encode("ascii"), dtype=np.uint8)
    colons = np.flatnonzero(b == ord(":"))
    if not _ALLOWED[b].all() or (len(colons) and (colons[-1] + 1 == len(b) or (b[colons + 1] != ord(" ")).any())):
        raise _Refuse("outside the subset")
    del colons
    opens, closes = _OPEN[b], _CLOSE[b]
    # steps of one: a depth past the limit passes _MAX_DEPTH + 1 first, so int8 cannot wrap unseen
    depth = np.cumsum(opens.view(np.int8) - closes.view(np.int8), dtype=np.int8)
    ends = np.cumsum(lengths + 1) - 1  # just past each value
    starts = ends - lengths
    filled = lengths > 0
    starts, ends = starts[filled], ends[filled]
    collection = _OPEN[b[starts]]
    if len(starts) and (depth.min() < 0 or depth.max() > _MAX_DEPTH or depth[ends - 1].any()
                   or (_CLOSE[b[ends - 1]] != collection).any()
                   or int(np.count_nonzero(closes & (depth == 0))) != int(collection.sum())
                   or np.add.reduceat(_NOT_IN_WORD[b], starts, dtype=np.int64)[~collection].any()):
        raise _Refuse("not one value per line")
    del opens, closes, depth, collection
    inside = _IN_WORD[b]
    edge = np.flatnonzero(np.diff(np.concatenate([[False], inside, [False]]).view(np.int8)))
    first, after = edge[0::2], edge[1::2]  # each run of word characters: [first, after)
    word = _WORD_START[b[first]]
    maybe_null = np.flatnonzero(word & (after - first == 4))
    if len(maybe_null):
        k = first[maybe_null]
        word[maybe_null[(b[k[:, None] + np.arange(4)] == _NULL).all(axis=1)]] = False
    quotes = np.empty(2 * int(word.sum()), dtype=np.int64)
    quotes[0::2], quotes[1::2] = first[word], after[word]
    del first, after, word, edge, inside
    return str(memoryview(np.insert(b, quotes, ord('"'))), "ascii").split("\n")


#: A key line: (line number, indent, key, column where its value starts, the value's text or "").
KeyRow = tuple[int, int, str, int, str]


def key_rows(text: str) -> list[KeyRow]:
    """Every key line of ``text``, a text ``parse_subset`` reads (so every line matches ``_LINES``).

    What ``_layout`` needs to place the frames without a YAML parser.
    """
    return [(number, len(spaces), key, len(spaces) + len(key) + 1 + len(gap) if value.strip(" ") else -1,
             value.rstrip(" "))
            for number, (spaces, key, gap, value) in enumerate(_LINES.findall(text)) if key]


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
