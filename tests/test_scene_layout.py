"""The text layout from the fast reader's key lines against the one from ruamel's nodes.

``FramesLayout.from_subset`` places every frame from the lines ``_fast`` reads; the oracle
is ``FramesLayout.build`` over ruamel's composed nodes of the same text (what saves used
before). On random scene texts in the subset (comments above, inside and after frames,
blank lines, several indentations, ``units`` in every form, ``frames`` null, empty, not
last, no final newline) the two must hold the same offsets, and the same edits through
``SceneFile`` with either layout must write the same text, which loads back as the tree.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from quick import examples

from frametree import SceneFile, Transform, load_scene
from frametree._scene._bulk import fast_frames
from frametree._scene._fast import parse_subset
from frametree._scene._layout import FramesLayout, NoLayout
from frametree._scene._yaml import compose_fast

from bench.scene import scene_text

UNITS = ["", "units: {angle: deg, length: m}", "units: {angle: rad}", "units: {length: mm}",
         "units: {length: m, angle: deg}  # units", "units: {}", "units:\n{t}angle: deg\n{t}length: cm",
         "units:\n{t}angle: rad", "units:\n{t}length: m  # metres\n{t}angle: deg",
         "units: { angle: deg }"]


@st.composite
def scene_texts(draw: st.DrawFn) -> str:
    """A scene text in ``_fast``'s subset, written the many ways people write them."""
    top = draw(st.sampled_from(["", "", " "]))
    indent = " " * draw(st.sampled_from([2, 2, 4, 1]))
    step = " " * draw(st.sampled_from([2, 2, 4, 3]))
    comment = st.sampled_from(["", "", "", "#", "# a note", " # deeper", "   # deeper still", "\n"])

    def extra(depth: str) -> list[str]:
        out = []
        for _ in range(draw(st.integers(0, 2))):
            c = draw(comment)
            out.append("" if c == "\n" else (depth + c if c else ""))
        return out

    n = draw(st.integers(0, 6))
    frames: list[str] = []
    names = ["world"] + [f"f{i}" for i in range(1, n)]
    for i, name in enumerate(names):
        frames += [top + line for line in extra(indent if draw(st.booleans()) else "")]
        parent = None if i == 0 else names[draw(st.integers(0, i - 1))]
        body = [] if parent is None else [f"parent: {parent}"]
        if parent is not None and draw(st.booleans()):
            body.append(f"translation: [{i}, {draw(st.sampled_from(['0.5', '-2', '1e-3']))}, 0]")
        if parent is not None and draw(st.booleans()):
            body.append(draw(st.sampled_from(["rotation: {wxyz: [1, 0, 0, 0]}", "rotation: {rpy: [0, 10, 90]}",
                                              "rotation: {axis: [0, 0, 1], angle: 30}"])))
        meta = draw(st.sampled_from([None, "flow", "block"]))
        if meta == "flow":
            body.append("metadata: {mesh: m.obj, mass: 2}")
        if draw(st.booleans()) or meta == "block":
            frames.append(f"{top}{indent}{name}:" + draw(st.sampled_from(["", "  # block"])))
            for line in body:
                frames += [top + indent + step + c.lstrip(" ") if c.strip() else c for c in extra("")]
                frames.append(top + indent + step + line)
            if meta == "block":
                frames += [top + indent + step + "metadata:", top + indent + step * 2 + "mesh: m.obj",
                           top + indent + step * 2 + "tags: [a, b]"]
            if not body and meta != "block":  # an empty block body is null: a root
                frames[-1] = f"{top}{indent}{name}: {{}}"
        else:
            frames.append(f"{top}{indent}{name}: {{{', '.join(body)}}}")
    if not frames:
        head = top + draw(st.sampled_from(["frames:", "frames: {}", "frames: {}  # none yet", "frames: null"]))
        frames = [head]
    else:
        frames.insert(0, top + draw(st.sampled_from(["frames:", "frames:  # the frames"])))
    frames += [top + line for line in extra(draw(st.sampled_from(["", indent, indent + step])))]
    units = draw(st.sampled_from(UNITS)).replace("\n", "\n" + top).replace("{t}", step)
    parts = [[top + "frametree: 1"], [top + units] if units else [], frames]
    order = draw(st.permutations([0, 1, 2]))
    lines = draw(st.sampled_from([[], ["# header"], ["# header", ""]]))
    for k in order:
        lines += parts[k]
    return "\n".join(lines) + draw(st.sampled_from(["\n", "", "\n\n", "\n# trailer\n", "\n# trailer"]))


def ruamel_layout(text: str) -> FramesLayout | None:
    try:
        return FramesLayout.build(text, compose_fast(text)[1])
    except NoLayout:
        return None


def subset_layout(text: str) -> FramesLayout | None:
    try:
        return FramesLayout.from_subset(text)
    except NoLayout:
        return None


def assert_same_layout(a: FramesLayout | None, b: FramesLayout | None) -> None:
    assert (a is None) == (b is None), (a, b)
    if a is None or b is None:
        return
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert x == y, (name, x, y)


@settings(max_examples=examples(500), deadline=None)
@given(scene_texts())
def test_the_layout_from_key_lines_is_the_layout_from_ruamel_nodes(text: str) -> None:
    assert parse_subset(text) is not None, text  # the generator writes the subset ...
    assert fast_frames(text) is not None, text  # ... and valid scenes
    assert_same_layout(ruamel_layout(text), subset_layout(text))


@pytest.mark.parametrize("n", [1, 2, 50, 2000])
def test_bench_scenes_have_the_same_layout_both_ways(n: int) -> None:
    text = scene_text(n)
    assert subset_layout(text) is not None
    assert_same_layout(ruamel_layout(text), subset_layout(text))


def test_a_flow_style_frames_mapping_has_no_layout_either_way() -> None:
    text = "frametree: 1\nframes: {a: {}, b: {parent: a}}\n"
    assert parse_subset(text) is not None
    assert ruamel_layout(text) is None and subset_layout(text) is None


@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=scene_texts(), ops=st.lists(st.tuples(st.sampled_from(["move", "add", "remove", "meta", "units"]),
                                                  st.integers(0, 100)), min_size=1, max_size=5))
def test_saves_with_either_layout_write_the_same_text(tmp_path, text, ops) -> None:
    files = []
    for name in ("fast.yaml", "careful.yaml"):
        path = tmp_path / name
        path.write_bytes(text.encode())
        files.append((path, SceneFile.open(path)))  # its layout from the key lines ...
    files[1][1]._layout = ruamel_layout(text)  # ... and this one's from ruamel's nodes
    assert_same_layout(files[1][1]._layout, files[0][1]._layout)
    for k, (op, at) in enumerate(ops):
        for _, sf in files:
            tree = sf.tree
            names = list(tree)
            name = names[at % len(names)] if names else None
            if op == "move" and name is not None and tree.parent(name) is not None:
                tree.set_transform(name, Transform.from_translation([at, 0.25, -1]))
            elif op == "add":
                tree.add_frame(f"new{k}", name, Transform.from_rpy([at, 0, 0], degrees=True) if name else None)
            elif op == "remove" and name is not None and not tree.children(name):
                tree.remove_frame(name)
            elif op == "meta" and name is not None:
                tree.set_metadata(name, {"k": at})
            elif op == "units":
                tree.length_unit = f"u{at}"
            sf.save()
        (path, fast), (other, _) = files
        written = path.read_text()
        assert other.read_text() == written
        back = load_scene(path)
        assert list(back) == list(fast.tree)
        for frame in back:
            assert back.parent(frame) == fast.tree.parent(frame)
            assert back.transform(frame).approx_equal(fast.tree.transform(frame), atol=1e-12)
            assert back.metadata(frame) == fast.tree.metadata(frame)
        fresh = ruamel_layout(written)
        assert (fresh is None) == (fast._layout is None)
        if fresh is not None:  # (a layout kept across saves also remembers the indentation of frames gone)
            assert fresh.names == fast._layout.names
            for offsets in ("head", "key", "end"):
                np.testing.assert_array_equal(getattr(fresh, offsets), getattr(fast._layout, offsets))


def test_same_frames_are_those_written_alike_in_both_texts(tmp_path) -> None:
    text = "frametree: 1\nframes:\n  a: {}\n  b:\n    parent: a\n    translation: [1, 2, 3]\n  c: {parent: b}\n"
    edited = text.replace("[1, 2, 3]", "[1, 2, 4]").replace("  c: {parent: b}\n", "  c: {parent: a}\n  d: {}\n")
    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    first.write_text(text)
    second.write_text(edited)
    old, new = SceneFile.open(first), SceneFile.open(second)
    assert new.same_frames(old) == {"a"}
    assert old.same_frames(old) == {"a", "b", "c"}
    second.write_text(edited.replace("  d: {}", "  d: {metadata: {k: &k 1, j: *k}}"))  # aliases: cannot say
    assert SceneFile.open(second).same_frames(old) == set()
    second.write_text(edited.replace("frametree: 1", "frametree: 1\nunits: {angle: rad}"))  # other angles
    assert SceneFile.open(second).same_frames(old) == set()
