"""Keyframed scenes on the fast path (``_scene._bulk_keyframes``): exactly what the careful
path gives, or a refusal.

The oracle is the careful path alone, ``load_text(text, "<t>", try_fast=False)`` (ruamel's
YAML 1.2 and the pydantic models), on random keyframed scenes in the shapes frametree
saves and the docs write (several rotation forms, both angle units, long turns, mistakes).
When the fast path reads a text, the careful path reads it too, to the same names,
parents, poses, and to bit-identical stamps and samples of every moving frame (the
samples a long turn adds included); when it refuses, ``loads_scene`` gives what the
careful path gives, or a ``SceneError`` whose every problem has a line.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from quick import examples

import frametree
from frametree._scene import _load
from frametree._scene._bulk import fast_frames

from bench.trajectory import trajectory_text
from test_scene_fast_scenes import _assert_same, _bits, _careful


def _assert_same_motions(got: object, careful: _load.Loaded, text: str) -> None:
    _assert_same(got, careful, text)
    motions = got.motions  # type: ignore[attr-defined]
    assert [m[:2] for m in motions] == [m[:2] for m in careful.motions], text
    for (_, _, stamps, samples), (_, _, want_stamps, want_samples) in zip(motions, careful.motions):
        assert _bits(stamps) == _bits(want_stamps), (text, stamps, want_stamps)
        assert _bits(samples._dq) == _bits(want_samples._dq), (text, samples._dq, want_samples._dq)
    tree, want = got.tree, careful.tree  # type: ignore[attr-defined]
    for name in want:
        assert tree.is_dynamic(name) == want.is_dynamic(name), (name, text)
        if want.is_dynamic(name):
            assert tree.interpolation(name) == want.interpolation(name), (name, text)
            (t, tf), (t_want, tf_want) = tree.samples(name), want.samples(name)
            assert _bits(t) == _bits(t_want) and _bits(tf._dq) == _bits(tf_want._dq), (name, text)


def _rule(text: str) -> bool:
    """Fast and careful paths agree on ``text``, or the fast path refuses and ``loads_scene``
    still gives the careful path's outcome; True when the fast path read it."""
    got = fast_frames(text)
    careful = _careful(text)
    if got is not None:
        assert not isinstance(careful, frametree.SceneError), f"read a text the careful path refuses:\n{text}\n{careful}"
        _assert_same_motions(got, careful, text)
        return True
    try:
        frametree.loads_scene(text, source="s.yaml")
    except frametree.SceneError as exc:
        assert isinstance(careful, frametree.SceneError), f"refused what the careful path loads:\n{text}"
        assert exc.problems and all(p.line is not None and p.column is not None for p in exc.problems), exc.problems
    else:
        assert not isinstance(careful, frametree.SceneError), f"loaded what the careful path refuses:\n{text}"
    return False


# ---------------------------------------------------------------- random keyframed scenes
_WORDS = {"rotation:wxyz": 4, "rotation:xyzw": 4, "rotation:rpy": 3, "rotation:axis": 3}


@st.composite
def _number(draw: st.DrawFn, low: float = -3.0, high: float = 3.0) -> str:
    x = draw(st.floats(low, high, allow_nan=False))
    form = draw(st.sampled_from(["repr", "short", "int", "exp", "neg0"]))
    if form == "repr":
        return repr(x)
    if form == "short":
        return f"{x:.3f}"
    if form == "int":
        return str(int(x))
    if form == "exp":
        return f"{x:.4e}"
    return "-0.0"


@st.composite
def _keyframe(draw: st.DrawFn, t: str, rotation: str | None, translated: bool, step: float, k: int) -> str:
    fields = [f"t: {t}"]
    parts = []
    if translated:
        parts.append("translation: [" + ", ".join(draw(_number()) for _ in range(3)) + "]")
    if rotation == "rotation:axis":
        axis = draw(st.sampled_from(["[0, 0, 1]", "[0, 0, -1]", "[1, 0, 0]", "[0.6, 0.8, 0]", None]))
        axis = axis or "[" + ", ".join(draw(_number()) for _ in range(3)) + "]"
        angle = draw(st.one_of(st.just(f"{k * step:.6g}"), _number(-400.0, 400.0)))
        parts.append(f"rotation: {{axis: {axis}, angle: {angle}}}")
    elif rotation == "rotation:rpy":
        parts.append("rotation: {rpy: [" + ", ".join(draw(st.one_of(st.just(f"{k * step:.6g}"), _number(-200.0, 200.0)))
                                                    for _ in range(3)) + "]}")
    elif rotation is not None:
        parts.append(f"rotation: {{{rotation[9:]}: [" + ", ".join(draw(_number()) for _ in range(4)) + "]}")
    if parts and draw(st.booleans()):
        parts.reverse()  # rotation before translation, as the docs write one
    return "{" + ", ".join(fields + parts) + "}"


_NUMBER_MUTATIONS = ["01", ".5", "1.", "+1", "-.5", "1e999", "nan", "true", "1_0", "0x1F", "1e5", "-0", "2E-3"]
_MUTATIONS = [*_NUMBER_MUTATIONS, "covariance", "comment", "blank", "spacing", "order", "tab", "@", "misplaced"]


@st.composite
def _keyframed_scenes(draw: st.DrawFn) -> str:
    unit = draw(st.sampled_from(["deg", "rad", None]))
    lines = ["frametree: 1"] + ([f"units: {{angle: {unit}, length: m}}"] if unit else []) + [
        "frames:", "  world: {}", "  base:", "    parent: world", "    translation: [0, 0, 1]"]
    for f in range(draw(st.integers(1, 3))):
        lines += [f"  mover{f}:", f"    parent: {draw(st.sampled_from(['world', 'base']))}"]
        method = draw(st.sampled_from([None, "linear", "sclerp", "step"]))
        if method:
            lines.append(f"    interpolation: {method}")
        count = draw(st.integers(0, 6))
        if count == 0:
            lines.append("    keyframes: []")
            continue
        lines.append("    keyframes:" + draw(st.sampled_from(["", "  # a comment", " "])))
        mixed = draw(st.booleans())
        rotation = draw(st.sampled_from([None, *_WORDS]))
        translated = draw(st.booleans())
        step = draw(st.sampled_from([10.0, 90.0, 180.0, 270.0, 0.5]))
        time = 0.0
        for k in range(count):
            if mixed:
                rotation = draw(st.sampled_from([None, *_WORDS]))
                translated = draw(st.booleans())
            time += draw(st.sampled_from([0.5, 1.0, 0.001, 7.25]))
            t = draw(st.sampled_from([f"{time:.6g}", repr(time)]))
            lines.append("      - " + draw(_keyframe(t, rotation, translated, step, k)))
        lines += draw(st.sampled_from([[], ["  static:", "    parent: base", "    rotation: {rpy: [1, 2, 3]}"]]))
    text = "\n".join(lines) + "\n"
    mutation = draw(st.sampled_from(_MUTATIONS + [""] * 15))
    keyframe_lines = [i for i, line in enumerate(lines) if line.startswith("      - ")]
    if mutation and keyframe_lines:
        i = draw(st.sampled_from(keyframe_lines))
        line = lines[i]
        if mutation in _NUMBER_MUTATIONS:  # one number written another way: in t, or in a list
            where = draw(st.sampled_from([r"\{t: [^,}]+", r"\[[^,\]]+"]))
            line = re.sub(where, lambda m: m.group(0)[:m.group(0).index(" ") + 1 if "t:" in m.group(0) else 1]
                          + mutation, line, count=1)
        elif mutation == "covariance":
            line = line[:-1] + ", covariance: {sigma: [1, 1, 1, 1, 1, 1]}}"
        elif mutation == "comment":
            line += "  # a note"
        elif mutation == "blank":
            line += "\n"
        elif mutation == "spacing":
            line = line.replace(", ", ",", 1)
        elif mutation == "order":
            line = line.replace("{t: ", "{t: 99, u: ", 1)
        elif mutation == "tab":
            line = line.replace(" ", "\t", 1)
        elif mutation == "@":
            line += " # @"
        elif mutation == "misplaced":  # a number split in two here, one left out of a later keyframe
            line = re.sub(r", (-?[0-9])([0-9.])", r",\1 \2", line, count=1)
            later = [k for k in keyframe_lines if k > i]
            if later:
                k = draw(st.sampled_from(later))
                lines[k] = re.sub(r", -?[0-9][^,\]]*", ", ", lines[k], count=1)
        lines[i] = line
        text = "\n".join(lines) + "\n"
    return text


@settings(max_examples=examples(400), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_keyframed_scenes())
def test_random_keyframed_scenes_read_as_the_careful_path_or_are_handed_over(text: str) -> None:
    _rule(text)


def test_the_random_keyframed_scenes_reach_the_fast_path() -> None:
    """The generator above is not all refusals: a good share of what it draws is read (and agrees)."""
    read = []

    @settings(max_examples=examples(120), deadline=None, database=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(_keyframed_scenes())
    def draw(text: str) -> None:
        read.append(_rule(text))

    draw()
    # (many draws are mistakes, refused by both paths: about a sixth are read, 109 of 600
    # derandomized draws measured; which draws those are depends on what else the session
    # imported, so the bar is some four standard deviations below that)
    assert sum(read) >= len(read) // 20, read
    assert all(_rule(text) for text in (trajectory_text(2, 7), trajectory_text(3, 2, seed=1)))


# ---------------------------------------------------------------- the shapes frametree saves and the docs write
def _saved(tmp_path: object, method: str, rotations: frametree.Transform) -> str:
    tree = frametree.FrameTree()
    tree.add_frame("world")
    tree.add_frame("arm", parent="world", transform=frametree.Transform.identity())
    tree.make_dynamic("arm", interpolation=method)
    tree.set_transform("arm", rotations, stamp=np.arange(len(rotations)) * 0.25)
    tree.add_frame("tool", parent="arm", transform=frametree.Transform.from_translation([0.1, 0, 0]))
    path = tmp_path / "saved.yaml"  # type: ignore[operator]
    frametree.save_scene(tree, path)
    return path.read_text()


DOCS = """frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  turntable:
    parent: world
    keyframes:                 # interpolation: linear, the default (tf2's)
      - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 2, rotation: {axis: [0, 0, 1], angle: 90}}
  spinner:
    parent: turntable
    interpolation: sclerp
    keyframes:
      - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 2, rotation: {axis: [0, 0, 1], angle: 270}, translation: [0, 0, 1]}
"""


@pytest.mark.parametrize("method", ["linear", "sclerp", "step"])
def test_keyframes_as_frametree_saves_them_take_the_fast_path(tmp_path, monkeypatch, method: str) -> None:
    rng = np.random.default_rng(3)
    rotations = frametree.Transform.from_axis_angle(rng.normal(size=(6, 3)), rng.uniform(-3, 3, 6),
                                                    translation=rng.normal(size=(6, 3)))
    text = _saved(tmp_path, method, rotations)
    assert "keyframes:\n      - {t: 0.0, translation: [" in text  # (the shape this test is about)
    assert _rule(text)
    _refuse_the_careful_path(monkeypatch)
    tree = frametree.loads_scene(text)
    np.testing.assert_allclose(tree.pose("arm", relative_to="world", at=0.5).as_matrix(),
                               rotations[2].as_matrix(), atol=1e-12)  # (the oracle: what was saved)


def _refuse_the_careful_path(monkeypatch: pytest.MonkeyPatch) -> None:
    def careful(*args: object, **kwargs: object) -> None:
        raise AssertionError("the careful path was taken")
    monkeypatch.setattr(_load, "load_text", careful)
    monkeypatch.setattr(_load, "_fast", careful)
    monkeypatch.setattr(_load, "_slow", careful)


def test_keyframes_as_the_docs_write_them_take_the_fast_path(tmp_path, monkeypatch) -> None:
    assert _rule(DOCS)
    turntable = open("scenes/turntable.yaml").read()  # several shapes of keyframe in one frame
    assert _rule(turntable)
    _refuse_the_careful_path(monkeypatch)
    tree = frametree.loads_scene(DOCS)
    # a quarter turn in two seconds: 45 degrees at t = 1 (oracle: the rotation written by hand)
    c = np.cos(np.radians(45.0))
    np.testing.assert_allclose(tree.pose("turntable", relative_to="world", at=1.0).as_matrix()[:3, :3],
                               [[c, -c, 0], [c, c, 0], [0, 0, 1]], atol=1e-12)
    # 270 degrees as written is three quarter turns the long way: intermediate samples make it so
    stamps, _ = tree.samples("spinner")
    assert len(stamps) > 2
    path = tmp_path / "turntable.yaml"
    path.write_text(turntable)
    assert frametree.load_scene(path).is_dynamic("platter")


@pytest.mark.parametrize("text, line", [
    (DOCS.replace("{t: 2, rotation: {axis: [0, 0, 1], angle: 90}}", "{t: 0, rotation: {axis: [0, 0, 1], angle: 90}}"),
     9),
    (DOCS.replace("{axis: [0, 0, 1], angle: 90}", "{wxyz: [0, 0, 0, 0]}"), 9),
    (DOCS.replace("{axis: [0, 0, 1], angle: 90}", "{axis: [0, 0, 0], angle: 90}"), 9),
    (DOCS.replace("angle: 270}, translation: [0, 0, 1]", "angle: 270}, translation: [0, 0, 1], covariance: [1]"),
     15),
    (DOCS.replace("{t: 2, rotation: {axis: [0, 0, 1], angle: 90}}", "{t: 2, rotation: {axis: [1, 0, 0], angle: 200}}"),
     9),
    (DOCS.replace("    keyframes:                 #", "    translation: [1, 2, 3]\n    keyframes:  #"), 8),
    (DOCS.replace("interpolation: sclerp", "interpolation: cubic"), 12),
])
def test_bad_keyframes_are_handed_over_and_located(text: str, line: int) -> None:
    assert fast_frames(text) is None
    with pytest.raises(frametree.SceneError) as info:
        frametree.loads_scene(text, source="s.yaml")
    assert all(p.line is not None and p.column is not None for p in info.value.problems), info.value.problems
    assert line in [p.line for p in info.value.problems], info.value.problems
    assert str(info.value).startswith(f"s.yaml:{info.value.problems[0].line}:")


def test_a_save_after_a_fast_load_keeps_the_keyframes_text(tmp_path) -> None:
    path = tmp_path / "docs.yaml"
    path.write_text(DOCS)
    sf = frametree.SceneFile.open(path)
    sf.tree.add_frame("extra", parent="world", transform=frametree.Transform.from_translation([1, 0, 0]))
    sf.save()
    text = path.read_text()
    assert text.startswith(DOCS.rstrip("\n"))
    assert _rule(text)


@pytest.mark.parametrize("text", [
    DOCS.replace("\n      - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}", "\n    - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}"),
    DOCS.replace("      - {t", "  - {t"),  # items less indented than their key: not YAML
    DOCS.replace("      - {t", "    - {t"),  # items as indented as their key: YAML's block sequence still
    DOCS.replace("angle: 90}}\n", "angle: 90}}\n      # a comment among the keyframes\n"),
    DOCS.replace("angle: 90}}\n", "angle: 90}}\n        more: 1\n"),
    DOCS.replace("  spinner:\n", "  spinner:\n    metadata:\n      keyframes:\n        - {t: 0}\n"),
    DOCS.replace("{t: 0, rotation", "{t: 0, t: 1, rotation"),
    DOCS + "# keyframes:\n#   - {t: 0}\n",
    # a number too many in one keyframe and one too few in the next: the counts and the text
    # between the numbers agree with the shape's, the places of the numbers do not
    DOCS.replace("angle: 90}}\n", "angle: 90}}\n      - {t: 3, rotation: {axis: [0,5 0, 1], angle: 90}}\n"
                 "      - {t: 4, rotation: {axis: [0, , 1], angle: 90}}\n", 1),
])
def test_keyframe_blocks_the_fast_path_does_not_take_whole_are_handed_over(text: str) -> None:
    _rule(text)


@pytest.mark.parametrize("angle", ["1e308", "-1e308", "1e12", "360001"])
def test_a_turn_of_too_many_whole_turns_is_refused_and_located(angle: str) -> None:
    """An axis/angle turn needing more intermediate samples than fit (1e308 degrees: 1e306 of
    them) is a located problem on both paths, not a TypeError or a MemoryError."""
    text = DOCS.replace("angle: 90}", f"angle: {angle}}}")
    assert not _rule(text)
    with pytest.raises(frametree.SceneError) as info:
        frametree.loads_scene(text, source="s.yaml")
    assert [(p.line, p.column) for p in info.value.problems] == [(9, 16)], info.value.problems
    assert "1000 whole turns" in str(info.value)
    assert _rule(DOCS.replace("angle: 90}", "angle: 360000}"))  # (1000 whole turns: honoured)
