"""ROS JSON defects of issue 19 (items 6, 13, and 19's count): stamps split into seconds and
nanoseconds exactly (checked against ``fractions.Fraction``, which is exact), a ``sec`` beyond
the message's integer refused, deep nesting refused located, and the CLI's count of messages."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import frametree as ft
from frametree._cli import main


def moving(stamps: list[float]) -> ft.FrameTree:
    tree = ft.FrameTree()
    tree.add_frame("map")
    tree.add_frame("odom", "map", ft.Transform.from_translation([1, 0, 0]))
    for k, stamp in enumerate(stamps):
        tf = ft.Transform.from_translation([k, 0, 0])
        if k == 0:
            tree.add_frame("base", "odom", tf, stamp=stamp)
        else:
            tree.set_transform("base", tf, stamp=stamp)
    return tree


def exact_ns(stamp: float) -> int:
    """The oracle: the float's exact value in nanoseconds, rounded half to even."""
    return round(Fraction(stamp) * 10**9)


# a float that is the nearest to a whole number of nanoseconds (what a ROS reader makes, what a
# decimal stamp with 9 places or fewer is), or any float from 2**23 s on (floats > 1 ns apart)
ros_stamps = st.builds(lambda sec, ns: float(Fraction(sec * 10**9 + ns, 10**9)),
                       st.integers(0, 2**31 - 2), st.integers(0, 10**9 - 1))  # (2**31 - 1 s + 999999999 ns
# is the float 2**31, a second past what a ROS 2 stamp holds)
late_stamps = st.floats(2.0**23, 2.0**31 - 1, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(ros_stamps, late_stamps), min_size=2, max_size=6, unique=True))
@example([1700000003.75, 1700000004.0])  # written as nanosec 750000128 on main
@example([12.345, 1700000000.123456789])
def test_tf_json_round_trip_keeps_every_stamp(tmp_path_factory, stamps):
    stamps = sorted(stamps)
    tree = moving(stamps)
    path = tmp_path_factory.mktemp("tf") / "tf.json"
    ft.save_tf_json(tree, path)
    messages = json.loads(path.read_text())["transforms"]
    written = [m["header"]["stamp"]["sec"] * 10**9 + m["header"]["stamp"]["nanosec"]
               for m in messages if m["child_frame_id"] == "base"]
    assert written == [exact_ns(s) for s in stamps]
    back = ft.load_tf_json(path)
    assert back.samples("base")[0].tolist() == stamps  # the same floats, bit for bit
    assert back.pose("base", relative_to="map", at=stamps[0]).approx_equal(
        tree.pose("base", relative_to="map", at=stamps[0]), atol=1e-12)


def test_stamps_beyond_the_message_refused_on_export() -> None:
    late = moving([2.0**31 - 2, 2.0**31 + 1])
    with pytest.raises(ft.FrameTreeError, match=r"frame 'base': a ROS 2 stamp is a time up to 2147483647.999999999 s"):
        ft.dumps_tf_json(late)
    assert json.loads(ft.dumps_tf_json(late, ros=1))["transforms"][-1]["header"]["stamp"] == {
        "secs": 2**31 + 1, "nsecs": 0}
    with pytest.raises(ft.FrameTreeError, match=r"stamp_ns: expected a whole number of nanoseconds from 0 to "):
        ft.dumps_tf_json(late, stamp_ns=2**31 * 10**9)


def message(sec: int, key: str = "sec", ns: str = "nanosec") -> dict:
    return {"header": {"stamp": {key: sec, ns: 0}, "frame_id": "a"}, "child_frame_id": "b",
            "transform": {"translation": {"x": 0, "y": 0, "z": 0}, "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}}


@pytest.mark.parametrize(("messages", "error"), [
    ([message(9223372037), message(9223372038)], r"transforms\[0\].header.stamp: expected whole sec from "
                                                 r"-2147483648 to 2147483647 \(ROS 2's int32\)"),
    ([message(1), message(2**31)], r"transforms\[1\].header.stamp: expected whole sec from"),
    ([message(-1, "secs", "nsecs"), message(1, "secs", "nsecs")],
     r"transforms\[0\].header.stamp: expected whole secs from 0 to 4294967295 \(ROS 1's uint32\)"),
])
def test_seconds_beyond_the_message_refused(tmp_path: Path, messages, error) -> None:
    path = tmp_path / "tf.json"
    path.write_text(json.dumps({"transforms": messages}))
    with pytest.raises(ft.FormatError, match=error) as info:  # on main: OverflowError
        ft.load_tf_json(path)
    assert str(info.value).startswith(f"{path}: ")


def test_negative_ros2_seconds_still_read(tmp_path: Path) -> None:
    path = tmp_path / "tf.json"
    path.write_text(json.dumps({"transforms": [message(-2), message(-1)]}))
    assert ft.load_tf_json(path).samples("b")[0].tolist() == [-2.0, -1.0]


def test_deep_nesting_is_a_located_format_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "tf.json"
    path.write_text('{"transforms": [\n  ' + "[" * 5000 + "]" * 5000 + "]}")
    with pytest.raises(ft.FormatError) as info:  # on main: RecursionError
        ft.load_tf_json(path)
    assert str(info.value) == (f"{path}:2:101: nested too deeply: expected at most 100 levels of arrays and "
                               "objects, got more")
    assert main(["import", str(path)]) == 3
    assert capsys.readouterr().err == f"frametree: {info.value}\n"


def test_brackets_in_strings_are_not_nesting(tmp_path: Path) -> None:
    path = tmp_path / "tf.json"
    odd = '[{\\"\\\\' * 50  # brackets, escaped quotes and backslashes, all inside the frame id
    text = json.dumps({"transforms": [message(1), message(2)]}).replace('"frame_id": "a"', f'"frame_id": "a{odd}"')
    path.write_text(text)
    assert ft.load_tf_json(path).parent("b") == "a" + json.loads(f'"{odd}"')
    exactly = tmp_path / "deep.json"
    exactly.write_text("[" * 97 + json.dumps(message(1)) + "]" * 97)  # 100 levels: message, header, stamp
    with pytest.raises(ft.FormatError, match=r"expected a TransformStamped"):  # read, and refused for its shape
        ft.load_tf_json(exactly)
    text = "[" * 98 + json.dumps(message(1)) + "]" * 98
    exactly.write_text(text)
    column = text.index('{"sec"') + 1
    with pytest.raises(ft.FormatError, match=rf"deep.json:1:{column}: nested too deeply"):
        ft.load_tf_json(exactly)  # at the stamp's brace, level 101


def test_cli_export_counts_the_messages_it_writes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tree = moving([1.0, 2.0, 3.0, 4.0])  # 2 edges, one of them moving with 4 samples: 5 messages
    scene = tmp_path / "scene.yaml"
    ft.save_scene(tree, scene)
    out = tmp_path / "tf.json"
    assert main(["export", str(scene), "-o", str(out)]) == 0
    count = len(json.loads(out.read_text())["transforms"])
    assert count == 5
    assert capsys.readouterr().out == f"{out}: {count} transforms for 2 edges from {scene}\n"
    assert np.array_equal(ft.load_tf_json(out).samples("base")[0], [1.0, 2.0, 3.0, 4.0])
