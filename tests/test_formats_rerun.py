"""rerun recordings: frames written as rerun's named transform frames, read back by rerun and by frametree.

Oracles: rerun's own dataframe API (``ChunkStore.reader``, DataFusion) over the file
frametree wrote, its float32 transforms made 4x4 matrices by scipy and multiplied along
chains, and its latest-at query at chosen times; recordings logged here with rerun's
own API (entity-path hierarchy, axis-angle rotations) for what frametree reads of
recordings it did not write.
"""

from __future__ import annotations

import builtins
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rr = pytest.importorskip("rerun", reason="rerun-sdk (the 'rerun' extra, in the test extra) is not installed")
pytest.importorskip("datafusion", reason="datafusion (rerun's dataframe API, in the test extra) is not installed")

import frametree as ft  # noqa: E402
from frametree._cli import main  # noqa: E402
from viewer_scene import MOVING, SCENE, STATIC, T0, TIMES, assert_same_poses, matrix, scene  # noqa: E402

NS = 1_000_000_000


def ns_of(t: float) -> int:
    """The whole nanoseconds nearest ``t`` seconds, from the float's exact value."""
    return round(Fraction(t) * NS)


F32 = 2e-6  # float32 translations of a few metres, rotations of norm 1


def frames(path: Path, index: str | None, **query: Any) -> tuple[list[int], dict[str, list[Any]]]:
    """Rerun's dataframe of the file on ``index``: its times (ns) and columns by name."""
    store = rr.chunk.RrdReader(str(path)).stream().collect()
    table = store.reader(index, **query).to_arrow_table()
    times = table.column(index).cast("int64").to_pylist() if index else []
    return times, {name: table.column(name).to_pylist() for name in table.column_names if name != index}


def edge(columns: dict[str, list[Any]], entity: str, row: int) -> tuple[str, str, np.ndarray] | None:
    """Row ``row``'s (parent, child, 4x4 matrix) of ``entity``'s Transform3D, ``None`` where it has none."""
    t = columns[f"/frames/{entity}:Transform3D:translation"][row]
    if t is None:
        return None
    q = columns[f"/frames/{entity}:Transform3D:quaternion"][row][0]
    return (columns[f"/frames/{entity}:Transform3D:parent_frame"][row][0],
            columns[f"/frames/{entity}:Transform3D:child_frame"][row][0], matrix(t[0], q))


def test_rerun_reads_every_frame_at_its_times(tmp_path: Path) -> None:
    tree = scene()
    rows = ft.save_rrd(tree, tmp_path / "scene.rrd")
    _, static = frames(tmp_path / "scene.rrd", None)
    for name in STATIC:
        parent, child, m = edge(static, name, 0)  # type: ignore[misc]
        assert (parent, child) == (tree.parent(name), name)
        np.testing.assert_allclose(m, tree.transform(name).as_matrix(), atol=F32, rtol=0)
    assert edge(static, "world", 0)[:2] == ("tf#/", "world")  # type: ignore[index]  # the root, in rerun's root
    times, columns = frames(tmp_path / "scene.rrd", "time")
    seen: dict[str, list[int]] = {name: [] for name in MOVING}
    for k, ns in enumerate(times):
        for name in MOVING:
            found = edge(columns, name, k)
            if found is None:
                continue
            seen[name].append(ns)
            assert found[:2] == (tree.parent(name), name)
            ours = tree.pose(name, relative_to=tree.parent(name), at=ns / NS).as_matrix()  # type: ignore[arg-type]
            np.testing.assert_allclose(found[2], ours, atol=F32, rtol=0, err_msg=f"{name} at {ns}")
    assert rows == sum(map(len, seen.values())) + len(STATIC)
    for name in MOVING:  # every sample is a row; linear and screw motion 30 rows a second between; step not
        stamps = [ns_of(t) for t in tree.samples(name)[0].tolist()]
        assert set(stamps) <= set(seen[name])
        gaps = np.diff(seen[name]) / NS
        assert gaps.max() <= (0.75 if name == "gate" else 1 / 30 + 1e-6)  # (floats at 1.7e9 s: 0.24 us apart)
    assert seen["gate"] == [ns_of(t) for t in tree.samples("gate")[0].tolist()]
    # 4x4 products of rerun's rows along chains, at a time every frame has a row
    k = times.index(ns_of(T0 + 1.0))
    slider = (edge(static, "base", 0)[2] @ edge(columns, "arm", k)[2]  # type: ignore[index]
              @ edge(columns, "slider", k)[2])  # type: ignore[index]
    np.testing.assert_allclose(slider, tree.pose("slider", relative_to="world", at=T0 + 1.0).as_matrix(), atol=F32)
    camera = edge(columns, "drone", k)[2] @ edge(static, "camera", 0)[2]  # type: ignore[index]
    np.testing.assert_allclose(camera, tree.pose("camera", relative_to="world", at=T0 + 1.0).as_matrix(), atol=F32)


def test_rerun_latest_at_query_shows_the_pose_of_the_last_row_before(tmp_path: Path) -> None:
    tree = scene()
    ft.save_rrd(tree, tmp_path / "scene.rrd")
    rows, own = frames(tmp_path / "scene.rrd", "time")
    wanted = np.array([ns_of(t) for t in TIMES.tolist()], dtype=np.int64)
    times, columns = frames(tmp_path / "scene.rrd", "time", fill_latest_at=True,
                            using_index_values=wanted.astype("datetime64[ns]"))
    assert times == wanted.tolist()
    for k, ns in enumerate(times):
        for name in MOVING:  # the pose of the frame's latest row at or before
            shown = max(r for j, r in enumerate(rows) if r <= ns and edge(own, name, j) is not None) / NS
            ours = tree.pose(name, relative_to=tree.parent(name), at=shown).as_matrix()  # type: ignore[arg-type]
            np.testing.assert_allclose(edge(columns, name, k)[2], ours, atol=F32, rtol=0)  # type: ignore[index]


def test_frametree_to_rrd_and_back_is_the_same_tree_to_1e9(tmp_path: Path) -> None:
    tree = scene()
    ft.save_rrd(tree, tmp_path / "scene.rrd")
    back = ft.load_rrd(tmp_path / "scene.rrd")
    assert list(back) == list(tree)
    assert_same_poses(tree, back, atol=1e-9)
    assert [back.interpolation(n) for n in ("drone", "gate", "arm")] == ["sclerp", "step", "linear"]
    for name in ("drone", "gate"):
        np.testing.assert_array_equal(back.samples(name)[0], tree.samples(name)[0])
    ft.save_rrd(tree, tmp_path / "sparse.rrd", rate=None)  # the samples only: the same tree back
    assert_same_poses(tree, ft.load_rrd(tmp_path / "sparse.rrd"), atol=1e-9)
    tree.add_frame("alone")  # a root without children: no edge names it, its entity does
    ft.save_rrd(tree, tmp_path / "alone.rrd")
    assert set(ft.load_rrd(tmp_path / "alone.rrd")) == {*tree}
    ft.save_rrd(ft.FrameTree(), tmp_path / "empty.rrd")
    assert len(ft.load_rrd(tmp_path / "empty.rrd")) == 0


def test_a_scene_near_time_zero_is_on_a_duration_timeline(tmp_path: Path) -> None:
    tree = ft.loads_scene("frametree: 1\nunits: {length: cm}\nframes:\n  a: {}\n  b:\n    parent: a\n    keyframes:\n"
                          "      - {t: 0, translation: [0, 0, 0]}\n      - {t: 2, translation: [100, 0, 0]}\n")
    ft.save_rrd(tree, tmp_path / "cm.rrd", rate=2)
    store = rr.chunk.RrdReader(str(tmp_path / "cm.rrd")).stream().collect()
    table = store.reader("time").to_arrow_table()
    assert str(table.column("time").type) == "duration[ns]"
    assert table.column("time").cast("int64").to_pylist() == [0, NS // 2, NS, 3 * NS // 2, 2 * NS]
    assert [r[0][0] for r in table.column("/frames/b:Transform3D:translation").to_pylist()] == [0, 0.25, 0.5, 0.75, 1]
    back = ft.load_rrd(tmp_path / "cm.rrd")
    assert back.length_unit == "m" and back.samples("b")[0].tolist() == [0.0, 2.0]


def logged(path: Path, log: Any) -> Path:
    """A recording made with rerun's own logging API: ``log(rec)`` then saved to ``path``."""
    rec = rr.RecordingStream("test")
    rec.save(str(path))
    log(rec)
    rec.flush()
    rec.disconnect()
    return path


def test_a_recording_logged_by_rerun_reads_with_its_implicit_and_named_frames(tmp_path: Path) -> None:
    def log(rec: Any) -> None:
        rec.log("world/robot", rr.Transform3D(translation=[1, 0, 0],
                                              rotation_axis_angle=rr.RotationAxisAngle([0, 0, 1], degrees=90)),
                static=True)
        for k in range(3):
            rec.set_time("sim", duration=0.5 * k)
            rec.log("world/robot/arm", rr.Transform3D(translation=[0, 0, 0.1 * k]))
            rec.log("tfs", rr.Transform3D(translation=[k, 0, 0], quaternion=[0, 0, 0, 1], child_frame="tool",
                                          parent_frame="tf#/world/robot/arm"))
            rec.log("world/points", rr.Points3D([[0, 0, 0]]))  # not a transform: not read

    tree = ft.load_rrd(logged(tmp_path / "theirs.rrd", log))
    assert tree.parent("tf#/world/robot") == "tf#/world" and tree.parent("tool") == "tf#/world/robot/arm"
    assert tree.is_dynamic("tool") and tree.samples("tool")[0].tolist() == [0.0, 0.5, 1.0]
    # tool at t = 1: (2, 0, 0) in arm, arm (0, 0, 0.1) in robot, robot turned 90 about z at (1, 0, 0)
    np.testing.assert_allclose(tree.pose("tool", relative_to="tf#/world", at=1.0).translation, [1, 2, 0.2],
                               atol=1e-6)
    assert main(["import", str(tmp_path / "theirs.rrd"), "--timeline", "other"]) == 3


def test_what_frametree_cannot_hold_is_refused_naming_the_entity(tmp_path: Path) -> None:
    (tmp_path / "junk.rrd").write_bytes(b"junk")
    with pytest.raises(ft.FormatError, match="expected a readable rerun recording"):
        ft.load_rrd(tmp_path / "junk.rrd")
    with pytest.raises(ft.FormatError, match="no such file"):
        ft.load_rrd(tmp_path / "missing.rrd")
    scaled = logged(tmp_path / "scaled.rrd", lambda rec: rec.log("a", rr.Transform3D(scale=2), static=True))
    with pytest.raises(ft.FormatError, match=r"entity /a at 0 ns: expected a rigid transform \(scale 1\)"):
        ft.load_rrd(scaled)
    points = logged(tmp_path / "points.rrd", lambda rec: rec.log("p", rr.Points3D([[0, 0, 0]]), static=True))
    with pytest.raises(ft.FormatError, match="expected Transform3D rows, got none"):
        ft.load_rrd(points)

    def ticks(rec: Any) -> None:
        for k in range(2):
            rec.set_time("frame", sequence=k)
            rec.log("a", rr.Transform3D(translation=[k, 0, 0]))

    with pytest.raises(ft.FormatError, match="timeline 'frame': expected timestamps or durations"):
        ft.load_rrd(logged(tmp_path / "ticks.rrd", ticks))
    with pytest.raises(ft.FrameTreeError, match="rate: expected rows a second > 0 or None"):
        ft.save_rrd(scene(), tmp_path / "x.rrd", rate=0)


def test_the_cli_exports_and_imports_rrd(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    out = tmp_path / "scene.rrd"
    assert main(["export", "--scene", str(tmp_path / "scene.yaml"), "-o", str(out), "--rate", "0"]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: 16 transforms for 6 edges")
    assert main(["export", "--scene", str(tmp_path / "scene.yaml"), "--format", "rrd"]) == 2
    assert main(["export", "--scene", str(tmp_path / "scene.yaml"), "-o", str(tmp_path / "s.json"),
                 "--rate", "5"]) == 2
    assert main(["import", str(out), "-o", str(tmp_path / "back.yaml")]) == 0
    assert_same_poses(scene(), ft.load_scene(tmp_path / "back.yaml"), atol=1e-9)
    assert list(tmp_path.glob(".frametree-*")) == []  # no temporary file left


def test_a_missing_extra_is_one_line_naming_the_pip_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    real_import = builtins.__import__

    def no_rerun(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("rerun"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rerun)
    with pytest.raises(ft.MissingExtraError) as err:
        ft.save_rrd(scene(), tmp_path / "x.rrd")
    assert str(err.value) == "writing rerun recordings needs the 'rerun-sdk' package: pip install 'frametree[rerun]'"
    (tmp_path / "x.rrd").write_bytes(b"")
    assert main(["import", str(tmp_path / "x.rrd")]) == 6
    assert capsys.readouterr().err == ("frametree: reading rerun recordings needs the 'rerun-sdk' package: "
                                       "pip install 'frametree[rerun]'\n")
