"""Whole scenes against the fast readers: exactly what the careful path gives, or a refusal.

The readers under test are ``_bulk.fast_frames`` and the column reader alone
(``_bulk._from_columns``, which ``fast_frames`` tries first). The oracle is the careful path alone,
``load_text(text, "<t>", try_fast=False)`` (ruamel's YAML 1.2 and the pydantic models).
The rule, checked on every text here:

* the reader never raises;
* when it accepts, the careful path accepts too and gives the same names in order, the
  same parents, angle unit and length unit, bit-identical dual quaternions and equal
  metadata (types included: 1, 1.0 and True differ);
* when it refuses, ``frametree.loads_scene`` loads what the careful path loads, or raises
  ``SceneError`` (and nothing else) whose every problem has a line.
"""

from __future__ import annotations

import functools
import itertools
import random
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from quick import examples

import frametree
from frametree._scene._bulk import _from_columns, fast_frames
from frametree._scene._fast import Refuse, key_lines
from frametree._scene._load import load_text

from bench.scene import scene_text
from test_scene_fast import _same  # equal values of equal types, all the way down

Reader = Callable[[str], Any]


def column_frames(text: str) -> Any:
    """The column reader alone: what it reads, or ``None`` where it leaves the text to the
    whole-document reader (or, after an error, to the careful path), as ``fast_frames`` does."""
    try:
        return _from_columns(key_lines(text))
    except (Refuse, ValueError, TypeError, IndexError, OverflowError, RecursionError,
            frametree.FrameTreeError, frametree.TransformError):
        return None


@pytest.fixture(params=["fast_frames", "column_frames"], scope="module")
def reader(request: pytest.FixtureRequest) -> Reader:
    return fast_frames if request.param == "fast_frames" else column_frames


# ---------------------------------------------------------------- the rule
@functools.lru_cache(maxsize=4096)
def _careful(text: str) -> Any:
    """The careful path's ``Loaded``, or the ``SceneError`` it raised."""
    try:
        return load_text(text, "<t>", try_fast=False)
    except frametree.SceneError as exc:
        return exc


def _bits(dq: np.ndarray) -> bytes:
    return np.ascontiguousarray(dq, dtype=np.float64).tobytes()


def _assert_trees_agree(tree: frametree.FrameTree, want: frametree.FrameTree, text: str) -> None:
    names = list(want)
    assert list(tree) == names, text
    assert tree.length_unit == want.length_unit, text
    for name in names:
        assert tree.parent(name) == want.parent(name), (name, text)
        assert _bits(tree.transform(name)._dq) == _bits(want.transform(name)._dq), (name, text)
        assert _same(tree.metadata(name), want.metadata(name)), (name, text)


def _assert_same(got: Any, careful: Any, text: str) -> None:
    tree, angle_unit, names, parents, transforms, metadata = got[:6]
    assert names == careful.names, f"names differ on\n{text}"
    assert all(type(n) is str for n in names)
    assert parents == careful.parents, f"parents differ on\n{text}"
    assert angle_unit == careful.angle_unit, f"angle unit differs on\n{text}"
    assert transforms._dq.shape == careful.transforms._dq.shape, text
    assert _bits(transforms._dq) == _bits(careful.transforms._dq), (
        f"transforms differ on\n{text}\n{transforms._dq!r}\n{careful.transforms._dq!r}")
    assert _same(metadata, careful.metadata), f"metadata differs on\n{text}: {metadata!r} {careful.metadata!r}"
    _assert_trees_agree(tree, careful.tree, text)


def _rule(read: Reader, text: str) -> bool:
    """Check the rule for ``read`` on ``text``; True when it accepted."""
    try:
        got = read(text)
    except Exception as exc:  # noqa: BLE001 - the reader must never raise
        pytest.fail(f"{getattr(read, '__name__', read)} raised {exc!r} on\n{text!r}")
    careful = _careful(text)
    if got is not None:
        assert not isinstance(careful, frametree.SceneError), (
            f"accepted a text the careful path refuses:\n{text}\n{careful}")
        _assert_same(got, careful, text)
        return True
    try:
        tree = frametree.loads_scene(text, source="s.yaml")
    except frametree.SceneError as exc:
        assert isinstance(careful, frametree.SceneError), f"loads_scene refused what the careful path loads:\n{text}"
        assert exc.problems and all(p.line is not None for p in exc.problems), (text, exc.problems)
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"loads_scene raised {exc!r} (not a SceneError) on\n{text!r}")
    else:
        assert not isinstance(careful, frametree.SceneError), (
            f"loads_scene loaded a text the careful path refuses:\n{text}")
        _assert_trees_agree(tree, careful.tree, text)
    return False


def _accepts(read: Reader, text: str) -> None:
    assert _rule(read, text), f"expected {read.__name__} to read\n{text}"


def _valid(text: str) -> bool:
    return not isinstance(_careful(text), frametree.SceneError)


# ---------------------------------------------------------------- building scenes
HEAD = "frametree: 1\nframes:\n"
FIELDS = {
    "parent": "w",
    "translation": "[1, -2.5, 3e-2]",
    "rotation": "{axis: [0, 0, 1], angle: 30}",
    "metadata": "{mesh: meshes/a.obj, mass: 1.5}",
}


def _block(fields: list[tuple[str, str]], *, name: str = "a", frame: int = 2, field: int = 4,
           root: str = "w: {}") -> str:
    lines = [" " * frame + root, " " * frame + name + ":"]
    lines += [" " * field + f"{k}: {v}" if v else " " * field + f"{k}:" for k, v in fields]
    return HEAD + "\n".join(lines) + "\n"


@pytest.mark.parametrize("order", list(itertools.permutations(FIELDS)))
def test_every_field_order_is_read_exactly(reader: Reader, order: tuple[str, ...]) -> None:
    _accepts(reader, _block([(k, FIELDS[k]) for k in order]))


@pytest.mark.parametrize("kept", [c for r in range(4) for c in itertools.combinations(FIELDS, r)])
def test_missing_fields(reader: Reader, kept: tuple[str, ...]) -> None:
    text = _block([(k, FIELDS[k]) for k in kept]) if kept else HEAD + "  w: {}\n  a:\n"
    accepted = _rule(reader, text)
    if reader is fast_frames and _valid(text):
        assert accepted


BODIES = [
    # no body, {} bodies, flow bodies and block ones mixed
    HEAD + "  w:\n  a:\n    parent: w\n  b: {}\n  c: {parent: a, translation: [1, 2, 3]}\n  d:\n    parent: c\n",
    HEAD + "  w: {}\n  a: {parent: w}\n  b:\n    parent: a\n    rotation: {rpy: [1, 2, 3]}\n  c:\n",
    HEAD + "  w:\n  x:\n  y:\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n  b: {parent: a, rotation: {wxyz: [1, 0, 0, 0]}, translation: [0, 0, 1]}\n"
           "  c:\n    translation: [1, 2, 3]\n    parent: b\n  d: {}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation:\n",  # a field with no value (null)
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation:\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    metadata:\n",
    HEAD + "  w: {}\n  a:\n    parent:\n",
    HEAD + "  w: {metadata: {k: v}}\n  a:\n    parent: w\n",
    HEAD + "  w:\n    metadata: {k: v}\n  a:\n    parent: w\n",
    HEAD + "  w:\n    translation: [1, 2, 3]\n",  # a root with a pose
    HEAD + "  w:\n    rotation: {rpy: [0, 0, 0]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation: {axis: [0, 0, 1], angle: 30}\n    matrix: [[1, 0, 0, 0], "
           "[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    dual_quaternion: [1, 0, 0, 0, 0, 0, 0, 0]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    joint: {type: revolute, axis: [0, 0, 1]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    keyframes: [{t: 0, translation: [0, 0, 0]}, {t: 1, translation: [1, 0, 0]}]"
           "\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    interpolation: step\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotaton: {wxyz: [1, 0, 0, 0]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    Parent: w\n",
    HEAD + "  w: []\n  a:\n    parent: w\n",
    HEAD + "  w: 1\n  a:\n    parent: w\n",
    HEAD + "  w: x\n  a:\n    parent: w\n",
    HEAD + "  w: {}\n  a: {parent: w}\n    translation: [1, 2, 3]\n",  # block lines under a flow body
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1, 2, 3]\n  b: {parent: a}\n  c:\n      parent: b\n",
]


@pytest.mark.parametrize("text", BODIES)
def test_bodies_of_every_shape(reader: Reader, text: str) -> None:
    _rule(reader, text)


LAYOUT = [
    # fields at different indentations in different frames
    HEAD + "  w: {}\n  a:\n    parent: w\n  b:\n      parent: a\n      translation: [1, 2, 3]\n  c:\n   parent: b\n",
    HEAD + "  w: {}\n  a:\n   parent: w\n   translation: [1, 2, 3]\n  b:\n          parent: a\n",
    # frame names at 4 spaces, at 1, at 8
    "frametree: 1\nframes:\n    w: {}\n    a:\n        parent: w\n        translation: [1, 2, 3]\n",
    "frametree: 1\nframes:\n    w: {}\n    a:\n      parent: w\n      translation: [1, 2, 3]\n",
    "frametree: 1\nframes:\n w: {}\n a:\n  parent: w\n",
    "frametree: 1\nframes:\n        w: {}\n        a:\n          parent: w\n",
    # frame names at two indentations (a YAML error) and a frame name more indented after a body
    "frametree: 1\nframes:\n  w: {}\n    a:\n      parent: w\n",
    "frametree: 1\nframes:\n    w: {}\n  a:\n    parent: w\n",
    "frametree: 1\nframes:\n  w: {}\n  a:\n    parent: w\n   b:\n    parent: w\n",
    # a field line less (or more) indented than its siblings
    HEAD + "  w: {}\n  a:\n    parent: w\n   translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n     translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n      parent: w\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1, 2, 3]\n  rotation: {rpy: [1, 2, 3]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n  translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\ntranslation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n  parent: w\n",
    HEAD + "  w: {}\n  a:\nparent: w\n",
    # fields of a frame nested under a field
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation:\n      parent: w\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation:\n      wxyz: [1, 0, 0, 0]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation:\n      axis: [1, 0, 0]\n      angle: 90\n"
           "    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation:\n     axis: [1, 0, 0]\n      angle: 90\n",
    # tabs
    HEAD + "  w: {}\n  a:\n\tparent: w\n",
    HEAD + "  w: {}\n  a:\n    parent:\tw\n",
    HEAD + "  w: {}\n  a:\n    parent: w\t\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1,\t2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w  \t# c\n",
    HEAD + "\tw: {}\n",
]


@pytest.mark.parametrize("text", LAYOUT)
def test_indentation_and_tabs(reader: Reader, text: str) -> None:
    _rule(reader, text)


DUPLICATES = [
    HEAD + "  w: {}\n  a:\n    parent: w\n    parent: w\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1, 2, 3]\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    translation: [1, 2, 3]\n    parent: w\n    translation: [4, 5, 6]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    metadata: {k: 1}\n    rotation: {rpy: [1, 2, 3]}\n    metadata: {k: 1}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n  a:\n    parent: w\n",  # adjacent frames
    HEAD + "  w: {}\n  a:\n    parent: w\n  a: {parent: w}\n",
    HEAD + "  w: {}\n  a: {}\n  a:\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n" + "".join(f"  f{i}:\n    parent: w\n" for i in range(40))
    + "  a:\n    parent: w\n    translation: [1, 2, 3]\n",  # far apart
    HEAD + "  w: {}\n" + "".join(f"  f{i}:\n    parent: w\n" for i in range(40)) + "  w:\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation: {wxyz: [1, 0, 0, 0], wxyz: [1, 0, 0, 0]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation: {axis: [0, 0, 1], angle: 3, angle: 3}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation: {axis: [0, 0, 1], angle: 3, axis: [0, 0, 1]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    metadata: {k: 1, k: 2}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    metadata: {k: {j: 1, j: 1}}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    metadata:\n      k: 1\n      k: 1\n",
    "frametree: 1\nframetree: 1\nframes:\n  w: {}\n",
    "frametree: 1\nframes:\n  w: {}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {angle: rad}\nframes:\n  w: {}\nunits: {angle: rad}\n",
    "frametree: 1\nunits:\n  angle: rad\n  angle: deg\nframes:\n  w: {}\n",
]


@pytest.mark.parametrize("text", DUPLICATES)
def test_duplicate_keys_are_never_read_as_one(reader: Reader, text: str) -> None:
    assert not _rule(reader, text) or _valid(text)
    assert not _valid(text)  # YAML 1.2 (as ruamel reads it) refuses every duplicate key


NUMBERS = ["-0", "-0.0", "0", "0.0", "1e3", "1E+3", "1e+3", "1.5e-3", "1.5E-3", "010", "0o10", "0x1F", "1.",
           ".5", "-.5", "+1", "+1.5", "1_000", "1" + "0" * 399, "-1" + "0" * 399, "1" + "0" * 4999, "1e400",
           "-1e400", "1e-400", "nan", ".nan", ".NaN", "NaN", "inf", ".inf", "-.inf", ".Inf", "Infinity",
           "-Infinity", "0.1", "123456789012345678901234567890", "1e308", "2.2250738585072014e-308", "5e-324",
           "0.30000000000000004", "1.0000000000000002", "00", "0e0", "1e", "e1", "1.2.3", "-", "1,5", "true",
           "null", "~", "''", "'1'", '"1"', "0b11", "0o17", "1__0", "_1", "1_", "1e3_0", "--1", "1-", "1e-",
           "infinity", "iNF", "NAN", "\u0661", "\uff11", "\u0663.\u0665", "9007199254740993",
           "2.4703282292062328e-324", "0.1e-999999999", "1.0000000000000000000000000001"]
SPOTS = [
    "translation: [{n}, 2, 3]", "translation: [1, 2, {n}]",
    "rotation: {{wxyz: [{n}, 0.5, 0, 0]}}", "rotation: {{wxyz: [1, 0, 0, {n}]}}",
    "rotation: {{xyzw: [0, {n}, 0, 1]}}", "rotation: {{rpy: [{n}, 20, 30]}}", "rotation: {{rpy: [10, 20, {n}]}}",
    "rotation: {{axis: [{n}, 1, 0], angle: 30}}", "rotation: {{axis: [1, 0, 0], angle: {n}}}",
    "rotation: {{angle: {n}, axis: [0, 1, 1]}}", "metadata: {{k: {n}}}", "metadata: {{k: [{n}, {n}]}}",
]


@pytest.mark.parametrize("number", NUMBERS, ids=lambda n: n if len(n) < 40 else f"{n[:4]}..({len(n)} characters)")
def test_numbers_in_every_spelling_and_place(reader: Reader, number: str) -> None:
    for spot in SPOTS:
        for units in ("", "units: {angle: rad}\n"):
            text = f"frametree: 1\n{units}frames:\n  w: {{}}\n  a:\n    parent: w\n    {spot.format(n=number)}\n"
            _rule(reader, text)


def test_plain_number_spellings_are_read_by_the_fast_path() -> None:
    for number in ["-0", "-0.0", "0", "1e3", "1E3", "1.5e-3", "0.1", "5e-324", "123456789012345678901234567890"]:
        for spot in SPOTS[:2] + SPOTS[5:9]:
            _accepts(fast_frames, HEAD + "  w: {}\n  a:\n    parent: w\n    " + spot.format(n=number) + "\n")


BRACKETS = [
    "translation: [ 1, 2, 3 ]", "translation: [1,2,3]", "translation: [1 ,2 , 3]", "translation: [  1,  2,  3  ]",
    "translation: [1, 2, 3,]", "translation: [1, 2, 3, ]", "translation: [1, 2,, 3]", "translation: [,1, 2, 3]",
    "translation: [1, 2]", "translation: [1, 2, 3, 4]", "translation: []", "translation: [[1, 2, 3]]",
    "translation: {x: 1, y: 2, z: 3}", "translation: 1", "translation: [1 2 3]", "translation: [1, 2, 3]]",
    "translation: [1, 2, 3", "translation: [1, 2, 3] [4]", "translation: [1, 2, 3], 4",
    "rotation: { wxyz: [ 1, 0, 0, 0 ] }", "rotation: {wxyz: [1,0,0,0]}", "rotation: {wxyz:[1, 0, 0, 0]}",
    "rotation: {wxyz : [1, 0, 0, 0]}", "rotation: {wxyz: [1, 0, 0, 0],}", "rotation: {wxyz: [1, 0, 0]}",
    "rotation: {wxyz: [1, 0, 0, 0, 0]}", "rotation: {xyzw: [0, 0, 0]}", "rotation: {rpy: [1, 2]}",
    "rotation: {rpy: [1, 2, 3, 4]}", "rotation: {axis: [0, 1], angle: 3}", "rotation: {axis: [0, 0, 1], angle: [3]}",
    "rotation: {axis: [0, 0, 1],angle: 3}", "rotation: { axis: [0,0,1] , angle: 3 }", "rotation: {axis: [0, 0, 1]}",
    "rotation: {angle: 3}", "rotation: {}", "rotation: []", "rotation: wxyz", "rotation: [1, 0, 0, 0]",
]


@pytest.mark.parametrize("value", BRACKETS)
def test_spaces_commas_and_counts(reader: Reader, value: str) -> None:
    _rule(reader, HEAD + "  w: {}\n  a:\n    parent: w\n    " + value + "\n")


@pytest.mark.parametrize("parent", ["null", "Null", "NULL", "~", "", "true", "True", "false", "123", "1.5", "'w'",
                                    '"w"', "'a-b'", '"a.b"', "a-b", "a.b", "a/b", "_x", "/abs", "x_1.2-3/4", "[w]",
                                    "{w: 1}", "w w", "w #c", "w#c", "'null'", "-w", "-", "ww", "W", "on", "y"])
def test_parent_values(reader: Reader, parent: str) -> None:
    names = HEAD + "  w: {}\n  a-b: {}\n  a.b: {}\n  a/b: {}\n  _x: {}\n  /abs: {}\n  x_1.2-3/4: {}\n  '123': {}\n"
    names += "  'on': {}\n  'y': {}\n  'null': {}\n  '1.5': {}\n"
    text = names + "  c:\n    parent: " + parent + "\n    translation: [1, 2, 3]\n"
    _rule(reader, text)
    _rule(reader, text.replace("  c:\n    parent: " + parent + "\n", "  c:\n    translation: [1, 2, 3]\n    parent: "
                               + parent + "\n"))


ROTATIONS = [
    "{angle: 30, axis: [1, 2, 3]}", "{axis: [1, 2, 3], angle: 30}", "{axis: [1, 2, 3], angle: 30, extra: 1}",
    "{wxyz: [1, 2, 3, 4], xyzw: [1, 2, 3, 4]}", "{wxyz: [1, 2, 3, 4], angle: 3}", "{rpy: [1, 2, 3], axis: [1, 0, 0]}",
    "{wxyz: [0, 0, 0, 0]}", "{xyzw: [0, 0, 0, 0]}", "{wxyz: [0.0, -0.0, 0, -0]}", "{axis: [0, 0, 0], angle: 30}",
    "{axis: [0, 0, 0], angle: 0}", "{axis: [0.0, -0.0, 0], angle: 30}", "{wxyz: [1e-200, 0, 0, 0]}",
    "{wxyz: [1e-300, 1e-300, 0, 0]}", "{axis: [1e-300, 0, 0], angle: 10}", "{wxyz: [1e300, 1e300, 0, 0]}",
    "{axis: [1e300, 1e300, 0], angle: 10}", "{wxyz: [-1, 0, 0, 0]}", "{xyzw: [0, 0, 0, -1]}", "{rpy: [180, 90, -180]}",
    "{rpy: [0, 0, 0]}", "{axis: [0, 0, 1], angle: 360}", "{axis: [0, 0, 1], angle: -720}",
    "{axis: [0, 0, 1], angle: 0}",
    "{w: 1, x: 0, y: 0, z: 0}", "{x: 0, y: 0, z: 0, w: 1}", "{euler: [1, 2, 3], sequence: xyz}",
    "{sequence: ZYX, euler: [1, 2, 3]}", "{matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}", "{WXYZ: [1, 0, 0, 0]}",
    "{wxyz: [1, 0, 0, 0], wxyz2: 1}", "{quaternion: [1, 0, 0, 0]}", "{rpy: [1, 2, 3], units: rad}",
    "{wxyz: {w: 1}}", "{axis: {x: 1}, angle: 3}", "{wxyz: [1, 0, 0, 0]} # c", "{wxyz: [1, 0, 0, 0]}  # c",
    "{wxyz: [1, 0, 0, 0]}#c", "{wxyz: [1, 0, 0, 0] # c}", "{wxyz: [1, 0, #c\n 0, 0]}",
]


@pytest.mark.parametrize("rotation", ROTATIONS)
@pytest.mark.parametrize("units", ["", "units: {angle: rad}\n", "units:\n  angle: deg\n"])
def test_rotation_forms(reader: Reader, rotation: str, units: str) -> None:
    text = "frametree: 1\n" + units + "frames:\n  w: {}\n  a:\n    parent: w\n    translation: [1, 2, 3]\n"
    _rule(reader, text + "    rotation: " + rotation + "\n")
    _rule(reader, text.replace("    translation: [1, 2, 3]\n",
                               "    rotation: " + rotation + "\n    translation: [1, 2, 3]\n"))


def _deep(depth: int) -> str:
    return "{k: " * depth + "1" + "}" * depth


PLAIN_METADATA = [  # what the fast path reads
    "metadata: {mesh: a.obj, mass: 1.5, n: 2, tags: [x, y], none: null}", "metadata: {}", "metadata: null",
    "metadata:\n      mesh: a.obj\n      mass: 1.5",
    "metadata:\n      mesh: a.obj\n      nested:\n        deeper:\n          deepest: [1, 2]\n      after: 3",
]
METADATA = PLAIN_METADATA + [
    "metadata: {ok: true, no: False, e: 1E+3}", "metadata: ~", "metadata:", "metadata: []", "metadata: [1, 2]",
    "metadata: 1", "metadata: text", "metadata: {mass: .5}", "metadata: {mass: 1e400}", "metadata: {mass: .inf}",
    "metadata: {mass: nan}", "metadata: {on: yes, y: n}", "metadata: {1: a}", "metadata: {null: a}",
    "metadata: {when: 2001-12-14}", "metadata: {t: 12:30}", "metadata: {k: 'quoted # not a comment'}",
    "metadata: {k: a#b}", "metadata: {k: a #b}", "metadata: {k: [1, {x: [2, {y: z}]}]}",
    "metadata: " + _deep(30), "metadata: " + _deep(33), "metadata: " + _deep(99), "metadata: " + _deep(101),
    "metadata: {k: [[[[[[[[[[1]]]]]]]]]]}", "metadata: {a: 1, b: 2.0, c: -0, d: -0.0, e: 1e3, f: 010}",
    "metadata: {a: True, b: FALSE, c: Null, d: NULL}", "metadata: {mesh: /abs/p.obj, uri: http://x}",
    "metadata: {k: &a [1]}", "metadata: {k: !!str 1}",
    "metadata:\n      - 1\n      - 2",
    "metadata:\n      mesh: a.obj\n     mass: 1.5",
    "metadata:\n        mesh: a.obj\n      mass: 1.5",
    "metadata:\n      k:\n      j: {}",
]


@pytest.mark.parametrize("metadata", METADATA)
def test_metadata_in_every_shape(reader: Reader, metadata: str) -> None:
    before = HEAD + "  w: {}\n  a:\n    parent: w\n    " + metadata + "\n    translation: [1, 2, 3]\n  b: {parent: a}\n"
    after = HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1, 2, 3]\n    " + metadata + "\n  b: {parent: a}\n"
    for text in (before, after):
        _rule(reader, text)


def test_block_and_flow_metadata_are_read_by_the_fast_path() -> None:
    for metadata in PLAIN_METADATA:
        _accepts(fast_frames, HEAD + "  w: {}\n  a:\n    parent: w\n    " + metadata + "\n    translation: [1, 2, 3]\n")


BASE = ("frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  w: {}\n  a:\n    parent: w\n"
        "    translation: [1, 2, 3]\n    rotation: {axis: [0, 0, 1], angle: 30}\n    metadata: {k: v}\n"
        "  b:\n    rotation: {wxyz: [1, 2, 3, 4]}\n    parent: a\n")
TOP = [
    "frametree: 1\nunits:\n  angle: rad\n  length: mm\nframes:\n  w: {}\n  a:\n    parent: w\n"
    "    rotation: {rpy: [1, 2, 3]}\n",
    "frametree: 1\nunits: {length: mm, angle: rad}\nframes:\n  w: {}\n  a:\n    parent: w\n    rotation: {rpy: [1, 2, 3]}\n",
    "frames:\n  w: {}\n  a:\n    parent: w\n    rotation: {rpy: [1, 2, 3]}\nunits: {angle: rad}\nframetree: 1\n",
    "units: {angle: rad}\nframes:\n  w: {}\n  a:\n    parent: w\n    rotation: {rpy: [1, 2, 3]}\nframetree: 1\n",
    "frames:\n  w: {}\n  a:\n    parent: w\nframetree: 1\n",
    "frametree: 1\nunits:\n  angle: rad\nframes:\n  w: {}\n  a:\n    parent: w\n"
    "    rotation: {axis: [1, 0, 0], angle: 2}\n",
    "frametree: 1\nunits: {angle: grad}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {angle: degrees}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {angle: RAD}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {length: ''}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {length: 1}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {length: null}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {time: s}\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {}\nframes:\n  w: {}\n",
    "frametree: 1\nunits:\nframes:\n  w: {}\n",
    "frametree: 1\nunits: rad\nframes:\n  w: {}\n",
    "frametree: 1\nframes:\n", "frametree: 1\nframes: {}\n", "frametree: 1\nframes: null\n",
    "frametree: 1\nframes: ~\n", "frametree: 1\nframes: []\n",
    "frametree: 1\nframes: 0\n", "frametree: 1\nframes: -0\n", "frametree: 1\nframes: 0.0\n",
    "frametree: 1\nframes: ''\n", "frametree: 1\n", "frametree: 1\nframes:\nunits: {}\n",
    "frametree: 2\nframes:\n  w: {}\n", "frametree: 1.0\nframes:\n  w: {}\n", "frametree: '1'\nframes:\n  w: {}\n",
    "frametree: 01\nframes:\n  w: {}\n", "frametree: +1\nframes:\n  w: {}\n", "frametree: true\nframes:\n  w: {}\n",
    "frametree:\nframes:\n  w: {}\n", "frames:\n  w: {}\n", "frametree: 1\nframes:\n  w: {}\nextra: 1\n",
    "frametree: 1\nframes: {w: {}, a: {parent: w, translation: [1, 2, 3]}}\n",
    '{"frametree": 1, "frames": {"w": {}, "a": {"parent": "w", "translation": [1, 2, 3]}}}\n',
    "%YAML 1.2\n---\nframetree: 1\nframes:\n  w: {}\n", "---\nframetree: 1\nframes:\n  w: {}\n",
    "frametree: 1\nframes:\n  w: {}\n...\n", "frametree: 1\nframes:\n  w: {}\n---\nframetree: 1\n",
    "", "\n", "# only a comment\n", "[]\n", "frametree\n",
]


@pytest.mark.parametrize("text", TOP)
def test_top_level_shapes(reader: Reader, text: str) -> None:
    _rule(reader, text)


def test_top_level_orders_are_read_by_the_fast_path() -> None:
    for text in TOP[:6]:
        _accepts(fast_frames, text)


def _comments(text: str, rng: random.Random) -> str:
    """``text`` with comment lines at odd indentations and comments after values."""
    out = []
    for line in text.split("\n"):
        if line and line[-1] not in ":" and rng.random() < 0.5:
            line += rng.choice([" # c", "  # c", "   #c #d", " #", "  #: x, [y"])
        out.append(line)
        if rng.random() < 0.4:
            out.append(" " * rng.randrange(0, 9) + rng.choice(["# c", "#", "#x: 1", "# - a"]))
        if rng.random() < 0.2:
            out.append(rng.choice(["", " ", "    "]))
    return "\n".join(out)


BLOCK_BASE = BASE.replace("    metadata: {k: v}\n",
                          "    metadata:\n      k: v\n      n:\n        j: [1, 2]\n      m: 3\n")


@pytest.mark.parametrize("seed", range(16))
def test_comments_and_blank_lines_everywhere(reader: Reader, seed: int) -> None:
    rng = random.Random(seed)
    text = _comments(BASE if seed % 2 else BLOCK_BASE, rng)
    accepted = _rule(reader, text)
    assert _valid(text)
    if reader is fast_frames:
        assert accepted, text


COMMENTED = [
    BASE.replace("parent: w\n", "parent: w # c\n"), BASE.replace("parent: w\n", "parent: w  # c\n"),
    BASE.replace("parent: w\n", "parent: w#c\n"), BASE.replace("parent: w\n", "parent: w #c #d\n"),
    BASE.replace("[1, 2, 3]", "[1, 2, 3]#c"), BASE.replace("[1, 2, 3]", "[1, 2, #c\n 3]"),
    BASE.replace("{k: v}", "{k: v # c}"), BASE.replace("{k: v}", "{k: 'v # c'}"), BASE.replace("{k: v}", '{k: "v#c"}'),
    BASE.replace("    parent: a\n", "# c\n    parent: a\n"),
    BASE.replace("    parent: a\n", "      # c\n    parent: a\n"),
    BASE.replace("    parent: a\n", "#c\n\n \n    parent: a\n"), BASE.replace("  b:\n", "  b: # c\n"),
    BASE.replace("  b:\n", "  b:  #c\n"), BASE.replace("frames:\n", "frames: # c\n"), "# c\n" + BASE,
    BASE + "# end", BASE + "\n\n\n", BASE.replace("\n", "\n\n"), BASE.replace("\n", " \n"), BASE.replace("\n", "  \n"),
    BASE.replace("w: {}\n", "w: {}   \n"), BASE.rstrip("\n"), BASE.rstrip("\n") + " ", BASE.rstrip("\n") + "  # c",
    BASE.replace("\n", "\r\n"), BASE.replace("\n", "\r"), BASE.replace("\n", "\r\n", 3), "\ufeff" + BASE,
    "\ufeff" + BASE.replace("\n", "\r\n"), BASE.replace("w: {}", "w: {}\ufeff"), BASE.replace("k: v", "k: \u00e9"),
    BASE.replace("  b:", "  \u00e9:"), BASE.replace("  b:", "  b\u00a0:"), BASE.replace("k: v", "k: v\x00"),
    BASE.replace("{k: v}", "{k: v}\u2028"), BASE.replace("\n", "\n\x0c", 1),
]


@pytest.mark.parametrize("text", COMMENTED)
def test_comments_line_ends_and_odd_characters(reader: Reader, text: str) -> None:
    _rule(reader, text)


NAMES = ["parent", "translation", "rotation", "metadata", "frames", "units", "frametree", "angle", "axis", "wxyz",
         "my frame", "a:b", "a::b", "-a", "a#b", "a  ", "'quoted'", '"dq"', "'a: b'", "\u00e9t\u00e9", "x" * 256,
         "x" * 257, "1", "1.5", "true", "null", "~", "''", "? q", "[a]", "{a}", "&anchor a", "!tag a", "a\\b", "a\"b"]


@pytest.mark.parametrize("name", NAMES)
def test_frame_names_that_look_like_other_things(reader: Reader, name: str) -> None:
    """Frames named like fields or top-level keys, or spelt in ways only YAML reads."""
    text = HEAD + f"  w: {{}}\n  {name}:\n    parent: w\n    translation: [1, 2, 3]\n  b:\n    parent: {name}\n"
    _rule(reader, text)
    _rule(reader, HEAD + f"  {name}: {{}}\n  b:\n    translation: [1, 2, 3]\n    parent: {name}\n")
    _rule(reader, HEAD + f"  {name}:\n  {name[::-1]}:\n    parent: {name}\n")


def test_frames_named_like_fields_are_read_exactly(reader: Reader) -> None:
    text = (HEAD + "  parent: {}\n  translation:\n    parent: parent\n    translation: [1, 2, 3]\n"
            "  rotation:\n    rotation: {rpy: [1, 2, 3]}\n    parent: translation\n  metadata:\n"
            "    parent: rotation\n    metadata: {parent: x, translation: [1, 2, 3], rotation: {wxyz: [0, 0, 0, 0]}}\n")
    accepted = _rule(reader, text)
    assert accepted or reader is not fast_frames


SPELLINGS = [
    # keys spelt otherwise
    HEAD + "  w: {}\n  a:\n    parent : w\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    'parent': w\n    \"translation\": [1, 2, 3]\n",
    HEAD + "  w: {}\n  a  :\n    parent: w\n",
    HEAD + "  w: {}\n  ? a\n  : parent: w\n",
    HEAD + "  w: {}\n  a:\n    ? parent\n    : w\n",
    # values on the next line, plain scalars folded over lines, flow values over lines
    HEAD + "  w: {}\n  a:\n    parent:\n      w\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation:\n      [1, 2, 3]\n",
    HEAD + "  w: {}\n  w x: {}\n  a:\n    parent: w\n      x\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  w x: {}\n  a:\n    translation: [1, 2, 3]\n    parent: w\n     x\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1,\n      2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [1,\n  2, 3]\n",
    HEAD + "  w: {}\n  a: {parent: w,\n    translation: [1, 2, 3]}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    rotation: {axis: [0, 0, 1],\n               angle: 30}\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    metadata: {k: v,\n      j: [1,\n 2]}\n",
    # quoted values, anchors, aliases, merge keys, tags
    HEAD + "  w: {}\n  a:\n    parent: 'w'\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: \"w\"\n    metadata: {k: \"a\\tb\"}\n",
    HEAD + "  w: {}\n  a: &body\n    parent: w\n    translation: [1, 2, 3]\n  b: *body\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: &t [1, 2, 3]\n  b:\n    parent: a\n    translation: *t\n",
    HEAD + "  w: {}\n  a: &body\n    parent: w\n  b:\n    <<: *body\n    translation: [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: !!str w\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: !!seq [1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation: [!!float 1, 2, 3]\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation:\n      - 1\n      - 2\n      - 3\n",
    HEAD + "  w: {}\n  a:\n    parent: w\n    translation:\n    - 1\n    - 2\n    - 3\n",
    HEAD + "  w: {}\n  a:\n    parent: |\n      w\n",
    HEAD + "  w: {}\n  a:\n    parent: >-\n      w\n",
    # parents given before their frame, cycles, self-parents in block style
    HEAD + "  a:\n    parent: w\n    translation: [1, 2, 3]\n  w: {}\n",
    HEAD + "  b:\n    parent: a\n  a:\n    parent: w\n  w:\n",
    HEAD + "  w: {}\n  a:\n    parent: b\n  b:\n    parent: a\n",
    HEAD + "  w: {}\n  a:\n    parent: a\n",
    HEAD + "  w: {}\n  a:\n    parent: nowhere\n    translation: [1, 2, 3]\n",
    # frames at the top level, a body-less frames block with only comments
    "frametree: 1\nframes:\nw: {}\n",
    "frametree: 1\nframes:\n  # nothing yet\n",
    "frametree: 1\nframes:\n# nothing yet\nunits: {angle: rad}\n",
]


@pytest.mark.parametrize("text", SPELLINGS)
def test_other_spellings_of_the_same_scene(reader: Reader, text: str) -> None:
    _rule(reader, text)


# ---------------------------------------------------------------- random scenes
# A scene is drawn clean (every ingredient valid, so acceptance is exercised) about half of
# the time; else with one, two or a few mutations, at mutation points drawn up front (so a
# lone mutation is the one thing the readers meet, not hidden behind another).
_NAMES = ["w", "a", "b", "c", "arm", "a-b", "a.b", "a/b", "_x", "/abs", "x_1.2-3/4", "link_7", "L", "on", "y"]
_GOOD_NUMBERS = ["0", "1", "-1", "2.5", "-0.75", "0.125", "3", "12", "0.1"] * 4 + [
    "1e3", "1E+3", "1.5e-3", "-0", "-0.0", "123456789012345678901234567890", "-2.0000000001", "1E3", "5e-324"]
_BAD_NUMBERS = ["010", "1.", ".5", "+1", "1_000", "1" + "0" * 400, "-1" + "0" * 400, "1e400", "nan", ".nan",
                "inf", ".inf", "Infinity", "0x1F", "true", "null", "a", "''"]


class _Mutations:
    """Which of the mutation points met while drawing one scene go wrong."""

    def __init__(self, at: set[int]) -> None:
        self.at, self.seen = at, 0


def _wrong(draw: st.DrawFn, bad: _Mutations) -> bool:
    bad.seen += 1
    return bad.seen in bad.at


@st.composite
def _number(draw: st.DrawFn, bad: _Mutations, nonzero: bool = False) -> str:
    if _wrong(draw, bad):
        return draw(st.sampled_from(_BAD_NUMBERS))
    pool = [n for n in _GOOD_NUMBERS if float(n) != 0] if nonzero else _GOOD_NUMBERS
    return draw(st.sampled_from(pool))


@st.composite
def _vector(draw: st.DrawFn, size: int, bad: _Mutations, nonzero_first: bool = False) -> str:
    count = draw(st.sampled_from([size - 1, size + 1, 0])) if _wrong(draw, bad) else size
    items = [draw(_number(bad, nonzero=nonzero_first and i == 0)) for i in range(count)]
    sep = draw(st.sampled_from([", ", ", ", ", ", ",", " , ", ",  "]))
    inner = sep.join(items) + draw(st.sampled_from([""] * 12 + [",", " "]))
    pad = draw(st.sampled_from(["", "", "", " "]))
    return "[" + pad + inner + pad + "]"


@st.composite
def _rotation(draw: st.DrawFn, bad: _Mutations) -> str:
    form = draw(st.sampled_from(["wxyz", "xyzw", "rpy", "axis", "angle-first"]))
    if form in ("wxyz", "xyzw"):
        items = [f"{form}: {draw(_vector(4, bad, nonzero_first=True))}"]
    elif form == "rpy":
        items = [f"rpy: {draw(_vector(3, bad))}"]
    else:
        items = [f"axis: {draw(_vector(3, bad, nonzero_first=True))}", f"angle: {draw(_number(bad))}"]
        if form == "angle-first":
            items.reverse()
    if _wrong(draw, bad):
        items.append(draw(st.sampled_from(["extra: 1", "rpy: [0, 0, 0]", items[0], "wxyz: [0, 0, 0, 0]"])))
    pad = draw(st.sampled_from(["", "", "", " "]))
    return "{" + pad + ", ".join(items) + pad + "}"


@st.composite
def _metadata(draw: st.DrawFn, indent: int, bad: _Mutations) -> str | list[str]:
    if _wrong(draw, bad):
        return draw(st.sampled_from(["[1, 2]", "1", "text", "{mass: .inf}", "{k: 1, k: 2}", _deep(101),
                                     "{mass: 1" + "0" * 400 + "}"]))
    kind = draw(st.integers(0, 9))
    if kind <= 4:
        keys = draw(st.lists(st.sampled_from(["mesh", "mass", "tags", "k", "on", "n", "ok"]), max_size=3, unique=True))
        values = {"mesh": "meshes/a-1.obj", "mass": draw(_number(bad)), "tags": "[x, y, 2]", "k": "{j: [1, {l: m}]}",
                  "on": "yes", "n": "null", "ok": "true"}
        return "{" + ", ".join(f"{k}: {values[k]}" for k in keys) + "}"
    if kind == 5:
        return draw(st.sampled_from(["null", "~", "", "{}"]))
    if kind == 6:
        return _deep(draw(st.sampled_from([1, 5, 31, 40])))
    step = draw(st.sampled_from([2, 2, 1, 3]))
    lines = [" " * (indent + step) + "mesh: a.obj", " " * (indent + step) + f"mass: {draw(_number(bad))}"]
    if kind == 9:
        lines += [" " * (indent + step) + "nested:", " " * (indent + 2 * step) + "deep: [1, 2]"]
    return lines


@st.composite
def _frame(draw: st.DrawFn, name: str, earlier: list[str], frame_indent: int, bad: _Mutations) -> list[str]:
    """The lines of one frame: its fields in any order, block style mostly, else flow or empty."""
    fields: list[tuple[str, str | list[str]]] = []
    if earlier:
        parent = draw(st.sampled_from(earlier))
        if _wrong(draw, bad):
            parent = draw(st.sampled_from(["nowhere", "null", "~", "", "true", "123", "'w'", name, "[w]"]))
        fields.append(("parent", parent))
        if draw(st.booleans()):
            fields.append(("translation", draw(_vector(3, bad))))
        if draw(st.integers(0, 3)):
            fields.append(("rotation", draw(_rotation(bad))))
    elif _wrong(draw, bad):
        fields.append(("translation", draw(_vector(3, bad))))  # a root with a pose
    field_indent = frame_indent + draw(st.sampled_from([2, 2, 2, 2, 1, 3, 4]))
    if draw(st.integers(0, 3)) == 0:
        fields.append(("metadata", draw(_metadata(field_indent, bad))))
    if fields and _wrong(draw, bad):
        fields.append(draw(st.sampled_from(fields)))  # a duplicate field
    fields = draw(st.permutations(fields))
    style = draw(st.sampled_from(["block"] * 6 + ["flow", "empty"]))
    if any(isinstance(v, list) for _, v in fields):
        style = "block"
    head = " " * frame_indent + name + ":"
    if style == "empty" or not fields:
        return [head + draw(st.sampled_from(["", " {}", "", " {}", " null", " ~"]))]
    if style == "flow":
        return [head + " {" + ", ".join(f"{k}: {v}" for k, v in fields) + "}"]
    lines = [head]
    for k, v in fields:
        indent = field_indent + (draw(st.sampled_from([-1, 1, -2, -field_indent])) if _wrong(draw, bad) else 0)
        if isinstance(v, list):
            lines.append(" " * indent + k + ":")
            lines += v
        else:
            lines.append(" " * indent + k + (": " + v if v else ":"))
    return lines


@st.composite
def _scenes(draw: st.DrawFn) -> str:
    bad = _Mutations(draw(st.sets(st.integers(1, 60), max_size=draw(st.sampled_from([0, 0, 0, 1, 1, 2, 3, 6])))))
    frame_indent = draw(st.sampled_from([2, 2, 2, 4, 1, 3]))
    count = draw(st.integers(1, 7))
    names = draw(st.lists(st.sampled_from(_NAMES), min_size=count, max_size=count, unique=True))
    if _wrong(draw, bad):
        names.insert(draw(st.integers(1, count)), draw(st.sampled_from(names)))  # a duplicate frame
    units = draw(st.sampled_from(["", "", "units: {angle: rad}", "units: {angle: deg, length: mm}",
                                  "units:\n  angle: rad\n  length: cm", "units: {}", "units:\n  length: m"]))
    if _wrong(draw, bad):
        units = draw(st.sampled_from(["units: {angle: grad}", "units: {length: 1}", "units: rad", "units: []"]))
    version = draw(st.sampled_from(["2", "1.0", "'1'", "01"])) if _wrong(draw, bad) else "1"
    lines: list[str] = []
    for i, name in enumerate(names):
        lines += draw(_frame(name, names[:i], frame_indent, bad))
    blocks = ["frametree: " + version, "frames:\n" + "\n".join(lines)] + ([units] if units else [])
    blocks = draw(st.permutations(blocks)) if draw(st.integers(0, 4)) == 0 else [blocks[0], *blocks[2:], blocks[1]]
    out = []
    for line in "\n".join(blocks).split("\n"):  # comments, blank lines, trailing spaces
        roll = draw(st.integers(0, 39))
        if roll == 0 and not line.endswith(":"):
            line += draw(st.sampled_from([" # c", "  # c", " #c: [x"]))
        elif roll == 1:
            line += draw(st.sampled_from([" ", "  "]))
        out.append(line)
        roll = draw(st.integers(0, 29))
        if roll == 0:
            out.append(" " * draw(st.integers(0, 8)) + "# note")
        elif roll == 1:
            out.append("")
    text = "\n".join(out) + draw(st.sampled_from(["\n"] * 12 + ["", "\n\n", "  "]))
    ending = draw(st.integers(0, 29))
    if ending == 0:
        text = text.replace("\n", "\r\n")
    elif ending == 1:
        text = "\ufeff" + text
    elif _wrong(draw, bad):
        text = text.replace(" " * frame_indent, "\t", 1)
    return text


@settings(max_examples=examples(1500), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_scenes())
def test_random_scenes_obey_the_rule(text: str) -> None:
    for read in (fast_frames, column_frames):
        _rule(read, text)


def test_shuffled_commented_small_scenes(reader: Reader) -> None:
    """Bench scenes with their fields shuffled, indented variously and commented."""
    rngs = [random.Random(s) for s in range(60)]
    accepted = sum(_rule(reader, _comments(_shuffled(scene_text(12, seed=s), r, vary=True), r))
                   for s, r in enumerate(rngs))
    assert accepted == 60 or reader is not fast_frames


# ---------------------------------------------------------------- a big scene
def _shuffled(text: str, rng: random.Random, *, vary: bool) -> str:
    """``text`` (``bench.scene.scene_text``) with the field lines of each frame shuffled and,
    if ``vary``, each frame's fields at its own indentation."""
    lines = text.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        out.append(line)
        i += 1
        if line.startswith("  ") and not line.startswith("   ") and line.endswith(":"):
            body = []
            while i < len(lines) and lines[i].startswith("    "):
                body.append(lines[i].strip())
                i += 1
            rng.shuffle(body)
            indent = " " * (rng.choice([3, 4, 4, 5, 6, 8]) if vary else 4)
            out += [indent + b for b in body]
    return "\n".join(out)


@pytest.mark.parametrize("vary", [False, True])
def test_a_big_shuffled_scene_loads_exactly(reader: Reader, vary: bool) -> None:
    text = _shuffled(scene_text(300), random.Random(14), vary=vary)
    assert text != scene_text(300)
    if reader is fast_frames or not vary:
        _accepts(reader, text)
    else:
        _rule(reader, text)


def test_the_bench_scene_loads_exactly(reader: Reader) -> None:
    _accepts(reader, scene_text(300))
    _accepts(reader, scene_text(300).replace("  ", "    "))  # frame names at 4 spaces, fields at 8
