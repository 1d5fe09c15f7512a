"""Every text frametree writes loads back as what was written: names, parents, poses, metadata.

Trees are drawn at random (names with unicode, quotes, backslashes and YAML's special
words, names at the length limit, metadata of nested mappings, lists and scalars),
written by ``dumps_scene`` and by a ``SceneFile`` splicing into a commented file, and
read back. Poses are compared with 4x4 matrices built here from the drawn numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles import homogeneous
from quick import examples

import frametree
from frametree import FrameTree, SceneFile, Transform, dumps_scene, load_scene, loads_scene

MAX = 256  # the documented limit on frame names
SPECIAL = ["on", "off", "yes", "no", "y", "n", "~", "null", "Null", "true", "False", "0x1F", "0o17", "1e3",
           "1_000", ".inf", "-.inf", ".nan", "2001-01-01", "2001-12-14t21:59:43.10-05:00", "12:30:00",
           "-", "?", ":", "- a", "? b", "a: b", "a #b", "#c", "&x", "*x", "!t", "|", ">", "%", "@", "`",
           "'", '"', "\\", "[", "]", "{", "}", ",", "<<", "=", "...", "---", " lead", "trail ", "a  b"]

printable = st.characters(blacklist_categories=("Cs", "Cc", "Cf", "Zl", "Zp", "Co", "Cn"),
                          blacklist_characters="\u00a0\u1680\u2000\u2001\u2002\u2003\u2004\u2005\u2006"
                          "\u2007\u2008\u2009\u200a\u202f\u205f\u3000")
names = st.one_of(
    st.sampled_from(SPECIAL),
    st.text(printable, min_size=1, max_size=12),
    st.text(st.sampled_from('ab"\\: #\'é'), min_size=MAX - 3, max_size=MAX),  # near the limit, escapes
).filter(lambda n: n.isprintable())

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**30), 10**30),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=20),
    st.sampled_from(SPECIAL), st.dates(), st.datetimes(), st.binary(max_size=8),
)
keys = st.one_of(st.text(st.characters(blacklist_categories=("Cs",)), max_size=10), st.integers(-5, 5),
                 st.sampled_from(SPECIAL))
metadata = st.dictionaries(
    keys, st.recursive(scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(keys, inner, max_size=3),
                       max_leaves=12), max_size=4)
unit_float = st.floats(-1, 1, allow_nan=False)
translation = st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3)


def quaternion_matrix(q: list[float]) -> np.ndarray:
    """The rotation matrix of the unit quaternion along ``q`` (Hamilton, active), written out."""
    w, x, y, z = np.asarray(q, dtype=float) / math.sqrt(sum(v * v for v in q))
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@st.composite
def trees(draw):
    """(tree, {name: 4x4 oracle of its edge}) for a random tree."""
    frame_names = draw(st.lists(names, min_size=1, max_size=8, unique=True))
    tree = FrameTree()
    oracle = {}
    for i, name in enumerate(frame_names):
        parent = None if i == 0 or draw(st.integers(0, 5)) == 0 else frame_names[draw(st.integers(0, i - 1))]
        tf = None
        oracle[name] = np.eye(4)
        if parent is not None:
            q = draw(st.lists(unit_float, min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 1e-2))
            t = draw(translation)
            tf = Transform.from_quaternion(q, translation=t)
            oracle[name] = homogeneous(quaternion_matrix(q), np.array(t))
        tree.add_frame(name, parent, tf, metadata=draw(st.none() | metadata))
    return tree, oracle


def same_tree(loaded: FrameTree, tree: FrameTree, oracle: dict[str, np.ndarray]) -> None:
    assert list(loaded) == list(tree)
    for name in tree:
        assert loaded.parent(name) == tree.parent(name)
        assert loaded.metadata(name) == tree.metadata(name)
        scale = max(1.0, float(np.abs(oracle[name][:3, 3]).max()))
        np.testing.assert_allclose(loaded.transform(name).as_matrix(), oracle[name], rtol=0, atol=1e-12 * scale)


@settings(max_examples=examples(100), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(drawn=trees())
def test_dumps_scene_loads_back(drawn):
    tree, oracle = drawn
    same_tree(loads_scene(dumps_scene(tree)), tree, oracle)


BASE = """# a scene someone wrote by hand
frametree: 1
units: {angle: deg}

frames:
  # the world
  world: {}
  table:            # stays as written
    parent: world
    translation: [1, 2, 0]
    rotation: {axis: [0, 0, 1], angle: 90}
  cup: {parent: table, metadata: {colour: red}}
"""


@settings(max_examples=examples(40), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture])
@given(drawn=trees(), data=st.data())
def test_scene_file_edits_of_a_commented_file_load_back(tmp_path, drawn, data):
    extra, oracle = drawn
    path = tmp_path / "scene.yaml"
    path.write_text(BASE)
    sf = SceneFile.open(path)
    tree = sf.tree
    expected = {"world": np.eye(4), "table": homogeneous(quaternion_matrix([1, 0, 0, 1]), np.array([1, 2, 0])),
                "cup": np.eye(4)}
    for name in extra:  # graft the drawn tree on: its roots (and names taken already) under table
        if name in tree:
            continue
        parent = extra.parent(name)
        if parent in tree:
            tree.add_frame(name, parent, extra.transform(name), metadata=extra.metadata(name))
            expected[name] = oracle[name]
        else:
            tree.add_frame(name, "table", metadata=extra.metadata(name))
            expected[name] = np.eye(4)
    q = data.draw(st.lists(unit_float, min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 1e-2))
    t = data.draw(translation)
    tree.set_transform("cup", Transform.from_quaternion(q, translation=t))
    expected["cup"] = homogeneous(quaternion_matrix(q), np.array(t))
    tree.set_metadata("cup", data.draw(metadata))
    sf.save()
    text = path.read_text()
    assert text.startswith("# a scene someone wrote by hand\n") and "# stays as written" in text
    same_tree(load_scene(path), tree, expected)


# ---------------------------------------------------------------- one rule for names
def test_a_name_past_the_limit_is_refused_everywhere_with_the_same_message(tmp_path):
    long = "a" * (MAX + 1)
    tree = FrameTree()
    tree.add_frame("scene")
    with pytest.raises(frametree.FrameTreeError) as in_code:
        tree.add_frame(long, "scene")
    expected = f"frame name: expected at most {MAX} characters, got {MAX + 1}"
    assert str(in_code.value).startswith(expected)
    with pytest.raises(frametree.FrameTreeError, match=expected):
        FrameTree.from_frames(["scene", long], [None, "scene"])
    with pytest.raises(frametree.SceneError) as in_file:
        loads_scene(f"frametree: 1\nframes:\n  scene: {{}}\n  {long}: {{parent: scene}}\n", source="s.yaml")
    (problem,) = in_file.value.problems
    assert (problem.line, problem.column) == (4, 3) and problem.message.startswith(expected)
    tree.add_frame("b" * MAX, "scene")  # at the limit: fine, and it reads back
    assert "b" * MAX in loads_scene(dumps_scene(tree))


def test_the_cli_refuses_a_long_name_and_leaves_the_file_loadable(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "s.yaml"
    path.write_text("frametree: 1\nframes:\n  scene: {}\n")
    run = subprocess.run([sys.executable, "-m", "frametree", "set", "a" * 2000, "--scene", str(path), "--parent", "scene"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and f"expected at most {MAX} characters" in run.stderr
    assert len(run.stderr.splitlines()) == 1
    assert list(load_scene(path)) == ["scene"]


@pytest.mark.parametrize("name", ["a\tb", "a\nb", "a\rb", "a\x00b", "a\u2028b", "a\u200bb", "\ud800"])
def test_control_and_format_characters_are_refused_in_names(name):
    with pytest.raises(frametree.FrameTreeError, match="frame name: expected printable characters"):
        FrameTree().add_frame(name)


def test_metadata_strings_with_characters_libyaml_breaks_lines_at_load_back():
    tree = FrameTree()
    odd = {"\x85": ["a\u2028b", "x\u2029", "nel\x85 "], "k": {"\u2028": "\x85"}}
    tree.add_frame("a", metadata=odd)
    text = dumps_scene(tree)
    assert not any(c in text for c in "\x85\u2028\u2029")  # escaped, not written raw
    assert loads_scene(text).metadata("a") == odd
