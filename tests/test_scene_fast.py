"""The fast path (``_scene._fast``) against the careful path: the same data, or a refusal.

The oracle is ruamel.yaml's safe loader (YAML 1.2), which the careful path uses, with
py-yaml12 (YAML 1.2's grammar), and the careful path itself (``load_text(...,
try_fast=False)``) for whole scenes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from quick import examples
from ruamel.yaml import YAML
import yaml12

import frametree
from frametree._scene._bulk import Frames, _from_columns, _from_data, fast_frames
from frametree._scene._fast import Refuse, key_lines, parse_subset
from frametree._scene._load import load_text

from bench.scene import scene_text


def _ruamel(text: str) -> tuple[bool, object]:
    try:
        return True, YAML(typ="safe", pure=False).load(text)
    except Exception:  # noqa: BLE001 - any refusal of ruamel's
        return False, None


def _same(a: object, b: object) -> bool:
    """Equal values of equal types, all the way down (1 and 1.0 and True differ)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


def _check(text: str) -> bool:
    """The fast parse agrees with ruamel or refuses; True when it accepted."""
    got = parse_subset(text)
    if got is None:
        return False
    ok, want = _ruamel(text)
    assert ok, f"fast path accepted text ruamel refuses:\n{text}"
    yaml12.parse_yaml(text)  # and YAML 1.2 reads it (py-yaml12 raises ValueError if not)
    assert _same(got, want), f"fast path read\n{text}\nas {got!r}, ruamel as {want!r}"
    return True


TRICKY = [
    "a: on\nb: yes\nc: no\nd: off\ne: y\nf: n\n",
    "a: 010\n", "a: 0o10\n", "a: 0x1F\n", "a: 1e3\n", "a: 1E3\n", "a: 1.5e-3\n", "a: -0\n", "a: +1\n",
    "a: .5\n", "a: 1.\n", "a: 1_000\n", "a: .inf\n", "a: -.inf\n", "a: .nan\n", "a: nan\n", "a: inf\n",
    "a: Infinity\n", "a: -Infinity\n", "a: [-Infinity]\n", "a: [NaN]\n", "a: 1e999\n", "a: [1e400]\n",
    "a: null\n", "a: Null\n", "a: NULL\n", "a: ~\n", "a:\n", "a: true\n", "a: True\n", "a: false\n",
    "null: 1\n", "Null: 1\n", "true: 1\n", "1: a\n", "a: 2001-12-14\n", "a: 12:30\n", "a: 1:2\n",
    "a: b: c\n", "a: {b: 1, b: 2}\n", "a: 1\na: 2\n", "a: [1, 2,]\n", "a: [1,2]\n", "a: {b:1}\n",
    "a: [1\nb: 2]\n", "a: [1\nb: 2], 3\n", "a: [1], [2]\n", "a: {b: 1}, c: 2\n", "a: x, y\n",
    "a: a b\n", "a: 'q'\n", 'a: "q"\n', "a: &x 1\nb: *x\n", "a: !!str 1\n", "a: |\n  x\n",
    "a:\n  - 1\n  - 2\n", "---\na: 1\n", "a: 1\n...\n", "%YAML 1.1\n---\na: yes\n", "a:\tb\n",
    "a: 1\r\nb: 2\r\n", "a: 1 # c\nb: 2#c\n", "# only\n", "", "a: [a#b]\n", "a: b #c\n",
    "a:\n  b: 1\n c: 2\n", "a:\n    b: 1\n  c: 2\n", "  a: 1\n  b: 2\n", "  a: 1\nb: 2\n",
    "a:\n  b:\n    c: [1, {d: [2, 3]}]\n  e: -1.25\n", "a: [[[[1]]]]\n", "a: {}\nb: []\n",
    "a: /abs/path.obj\nb: meshes/x-1.obj\n", "a: -a\n", "a: [-a]\n", "a: a-\n", "a: _x\n", "a: e5\n",
    "a: 1a\n", "a: [1a]\n", "a: 00\n", "a: -\n", "a: [a, null, 1]\n", "a: <<\n", "<<: {b: 1}\n",
    "a: " + "[" * 40 + "]" * 40 + "\n", "x" * 300 + ": 1\n", "a: {b: [1, 2], c: {d: e}}\n",
    "a: 1e+3\n", "a: [1E+2, -2e+0, 0e+0]\n", "a: c++\n", "a: 1+2\n", "a: [+1]\n", "a: {b: +1}\n", "a: e+3\n",
]


@pytest.mark.parametrize("text", TRICKY)
def test_tricky_documents_match_ruamel_or_are_refused(text: str) -> None:
    _check(text)


def test_the_subset_is_read_at_all() -> None:
    accepted = sum(_check(t) for t in TRICKY)
    assert accepted >= 20  # the checks above are not vacuous
    assert parse_subset("a: 1e3\nb: on\nc: 010\n") is None or parse_subset("a: 1e3\nb: on\n") == {"a": 1000.0,
                                                                                                  "b": "on"}
    assert parse_subset("a: 1e3\nb: on\n") == {"a": 1000.0, "b": "on"}


@pytest.mark.parametrize("text", [
    "a:\n  b: 1\nc:\n  d:\n    e: [1, {f: g}]\n  h: 2\ni: 3\n",  # one indentation per depth
    "a:\n    b: 1\nc:\n  d: 2\n",  # depth 1 at two indentations: followed line by line
    "  a:\n      b: 1\n  c:\n    d:\n       e: x\n    f: 2  # c\n",
    "a:\n  b:\nc: {d: [1, 2], e: {}}\nf:\n",  # keys with nothing below them are null
])
def test_the_block_structure_is_read_as_ruamel_reads_it(text: str) -> None:
    assert _check(text), "expected the fast path to read this text"


_ATOMS = st.sampled_from(["0", "1", "-1", "010", "1e3", "1.5", ".5", "+1", "0x1F", "1_0", "-0", "1.",
                          "on", "yes", "no", "y", "null", "Null", "~", "true", "True", "nan", ".inf",
                          "a", "b", "a-b", "a.b", "/x", "_", "a b", "'a'", '"a"', "", "-", "1:2", "a:b",
                          "#", " #c", "&x", "*x", "!t", "[]", "{}", "Infinity"])
_KEYS = st.sampled_from(["a", "b", "c", "a", "1", "null", "on", "x-y", "k.l", "<<", "a b", "true"])
_SEP = st.sampled_from([", ", ",", " ,", ": ", ":", " "])


def _flow(draw: st.DrawFn, depth: int) -> str:
    kind = draw(st.integers(0, 2 if depth < 3 else 0))
    if kind == 0:
        return draw(_ATOMS)
    items = [(_flow(draw, depth + 1) if kind == 1 else draw(_KEYS) + draw(_SEP) + _flow(draw, depth + 1))
             for _ in range(draw(st.integers(0, 3)))]
    sep = draw(_SEP)
    return ("[" if kind == 1 else "{") + sep.join(items) + ("]" if kind == 1 else "}")


@st.composite
def _documents(draw: st.DrawFn) -> str:
    lines = []
    for _ in range(draw(st.integers(1, 8))):
        indent = " " * draw(st.sampled_from([0, 0, 2, 2, 4, 1, 3]))
        value = draw(st.one_of(st.just(""), st.builds(lambda: None).map(lambda _: ""), st.just(None)))
        value = _flow(draw, 0) if value is None else value
        lines.append(f"{indent}{draw(_KEYS)}:{' ' if value else ''}{value}{draw(st.sampled_from(['', ' # c', '  ']))}")
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "\n\n"]))


@settings(max_examples=examples(3000), deadline=None)
@given(_documents())
def test_random_documents_match_ruamel_or_are_refused(text: str) -> None:
    _check(text)


def _same_load(text: str) -> None:
    fast = fast_frames(text)
    assert fast is not None, "expected the fast path to read this scene"
    tree, angle_unit, names, parents, transforms, metadata = fast[:6]
    careful = load_text(text, "<t>", try_fast=False)
    assert names == careful.names and parents == careful.parents and angle_unit == careful.angle_unit
    np.testing.assert_array_equal(transforms._dq, careful.transforms._dq)
    assert metadata == careful.metadata
    assert tree.length_unit == careful.tree.length_unit
    for name in names:
        assert tree.metadata(name) == careful.tree.metadata(name)
    np.testing.assert_array_equal(tree.pose(names[-1], relative_to=names[0])._dq,
                                  careful.tree.pose(names[-1], relative_to=names[0])._dq)


@pytest.mark.parametrize("n", [1, 2, 7, 300])
def test_bench_scenes_load_exactly_as_the_careful_path(n: int) -> None:
    _same_load(scene_text(n))


def test_seed_file_and_forms_load_exactly_as_the_careful_path() -> None:
    with open("scenes/prop_in_container.yaml") as f:
        _same_load(f.read())
    _same_load("frametree: 1\nunits:\n  angle: rad\nframes:\n  w:\n  a: {parent: w, rotation: {xyzw: [0, 0, 1, 1]}}\n"
               "  b:\n    parent: a\n    rotation:\n      axis: [1, 1, 0]\n      angle: 2\n"
               "    translation: [1, 2e3, -3]\n  c: {parent: b, metadata: {k: [1, {x: y}], n: null}}\n"
               "  d: {parent: c, rotation: {rpy: [1, 2, 3]}}\n  e: {parent: w, metadata: null}\n")


@pytest.mark.parametrize("text", [
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, rotation: {wxyz: [0, 0, 0, 0]}}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: x}\n",
    "frametree: 1\nframes:\n  a: {parent: b}\n  b: {parent: a}\n",
    "frametree: 1\nframes:\n  w: {translation: [1, 2, 3]}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, translation: [1, 2]}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, translation: [1, 2, nan]}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, translation: [1, 2, a]}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, rotation: {wxyz: [1, 0, 0, 0], rpy: [0, 0, 0]}}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, rotaton: {wxyz: [1, 0, 0, 0]}}\n",
    "frametree: 2\nframes:\n  w: {}\n",
    "frametree: 1\nunits: {angle: grad}\nframes:\n  w: {}\n",
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, metadata: [1]}\n",
    # an integer too big for a float (once an OverflowError out of load_scene), flow and block style
    "frametree: 1\nframes:\n  w: {}\n  a: {parent: w, translation: [1, 2, 1" + "0" * 400 + "]}\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    translation: [1, 2, 1" + "0" * 400 + "]\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    rotation: {axis: [0, 0, 1], angle: 1" + "0" * 400 + "}\n",
    # the same mistakes in the block shape the column reader takes
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    rotation: {wxyz: [0, 0, 0, 0]}\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: x\n",
    "frametree: 1\nframes:\n  w:\n    translation: [1, 2, 3]\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    parent: w\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n  a:\n    parent: w\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    translation: [1, 2]\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    rotation: {axis: [0, 0, 0], angle: 3}\n",
    "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    metadata: [1]\n",
])
def test_bad_scenes_take_the_careful_path_and_are_located(text: str) -> None:
    assert fast_frames(text) is None
    with pytest.raises(frametree.SceneError) as info:
        frametree.loads_scene(text, source="s.yaml")
    assert all(p.line is not None for p in info.value.problems), info.value.problems


# ---------------------------------------------------------------- the column reader (``_bulk._from_columns``)
def _by_columns(text: str) -> Frames | None:
    try:
        return _from_columns(key_lines(text))
    except (Refuse, ValueError, TypeError, IndexError, OverflowError,  # not its shape
            frametree.FrameTreeError, frametree.TransformError):  # or not a valid scene
        return None


def _assert_same_frames(a: Frames, b: Frames) -> None:
    assert a[1:4] == b[1:4] and a[5] == b[5] and a[0].length_unit == b[0].length_unit
    np.testing.assert_array_equal(a[4]._dq, b[4]._dq)


_CANONICAL = ("frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  w: {}\n  r:\n  a:\n    parent: w\n"
              "    translation: [0.0, 0.0, 100.0]\n    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n    metadata:\n"
              "      mesh: prop.obj\n      sub:\n        k: {x: [1, 2]}\n  b:\n    parent: a\n"
              "    translation: [1, -2.5, 3e-3]\n    rotation: {xyzw: [0, 0, 1, 1]}\n"
              "    metadata: {n: null, words: [a, b]}\n  c:\n    rotation: {rpy: [1, 2, 3]}\n    parent: b\n"
              "  d:\n    metadata:\n    parent: w\n    rotation: {axis: [1, 1, 0], angle: 30}\n  e:\n    parent: d\n")


@pytest.mark.parametrize("text", [_CANONICAL, scene_text(40), scene_text(2),
                                  _CANONICAL.replace("\n    ", "\n      ").replace("\n  ", "\n    "),
                                  _CANONICAL.replace("[0.0, 0.0, 100.0]", "[ 0.0 , 0.0,100.0 ]"),
                                  _CANONICAL.replace("\n  r:\n", "\n  # a comment\n\n  r:  # and another\n")])
def test_the_column_reader_takes_the_block_shape_and_reads_it_as_the_careful_path(text: str) -> None:
    by_columns = _by_columns(text)
    assert by_columns is not None, "expected the column reader to take this text"
    _same_load(text)
    _assert_same_frames(by_columns, _from_data(parse_subset(text)))


@pytest.mark.parametrize("variant", [
    ("{wxyz: [1.0, 0.0, 0.0, 0.0]}", "{angle: 30, axis: [1, 0, 0]}"),  # angle first
    ("{wxyz: [1.0, 0.0, 0.0, 0.0]}", "{ wxyz: [1, 0, 0, 0] }"),
    ("  a:\n", "  a: {parent: w, translation: [1, 2, 3]}\n  z:\n"),  # a frame in flow style
    ("    parent: b\n", "    parent: b\n    junk: 1\n"),
])
def test_other_shapes_are_left_to_the_whole_document_reader(variant: tuple[str, str]) -> None:
    old, new = variant
    text = _CANONICAL.replace(old, new, 1)
    assert text != _CANONICAL
    assert _by_columns(text) is None
    if parse_subset(text) is not None and "junk" not in text:
        _same_load(text)


_GOOD = {
    "parent": st.just("w"),
    "translation": st.sampled_from(["[1, 2, 3]", "[1.5, -2, 3e3]", "[-0, -0.0, 0]", "[1e-2, 0, 0]", "[ 1 ,2,3 ]",
                                    "[1, 2, 3]  # c"]),
    "rotation": st.sampled_from(["{wxyz: [1, 0, 0, 0]}", "{xyzw: [0, 0, 1, 1]}", "{rpy: [10, 20, 30]}",
                                 "{axis: [0, 0, 1], angle: 45}", "{rpy: [1, 2, 3e-1]}", "{axis: [1, 2, 3], angle: -0}",
                                 "{wxyz: [1, 0, 0, 0]} # c"]),
    "metadata": st.sampled_from(["{m: x.obj}", "", "null", "{a: {b: [1, {c: d}]}}", "\n{sub}mesh: a.obj\n{sub}n: 2",
                                 "\n{sub}a:\n{sub}  b: 1"]),
}
_BAD = {
    "parent": st.sampled_from(["a", "null", "Null", "~", "true", "1", "x y", "'w'", "/w", "w#c", ""]),
    "translation": st.sampled_from(["[1, 2]", "[1, 2, 3, 4]", "[1e400, 0, 0]", "[010, 0, 0]", "[.5, 0, 0]",
                                    "[1., 0, 0]", "[+1, 0, 0]", "[1E+2, 0, 0]", "[1, [2], 3]", "[1, 2, 3], [4]",
                                    "[nan, 0, 0]", "[1 2, 3]", "[1,, 2, 3]", "[1, 2, 3,]", "", "{x: 1}",
                                    "[1, 2, 1" + "0" * 400 + "]"]),
    "rotation": st.sampled_from(["{axis: [0, 0, 1], angle: 45, angle: 3}", "{wxyz: [0, 0, 0, 0]}", "{wxyz: [1, 0, 0]}",
                                 "{axis: [0, 0, 1]}", "{wxyz: [1, 0, 0, 0]}}", "{wxyz: [1, 0, 0, 0], rpy: [0, 0, 0]}",
                                 "{quat: [1, 0, 0, 0]}", "{axis: [1, 2, 3], angle: [1]}", "{angle: 3, axis: [1, 0, 0]}",
                                 "{axis: [0, 0, 0], angle: 1}", ""]),
    "metadata": st.sampled_from(["{m: 1, m: 2}", "[1]", "{k: true}", "\n{sub}a: 1\n {sub}b: 2",
                                 "\n  {sub}a: 1\n{sub}b: 2", "{m: 1}\n{sub}n: 2"]),
    "joint": st.just("{type: fixed}"),
}


@st.composite
def _block_scenes(draw: st.DrawFn) -> str:
    """Scenes in the block shape, most of them valid, with one mistake or other shape now and then."""
    bad = draw(st.sampled_from([False, False, True]))  # whether mistakes may be drawn at all
    names = ["w"] + draw(st.lists(st.sampled_from(["a", "b", "c", "d", "e/f", "g.h", "w"][:7 if bad else 6]),
                                  max_size=6, unique=not bad))
    indent = draw(st.sampled_from([2, 2, 4]))
    field_indent = indent + draw(st.sampled_from([2, 2, 2, 4]))
    lines = ["frametree: 1"] + draw(st.sampled_from([[], ["units: {angle: rad}"], ["units:", "  angle: deg"]]))
    lines.append("frames:")
    for k, name in enumerate(names):
        fields = ["parent"] if k else []  # the first frame is the root: metadata only
        fields += draw(st.lists(st.sampled_from(["translation", "rotation", "metadata"] if k else ["metadata"]),
                                max_size=3, unique=True))
        fields = draw(st.permutations(fields))
        if bad and draw(st.integers(0, 3)) == 0:
            fields.append(draw(st.sampled_from(sorted(_BAD))))
        if not fields:
            lines.append(" " * indent + name + draw(st.sampled_from([":", ": {}"] + [": {parent: w}"] * bad)))
            continue
        lines.append(" " * indent + name + ":")
        for field in fields:
            wrong = bad and (field not in _GOOD or draw(st.integers(0, 5)) == 0)
            value = draw((_BAD if wrong else _GOOD)[field])
            pad = " " * (field_indent + (draw(st.sampled_from([0, 0, 0, 2, -1])) if bad else 0))
            value = value.replace("{sub}", " " * (field_indent + 2))
            lines.append(f"{pad}{field}:" + (" " + value if value and not value.startswith("\n") else value))
    if draw(st.booleans()):
        lines.append(draw(st.sampled_from(["# the end", "  # indented comment"] + ["other: 1", "frametree: 1"] * bad)))
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "  \n"]))


@settings(max_examples=examples(2500), deadline=None)
@given(_block_scenes())
def test_what_the_column_reader_takes_the_others_read_alike(text: str) -> None:
    """The column reader takes only texts in the subset, and reads them as the whole-document
    reader and the careful path do."""
    by_columns = _by_columns(text)
    if by_columns is None:
        return
    data = parse_subset(text)
    assert data is not None, f"the column reader took a text outside the subset:\n{text}"
    _assert_same_frames(by_columns, _from_data(data))
    careful = load_text(text, "<t>", try_fast=False)
    assert by_columns[2:4] == (careful.names, careful.parents) and by_columns[5] == careful.metadata
    np.testing.assert_array_equal(by_columns[4]._dq, careful.transforms._dq)


def test_the_random_block_scenes_reach_the_column_reader() -> None:
    """The property above is not vacuous: the generator's plain cases are taken."""
    text = "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    translation: [1, 2, 3]\n"
    assert _by_columns(text) is not None
    assert _by_columns(text.replace("[1, 2, 3]", "[1, 2, 3]  # c")) is not None


def test_a_saved_tree_with_big_numbers_takes_the_column_reader() -> None:
    """``repr`` writes 1e+20 with a plus: still the subset, read as the careful path reads it."""
    tree = frametree.FrameTree()
    tree.add_frame("w")
    tree.add_frame("far", "w", frametree.Transform.from_translation([1e20, -2.5e16, 3.0]))
    text = frametree.dumps_scene(tree)
    assert "e+20" in text
    assert _by_columns(text) is not None
    _same_load(text)


# ---------------------------------------------------------------- characters the fast path must hand over
def _outcome(text: str, try_fast: bool) -> tuple[object, ...]:
    """What loading ``text`` gives: the frames, or the located problems."""
    try:
        loaded = load_text(text, "s.yaml", try_fast=try_fast)
    except frametree.SceneError as exc:
        return ("refused", [(p.line, p.column, p.message) for p in exc.problems])
    return ("loaded", loaded.names, loaded.parents, loaded.transforms._dq.tolist(), loaded.metadata)


# Line breaks some reader keeps (YAML 1.2 breaks lines at "\r"; libyaml at the other three too),
# and characters YAML forbids anywhere, comments included.
_BREAKS = ["\r", "\x85", "\u2028", "\u2029"]
_FORBIDDEN = ["\x00", "\x07", "\x0b", "\x0c", "\x1b", "\x7f", "\x80", "\ufffe", "\ud800"]


def test_a_lone_carriage_return_ends_a_comment_on_every_path() -> None:
    """``\\r`` ends the comment, so the rotation after it is read: 90 degrees about z."""
    text = ("frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n"
            "    translation: [1, 2, 3]  # note\r    rotation: {rpy: [0, 0, 90]}\n")
    tree = frametree.loads_scene(text, source="s.yaml")
    want = np.eye(4)
    want[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # a quarter turn about z, as a matrix
    want[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(tree.pose("a", relative_to="w").as_matrix(), want, atol=1e-12)
    assert fast_frames(text) is None


@pytest.mark.parametrize("char", _BREAKS + _FORBIDDEN + ["\ufeff"])
def test_a_comment_with_a_character_the_subset_does_not_hold_is_handed_over(char: str) -> None:
    text = (f"frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n"
            f"    translation: [1, 2, 3]  # note{char}    rotation: {{rpy: [0, 0, 90]}}\n  # end{char}\n")
    assert fast_frames(text) is None
    assert parse_subset(text) is None
    assert _outcome(text, True) == _outcome(text, False)


@pytest.mark.parametrize("char", _FORBIDDEN)
def test_a_control_character_in_a_comment_is_refused_where_it_is(char: str) -> None:
    text = "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n    translation: [1, 2, 3]  # n" + char + "te\n"
    with pytest.raises(frametree.SceneError) as info:
        frametree.loads_scene(text, source="s.yaml")
    (problem,) = info.value.problems
    assert (problem.file, problem.line, problem.column) == ("s.yaml", 6, 32), problem


_ODD = st.sampled_from(_BREAKS + _FORBIDDEN + ["\ufeff", "\t", "\xa0", "\u00b0", "\U0001f600", " ", "#", ":"])
_SKELETON = ("frametree: 1{c0}\nframes:{c1}\n  w:{c2}\n  a:\n    parent: w{c3}\n    translation: [1, 2, {v0}3]{c4}\n"
             "    rotation: {{rpy: [0, 0, 90{v1}]}}{c5}\n    metadata: {{mesh: a{v2}.obj}}{c6}\n{c7}")


@st.composite
def _odd_scenes(draw: st.DrawFn) -> str:
    """A valid scene with odd characters in some of its comments and values."""
    slots = {}
    for slot in ("c0", "c1", "c2", "c3", "c4", "c5", "c6", "c7"):
        comment = draw(st.sampled_from(["", "", "  # c", " #"]))
        if comment or slot == "c7":
            plain = st.sampled_from("ab c")
            comment += "".join(draw(st.lists(st.one_of(_ODD, plain, plain, plain, plain), max_size=4)))
        if slot == "c7" and comment:
            comment = "# " + comment
        slots[slot] = comment
    for slot in ("v0", "v1", "v2"):
        slots[slot] = draw(st.sampled_from(["", "", "", "x"])) if slot == "v2" else ""
        if draw(st.integers(0, 4)) == 0:
            slots[slot] += draw(_ODD)
    return _SKELETON.format(**slots)


@settings(max_examples=600, deadline=None)
@given(_odd_scenes())
def test_fast_and_careful_paths_agree_on_odd_characters(text: str) -> None:
    """Whatever the fast path reads, it reads as the careful path does; the rest it hands over."""
    fast = fast_frames(text)
    careful = _outcome(text, False)
    if fast is not None:
        assert careful[0] == "loaded", f"the fast path read a text the careful path refuses: {text!r}"
        _same_load(text)
    assert _outcome(text, True) == careful, repr(text)
