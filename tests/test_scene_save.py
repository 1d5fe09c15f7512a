"""Saving keeps what people wrote: byte-for-byte checks on real files edited through the API."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from quick import examples

import frametree
from frametree import FrameTree, SceneError, Transform
from frametree import SceneFile, dumps_scene, load_scene, loads_scene, save_scene

SCENES = Path(__file__).resolve().parent.parent / "scenes"

ROOM = """\
# My room.   (a comment at the top, with odd   spacing)
frametree: 1
units: {angle: deg, length: m}   # metres

frames:
  # The floor is the root.
  room: {}

  # A table, turned a quarter.
  table:
    parent: room
    translation: [2, 1.5, 0]   # by the window
    rotation: {axis: [0, 0, 1], angle: 90}

  cup: {parent: table, translation: [0.3, 0.1, 0.75], metadata: {mesh: cup.obj}}

  # The lamp
  # hangs from the ceiling.
  lamp:
    parent: room
    rotation: {rpy: [180, 0, 0]}
    translation: [1, 1, 2.5]
# end of file
"""


def write(tmp_path: Path, text: str, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    return path


def same_poses(a: FrameTree, b: FrameTree, atol: float = 1e-12) -> None:
    assert set(a) == set(b)
    for name in a:
        assert a.parent(name) == b.parent(name), name
        assert a.transform(name).approx_equal(b.transform(name), atol=atol), name
        assert a.metadata(name) == b.metadata(name), name
    assert a.length_unit == b.length_unit


@pytest.mark.parametrize("scene", sorted(p.name for p in SCENES.glob("*.yaml")))
def test_loaded_and_saved_unchanged_is_byte_for_byte(tmp_path, scene):
    original = (SCENES / scene).read_bytes()
    path = write(tmp_path, original.decode())
    tree = load_scene(path)
    save_scene(tree, path)
    assert path.read_bytes() == original
    sf = SceneFile.open(path)
    sf.save()
    assert path.read_bytes() == original
    same_poses(load_scene(path), tree)


def test_set_transform_rewrites_only_that_frame(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    sf.tree.set_transform("cup", Transform.from_translation([0.5, 0.0, 0.75]))
    sf.save()
    expected = ROOM.replace(
        "  cup: {parent: table, translation: [0.3, 0.1, 0.75], metadata: {mesh: cup.obj}}\n",
        "  cup:\n    parent: table\n    translation: [0.5, 0.0, 0.75]\n    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n"
        "    metadata:\n      mesh: cup.obj\n")
    assert path.read_text() == expected
    assert "{axis: [0, 0, 1], angle: 90}" in path.read_text()  # the authored form survives
    same_poses(load_scene(path), sf.tree)


def test_add_remove_reparent_and_metadata(tmp_path):
    path = write(tmp_path, ROOM)
    tree = load_scene(path)
    tree.add_frame("book", "table", Transform.from_translation([0.1, 0.2, 0.8]), metadata={"title": "Dune"})
    tree.remove_frame("lamp")
    tree.set_metadata("room", {"owner": "me"})
    save_scene(tree, path)
    expected = ROOM.replace("  room: {}\n", "  room:\n    metadata:\n      owner: me\n")
    expected = expected.replace("""
  # The lamp
  # hangs from the ceiling.
  lamp:
    parent: room
    rotation: {rpy: [180, 0, 0]}
    translation: [1, 1, 2.5]
""", """
  book:
    parent: table
    translation: [0.1, 0.2, 0.8]
    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}
    metadata:
      title: Dune
""")
    assert path.read_text() == expected
    same_poses(load_scene(path), tree)

    tree = load_scene(path)
    tree.reparent("cup", "room")  # keeps the cup where it is, so its edge changes
    save_scene(tree, path)
    text = path.read_text()
    assert "  cup:\n    parent: room\n    translation: [1.9, 1.8, 0.75]\n" in text
    assert "rotation: {wxyz: [0.7071067811865476, 0.0, 0.0, 0.7071067811865475]}" in text
    same_poses(load_scene(path), tree)


def test_removed_frames_go_with_their_comments_and_blank_lines_stay_tidy(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    sf.tree.remove_frame("table", children="delete")
    sf.save()
    assert path.read_text() == ROOM.replace("""  # A table, turned a quarter.
  table:
    parent: room
    translation: [2, 1.5, 0]   # by the window
    rotation: {axis: [0, 0, 1], angle: 90}

  cup: {parent: table, translation: [0.3, 0.1, 0.75], metadata: {mesh: cup.obj}}

""", "")
    sf.tree.remove_frame("lamp")
    sf.save()
    assert path.read_text() == """\
# My room.   (a comment at the top, with odd   spacing)
frametree: 1
units: {angle: deg, length: m}   # metres

frames:
  # The floor is the root.
  room: {}
# end of file
"""


def test_value_set_back_is_not_rewritten(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    old = sf.tree.transform("table")
    sf.tree.set_transform("table", Transform.identity())
    sf.tree.set_transform("table", old)
    sf.tree.set_metadata("cup", {"mesh": "cup.obj"})
    sf.save()
    assert path.read_text() == ROOM


def test_repeated_saves_keep_splicing(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    for k in range(5):
        sf.tree.set_transform("cup", Transform.from_translation([k, 0, 0]))
        sf.tree.add_frame(f"extra{k}", "room")
        sf.save()
        assert sf.text == path.read_text()
        assert path.read_text().startswith(ROOM.split("  cup:")[0])
        same_poses(load_scene(path), sf.tree)
    text = path.read_text()
    assert text.index("extra0") < text.index("extra4")
    assert "    rotation: {rpy: [180, 0, 0]}\n    translation: [1, 1, 2.5]\n" in text


def test_new_frames_in_a_compact_file_follow_its_style(tmp_path):
    text = "frametree: 1\nframes:\n  a: {}\n  b: {parent: a}\n"
    path = write(tmp_path, text)
    tree = load_scene(path)
    tree.add_frame("c", "b", Transform.from_translation([1, 2, 3]))
    save_scene(tree, path)
    assert path.read_text() == text + ("  c:\n    parent: b\n    translation: [1.0, 2.0, 3.0]\n"
                                       "    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\n")


def test_crlf_and_missing_final_newline_are_kept(tmp_path):
    text = "frametree: 1\r\nframes:\r\n  a: {}  # root\r\n  b: {parent: a}"
    path = write(tmp_path, text)
    sf = SceneFile.open(path)
    sf.save()
    assert path.read_bytes() == text.encode()
    sf.tree.add_frame("c", "a")
    sf.save()
    assert path.read_bytes() == (text + "\r\n  c:\r\n    parent: a\r\n    translation: [0.0, 0.0, 0.0]\r\n"
                                 "    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}\r\n").encode()


def test_flow_style_frames_fall_back_to_the_canonical_form(tmp_path):
    path = write(tmp_path, "frametree: 1\nframes: {a: {}, b: {parent: a, translation: [1, 2, 3]}}\n")
    tree = load_scene(path)
    tree.add_frame("c", "a")
    save_scene(tree, path)
    assert path.read_text() == dumps_scene(tree)
    same_poses(load_scene(path), tree)


def test_empty_frames_and_length_unit_edits(tmp_path):
    path = write(tmp_path, "frametree: 1\nunits: {angle: rad, length: m}\nframes: {}   # nothing yet\n")
    sf = SceneFile.open(path)
    assert sf.angle_unit == "rad"
    sf.tree.add_frame("world")
    sf.tree.length_unit = "mm"
    sf.save()
    assert path.read_text() == "frametree: 1\nunits: {angle: rad, length: mm}\nframes:   # nothing yet\n  world: {}\n"
    assert load_scene(path).length_unit == "mm"


def test_tree_built_in_code_saves_a_clean_file(tmp_path):
    tree = FrameTree(length_unit="cm")
    tree.add_frame("scene")
    tree.add_frame("container", "scene", Transform.from_axis_angle([0, 1, 0], 30, degrees=True))
    tree.add_frame("prop", "container", Transform.from_translation([0, 0, 100]), metadata={"mesh": "prop.obj"})
    tree.add_frame("odd name: 1", "scene")
    expected = """\
frametree: 1
units: {angle: deg, length: cm}
frames:
  scene: {}
  container:
    parent: scene
    translation: [0.0, 0.0, 0.0]
    rotation: {wxyz: [0.9659258262890683, 0.0, 0.25881904510252074, 0.0]}
  prop:
    parent: container
    translation: [0.0, 0.0, 100.0]
    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}
    metadata:
      mesh: prop.obj
  "odd name: 1":
    parent: scene
    translation: [0.0, 0.0, 0.0]
    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}
"""
    assert dumps_scene(tree) == expected
    path = tmp_path / "new.yaml"
    save_scene(tree, path)
    assert path.read_text() == expected
    sf = SceneFile.new(tmp_path / "other.yaml", tree)
    sf.save()
    assert (tmp_path / "other.yaml").read_text() == expected
    assert dumps_scene(FrameTree()) == "frametree: 1\nunits: {angle: deg, length: m}\nframes: {}\n"
    same_poses(loads_scene(expected), tree)


def test_canonical_translation_has_no_rounding_noise():
    tree = FrameTree()
    tree.add_frame("a")
    tree.add_frame("b", "a", Transform.from_axis_angle([1, 2, 3], 77, degrees=True, translation=[0.1, 0.2, 0.3]))
    text = dumps_scene(tree)
    assert "translation: [0.1, 0.2, 0.3]" in text
    same_poses(loads_scene(text), tree, atol=1e-14)


# ------------------------------------------------------------------ atomic writes
@pytest.mark.parametrize("how", ["rename", "exchange"])
def test_a_failure_before_the_rename_leaves_the_old_file(tmp_path, monkeypatch, how):
    from frametree._scene import _atomic

    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    sf.tree.set_transform("cup", Transform.from_translation([9, 9, 9]))

    def boom(src, dst):
        raise OSError("disk on fire")

    if how == "rename":  # the plain rename, where there is no atomic exchange
        monkeypatch.setattr(_atomic, "_exchanger", lambda: None)
        monkeypatch.setattr(os, "replace", boom)
    else:
        monkeypatch.setattr(_atomic, "_exchanger", lambda: boom)
    with pytest.raises(OSError, match="disk on fire"):
        sf.save()
    assert path.read_text() == ROOM
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.yaml"]  # no temp file left
    monkeypatch.undo()
    sf.save()  # the change was not lost and is written now
    assert "translation: [9.0, 9.0, 9.0]" in path.read_text()


def test_a_failure_while_writing_leaves_the_old_file(tmp_path, monkeypatch):
    path = write(tmp_path, ROOM)
    tree = load_scene(path)
    tree.remove_frame("lamp")
    real_fsync = os.fsync
    calls = []

    def failing_fsync(fd):
        calls.append(fd)
        raise OSError("fsync failed")

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(OSError):
        save_scene(tree, path)
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert calls and path.read_text() == ROOM
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.yaml"]


def test_writes_keep_permissions_and_follow_symlinks(tmp_path):
    path = write(tmp_path, ROOM)
    path.chmod(0o640)
    link = tmp_path / "link.yaml"
    link.symlink_to(path)
    tree = load_scene(link)
    tree.add_frame("x", "room")
    save_scene(tree, link)
    assert link.is_symlink() and "  x:\n" in path.read_text()
    assert (path.stat().st_mode & 0o777) == 0o640


# ------------------------------------------------------------------ reload
def test_reload_picks_up_valid_changes_only(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    assert sf.reload() is False
    path.write_text(ROOM.replace("angle: 90", "angle: 45"))
    os.utime(path, ns=(1, 1))
    assert sf.reload() is True
    np.testing.assert_allclose(sf.tree.transform("table").as_rotation_matrix()[0, 0], np.cos(np.pi / 4))
    old_tree = sf.tree
    path.write_text(ROOM.replace("parent: room", "parent: nowhere", 1))
    os.utime(path, ns=(2, 2))
    assert sf.reload() is False
    assert sf.tree is old_tree and "nowhere" in str(sf.reload_error)
    sf.tree.add_frame("y", "room")
    with pytest.raises(frametree.SceneChangedError, match="changed on disk"):
        sf.save()  # the broken file is someone's edit: not overwritten by accident
    sf.save(overwrite=True)  # ... only on purpose
    assert load_scene(path).parent("y") == "room"


# ------------------------------------------------------------------ the round-trip promise
names = st.text(alphabet="abcxyz_-/0 :.é", min_size=1, max_size=6)
numbers = st.floats(min_value=-100, max_value=100, allow_nan=False)


@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(data=st.data())
def test_load_save_load_keeps_poses(tmp_path_factory, data):
    n = data.draw(st.integers(1, 12))
    frame_names = data.draw(st.lists(names, min_size=n, max_size=n, unique=True))
    tree = FrameTree()
    for i, name in enumerate(frame_names):
        parent = None if i == 0 or data.draw(st.booleans()) and i < 2 else frame_names[data.draw(st.integers(0, i - 1))]
        tf = None
        if parent is not None:
            q = data.draw(st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
                lambda v: np.linalg.norm(v) > 1e-3))
            t = data.draw(st.lists(numbers, min_size=3, max_size=3))
            tf = Transform.from_quaternion(q, translation=t)
        tree.add_frame(name, parent, tf, metadata=data.draw(st.sampled_from([None, {"k": 1}, {"on": "yes"}])))
    text = dumps_scene(tree)
    loaded = loads_scene(text)
    same_poses(loaded, tree)
    path = tmp_path_factory.mktemp("rt") / "s.yaml"
    path.write_text(text)
    sf = SceneFile.open(path)
    victim = data.draw(st.sampled_from(frame_names))
    if sf.tree.parent(victim) is not None:
        sf.tree.set_transform(victim, Transform.from_rpy(data.draw(st.lists(numbers, min_size=3, max_size=3)),
                                                         degrees=True))
    sf.save()
    same_poses(load_scene(path), sf.tree)


def test_large_translations_round_trip_to_full_precision():
    tree = FrameTree()
    tree.add_frame("a")
    t = [12345.678901234567, -9876.54321, 1e-7]
    tree.add_frame("b", "a", Transform.from_axis_angle([1, 1, 0], 33, degrees=True, translation=t))
    back = loads_scene(dumps_scene(tree)).transform("b")
    # 1e-15 of the scale (1e4): the float resolution of t = 2 d r* at that size
    np.testing.assert_allclose(back.translation, tree.transform("b").translation, rtol=1e-15, atol=1e-11)


def test_one_edit_in_a_big_file_is_cheap(tmp_path, monkeypatch):
    body = "".join(f"  f{i}: {{parent: root, translation: [{i}, 0, 0]}}  # frame {i}\n" for i in range(3000))
    path = write(tmp_path, "frametree: 1\nframes:\n  root: {}\n" + body)
    sf = SceneFile.open(path)
    sf.tree.set_transform("f1500", Transform.from_translation([1, 2, 3]))

    def no_reparse(*args, **kwargs):
        raise AssertionError("the save read the whole text again")

    from frametree._scene._layout import FramesLayout

    for how in ("build", "from_subset"):  # the layout read at open is shifted, not read again
        monkeypatch.setattr(FramesLayout, how, no_reparse)
    sf.save()
    monkeypatch.undo()
    text = path.read_text()
    assert "  f1499: {parent: root, translation: [1499, 0, 0]}  # frame 1499\n  f1500:  # frame 1500\n" \
        "    parent: root\n" in text
    assert text.endswith("  f2999: {parent: root, translation: [2999, 0, 0]}  # frame 2999\n")


# ------------------------------------------------------------------ random edit sequences
MIXED = """\
# header comment
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  # a block frame
  base:
    parent: world
    translation: [1, 0, 0]
    # a comment inside
    rotation: {rpy: [0, 0, 90]}

  arm: {parent: base, translation: [0, 0, 1]}   # trailing comment
  hand: {parent: arm, rotation: {axis: [1, 0, 0], angle: 45}}

  # two comment lines
  # above the camera
  camera:
    parent: hand
    metadata:
      model: x
      notes: |
        a block scalar
        over two lines
  lamp: {parent: world, translation: [0, 0, 3]}
# trailer
"""


def frame_blocks(text: str, layout) -> dict[str, str]:
    return {n: text[int(layout.key[i]):int(layout.end[i])] for i, n in enumerate(layout.names)}


@settings(max_examples=examples(30), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(ops=st.lists(st.tuples(st.sampled_from(["move", "add", "remove", "meta", "reparent", "units", "none"]),
                              st.integers(0, 1000)), min_size=1, max_size=8))
def test_random_edit_sequences_keep_untouched_text_and_offsets(tmp_path, ops):
    from frametree._scene._layout import FramesLayout
    from frametree._scene._yaml import compose_fast

    for text in (MIXED, COMPACT, MIXED.replace("\n", "\r\n")):
        check_edit_sequence(tmp_path, text, ops, FramesLayout, compose_fast)


COMPACT = """# header comment
frametree: 1
frames:
  world:  {}
  base:   {parent: world, translation: [1, 0, 0], rotation: {rpy: [0, 0, 90]}}
  arm:    {parent: base, translation: [0, 0, 1]}
  hand:   {parent: arm, rotation: {axis: [1, 0, 0], angle: 45}}
  camera: {parent: hand, metadata: {model: x}}
  lamp:   {parent: world, translation: [0, 0, 3]}
units: {length: m}  # at the end, and no final newline"""


def check_edit_sequence(tmp_path, text, ops, FramesLayout, compose_fast):
    path = tmp_path / "mixed.yaml"
    path.write_bytes(text.encode())
    first_line, last_line = text.splitlines()[0], text.splitlines()[-1]
    sf = SceneFile.open(path)
    original = frame_blocks(text, sf._layout)
    touched: set[str] = set()
    counter = 0
    for op, k in ops:
        names = list(sf.tree)
        name = names[k % len(names)]
        if op == "move" and sf.tree.parent(name) is not None:
            sf.tree.set_transform(name, Transform.from_translation([k, 0.5, -1]))
            touched.add(name)
        elif op == "add":
            counter += 1
            sf.tree.add_frame(f"new{counter}", name, Transform.from_rpy([k, 0, 0], degrees=True))
        elif op == "remove" and not sf.tree.children(name) and len(names) > 1:
            sf.tree.remove_frame(name)
            touched.add(name)
        elif op == "meta":
            sf.tree.set_metadata(name, {"k": k})
            touched.add(name)
        elif op == "reparent" and sf.tree.parent(name) is not None and name != "base":
            sf.tree.reparent(name, "world")
            touched.add(name)
        elif op == "units":
            sf.tree.length_unit = f"u{k}"
        sf.save()
        text = path.read_bytes().decode()
        assert text == sf.text
        assert text.splitlines()[0] == first_line
        if not last_line.startswith("units"):
            assert text.splitlines()[-1] == last_line
        same_poses(load_scene(path), sf.tree)
        fresh = FramesLayout.build(text, compose_fast(text)[1])
        assert fresh.names == sf._layout.names
        np.testing.assert_array_equal(fresh.key, sf._layout.key)
        np.testing.assert_array_equal(fresh.end, sf._layout.end)
        np.testing.assert_array_equal(fresh.head, sf._layout.head)
        blocks = frame_blocks(text, fresh)
        for frame, block in original.items():
            if frame not in touched and frame in blocks:
                assert blocks[frame] == block, frame


def test_metadata_that_is_not_plain_data_is_refused_where_it_is_set(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    with pytest.raises(frametree.FrameTreeError, match="frame 'cup': metadata.thing: expected a mapping, list"):
        sf.tree.set_metadata("cup", {"thing": object()})
    sf.save()
    assert path.read_text() == ROOM


# --------------------------------------------------------------------------- review findings
def test_editing_a_frame_that_holds_an_anchor_spells_the_alias_out(tmp_path):
    path = tmp_path / "alias.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {}\n  c: {parent: a, translation: &t [1, 2, 3]}\n"
                    "  d: {parent: a, translation: *t}\n  e: {parent: a}  # untouched\n")
    tree = load_scene(path)
    tree.set_transform("c", Transform.from_translation([5, 5, 5]))
    save_scene(tree, path)
    again = load_scene(path)
    np.testing.assert_allclose(again.pose("d", relative_to="a").translation, [1, 2, 3])
    np.testing.assert_allclose(again.pose("c", relative_to="a").translation, [5, 5, 5])
    assert "  e: {parent: a}  # untouched\n" in path.read_text()


def test_shared_values_in_metadata_of_two_edited_frames_do_not_clash(tmp_path):
    path = tmp_path / "meta.yaml"
    path.write_text("frametree: 1\nframes:\n  w: {}\n")
    tree = load_scene(path)
    shared = [1, 2]
    tree.add_frame("one", "w", metadata={"a": shared, "b": shared})
    tree.add_frame("two", "w", metadata={"a": shared, "b": shared})
    save_scene(tree, path)
    assert "&" not in path.read_text()
    assert load_scene(path).metadata("two") == {"a": [1, 2], "b": [1, 2]}


def test_save_refuses_to_overwrite_a_file_that_does_not_validate(tmp_path):
    path = tmp_path / "half_edited.yaml"
    text = "frametree: 1\n# a person is typing\nframes:\n  a: {}\n  b: {parent: a, translaton: [1, 0, 0]}\n"
    path.write_text(text)
    tree = FrameTree()
    tree.add_frame("a")
    with pytest.raises(SceneError, match="translaton"):
        save_scene(tree, path)
    assert path.read_text() == text


def test_unchanged_save_of_a_layout_it_cannot_splice_is_byte_identical(tmp_path):
    path = tmp_path / "flow.yaml"
    text = "frametree: 1  # v\nframes: {a: {}, b: {parent: a}}\n"
    path.write_text(text)
    SceneFile.open(path).save()
    save_scene(load_scene(path), path)
    assert path.read_text() == text


def test_scene_file_does_not_overwrite_an_edit_made_on_disk_meanwhile(tmp_path):
    path = tmp_path / "shared.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {}\n  b: {parent: a}\n")
    scene = SceneFile.open(path)
    by_hand = "frametree: 1\nframes:\n  a: {}\n  b: {parent: a}\n  c: {parent: a}  # typed in an editor\n"
    path.write_text(by_hand)
    os.utime(path, ns=(1, 1))  # a different stat even on coarse clocks
    scene.tree.set_transform("b", Transform.from_translation([1, 0, 0]))
    with pytest.raises(frametree.SceneChangedError, match="changed on disk"):
        scene.save()
    assert path.read_text() == by_hand
    assert scene.reload()
    assert "c" in scene.tree


@pytest.mark.parametrize("scene", sorted((Path(__file__).resolve().parents[1] / "scenes").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_the_canonical_form_is_a_fixed_point(scene):
    # Rewriting a frame twice must not change its digits (no noise in git diffs).
    once = dumps_scene(load_scene(scene))
    assert dumps_scene(loads_scene(once)) == once


def test_names_that_need_quotes_keep_their_letters():
    tree = FrameTree(length_unit="µm")
    tree.add_frame("naïve ☃")
    tree.add_frame("c: d", "naïve ☃")
    tree.add_frame("yes", "naïve ☃")
    text = dumps_scene(tree)
    assert '"naïve ☃":' in text and '"c: d":' in text and '"yes":' in text
    again = loads_scene(text)
    assert list(again) == ["naïve ☃", "c: d", "yes"] and again.length_unit == "µm"


def test_blank_lines_kept_by_a_block_scalar_are_data_and_survive_neighbour_edits(tmp_path):
    path = tmp_path / "keep.yaml"
    path.write_text("frametree: 1\nframes:\n  a: {}\n  b:\n    parent: a\n    metadata:\n      note: |+\n"
                    "        text\n        # hash line\n\n  c:\n    parent: a\n")
    tree = load_scene(path)
    note = tree.metadata("b")["note"]
    assert note == "text\n# hash line\n\n"
    tree.remove_frame("c")
    save_scene(tree, path)
    assert load_scene(path).metadata("b")["note"] == note
    tree = load_scene(path)
    tree.add_frame("z", "a")
    save_scene(tree, path)
    assert load_scene(path).metadata("b")["note"] == note


@pytest.mark.parametrize("units, expected", [
    ("units:\n  angle: rad   # radians!\n", "units:\n  angle: rad   # radians!\n  length: mm\n"),
    ("units: {angle: rad}  # r\n", "units: {angle: rad, length: mm}  # r\n"),
])
def test_a_new_length_label_goes_into_units_without_rewriting_the_file(tmp_path, units, expected):
    path = tmp_path / "units.yaml"
    frames = "frames:\n  a: {}  # root\n  b: {parent: a, rotation: {rpy: [0, 0, 1.5]}}\n"
    path.write_text("frametree: 1\n" + units + frames)
    scene = SceneFile.open(path)
    scene.tree.length_unit = "mm"
    scene.save()
    assert path.read_text() == "frametree: 1\n" + expected + frames
    assert load_scene(path).length_unit == "mm"


# ------------------------------------------------------------------ several writers, one file
def test_a_save_landing_during_the_parse_is_not_overwritten(tmp_path, monkeypatch):
    import frametree._scene._save as save_module

    path = write(tmp_path, ROOM)
    theirs = ROOM.replace("# end of file", "  chair: {parent: room}   # saved while we parsed\n# end of file")
    real_load_text = save_module.load_text

    def someone_saves_meanwhile(*args, **kwargs):
        os.replace(write(tmp_path, theirs, "their.yaml"), path)  # lands after our read, before our parse ends
        return real_load_text(*args, **kwargs)

    monkeypatch.setattr(save_module, "load_text", someone_saves_meanwhile)
    sf = SceneFile.open(path)
    monkeypatch.undo()
    assert "chair" not in sf.tree  # it parsed the bytes it read...
    sf.tree.add_frame("stool", "room")
    with pytest.raises(frametree.SceneChangedError, match="changed on disk"):
        sf.save()  # ... and knows the file now holds others
    assert path.read_text() == theirs


def test_an_edit_that_keeps_size_and_mtime_is_still_noticed(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    st = os.stat(path)
    edited = ROOM.replace("[2, 1.5, 0]", "[3, 1.5, 0]")  # same length, as `cp -p` of a same-size file
    path.write_text(edited)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert os.stat(path).st_size == st.st_size and os.stat(path).st_mtime_ns == st.st_mtime_ns
    sf.tree.add_frame("stool", "room")
    with pytest.raises(frametree.SceneChangedError):
        sf.save()
    assert path.read_text() == edited


def test_edit_holds_the_lock_from_read_to_rename(tmp_path):
    import fcntl

    path = write(tmp_path, ROOM)
    with SceneFile.edit(path) as sf:
        sf.tree.add_frame("stool", "room")
        other = os.open(tmp_path, os.O_RDONLY)  # another writer's try: the lock is the folder's
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(other)
    assert "stool" in load_scene(path)
    other = os.open(tmp_path, os.O_RDONLY)
    try:
        fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released after the save
    finally:
        os.close(other)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.yaml"]  # no lock file beside it
    assert SceneFile.last_saved_digest(path) == SceneFile.file_digest(path)


def test_a_new_scene_file_does_not_replace_one_that_appeared_meanwhile(tmp_path):
    path = tmp_path / "new.yaml"
    sf = SceneFile.new(path)
    sf.tree.add_frame("a", None)
    path.write_text(ROOM)
    with pytest.raises(frametree.SceneChangedError):
        sf.save()
    assert path.read_text() == ROOM


def test_a_save_past_the_load_limit_is_refused(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path, max_bytes=len(ROOM) + 100)
    for i in range(10):
        sf.tree.add_frame(f"box{i}", "room", Transform.from_translation([i, 0, 0]))
    with pytest.raises(SceneError, match="load limit"):
        sf.save()
    assert path.read_text() == ROOM  # nothing written: what is there still loads
    SceneFile.open(path, max_bytes=len(ROOM) + 100)


def test_text_that_is_not_utf8_is_never_written(tmp_path):
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    try:
        sf.tree.set_metadata("cup", {"mesh": "\ud800"})  # refused here, or at the save, or saved readably
        sf.save()
    except frametree.FrameTreeError:
        assert path.read_text() == ROOM
    else:  # saved in a form that reads back
        assert load_scene(path).metadata("cup") == {"mesh": "\ud800"}
    load_scene(path)


def test_leftover_temp_files_are_removed_and_nothing_else(tmp_path):
    path = write(tmp_path, ROOM)
    leftovers = [tmp_path / ".scene.yaml.k3j_x9a2.tmp", tmp_path / ".scene.yaml.00000000.tmp"]
    kept = [tmp_path / ".scene.yaml.short.tmp", tmp_path / ".other.yaml.k3j_x9a2.tmp",
            tmp_path / "scene.yaml.k3j_x9a2.tmp", tmp_path / ".scene.yaml.k3j_x9a2.tmp.bak"]
    for p in leftovers + kept:
        p.write_text(ROOM)
    (tmp_path / ".scene.yaml.abcdefgh.tmp").mkdir()  # not a file: not ours
    removed = SceneFile.open(path).remove_stale_temps()
    assert sorted(removed) == sorted(map(str, leftovers))
    assert not any(p.exists() for p in leftovers) and all(p.exists() for p in kept)


def test_removed_names_are_forgotten_once_saved(tmp_path):
    path = write(tmp_path, "frametree: 1\nframes:\n  root: {}\n"
                 + "".join(f"  f{i}: {{parent: root}}\n" for i in range(300)))
    sf = SceneFile.open(path)
    start = sf.tree.version
    for i in range(200):
        sf.tree.remove_frame(f"f{i}")
    assert len(sf.tree.changed_since(start)[1]) == 200
    sf.save()
    assert set(load_scene(path)) == {"root", *(f"f{i}" for i in range(200, 300))}
    with pytest.raises(ValueError, match="forgotten"):
        sf.tree.changed_since(start)  # the record is gone, and saying so beats a wrong answer
    assert sf.tree.changed_since(sf.tree.version) == (set(), set())
    # a SceneFile that still needed those records compares every frame instead
    other = write(tmp_path, path.read_text(), "other.yaml")
    sf2 = SceneFile.open(other)
    sf2.tree.remove_frame("f250")
    sf2.tree.forget_removed(sf2.tree.version)
    sf2.save()
    assert "f250" not in load_scene(other)


def test_the_digest_is_of_the_bytes_on_disk(tmp_path):
    path = tmp_path / "odd.yaml"
    path.write_bytes("\ufeff# ünïcödé\r\nframetree: 1\r\nframes:\r\n  a: {}\r\n".encode("utf-8"))
    assert SceneFile.open(path).digest == SceneFile.file_digest(path)  # else every save would refuse


def test_threads_editing_one_file_take_turns(tmp_path):
    import threading

    path = write(tmp_path, "frametree: 1\nframes:\n  root: {}\n")

    def work(k: int) -> None:
        for i in range(25):
            with SceneFile.edit(path) as sf:
                sf.tree.add_frame(f"t{k}_{i}", "root")

    threads = [threading.Thread(target=work, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert set(load_scene(path)) == {"root", *(f"t{k}_{i}" for k in range(3) for i in range(25))}


def test_an_editors_rename_landing_between_the_check_and_the_swap_is_kept(tmp_path, monkeypatch):
    # The service checks the file's digest, then renames its new text over the file. An
    # editor's own rename landing in between used to be unlinked by that rename, unseen.
    # Now the two files trade places atomically and the one taken out is checked again.
    from frametree._scene import _atomic

    if _atomic._exchanger() is None:
        pytest.skip("no atomic exchange of two files on this platform: the plain rename has the gap")
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    theirs = ROOM + "  shelf_x: {parent: room, translation: [0, 0, 2]}\n"
    real = _atomic._exchanger()
    landed = []

    def editor_first(a: str, b: str) -> bool:
        if not landed:  # the editor saves (write aside, rename over) right after the first check
            (tmp_path / "edit.tmp").write_text(theirs)
            os.replace(tmp_path / "edit.tmp", path)
            landed.append(True)
        return real(a, b)

    monkeypatch.setattr(_atomic, "_exchanger", lambda: editor_first)
    sf.tree.add_frame("stool", "room")
    with pytest.raises(frametree.SceneChangedError, match="changed on disk"):
        sf.save()
    assert landed and path.read_text() == theirs  # their save is in place, whole
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")) == []
    monkeypatch.undo()
    assert sf.reload() and "shelf_x" in sf.tree
    sf.tree.add_frame("stool", "room")
    sf.save()  # on the new text, both are kept
    assert {"shelf_x", "stool"} <= set(load_scene(path))


def test_without_an_exchange_the_first_check_still_refuses_a_changed_file(tmp_path, monkeypatch):
    from frametree._scene import _atomic

    monkeypatch.setattr(_atomic, "_exchanger", lambda: None)
    path = write(tmp_path, ROOM)
    sf = SceneFile.open(path)
    path.write_text(ROOM + "  shelf_x: {parent: room}\n")
    sf.tree.add_frame("stool", "room")
    with pytest.raises(frametree.SceneChangedError):
        sf.save()
    assert "shelf_x" in load_scene(path) and "stool" not in load_scene(path)
    sf.save(overwrite=True)
    assert "stool" in load_scene(path)


def test_the_comment_on_an_edited_frames_key_line_stays_with_it(tmp_path):
    text = ("# cell\nframetree: 1\nframes:\n  world: {}\n"
            "  gripper:   # vendor X, serial 42\n    parent: world\n    translation: [0, 0, 0.05]  # measured\n"
            "  finger: {parent: gripper, translation: [0, 0.02, 0.1]}\t# the left one\n"
            "  'q # r': {parent: world}  # quoted: a # there may be text, so not kept\n")
    path = write(tmp_path, text)
    sf = SceneFile.open(path)
    for name in ("gripper", "finger", "q # r"):
        sf.tree.set_transform(name, Transform.from_translation([1, 2, 3]))
    sf.save()
    written = path.read_text()
    assert "  gripper:   # vendor X, serial 42\n    parent: world\n    translation: [1.0, 2.0, 3.0]\n" in written
    assert "# measured" not in written  # (a comment on a value goes with the value it described)
    assert "  finger:\t# the left one\n    parent: gripper\n" in written
    assert "quoted" not in written and written.startswith("# cell\n")
    back = load_scene(path)
    assert [back.transform(n).translation.tolist() for n in ("gripper", "finger", "q # r")] == [[1, 2, 3]] * 3
    sf.tree.set_transform("gripper", Transform.from_translation([4, 5, 6]))  # and again, from the new layout
    sf.save()
    assert "  gripper:   # vendor X, serial 42\n    parent: world\n    translation: [4.0, 5.0, 6.0]\n" in path.read_text()
