"""Scene files are read as YAML 1.2 says, by every path: cases of the official yaml-test-suite.

The oracle is the yaml-test-suite (github.com/yaml/yaml-test-suite, its data branch): for
each case, whether it is an error, and for a valid one the data of its ``in.json``. The
cases are written into scene files where people write such text (frame metadata, a
translation), so a case the reader takes or refuses wrongly changes what the scene
loads. The suite's id stands beside each case.
"""

from __future__ import annotations

import pytest

import frametree
from frametree import SceneFile, load_scene, loads_scene
from frametree._scene._load import load_text

_HEAD = "frametree: 1\nframes:\n  w:\n  a:\n    parent: w\n"


def _metadata(lines: str) -> str:
    """A scene whose frame ``a`` has the block metadata ``lines`` (written at column 1, indented here)."""
    return _HEAD + "    metadata:\n" + "".join("      " + line + "\n" for line in lines.split("\n"))


def _refused(text: str) -> frametree.Problem:
    """The one problem both load paths report for ``text``."""
    found = []
    for try_fast in (True, False):
        with pytest.raises(frametree.SceneError) as info:
            load_text(text, "s.yaml", try_fast=try_fast)
        found.append(info.value.problems)
    assert found[0] == found[1]
    (problem,) = found[0]
    assert problem.file == "s.yaml" and problem.line is not None and problem.column is not None, problem
    return problem


# (suite id, metadata lines, line of the mistake in the scene file): errors YAML 1.2 refuses
# and ruamel's C loader (libyaml) took
ERRORS = [
    ("SU5Z", 'key: "value"# invalid comment', 7),  # a comment must follow a space
    ("9JBA", "key: [ a, b, c, ]#invalid", 7),
    ("CVW2", "key: [ a, b, c,#invalid\n]", 7),
    ("G5U8", "key: [-, -]", 7),  # a lone '-' is not a plain scalar in flow
    ("YJV2", "key: [-]", 7),
    ("9C9N", "flow: [a,\nb,\nc]", 8),  # flow lines must be indented past their key
    ("QB6E", 'quoted: "a\nb\nc"', 7),  # so must a quoted scalar's (placed at its start)
    ("X4QW", "block: ># comment\n  scalar", 7),
    ("S98Z", "empty block scalar: >\n \n  \n   \n # comment", 11),
    ("DK95/01", 'foo: "bar\n\tbaz"', 8),  # a tab cannot indent
    ("Y79Y/003", "key: [\n\tfoo,\n foo\n ]", 8),
]


@pytest.mark.parametrize("case, lines, line", ERRORS, ids=[c[0] for c in ERRORS])
def test_what_yaml_1_2_refuses_is_refused_at_its_line(case: str, lines: str, line: int) -> None:
    problem = _refused(_metadata(lines))
    assert problem.message.startswith("YAML syntax: ") and problem.line == line, problem


def test_a_translation_whose_lines_are_not_indented_is_refused() -> None:
    """9C9N in a frame's field: ``[1,`` then ``2, 3]`` under the key, not past it."""
    problem = _refused(_HEAD + "    translation: [1,\n    2, 3]\n")
    assert problem.message.startswith("YAML syntax: ") and problem.line == 7


def test_a_comment_stuck_to_a_flow_value_is_refused_where_it_starts() -> None:
    problem = _refused(_HEAD + "    translation: [1, 2, 3]#note\n")
    assert (problem.line, problem.column) == (6, 27) and "whitespace" in problem.message


# (suite id, flow metadata, its data as the suite's in.json gives it): valid YAML 1.2
# that ruamel's C loader refused
VALID = [
    ("UDM2", "{ url: http://example.org }", {"url": "http://example.org"}),
    ("UDM2, a mesh", "{url: http://example.org/a.obj, mass: 2}", {"url": "http://example.org/a.obj", "mass": 2}),
    ("58MP", "{x: :x}", {"x": ":x"}),
    ("JR7V", "{a: [a?string], b: [another ? string], c: {key: value? }, d: {key: value?}, e: {key?: value }}",
     {"a": ["a?string"], "b": ["another ? string"], "c": {"key": "value?"}, "d": {"key": "value?"},
      "e": {"key?": "value"}}),
    ("DBG4", '{k: [ ::vector, ": - ()", "Up, up and away!", -123, http://example.com/foo#bar ]}',
     {"k": ["::vector", ": - ()", "Up, up and away!", -123, "http://example.com/foo#bar"]}),
    ("HM87/00", "{k: [:x]}", {"k": [":x"]}),
    ("5T43", '{k: [{ "key":value }, { "key"::value }]}', {"k": [{"key": "value"}, {"key": ":value"}]}),
    ("4ABK, but for its last key", '{unquoted : "separate", http://foo.com}',
     {"unquoted": "separate", "http://foo.com": None}),
]


@pytest.mark.parametrize("case, flow, data", VALID, ids=[c[0] for c in VALID])
def test_valid_yaml_1_2_in_flow_metadata_loads(case: str, flow: str, data: dict[str, object]) -> None:
    text = _HEAD + f"    metadata: {flow}\n"
    for try_fast in (True, False):
        assert load_text(text, "s.yaml", try_fast=try_fast).tree.metadata("a") == data


def test_a_colon_before_a_flow_indicator_is_refused_not_misread() -> None:
    """4ABK's ``omitted value:,`` is the key 'omitted value' (YAML 1.2); ruamel's pure-Python
    parser, which reads the texts the C one refuses, would keep the colon: refused, placed."""
    problem = _refused(_HEAD + '    metadata: {url: http://foo.com, omitted value:, b: 1}\n')
    assert (problem.line, problem.column) == (6, 50) and "a ':' right before ','" in problem.message


def test_an_anchor_defined_again_replaces_the_first() -> None:
    """3GZX: an alias refers to the latest anchor of its name."""
    text = _metadata("First occurrence: &anchor Foo\nSecond occurrence: *anchor\nOverride anchor: &anchor Bar\n"
                     "Reuse anchor: *anchor")
    assert loads_scene(text).metadata("a") == {"First occurrence": "Foo", "Second occurrence": "Foo",
                                               "Override anchor": "Bar", "Reuse anchor": "Bar"}


@pytest.mark.parametrize("case, directive", [
    ("6LVF", "%FOO  bar baz # Should be ignored\n"),
    ("2LFX", "%FOO  bar baz # Should be ignored\n              # with a warning.\n"),
])
def test_a_reserved_directive_is_ignored(case: str, directive: str) -> None:
    tree = loads_scene(directive + "---\n" + _HEAD)
    assert tree.parent("a") == "w"


def test_a_file_read_by_the_pure_parser_still_places_its_problems() -> None:
    """The URL sends the text past the C parser; the unknown parent below is still at its line."""
    problem = _refused(_HEAD + "    metadata: {url: http://example.org/a.obj}\n  b: {parent: nowhere}\n")
    assert (problem.line, problem.column) == (7, 15) and "unknown frame 'nowhere'" in problem.message


def test_a_file_read_by_the_pure_parser_saves_byte_for_byte(tmp_path) -> None:
    text = ("# a room\nframetree: 1\nframes:\n  w:  # the world\n  a:\n    parent: w\n"
            "    metadata: {url: http://example.org/a.obj}  # where the mesh is\n"
            "  # the cup\n  b: {parent: a, translation: [1, 2, 3]}\n")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    sf = SceneFile.open(path)
    sf.save()
    assert path.read_text() == text
    sf.tree.set_metadata("b", {"k": 1})
    sf.save()
    assert path.read_text() == text.replace("  b: {parent: a, translation: [1, 2, 3]}\n",
                                            "  b:\n    parent: a\n    translation: [1.0, 2.0, 3.0]\n"
                                            "    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n    metadata:\n      k: 1\n")
    assert load_scene(path).metadata("a") == {"url": "http://example.org/a.obj"}


@pytest.mark.parametrize("tag, shown", [("!foo", "!foo"), ("!!python/object", "!!python/object"),
                                        ("!<tag:example.com,2000:app/foo>", "!<tag:example.com,2000:app/foo>")])
def test_an_unknown_tag_is_named_as_such_where_it_is(tag: str, shown: str) -> None:
    problem = _refused(_HEAD + f"    metadata: {{k: {tag} x}}\n")
    assert problem.message.startswith(f"unknown tag {shown}: expected no tag") and problem.frame == "a", problem
    assert (problem.line, problem.column) == (6, 19)
    assert "YAML syntax" not in problem.message


@pytest.mark.parametrize("char", ["\x85", "\u2028", "\u2029"])
def test_a_line_break_yaml_1_2_reads_as_text_is_refused_where_it_is(char: str) -> None:
    """YAML 1.1 readers end a line at these, YAML 1.2 does not: the file says which it means."""
    problem = _refused(_HEAD + f'    metadata: {{k: "x{char}y"}}\n')
    assert (problem.line, problem.column) == (6, 21) and f"U+{ord(char):04X}" in problem.message


def test_a_lone_surrogate_is_refused_where_it_is() -> None:
    problem = _refused(_HEAD + '    metadata: {k: "x\ud800"}\n')
    assert (problem.line, problem.column) == (6, 21) and "surrogate U+D800" in problem.message


@pytest.mark.parametrize("value", ["!!bool maybe", "!!bool fa#lse", "!!int 4x2", "!!float x"])
def test_a_value_its_tag_does_not_take_is_refused_where_it_is(value: str) -> None:
    """(``!!bool maybe`` once escaped as a KeyError.)"""
    problem = _refused(_HEAD + f"    metadata: {{k: {value}}}\n")
    assert (problem.line, problem.column) == (6, 19) and problem.message.startswith("cannot read this value")


# (suite id, block metadata, its data as the suite's in.json gives it): valid YAML 1.2 that
# ruamel read otherwise, without a word
READ_OTHERWISE = [
    ("Y2GN", "key: &an:chor value\nagain: *an:chor", {"key": "value", "again": "value"}),  # a ':' in an anchor
    ("S4JQ", 'quoted: "12"\nplain: 12\nnon-specific: ! 12', {"quoted": "12", "plain": 12, "non-specific": "12"}),
]


@pytest.mark.parametrize("case, lines, data", READ_OTHERWISE, ids=[c[0] for c in READ_OTHERWISE])
def test_what_older_readers_read_otherwise_is_read_as_yaml_1_2_says(case: str, lines: str,
                                                                     data: dict[str, object]) -> None:
    text = _metadata(lines)
    for try_fast in (True, False):
        assert load_text(text, "s.yaml", try_fast=try_fast).tree.metadata("a") == data


@pytest.mark.parametrize("case, flow, column", [("HM87/01", "{k: [?x]}", 20), ("652Z", "{ ?foo: bar, bar: 42 }", 17)])
def test_a_question_mark_stuck_to_a_flow_key_is_refused_not_misread(case: str, flow: str, column: int) -> None:
    """YAML 1.2 reads ``[?x]`` as the text '?x'; ruamel's loaders, C and pure, as the key 'x'."""
    problem = _refused(_HEAD + f"    metadata: {flow}\n")
    assert (problem.line, problem.column) == (6, column) and "in a flow collection" in problem.message, problem
