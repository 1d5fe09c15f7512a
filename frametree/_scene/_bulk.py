"""Scene frames in bulk, with no YAML library and no pydantic: ``fast_frames``.

The moving frames' keyframe blocks are cut out first (``_bulk_keyframes.cut_blocks``:
one line per keyframe, ``- {t: ..., translation: [...], rotation: {...}}``), leaving
``keyframes: @k`` in their place. Two readers take the key lines of what is left, a text
in ``_fast``'s subset, the first that can:

1. column by column (``_from_columns``), for the shape big files have (frametree's own
   saves among them): a block ``frames:`` mapping, each frame's fields one a line at one
   indentation, ``parent`` a plain word, ``translation`` three numbers in a list,
   ``rotation`` one of ``{wxyz: [...]}``, ``{xyzw: [...]}``, ``{rpy: [...]}`` and
   ``{axis: [...], angle: a}`` on one line, and ``metadata`` anything in the subset.
   Each field is checked and read for all the frames at once (the numbers of a column
   by one ``json.loads``, the metadata as one document), with no dictionary per frame;
   ``keyframes`` (a cut block, or ``[]``) and ``interpolation`` too, the blocks read by
   ``_bulk_keyframes.read_motions``;
2. else the whole document (``_fast.document``), converted frame by frame
   (``_from_data``): flow-style frames, an ``angle`` before its ``axis``, and the like
   (never a text with keyframe blocks).

Both end in ``_build``: the transforms from the checking constructors, a form at a time,
then ``FrameTree.from_frames``. What neither takes, or anything that goes wrong (a zero
quaternion, a cycle, an unknown parent, bad metadata), gives ``None``, and the careful
path (``_load``) reads the file and locates every problem. The column reader takes only
texts that the whole-document reader reads the same way: the tests compare the two, and
both with the careful path.
"""

from __future__ import annotations

import gc
import json
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .._errors import FrameTreeError, TransformError
from .._graph import FrameTree
from .._transform import Transform
from ._fast import MAX_DEPTH, KeyLines, Refuse, document, indent_levels, key_lines, plain_words
from ._text import SCENE_VERSION

if TYPE_CHECKING:  # (keyframes' readers are imported with the first text that has keyframes)
    from ._convert import Motion

__all__ = ["Frames", "fast_frames"]


class Frames(NamedTuple):
    """What ``fast_frames`` gives: the tree and what saving needs (``_load.Loaded``'s fields)."""

    tree: FrameTree
    angle_unit: str
    names: list[str]
    parents: list[str | None]
    transforms: Transform
    metadata: list[dict[str, Any] | None]
    motions: list[Motion]  # the moving frames' samples, as the careful path makes them
    in_subset: bool  # the whole text is in ``_fast``'s subset (no keyframe blocks were cut)


#: The rotations of one form: (frame indices, their rows of numbers, their angles for ``axis``).
Forms = dict[str, tuple[np.ndarray, np.ndarray, np.ndarray | None]]

_FRAME_KEYS = frozenset(("parent", "translation", "rotation", "metadata"))
_ROTATIONS = {"wxyz": 4, "xyzw": 4, "rpy": 3}
_IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])


def fast_frames(text: str) -> Frames | None:
    """The tree of ``text`` and what saving needs, or ``None`` to take the careful path."""
    was_enabled = gc.isenabled()
    gc.disable()  # millions of small objects, none of them cyclic: collecting is wasted time
    try:
        if "keyframes:" in text:
            from ._bulk_keyframes import cut_blocks

            rest, blocks = cut_blocks(text)
        else:
            rest, blocks = text, []
        lines = key_lines(rest)
        try:
            return _from_columns(lines, blocks)
        except (Refuse, ValueError, TypeError, IndexError, OverflowError):
            if blocks:  # (only the column reader reads keyframes)
                raise
            return _from_data(document(*lines))
    except (Refuse, FrameTreeError, TransformError, ValueError, TypeError, IndexError, OverflowError,
            RecursionError):
        return None
    finally:
        if was_enabled:
            gc.enable()


def _header(data: dict[str, Any]) -> tuple[str, str]:
    """The angle and length units of a scene's data, refusing other top-level keys or versions."""
    if not data.keys() <= {"frametree", "units", "frames"} or "frames" not in data:
        raise Refuse("top-level keys")
    if type(data.get("frametree")) is not int or data["frametree"] != SCENE_VERSION:
        raise Refuse("version")
    units = data.get("units", {})
    if type(units) is not dict or not units.keys() <= {"angle", "length"}:
        raise Refuse("units")
    angle_unit = units.get("angle", "deg")
    length_unit = units.get("length", "m")
    if angle_unit not in ("deg", "rad") or type(length_unit) is not str or not length_unit:
        raise Refuse("units")
    return angle_unit, length_unit


def _floats(rows: list[Any], width: int) -> np.ndarray:
    """Rows of ``width`` numbers (never bools, never strings) as a float array, or refuse."""
    # The parse gives int, float, str, None, list or dict (true and false are refused there):
    # None, containers and most words fail here; the words float() reads (nan, inf,
    # infinity) are not finite, so they are refused below.
    out = np.array(rows, dtype=float)
    if out.shape != (len(rows), width) or not np.isfinite(out).all():
        raise Refuse("not finite")
    return out


def _build(names: list[str], parents: list[str | None], metadata: list[dict[str, Any] | None],
           units: tuple[str, str], translated: np.ndarray, translations: np.ndarray, forms: Forms,
           motions: list[Motion] | None = None, in_subset: bool = True) -> Frames:
    """The tree: frame ``i`` of ``names`` is moved by ``translations[j]`` where
    ``translated[j] == i``, and turned by the rotation ``forms`` give it; the frames of
    ``motions`` move, as the careful path makes them (``_load._build``)."""
    n = len(names)
    angle_unit, length_unit = units
    t_all = np.zeros((n, 3))
    t_all[translated] = translations
    dq = np.tile(_IDENTITY, (n, 1))
    moved = np.zeros(n, dtype=bool)
    moved[translated] = True
    degrees = angle_unit == "deg"
    for form, (idx, rows, angles) in forms.items():
        t = t_all[idx]
        if form == "axis":
            tf = Transform.from_axis_angle(rows, angles, degrees=degrees, translation=t)
        elif form == "rpy":
            tf = Transform.from_rpy(rows, degrees=degrees, translation=t)
        else:
            tf = Transform.from_quaternion(rows, order=form, translation=t)
        dq[idx] = tf._dq
        moved[idx] = False
    if moved.any():
        dq[moved] = Transform.from_translation(t_all[moved])._dq
    transforms = Transform._wrap(dq)  # unit rows, each from a checking constructor
    tree = FrameTree.from_frames(names, parents, transforms, metadata=metadata, length_unit=length_unit)
    for i, interpolation, stamps, samples in motions or ():
        tree.make_dynamic(names[i], interpolation=interpolation)
        tree.set_transform(names[i], samples, stamp=stamps)
    return Frames(tree, angle_unit, names, parents, transforms, metadata, motions or [], in_subset)


# ---------------------------------------------------------------- the whole document, frame by frame
def _from_data(data: Any) -> Frames:
    if type(data) is not dict:
        raise Refuse("not a mapping")
    units = _header(data)
    frames = {} if data["frames"] is None else data["frames"]
    if type(frames) is not dict:
        raise Refuse("frames")
    n = len(frames)
    names = list(frames)
    parents: list[str | None] = [None] * n
    metadata: list[dict[str, Any] | None] = [None] * n
    translated: list[int] = []
    t_rows: list[Any] = []
    found: dict[str, tuple[list[int], list[Any], list[Any]]] = {}
    for i, body in enumerate(frames.values()):
        if body is None:
            continue
        if type(body) is not dict or not body.keys() <= _FRAME_KEYS:
            raise Refuse("frame keys")
        parent = body.get("parent")
        if parent is None:
            if len(body) > ("metadata" in body) + ("parent" in body):
                raise Refuse("a root with a pose")
        elif type(parent) is not str:  # (empty names cannot be written in the subset)
            raise Refuse("parent")
        parents[i] = parent
        if "metadata" in body:
            meta = body["metadata"]
            if meta is not None and type(meta) is not dict:
                raise Refuse("metadata")
            metadata[i] = meta
        if "translation" in body:
            translated.append(i)
            t_rows.append(body["translation"])
        if "rotation" in body:
            rotation = body["rotation"]
            if type(rotation) is not dict:
                raise Refuse("rotation")
            if len(rotation) == 1:
                ((form, value),) = rotation.items()
                if form not in _ROTATIONS:
                    raise Refuse("rotation form")
                extra = None
            elif len(rotation) == 2 and "axis" in rotation and "angle" in rotation:
                form, value, extra = "axis", rotation["axis"], rotation["angle"]
            else:
                raise Refuse("rotation form")
            group = found.setdefault(form, ([], [], []))
            group[0].append(i)
            group[1].append(value)
            group[2].append(extra)
    forms: Forms = {form: (np.array(idx, dtype=np.int64), _floats(values, _ROTATIONS.get(form, 3)),
                           _floats([[a] for a in extras], 1)[:, 0] if form == "axis" else None)
                    for form, (idx, values, extras) in found.items()}
    translations = _floats(t_rows, 3) if t_rows else np.zeros((0, 3))
    return _build(names, parents, metadata, units, np.array(translated, dtype=np.int64), translations, forms)


# ---------------------------------------------------------------- column by column
_FIELDS = {"parent": 0, "translation": 1, "rotation": 2, "metadata": 3, "keyframes": 4, "interpolation": 5}
_PARENT, _TRANSLATION, _ROTATION, _METADATA, _KEYFRAMES, _INTERPOLATION = range(6)
_OTHER = len(_FIELDS)
#: A rotation's text up to where its list starts (and the form it is).
_ROTATION_STARTS = {"{wxyz: ": "wxyz", "{xyzw: ": "xyzw", "{rpy: [": "rpy", "{axis: ": "axis"}
_AXIS_ANGLE = "], angle: "
_NUMERIC = np.zeros(256, dtype=bool)
_NUMERIC[np.frombuffer(b"0123456789-+.eE, []", dtype=np.uint8)] = True  # (JSON takes + only in an exponent)


def _numbers(texts: list[str], width: int) -> np.ndarray:
    """Texts that are each one flow list of ``width`` numbers (``[1, -2.5, 3e-3]``), read
    as JSON reads them (which YAML 1.2 agrees with for such text), as a float array."""
    joined = ",".join(texts)
    lengths = np.fromiter(map(len, texts), dtype=np.int64, count=len(texts))
    if not joined.isascii() or not lengths.all():
        raise Refuse("not lists of numbers")
    b = np.frombuffer(joined.encode("ascii"), dtype=np.uint8)
    starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]])
    # one '[' and one ']' in each text, at its ends; nothing but numbers, commas and spaces
    if (not _NUMERIC[b].all() or joined.count("[") != len(texts) or joined.count("]") != len(texts)
            or (b[starts] != ord("[")).any() or (b[starts + lengths - 1] != ord("]")).any()):
        raise Refuse("not lists of numbers")
    return _floats(json.loads("[" + joined + "]"), width)


def _from_columns(lines: KeyLines, blocks: list[str] | None = None) -> Frames:
    """The frames of the common block shape (this module's docstring), a field at a time;
    ``blocks``: the keyframe blocks ``cut_blocks`` took out of the text (emptied as read)."""
    blocks = [] if blocks is None else blocks
    indents, keys, values = lines
    if indents[0] != 0 or len(indent_levels(indents)) > MAX_DEPTH:
        raise Refuse("the top level is indented, or nested deeply")
    top = np.flatnonzero(indents == 0).tolist()
    top_keys = [keys[i] for i in top]
    if top_keys.count("frames") != 1:
        raise Refuse("no single frames key")
    k = top_keys.index("frames")
    first = top[k] + 1  # the frames' block: lines first .. end - 1
    end = top[k + 1] if k + 1 < len(top) else len(keys)
    if values[first - 1] or end - first < 2:
        raise Refuse("frames in flow style, or none")
    block = indents[first:end]
    name_indent = int(block[0])
    if not (block > name_indent).any() or (block < name_indent).any():
        raise Refuse("not a block of frames with fields")
    field_indent = int(block[block > name_indent].min())
    is_name, is_field = block == name_indent, block == field_indent
    is_sub = block > field_indent
    if not (is_name | is_field | is_sub).all():
        raise Refuse("an indentation between a frame's and its fields'")
    frame_of = np.cumsum(is_name) - 1
    name_rows = (np.flatnonzero(is_name) + first).tolist()
    names = [keys[i] for i in name_rows]
    n = len(names)
    braced = [j for j, i in enumerate(name_rows) if values[i]]  # written 'name: {}', or in flow
    field_rows = np.flatnonzero(is_field) + first
    fields = field_rows.tolist()
    field_of = frame_of[field_rows - first]
    codes = np.array([_FIELDS.get(keys[i], _OTHER) for i in fields], dtype=np.int64)
    field_values = [values[i] for i in fields]
    if ((codes == _OTHER).any() or (np.bincount(field_of * len(_FIELDS) + codes, minlength=1) > 1).any()
            or any(values[name_rows[j]] != "{}" for j in braced)
            or np.bincount(field_of, minlength=n)[braced].any()):
        raise Refuse("a field of another kind, twice, or under a frame in flow style")
    empty = np.fromiter(map(len, field_values), dtype=np.int64, count=len(fields)) == 0
    sub_rows = np.flatnonzero(is_sub) + first
    if len(sub_rows):  # a block of metadata: under a 'metadata:' line with nothing after it
        above = sub_rows[np.concatenate([[True], np.diff(sub_rows) > 1])] - 1
        if not is_field[above - first].all() or any(keys[i] != "metadata" or values[i] for i in above.tolist()):
            raise Refuse("a block under a field other than metadata")
    if (empty & (codes != _METADATA)).any():
        raise Refuse("a field with no value")
    column = [np.flatnonzero(codes == c) for c in range(len(_FIELDS))]
    parents_of = np.full(n, None, dtype=object)
    parent_values = [field_values[j] for j in column[_PARENT].tolist()]
    if parent_values and not plain_words(parent_values):
        raise Refuse("a parent that is not a plain name")
    parents_of[field_of[column[_PARENT]]] = parent_values
    posed = np.zeros(n, dtype=bool)
    posed[field_of[column[_TRANSLATION]]] = posed[field_of[column[_ROTATION]]] = True
    moving = np.zeros(n, dtype=bool)
    moving[field_of[column[_KEYFRAMES]]] = True
    if ((posed | moving) & (parents_of == None)).any():  # noqa: E711 - elementwise, on objects
        raise Refuse("a root with a pose")
    if (posed & moving).any() or not moving[field_of[column[_INTERPOLATION]]].all():
        raise Refuse("keyframes beside a pose, or an interpolation without them")
    translations = _numbers([field_values[j] for j in column[_TRANSLATION].tolist()], 3) \
        if len(column[_TRANSLATION]) else np.zeros((0, 3))
    forms = _rotations(field_of[column[_ROTATION]], [field_values[j] for j in column[_ROTATION].tolist()])
    metadata = _metadata(lines, n, field_rows[column[_METADATA]], field_of[column[_METADATA]], sub_rows)
    header = np.concatenate([np.arange(first), np.arange(end, len(keys))]).tolist()
    units = _header(document(indents[header], [keys[i] for i in header], [values[i] for i in header]))
    motions = None
    if len(column[_KEYFRAMES]) or blocks:
        methods: list[str | None] = [None] * n
        for j in column[_INTERPOLATION].tolist():
            methods[int(field_of[j])] = field_values[j]
        frames = field_of[column[_KEYFRAMES]].tolist()
        from ._bulk_keyframes import read_motions

        motions = read_motions(frames, [field_values[j] for j in column[_KEYFRAMES].tolist()],
                               [methods[i] for i in frames], blocks, units[0] == "deg")
    return _build(names, parents_of.tolist(), metadata, units, field_of[column[_TRANSLATION]], translations, forms,
                  motions, in_subset=not blocks)


def _rotations(frames: np.ndarray, texts: list[str]) -> Forms:
    """The rotations ``texts`` of ``frames``, grouped by form, their numbers read in bulk."""
    found: dict[str, tuple[list[int], list[str]]] = {}
    for i, text in zip(frames.tolist(), texts):
        form = _ROTATION_STARTS.get(text[:7])
        if form is None or text[-1] != "}":
            raise Refuse("a rotation of another form")
        group = found.setdefault(form, ([], []))
        group[0].append(i)
        group[1].append(text[6 if form == "rpy" else 7:-1])
    forms: Forms = {}
    for form, (idx, lists) in found.items():
        angles = None
        if form == "axis":  # '[x, y, z], angle: a' → '[x, y, z]' and '[a]'
            cut = [text.partition(_AXIS_ANGLE) for text in lists]
            if not all(sep for _, sep, _ in cut):
                raise Refuse("an axis without its angle after it")
            lists = [axis + "]" for axis, _, _ in cut]
            angles = _numbers(["[" + angle + "]" for _, _, angle in cut], 1)[:, 0]
        forms[form] = (np.array(idx, dtype=np.int64), _numbers(lists, _ROTATIONS.get(form, 3)), angles)
    return forms


def _metadata(lines: KeyLines, n: int, rows: np.ndarray, frames: np.ndarray,
              sub_rows: np.ndarray) -> list[dict[str, Any] | None]:
    """The metadata of ``frames`` from their ``metadata`` lines ``rows`` and the block lines
    below them (among ``sub_rows``), read as one document keyed by frame index."""
    metadata: list[dict[str, Any] | None] = [None] * n
    if not len(rows):
        return metadata
    indents, keys, values = lines
    selected = np.sort(np.concatenate([rows, sub_rows])).tolist()
    key_of = dict(zip(rows.tolist(), map(str, frames.tolist())))
    data = document(indents[selected], [key_of.get(i) or keys[i] for i in selected], [values[i] for i in selected])
    for frame, meta in data.items():
        if meta is not None and type(meta) is not dict:
            raise Refuse("metadata")
        metadata[int(frame)] = meta
    return metadata
