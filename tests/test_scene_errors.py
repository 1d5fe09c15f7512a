"""Every kind of bad scene file is refused with every problem, each at its line."""

from __future__ import annotations

import os

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from quick import examples

import frametree
from frametree import load_scene, loads_scene
from frametree._scene import _load  # the fast and the careful parse must agree: white-box


def problems(text: str, **kwargs) -> list[frametree.Problem]:
    with pytest.raises(frametree.SceneError) as err:
        loads_scene(text, source="bad.yaml", **kwargs)
    found = err.value.problems
    assert found, "a SceneError with no problems"
    for p in found:
        assert p.file == "bad.yaml"
        assert str(p).startswith("bad.yaml:")
    return found


def lines(found) -> list[int | None]:
    return [p.line for p in found]


def test_yaml_syntax_error_points_at_its_line():
    found = problems("frametree: 1\nframes:\n  a: {}\n  b: {parent: a, translation: [1, 2}\n")
    assert len(found) == 1 and found[0].line == 4 and "YAML syntax" in found[0].message
    found = problems("frametree: 1\nframes:\n  a: {}\n   b: {}\n")
    assert found[0].line == 4


def test_not_a_mapping_and_empty_file():
    assert "got [1, 2]" in problems("[1, 2]\n")[0].message
    assert "empty file" in problems("")[0].message
    assert "got 'hello'" in problems("hello\n")[0].message


def test_missing_and_unknown_version_refused_by_name():
    found = problems("frames:\n  a: {}\n")
    assert len(found) == 1 and "missing key 'frametree'" in found[0].message
    found = problems("# a comment\nframetree: 2\nframes:\n  a: {bogus: 1}\n")
    assert len(found) == 1 and found[0].line == 2
    assert "frametree: 2" in found[0].message and "version 1" in found[0].message
    assert "'1'" in problems("frametree: '1'\nframes: {}\n")[0].message


def test_unknown_keys_with_did_you_mean():
    found = problems("frametree: 1\nframes:\n  a: {}\n  b:\n    parent: a\n    translaton: [1, 2, 3]\n"
                     "    rotation: {axis: [0, 0, 1], angel: 3}\nunit: {angle: deg}\n")
    by_line = {p.line: p for p in found}
    assert "unknown key 'translaton' (did you mean 'translation'?)" in by_line[6].message
    assert by_line[6].frame == "b" and by_line[6].column == 5
    assert "unknown key 'angel' (did you mean 'angle'?)" in str(by_line[7])
    assert "missing key 'angle'" in str(found)  or any("missing key 'angle'" in p.message for p in found)
    assert "unknown key 'unit' (did you mean 'units'?)" in by_line[8].message


def test_unknown_parent_and_cycles_every_one():
    text = """frametree: 1
frames:
  root: {}
  a: {parent: rooot}
  b: {parent: c}
  c: {parent: d}
  d: {parent: b}
  e: {parent: e}
  f: {parent: nowhere}
"""
    found = problems(text)
    assert lines(found) == [4, 5, 6, 7, 8, 9]
    assert "unknown frame 'rooot' (did you mean 'root'?)" in found[0].message
    assert all("cycle" in p.message for p in found[1:4])
    assert "b -> c -> d -> b" in found[1].message
    assert "own parent" in found[4].message
    assert "unknown frame 'nowhere'" in found[5].message
    assert [p.frame for p in found] == ["a", "b", "c", "d", "e", "f"]


def test_two_pose_forms_and_two_rotation_forms():
    text = """frametree: 1
frames:
  root: {}
  a:
    parent: root
    rotation: {wxyz: [1, 0, 0, 0]}
    matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
  b:
    parent: root
    translation: [1, 2, 3]
    dual_quaternion: {real: [1, 0, 0, 0], dual: [0, 0, 0, 0]}
  c:
    parent: root
    rotation: {rpy: [0, 0, 1], axis: [0, 0, 1], angle: 2}
  d:
    parent: root
    rotation: {}
"""
    found = problems(text)
    assert lines(found) == [4, 10, 14, 17]
    assert "two pose forms, 'rotation' and 'matrix'" in found[0].message
    assert "translation: cannot go with 'dual_quaternion'" in found[1].message
    assert "two rotation forms" in found[2].message and "{rpy}" in found[2].message
    assert "expected one rotation form" in found[3].message


def test_wrong_lengths_and_non_numbers_each_at_its_place():
    text = """frametree: 1
frames:
  root: {}
  a:
    parent: root
    translation: [1, 2]
  b:
    parent: root
    translation: [1, two, 3]
  c:
    parent: root
    rotation: {wxyz: [1, 0, 0, 0, 0]}
  d:
    parent: root
    rotation: {axis: [0, 0, 1], angle: true}
  e:
    parent: root
    translation: 5
  f:
    parent: root
    matrix: [[1, 0, 0, 0], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
  g:
    parent: 7
"""
    found = problems(text)
    assert lines(found) == [6, 9, 12, 15, 18, 21, 23]
    assert "expected 3 numbers [x, y, z], got 2 items" in found[0].message
    assert found[1].column == 22 and "translation[1]: expected a finite number, got 'two'" in found[1].message
    assert "expected 4 numbers [w, x, y, z], got 5 items" in found[2].message
    assert "got true" in found[3].message
    assert "got 5" in found[4].message
    assert "matrix[1]: expected a row of 4 numbers" in found[5].message
    assert "expected a frame name, got 7" in found[6].message


def test_zero_nan_and_infinite_quaternions():
    text = """frametree: 1
frames:
  root: {}
  zero: {parent: root, rotation: {wxyz: [0, 0, 0, 0]}}
  nan: {parent: root, rotation: {xyzw: [0, 0, .nan, 1]}}
  inf: {parent: root, rotation: {w: .inf, x: 0, y: 0, z: 0}}
  axis: {parent: root, rotation: {axis: [0, 0, 0], angle: 10}}
  dq: {parent: root, dual_quaternion: {real: [0, 0, 0, 0], dual: [0, 0, 0, 0]}}
"""
    found = problems(text)
    assert lines(found) == [4, 5, 6, 7, 8]
    assert "non-zero quaternion" in found[0].message
    assert "finite number" in found[1].message and "finite number" in found[2].message
    assert "non-zero vector" in found[3].message
    assert "non-zero real part" in found[4].message


def test_matrices_that_are_not_rotations():
    text = """frametree: 1
frames:
  root: {}
  mirror:
    parent: root
    rotation:
      matrix: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]
  scaled:
    parent: root
    matrix:
      - [2, 0, 0, 1]
      - [0, 2, 0, 0]
      - [0, 0, 2, 0]
      - [0, 0, 0, 1]
  skewed:
    parent: root
    matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]
"""
    found = problems(text)
    assert lines(found) == [7, 10, 17]
    assert "reflection" in found[0].message
    assert "scale" in found[1].message
    assert "bottom row" in found[2].message


def test_duplicate_frame_names_all_reported():
    text = """frametree: 1
frames:
  root: {}
  a: {parent: root}
  b: {parent: root}
  a: {parent: b}
  b: {parent: root}
  a: {parent: root}
"""
    found = problems(text)
    assert lines(found) == [6, 7, 8]
    assert "duplicate frame name 'a' (first defined at line 4)" in found[0].message
    assert "duplicate frame name 'b' (first defined at line 5)" in found[1].message
    assert [p.frame for p in found] == ["a", "b", "a"]
    found = problems("frametree: 1\nframes:\n  a:\n    parent: x\n    parent: y\n")
    assert any(p.line == 5 and "duplicate key 'parent'" in p.message for p in found)


def test_many_problems_at_once_sorted_by_line():
    text = """frametree: 1
units: {angle: degrees}
frames:
  root: {}
  a: {parent: root, translaton: [1, 2, 3]}
  b: {parent: ghost}
  c: {parent: root, rotation: {wxyz: [0, 0, 0, 0]}}
  a: {}
  1: {}
"""
    found = problems(text)
    assert lines(found) == [2, 5, 6, 7, 8, 9]
    assert "expected 'deg' or 'rad', got 'degrees'" in found[0].message
    assert "quote it" in found[5].message


def test_root_with_a_pose_is_refused():
    found = problems("frametree: 1\nframes:\n  a:\n    translation: [1, 2, 3]\n")
    assert found[0].line == 4 or found[0].line == 3
    assert "root" in found[0].message


def test_missing_unreadable_and_too_large_files(tmp_path):
    with pytest.raises(frametree.SceneError, match="no such file") as err:
        load_scene(tmp_path / "nope.yaml")
    assert str(tmp_path / "nope.yaml") in str(err.value)
    with pytest.raises(frametree.SceneError, match="directory"):
        load_scene(tmp_path)
    big = tmp_path / "big.yaml"
    big.write_text("frametree: 1\nframes:\n" + "".join(f"  f{i}: {{}}\n" for i in range(200)))
    with pytest.raises(frametree.SceneError, match="too large"):
        load_scene(big, max_bytes=1000)
    assert len(load_scene(big)) == 200
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"frametree: 1\nframes:\n  a: {}\n  \xff\xfe: {}\n")
    with pytest.raises(frametree.SceneError) as err:
        load_scene(binary)
    assert err.value.problems[0].line == 4 and "UTF-8" in str(err.value)
    if os.geteuid() != 0:  # root reads anything
        locked = tmp_path / "locked.yaml"
        locked.write_text("frametree: 1\nframes: {}\n")
        locked.chmod(0)
        with pytest.raises(frametree.SceneError, match="permission"):
            load_scene(locked)


def billion_laughs(levels: int = 9) -> str:
    lines = ["frametree: 1", "frames:", "  root: {}", "  a:", "    parent: root", "    metadata:",
             "      l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, levels + 1):
        lines.append(f"      l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_billion_laughs_fails_fast():
    # 9**9 items if the aliases were expanded: a hang or a MemoryError, never this answer
    found = problems(billion_laughs())
    assert "aliases expand past the limit" in found[0].message
    assert found[0].line is not None
    # a few levels is fine, and the limit is adjustable
    assert len(loads_scene(billion_laughs(2))) == 2
    problems(billion_laughs(4), max_alias_nodes=100)


def test_recursive_alias_is_refused():
    found = problems("frametree: 1\nframes:\n  a:\n    metadata: &m {self: *m}\n")
    assert any("alias" in p.message for p in found)


def test_a_file_with_one_error_among_many_frames_still_points_at_it():
    body = "".join(f"  f{i}: {{parent: root, translation: [{i}, 0, 0]}}\n" for i in range(2000))
    text = "frametree: 1\nframes:\n  root: {}\n" + body.replace("[1234, 0, 0]", "[1234, 0]")
    found = problems(text)
    assert lines(found) == [4 + 1234] and found[0].frame == "f1234"


# ------------------------------------------------------------------ fast and slow paths agree

PIECES = [
    "translation: [1, 2, 3]", "translation: [1, 2]", "translation: [1, x, 3]", "translation: [1e3, .5, -0]",
    "rotation: {wxyz: [1, 0, 0, 0]}", "rotation: {wxyz: [0, 0, 0, 0]}", "rotation: {xyzw: [0, 0, 1, 1]}",
    "rotation: {axis: [0, 1, 0], angle: 30}", "rotation: {axis: [0, 1, 0]}", "rotation: {rpy: [1, 2, 3]}",
    "rotation: {euler: [1, 2, 3], sequence: ZYX}", "rotation: {euler: [1, 2, 3], sequence: xx}",
    "rotation: {w: 1, x: 0, y: 0, z: 0}", "rotation: {matrix: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}",
    "rotation: {matrix: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}", "rotation: {rpy: [0, 0, 0], wxyz: [1, 0, 0, 0]}",
    "dual_quaternion: {real: [1, 0, 0, 0], dual: [0, 1, 0, 0]}",
    "matrix: [[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]",
    "metadata: {k: v}", "metadata: [1, 2]", "translaton: [1, 2, 3]", "parent: 3",
]


def _document(draw_names, bodies):
    lines = ["frametree: 1", "frames:", "  root: {}"]
    for name, (parent, pieces) in zip(draw_names, bodies):
        inner = ", ".join(([f"parent: {parent}"] if parent else []) + pieces)
        lines.append(f"  {name}: {{{inner}}}")
    return "\n".join(lines) + "\n"


@settings(max_examples=examples(60), deadline=None)
@given(st.data())
def test_fast_path_accepts_exactly_what_the_slow_path_accepts(data):
    n = data.draw(st.integers(1, 5))
    names = data.draw(st.lists(st.sampled_from(["a", "b", "c", "d", "e", "f"]), min_size=n, max_size=n))
    bodies = []
    for _ in range(n):
        parent = data.draw(st.sampled_from(["root", "root", "a", "b", "ghost", None]))
        bodies.append((parent, data.draw(st.lists(st.sampled_from(PIECES), max_size=3))))
    text = _document(names, bodies)

    def run(force_slow: bool):
        original = _load._fast
        if force_slow:
            def always_slow(*args, **kwargs):
                raise _load._Slow("forced")
            _load._fast = always_slow
        try:
            return _load.load_text(text, "doc.yaml").tree, None
        except frametree.SceneError as exc:
            return None, [str(p) for p in exc.problems]
        finally:
            _load._fast = original

    fast, fast_problems = run(False)
    slow, slow_problems = run(True)
    assert (fast is None) == (slow is None), (text, fast_problems, slow_problems)
    if fast is None:
        assert fast_problems == slow_problems
    else:
        assert list(fast) == list(slow)
        for name in fast:
            assert fast.parent(name) == slow.parent(name)
            assert fast.transform(name).approx_equal(slow.transform(name), atol=1e-15)
            assert fast.metadata(name) == slow.metadata(name)


def test_an_integer_too_long_for_python_is_a_located_problem(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {}\n  b: {parent: a, translation: [1" + "0" * 5000 + ", 0, 0]}\n")
    with pytest.raises(frametree.SceneError) as info:
        load_scene(path)
    problem = info.value.problems[0]
    assert (problem.line, problem.frame) == (4, "b")
    assert "4300 digits" in problem.message


def test_names_that_are_not_strings_are_reported_at_their_own_lines(tmp_path):
    path = tmp_path / "names.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {}\n  ~: {}\n  b: {}\n  2.5: {}\n  1: {}\n  true: {}\n")
    with pytest.raises(frametree.SceneError) as info:
        load_scene(path)
    found = info.value.problems
    assert [p.line for p in found] == [4, 6, 7, 8]
    assert all("frame names must be non-empty strings" in p.message for p in found)
    assert "quote it: 'true'" in found[3].message and "duplicate" not in str(info.value)


# --------------------------------------------------------------------------- issue 9, item 3: nesting
def _check_in_subprocess(path) -> "subprocess.CompletedProcess[str]":
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "frametree", "check", str(path)], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("body", ["[" * 40_000, "- " * 40_000 + "x", "{a: " * 40_000])
def test_deep_nesting_is_a_located_problem_not_a_crash(tmp_path, body):
    deep = tmp_path / "deep.yaml"
    deep.write_text("frametree: 1\nframes:\n  a: {}\nextra: " + ("\n" if body.startswith("-") else "") + body + "\n")
    typo = tmp_path / "typo.yaml"
    typo.write_text("frametree: 1\nframes:\n  a: {parnt: b}\n")
    run = _check_in_subprocess(deep)
    assert run.returncode == _check_in_subprocess(typo).returncode != 0  # the scene-file code, not -11 / 139
    (line,) = run.stdout.splitlines()  # check: findings on stdout
    assert line.startswith(f"{deep}:") and "nested too deeply: expected at most 200 levels" in line
    file_line, column = line[len(str(deep)) + 1:].split(":")[:2]
    assert int(file_line) in (4, 5) and int(column) > 1


def test_nesting_at_the_limit_loads_and_one_more_level_is_refused():
    from frametree._scene._nesting import MAX_NESTING

    # levels: the document, frames, the frame, metadata, then lists
    def scene(lists: int) -> str:
        return ("frametree: 1\nframes:\n  a:\n    metadata:\n      x: " + "[" * lists + "]" * lists + "\n")

    with pytest.raises(frametree.SceneError, match=r"metadata.x\[0\].*: nested too deeply: expected at most 100"):
        loads_scene(scene(MAX_NESTING - 4))  # past the metadata limit, within the YAML one: the metadata rule
    found = problems(scene(MAX_NESTING - 3))
    assert [(p.line, p.column) for p in found] == [(5, 10 + MAX_NESTING - 4)]
    assert "nested too deeply: expected at most 200 levels of mappings and lists" in found[0].message
    assert "x" in loads_scene(scene(99)).metadata("a")  # metadata 100 levels deep (its mapping is one)


# Texts that hide brackets from a naive count: inside quotes, comments, tags, block scalars.
_PIECES = ["[", "]", "{", "}", "a, ", '"]]", ', '"[[", ', "']]', ", "'it''s ]', ", "# ]]\n", "\n", " ",
           "!t ", "- ", "x: ", '"\\"]]", ', 'a", ', '"x", ', "it's, ", "'a''', ", 'a\\", ', '"', "'",
           '""', "''", '"\\\\", ', ": ", ",", "b#", " #"]


def _exact_depth(text: str) -> int:
    """The oracle: how deep ``text`` nests, from ruamel's pure-Python parser (no C stack
    frames), up to where a syntax error stops it, as it stops the C one."""
    from ruamel.yaml import YAML

    level = deepest = 0
    try:
        for event in YAML(typ="safe", pure=True).parse(text):
            name = type(event).__name__
            level += name in ("MappingStartEvent", "SequenceStartEvent")
            level -= name in ("MappingEndEvent", "SequenceEndEvent")
            deepest = max(deepest, level)
    except Exception:  # noqa: BLE001 - a syntax error: what came before is what the parser saw
        pass
    return deepest


def _c_depth(text: str) -> int:
    """How deep libyaml's own (iterative) event stream goes before it stops at a syntax error."""
    from ruamel.yaml import YAML

    parser = YAML(typ="safe", pure=False).Parser(text)
    level = deepest = 0
    try:
        while parser.check_event():
            name = type(parser.get_event()).__name__
            level += name in ("MappingStartEvent", "SequenceStartEvent")
            level -= name in ("MappingEndEvent", "SequenceEndEvent")
            deepest = max(deepest, level)
    except Exception:  # noqa: BLE001 - its syntax error: the text does not load, and went no deeper
        pass
    finally:
        parser.dispose()
    return deepest


def _refused_iff_too_deep(text: str, exact: int) -> None:
    from frametree._scene._nesting import MAX_NESTING, NestingError, check_nesting

    try:
        check_nesting(text)
    except NestingError:
        assert exact > MAX_NESTING
    else:  # or libyaml, whose composer is what must not recurse too deep, stops sooner at a
        # syntax error the pure parser reads past ("[{: [" ...): the text is refused as such
        assert exact <= MAX_NESTING or _c_depth(text) <= MAX_NESTING


@settings(max_examples=examples(80), deadline=None)
@given(st.lists(st.sampled_from(_PIECES), max_size=60), st.integers(150, 260))
@example(pieces=["{", ": "], depth=198)  # the pure parser goes to 201, libyaml stops at a syntax error
def test_the_nesting_bound_never_lets_a_deeper_text_through(pieces, depth):
    text = "a: " + "[" * (depth // 2) + "".join(pieces) + "[" * (depth - depth // 2) + "".join(pieces)
    _refused_iff_too_deep(text, _exact_depth(text))


def test_the_nesting_check_costs_little_next_to_a_load():
    """Not a timing assertion: ordinary 2 000-frame files must not take the slow event count."""
    from frametree._scene import _nesting

    tree = frametree.FrameTree()
    tree.add_frame("r")
    for i in range(2000):
        tree.add_frame(f"f{i}", "r", frametree.Transform.from_rpy([i, -i, 0.5], degrees=True,
                                                                    translation=[-i, 1, 2]),
                       metadata={"mesh": f"m{i}.obj", "tags": ["a", "b"]})
    text = frametree.dumps_scene(tree)
    called = []
    original = _nesting._exact
    _nesting._exact = lambda t: called.append(t)  # type: ignore[assignment]
    try:
        _nesting.check_nesting(text)
        _nesting.check_nesting(text.replace("mesh: m1.obj", "mesh: 'm1.obj'"))
        by_hand = "frametree: 1\nframes:\n  r: {}\n" + "".join(
            f"  f{i}: {{parent: r, metadata: {{mesh: \"m-{i}.obj\", tag: 'it''s', at: [1, -2]}}}}  # see [1]\n"
            for i in range(2000))
        _nesting.check_nesting(by_hand)  # quoted strings inside flow mappings, brackets in comments
    finally:
        _nesting._exact = original
    assert called == []


# --------------------------------------------------------------------------- issue 9, item 8: details
def test_a_yaml_1_1_directive_is_refused_at_its_line():
    found = problems("%YAML 1.1\n---\nframetree: 1\nframes:\n  a: {metadata: {x: yes}}\n")
    assert [(p.line, p.column) for p in found] == [(1, 1)]
    assert "frametree reads YAML 1.2" in found[0].message and "got %YAML 1.1" in found[0].message
    tree = loads_scene("%YAML 1.2\n---\nframetree: 1\nframes:\n  a: {metadata: {x: yes}}\n")
    assert tree.metadata("a") == {"x": "yes"}


def test_names_with_a_tab_or_newline_are_each_reported_at_their_key():
    found = problems('frametree: 1\nframes:\n  ok: {}\n  "a\\tb": {parent: ok}\n  "c\\nd": {parent: "a\\tb"}\n'
                     '  "e\\u0007": {}\n')
    assert [(p.line, p.column) for p in found] == [(4, 3), (5, 3), (6, 3)]
    assert "a tab" in found[0].message and "a newline" in found[1].message and "U+0007" in found[2].message
    assert all("expected printable characters" in p.message for p in found)
    assert not any("unknown" in p.message for p in found)  # 'c\nd' names a parent that is there


@pytest.mark.parametrize("key, hint", [("0x1F", "'0x1F'"), ("1e3", "'1e3'"), ("~", "'~'"),
                                       ("2001-01-01", "'2001-01-01'"), ("null", "'null'"), ("0o17", "'0o17'"),
                                       ("True", "'True'"), (".inf", "'.inf'"), ("-12", "'-12'")])
def test_quoting_hints_quote_the_key_as_written(key, hint):
    (found,) = problems(f"frametree: 1\nframes:\n  {key}: {{}}\n")
    assert found.message.endswith(f"(quote it: {hint})") and (found.line, found.column) == (3, 3)


def test_a_tab_in_indentation_says_tab():
    (found,) = problems("frametree: 1\nframes:\n\ta: {}\n")
    assert (found.line, found.column) == (3, 1) and "a tab" in found.message and "spaces" in found.message
    (found,) = problems("frametree: 1\nframes:\n  a:\n  \tparent: b\n")
    assert "tab" in found.message


@st.composite
def _block_texts(draw):
    """Block YAML (indented, compact and explicit-key forms, a flow tail) and how deep it nests."""
    depth = draw(st.integers(150, 260))
    parts, indent, left = [], 0, depth
    while left > 0:
        form = draw(st.sampled_from(["inline", "map", "seq_in_map", "key", "flow"]))
        if form == "inline":
            parts.append("- ")
            indent, left = indent + 2, left - 1
        elif form == "map":
            step = draw(st.integers(1, 3))
            parts.append("k:\n" + " " * (indent + step))
            indent, left = indent + step, left - 1
        elif form == "seq_in_map" and left >= 2:
            parts.append("k:\n" + " " * indent + "- ")
            indent, left = indent + 2, left - 2
        elif form == "key":
            parts.append("? ")
            indent, left = indent + 2, left - 1
        elif form == "flow":
            parts.append("[" * left + "x" + "]" * left)
            left = 0
    if not parts[-1].endswith("]"):
        parts.append("x")
    return "".join(parts) + "\n", depth


@settings(max_examples=examples(60), deadline=None)
@given(_block_texts())
def test_the_nesting_bound_holds_for_block_collections(drawn):
    text, depth = drawn
    exact = _exact_depth(text)
    assert exact == depth  # the text nests as drawn
    _refused_iff_too_deep(text, exact)


@pytest.mark.parametrize("text, where", [
    ("frametree: 1\nframes:\n  w: {k: v\x00}\n", "s.yaml:3:11:"),
    ("frametree: 1\nframes:\n  w: {}\n\x0c  a: {parent: w}\n", "s.yaml:4:1:"),
])
def test_a_control_character_is_located(text: str, where: str) -> None:
    """The reader's errors carry an offset, not a mark: it is turned into the line and column."""
    with pytest.raises(frametree.SceneError) as info:
        frametree.loads_scene(text, source="s.yaml")
    assert str(info.value).startswith(where + " YAML syntax: unacceptable character #x00")
    assert all(p.line is not None for p in info.value.problems)
