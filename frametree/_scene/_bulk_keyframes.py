"""Moving frames' keyframes in bulk, with no YAML library and no pydantic: ``cut_blocks``
and ``read_motions``, for ``_bulk``'s column reader.

A keyframe is a flow mapping on one line of a block sequence, in the shapes frametree
saves and the docs write::

    keyframes:
      - {t: 0.0, translation: [0.0, 0.0, 0.0], rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}}
      - {t: 2, rotation: {axis: [0, 0, 1], angle: 90}, translation: [0, 0, 1]}

``t`` first, then ``translation`` and ``rotation`` (``wxyz``, ``xyzw``, ``rpy`` or
``axis`` and ``angle``), either, both in either order, or neither, one space after
each colon and comma (``_TEMPLATES``). Every keyframe of one frame has one shape.

``cut_blocks`` takes each such block out of the text, leaving ``keyframes: @k`` (``@``
is in no text it takes), so the rest is in ``_fast``'s subset; ``read_motions`` reads a
block at a time, in chunks of lines, with no object per keyframe: the numbers are the
text's runs of number characters (a JSON number's: digits, and ``-``, ``+``, ``.``,
``e``, ``E`` where a number may hold them), and what is left of every line must be its
shape's, with one run where the shape has a number (checked on the bytes, in numpy);
the runs are then read by one ``json.loads``, which refuses any run that is not one
JSON number (``01``, ``1.``, ``.5``, ``+1``: YAML and JSON might read them apart). Then
the keyframes become samples as the careful path makes them: its pose constructors
(``_convert``), its rule for turns of a half turn or more (``_turns``), checks of
increasing ``t``.

Anything else (another shape, a comment or a blank line among the keyframes, a
covariance, a joint's positions, a problem of any kind) raises ``Refuse``, and the
careful path reads the file and locates the problem as ``FILE:LINE:COLUMN``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence

import numpy as np

from .._transform import Transform
from ._convert import _FORMS, Motion
from ._fast import Refuse, _refuse_constant
from ._turns import Written, long_turns

__all__ = ["MARK", "cut_blocks", "read_motions"]

MARK = "@"  # in ``keyframes: @k``: the k-th block cut (refused anywhere but in a frame's keyframes)
_INTERPOLATIONS = ("linear", "sclerp", "step")
_CHUNK = 8192  # keyframe lines read at a time (bounds the memory a block's reading takes)
# A 'keyframes:' line (a comment after it allowed) and the block sequence under it, deeper.
_BLOCK = re.compile(r"keyframes:(?:[ ]+#[^\n]*)?[ ]*\n( +- )")
_NUMBER = re.compile(r"-?(?:0|[1-9][0-9]*)(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?")


#: A keyframe shape: (its ``_convert._FORMS`` key, how it writes its rotation: a ``Written``
#: kind, and where its numbers are: the translation's, the rotation's, the angle's, or ``None``).
Shape = tuple[str, str, "list[int] | None", "list[int] | None", "int | None"]


def _shapes() -> dict[str, Shape]:
    """Each keyframe shape, its numbers written ``#`` (``_NUMBER.sub``), and what it holds."""
    rotations = {"{wxyz: [#, #, #, #]}": ("rotation:wxyz", "", 4), "{xyzw: [#, #, #, #]}": ("rotation:xyzw", "", 4),
                 "{rpy: [#, #, #]}": ("rotation:rpy", "rpy", 3), "{axis: [#, #, #], angle: #}": ("rotation:axis_angle",
                                                                                               "axis", 3)}
    translation = "translation: [#, #, #]"
    out: dict[str, Shape] = {"{t: #}": ("identity", "none", None, None, None),
                             "{t: #, " + translation + "}": ("translation", "none", [1, 2, 3], None, None)}
    for rotation, (form, kind, width) in rotations.items():
        angle = 1 if kind == "axis" else 0
        r = "rotation: " + rotation
        out["{t: #, " + r + "}"] = (form, kind, None, list(range(1, 1 + width)), 1 + width if angle else None)
        out["{t: #, " + translation + ", " + r + "}"] = (form, kind, [1, 2, 3], list(range(4, 4 + width)),
                                                         4 + width if angle else None)
        out["{t: #, " + r + ", " + translation + "}"] = (form, kind, list(range(1 + width + angle, 4 + width + angle)),
                                                         list(range(1, 1 + width)), 1 + width if angle else None)
    return out


_TEMPLATES = _shapes()


def cut_blocks(text: str) -> tuple[str, list[str]]:
    """``text`` with every keyframe block cut out (its ``keyframes:`` line left as
    ``keyframes: @k``), and the blocks, each its lines of ``- {...}`` to the first other line."""
    if "keyframes:" not in text or "- " not in text:
        return text, []
    if MARK in text:
        raise Refuse("an '@' in a text with keyframes")
    pieces: list[str] = []
    blocks: list[str] = []
    done = at = 0
    while (at := text.find("keyframes:", at)) >= 0:
        start = text.rfind("\n", 0, at) + 1
        found = _BLOCK.match(text, at)
        at += 10
        if found is None or text[start:found.start()].strip(" ") or len(found.group(1)) - 2 < found.start() - start:
            continue  # (no block sequence under it, not a key at a line's start, or items less indented)
        item = re.compile("(?:" + re.escape(found.group(1)) + "[^\n]*(?:\n|$))*")
        run = item.match(text, found.start(1))
        end = run.end() if run else found.end()
        pieces += [text[done:start], text[start:found.start()], f"keyframes: {MARK}{len(blocks)}\n"]
        blocks.append(text[found.start(1):end])
        done = at = end
    pieces.append(text[done:])
    return "".join(pieces), blocks


_DIGIT = np.zeros(256, dtype=bool)
_DIGIT[np.frombuffer(b"0123456789", dtype=np.uint8)] = True
_SIGN_OR_POINT = np.zeros(256, dtype=bool)
_SIGN_OR_POINT[np.frombuffer(b"-+.", dtype=np.uint8)] = True
_EXPONENT = np.zeros(256, dtype=bool)
_EXPONENT[np.frombuffer(b"eE", dtype=np.uint8)] = True
_COMMA = ord(",")


def _number_chars(b: np.ndarray) -> np.ndarray:
    """Which bytes of ``b`` belong to a number: digits, a sign or point before a digit, an
    exponent's letter after one (so ``angle``'s ``e`` and a list item's ``-`` do not)."""
    digit = _DIGIT[b]
    out = digit.copy()
    out[:-1] |= _SIGN_OR_POINT[b[:-1]] & digit[1:]
    out[1:] |= _EXPONENT[b[1:]] & digit[:-1]
    return out


def _run_places(mask: np.ndarray) -> np.ndarray:
    """Where each run of ``mask`` starts, counted in the characters not in ``mask`` before it."""
    starts = np.flatnonzero(np.concatenate([mask[:1], mask[1:] & ~mask[:-1]]))
    return starts - np.cumsum(mask)[starts] + 1  # (the characters before, less those in runs)


def _numbers(lines: bytes, prefix: str, template: str) -> np.ndarray:
    """The numbers of ``lines`` (each ending in a line feed), each ``prefix`` then a keyframe
    of the shape ``template`` (``_TEMPLATES``), ``(N, numbers in the shape)``; or refuse."""
    line = np.frombuffer((prefix + template.replace("#", "0") + "\n").encode("ascii"), dtype=np.uint8)
    line_mask = _number_chars(line)
    skeleton = line[~line_mask]
    slots = np.zeros(len(skeleton), dtype=bool)  # after which of the skeleton's characters a number stands
    slots[_run_places(line_mask)] = True
    width = int(np.count_nonzero(slots))
    data = np.frombuffer(lines, dtype=np.uint8)
    ends = np.flatnonzero(data == ord("\n"))
    n = len(ends)
    out = np.empty((n, width))
    for lo in range(0, n, _CHUNK):
        hi = min(lo + _CHUNK, n)
        chunk = data[0 if lo == 0 else int(ends[lo - 1]) + 1:int(ends[hi - 1]) + 1]
        mask = _number_chars(chunk)
        rest = chunk[~mask]
        places = _run_places(mask)
        # every line's text but its numbers is the shape's, and its numbers stand where the shape's do
        if len(places) != (hi - lo) * width or len(rest) != (hi - lo) * len(skeleton) \
                or not (rest.reshape(hi - lo, -1) == skeleton).all() or not slots[places % len(skeleton)].all():
            raise Refuse("a keyframe of another shape")
        keep = mask.copy()
        keep[:-1] |= mask[1:]  # a number's characters, and the character before each
        numbers = chunk[keep]
        numbers[~mask[keep]] = _COMMA
        values = json.loads("[" + numbers.tobytes().decode("ascii").lstrip(",") + "]",
                            parse_constant=_refuse_constant)
        out[lo:hi] = np.array(values, dtype=float).reshape(hi - lo, width)
    if not np.isfinite(out).all():
        raise Refuse("not finite")
    return out


#: The keyframes of one shape in a block: (the shape, their places in the block, their numbers).
Group = tuple[Shape, np.ndarray, np.ndarray]


def _groups(blocks: list[str], k: int) -> list[Group]:
    """The keyframes of ``blocks[k]``, by shape: all of one shape (read in one go), else line
    by line. The block is let go of (``blocks[k] = ""``): they are most of a big file."""
    block, blocks[k] = blocks[k], ""
    block = block if block.endswith("\n") else block + "\n"
    first = block[:block.index("\n")]
    prefix = first[:first.index("- ") + 2]
    template = _NUMBER.sub("#", first[len(prefix):])
    if template not in _TEMPLATES:
        raise Refuse("a keyframe of another shape")
    data = block.encode("ascii")
    if not first.isascii():
        raise Refuse("a keyframe of another shape")
    try:
        numbers = _numbers(data, prefix, template)
        return [(_TEMPLATES[template], np.arange(len(numbers)), numbers)]
    except Refuse:  # keyframes of several shapes (or none of them)
        pass
    lines = block.split("\n")[:-1]
    by_shape: dict[str, list[int]] = {}
    for k, line in enumerate(lines):
        by_shape.setdefault(_NUMBER.sub("#", line[len(prefix):]) if line.startswith(prefix) else "", []).append(k)
    if not by_shape.keys() <= _TEMPLATES.keys():
        raise Refuse("a keyframe of another shape")
    return [(_TEMPLATES[template], np.array(rows),
             _numbers("".join(lines[k] + "\n" for k in rows).encode("ascii"), prefix, template))
            for template, rows in by_shape.items()]


def _motion(blocks: list[str], k: int, degrees: bool) -> tuple[Written, np.ndarray, Transform]:
    """The keyframes of ``blocks[k]`` as the careful path makes them: how they are written, their
    stamps and samples (each shape's by its constructor in ``_convert``, in the block's order)."""
    groups = _groups(blocks, k)
    n = sum(len(rows) for _, rows, _ in groups)
    stamps = np.empty(n)
    dq = np.empty((n, 8))
    kinds = [""] * n
    numbers3, angles = np.zeros((n, 3)), np.zeros(n)
    for (form, kind, translation, rotation, angle), rows, numbers in groups:
        stamps[rows] = numbers[:, 0]
        t = numbers[:, translation] if translation else np.zeros((len(rows), 3))
        args = [] if rotation is None else [numbers[:, rotation]]
        if angle is not None:
            args.append(numbers[:, angle])
        dq[rows] = _FORMS[form][1](t, degrees, *args)._dq
        if kind in ("axis", "rpy"):
            numbers3[rows] = args[0]
        if kind == "axis":
            angles[rows] = args[1]
        if len(groups) == 1:
            kinds = [kind] * n
        else:
            for k in rows.tolist():
                kinds[k] = kind
    if (np.diff(stamps) <= 0).any():
        raise Refuse("keyframes out of order, or at a time already used")
    return Written(kinds, numbers3, angles), stamps, Transform._wrap(dq)


def read_motions(frames: Sequence[int], values: Sequence[str], methods: Sequence[str | None],
                 blocks: list[str], degrees: bool) -> list[Motion]:
    """The motions of ``frames`` (indices), whose ``keyframes`` fields read ``values``
    (``@k``: the k-th of ``blocks``, emptied as it is read; or ``[]``) and whose
    ``interpolation`` is ``methods``."""
    used = [v[1:] for v in values if v != "[]"]
    if not all(v == "[]" or v[:1] == MARK for v in values) or sorted(used) != sorted(map(str, range(len(blocks)))):
        raise Refuse("keyframes of another kind")
    if any(m is not None and m not in _INTERPOLATIONS for m in methods):
        raise Refuse("an interpolation of another kind")
    moving: list[tuple[Written, np.ndarray, Transform, str]] = []
    for value, method in zip(values, methods):
        if value == "[]":
            moving.append((Written.uniform("none", np.zeros((0, 3))), np.zeros(0), Transform.identity(0),
                           method or "linear"))
        else:
            moving.append((*_motion(blocks, int(value[1:]), degrees), method or "linear"))
    turned, refused = long_turns(moving, degrees)
    if refused:
        raise Refuse("a long turn that cannot be honoured")
    return [(i, method, stamps, samples) for i, (_, _, _, method), (stamps, samples) in zip(frames, moving, turned)]
