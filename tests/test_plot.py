"""``frametree plot`` and ``frametree.plot_frames``: a 3-D picture of the frames.

The oracle for where triads sit is the worked example in ``scenes/robot_arm.yaml``'s
header (the gripper tip at (-0.11, 0.195, 1.532) in world, pointing along world -y),
computed by hand, not by frametree.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="the plot extra is not installed (pip install 'frametree[plot]')")

import frametree as ft  # noqa: E402
from frametree._cli import main  # noqa: E402
from frametree._plot import AXIS_COLORS, MAX_LABELS  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARM = ROOT / "scenes" / "robot_arm.yaml"
ARM_FRAMES = ["world", "base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
              "wrist_2_link", "wrist_3_link", "tool0", "gripper_tip", "camera_link", "camera_optical_frame"]


def segments3d(coll) -> np.ndarray:
    # get_segments() gives the 2-D projection once the figure has been drawn (the plot
    # draws once to place its labels); matplotlib keeps the 3-D segments here.
    return np.asarray(coll._segments3d, dtype=float)


def triads(fig):
    """The x, y and z segment arrays, found by colour (one collection per axis)."""
    ax = fig.axes[0]
    found = {}
    for coll in ax.collections:
        colors = coll.get_colors()
        for k, color in enumerate(AXIS_COLORS):
            if len(colors) == 1 and np.allclose(colors[0], to_rgba(color)):
                found["xyz"[k]] = segments3d(coll)
    assert set(found) == set("xyz")
    return found


def labels(fig):
    return [t.get_text() for t in fig.axes[0].texts if t.get_gid() == "frame-label"]


@pytest.fixture(scope="module")
def arm_fig():
    return ft.plot_frames(ft.load_scene(ARM))


def test_one_triad_per_frame(arm_fig) -> None:
    segs = triads(arm_fig)
    assert all(len(s) == len(ARM_FRAMES) for s in segs.values())
    # each triad's three axes start at one origin and are orthogonal, of one length
    starts = np.stack([segs[a][:, 0] for a in "xyz"])
    assert np.allclose(starts, starts[0])
    dirs = np.stack([segs[a][:, 1] - segs[a][:, 0] for a in "xyz"], axis=-1)  # (N, 3, 3) columns x, y, z
    length = np.linalg.norm(dirs[0, :, 0])
    gram = np.einsum("nij,nik->njk", dirs, dirs) / length**2
    assert np.allclose(gram, np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(dirs / length), 1.0)  # right-handed


def test_triads_sit_where_the_worked_example_says(arm_fig) -> None:
    segs = triads(arm_fig)
    tip = ARM_FRAMES.index("gripper_tip")
    assert np.allclose(segs["x"][tip, 0], [-0.11, 0.195, 1.532], atol=1e-6)
    z_axis = segs["z"][tip, 1] - segs["z"][tip, 0]
    assert np.allclose(z_axis / np.linalg.norm(z_axis), [0, -1, 0], atol=1e-6)
    base = ARM_FRAMES.index("base_link")
    assert np.allclose(segs["x"][base, 0], [0, 0, 0.8])


def test_links_join_each_frame_to_its_parent(arm_fig) -> None:
    ax = arm_fig.axes[0]
    (links,) = [c for c in ax.collections if c.get_label() == "_links"]
    assert len(segments3d(links)) == len(ARM_FRAMES) - 1  # every frame but the root


def test_a_label_per_frame(arm_fig) -> None:
    named = [name for text in labels(arm_fig) for name in text.split(", ")]
    assert sorted(named) == sorted(ARM_FRAMES)
    # frames at one origin share one label (the camera and its optical frame)
    assert "camera_link, camera_optical_frame" in labels(arm_fig)


def test_equal_axis_scales_and_unit_legend(arm_fig) -> None:
    ax = arm_fig.axes[0]
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    assert np.allclose(spans, spans[0])
    aspect = ax.get_box_aspect()
    assert np.allclose(aspect, aspect[0])
    legend = ax.get_legend()
    assert "m" in legend.get_title().get_text().split()[2]
    assert [t.get_text() for t in legend.get_texts()][:3] == ["x axis", "y axis", "z axis"]
    assert ax.get_xlabel() == "x (m)"


def test_in_ref_and_a_subset_of_frames() -> None:
    fig = ft.plot_frames(ft.load_scene(ARM), relative_to="tool0", frames=["tool0", "gripper_tip"])
    segs = triads(fig)
    assert np.allclose(segs["x"][:, 0], [[0, 0, 0], [0, 0, 0.15]], atol=1e-12)
    assert sorted(labels(fig)) == ["gripper_tip", "tool0"]


def test_frames_under_another_root_are_left_out() -> None:
    tree = ft.FrameTree()
    tree.add_frame("a")
    tree.add_frame("a1", "a", ft.Transform.from_translation([1, 0, 0]))
    tree.add_frame("b")
    tree.add_frame("b1", "b", ft.Transform.from_translation([0, 1, 0]))
    assert sorted(labels(ft.plot_frames(tree))) == ["a", "a1"]
    assert sorted(labels(ft.plot_frames(tree, relative_to="b1"))) == ["b", "b1"]
    assert sorted(labels(ft.plot_frames(tree, frames=["b1"]))) == ["b1"]  # drawn in its own root, b
    with pytest.raises(ft.NoPathError):
        ft.plot_frames(tree, frames=["a1", "b1"])


def test_ten_thousand_frames_thin_their_labels() -> None:
    rng = np.random.default_rng(7)
    n = 10_000
    parents = [None] + [f"f{rng.integers(max(0, i - 30), i)}" for i in range(1, n)]
    tree = ft.FrameTree.from_frames([f"f{i}" for i in range(n)], parents,
                                    ft.Transform.from_translation(rng.normal(size=(n, 3)) * (np.arange(n) > 0)[:, None]))
    fig = ft.plot_frames(tree)
    assert all(len(s) == n for s in triads(fig).values())
    shown = labels(fig)
    assert 10 <= len(shown) <= MAX_LABELS
    assert shown[0] == "f0"  # the root is always named


def test_cli_writes_png_and_svg(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png, svg = tmp_path / "arm.png", tmp_path / "arm.svg"
    assert main(["plot", "--scene", str(ARM), "-o", str(png)]) == 0
    assert capsys.readouterr().out == f"{png}: 12 frames in world\n"
    assert main(["plot", "--scene", str(ARM), "--in", "tool0", "-o", str(svg)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in svg.read_text()[:1000]
    from matplotlib.image import imread

    pixels = imread(png)[..., :3]
    red = (pixels[..., 0] > 0.7) & (pixels[..., 1] < 0.35) & (pixels[..., 2] < 0.35)
    blue = (pixels[..., 2] > 0.7) & (pixels[..., 0] < 0.35)
    assert red.sum() > 50 and blue.sum() > 50  # triads are drawn, in their colours


@pytest.mark.parametrize("suffix", [".png", ".svg"])
def test_cli_gives_the_same_bytes_for_the_same_scene(tmp_path: Path, suffix: str) -> None:
    one, two = tmp_path / f"one{suffix}", tmp_path / f"two{suffix}"
    assert main(["plot", "--scene", str(ARM), "-o", str(one)]) == 0
    assert main(["plot", "--scene", str(ARM), "-o", str(two)]) == 0
    assert one.read_bytes() == two.read_bytes()


def test_cli_default_output_is_the_scene_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["plot", "--scene", str(ARM)]) == 0
    assert (tmp_path / "robot_arm.png").exists()


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", "--scene", str(ARM), "--frames", "nope", "-o", str(tmp_path / "x.png")]) == 4
    assert "unknown frame 'nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["plot", "--scene", str(ARM), "-o", str(tmp_path / "x.jpg")])
    assert exc.value.code == 2
    assert "expected a file name ending in .png, .svg or .pdf" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_missing_matplotlib_is_one_line_and_exit_6(tmp_path: Path) -> None:
    code = ("import sys; sys.modules['matplotlib'] = None\n"
            "from frametree._cli import main\n"
            f"sys.exit(main(['plot', '--scene', {str(ARM)!r}, '-o', {str(tmp_path / 'x.png')!r}]))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 6
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("frametree: plotting needs matplotlib")
    assert "pip install 'frametree[plot]'" in lines[0]


def test_import_frametree_stays_light() -> None:
    code = "import sys, frametree; print('matplotlib' in sys.modules, frametree.plot_frames.__module__)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["False", "frametree._plot"]


# --------------------------------------------------------------------------- moving frames
# The oracle is the keyframes of scenes/turntable.yaml, worked by hand: the stand is 0.8 up;
# marker_linear goes from (0.3, 0, 0) at t = 0 to (0, 0.3, 0) at t = 2 in the stand, on the
# straight line, so at t = 0.5 it is a quarter of the way: (0.225, 0.075, 0); the platter
# turns 0 -> 90 degrees about z, so at t = 1 it has turned 45 and the cup, 0.3 out on its
# x axis, is at (0.3 cos 45, 0.3 sin 45, 0.8).
TURNTABLE = ROOT / "scenes" / "turntable.yaml"
TT_FRAMES = ["room", "stand", "platter", "cup", "marker_linear", "marker_sclerp"]
R45 = 0.3 * np.sqrt(0.5)


def test_moving_frames_are_drawn_at_the_time_asked() -> None:
    tree = ft.load_scene(TURNTABLE)
    assert list(tree) == TT_FRAMES
    marker, cup, platter = TT_FRAMES.index("marker_linear"), TT_FRAMES.index("cup"), TT_FRAMES.index("platter")
    early = ft.plot_frames(tree, at=0.5)
    assert triads(early)["x"][marker, 0] == pytest.approx([0.225, 0.075, 0.8], abs=1e-9)
    assert early.axes[0].get_title() == "6 frames in room at t=0.5 s"
    late = triads(ft.plot_frames(tree, at=1.0))
    assert late["x"][marker, 0] == pytest.approx([0.15, 0.15, 0.8], abs=1e-9)  # on the chord, half-way
    assert late["x"][cup, 0] == pytest.approx([R45, R45, 0.8], abs=1e-9)
    x_axis = late["x"][platter, 1] - late["x"][platter, 0]
    assert x_axis / np.linalg.norm(x_axis) == pytest.approx([np.sqrt(0.5), np.sqrt(0.5), 0], abs=1e-9)


def test_without_at_moving_frames_are_drawn_at_the_latest_common_time() -> None:
    fig = ft.plot_frames(ft.load_scene(TURNTABLE))
    assert fig.axes[0].get_title() == "6 frames in room at t=2 s (latest common time)"
    segs = triads(fig)
    assert segs["x"][TT_FRAMES.index("marker_linear"), 0] == pytest.approx([0, 0.3, 0.8], abs=1e-9)
    assert segs["x"][TT_FRAMES.index("cup"), 0] == pytest.approx([0, 0.3, 0.8], abs=1e-9)
    assert ft.plot_frames(ft.load_scene(ARM)).axes[0].get_title() == f"{len(ARM_FRAMES)} frames in world"


def test_cli_at(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    png = tmp_path / "t.png"
    assert main(["plot", "--scene", str(TURNTABLE), "--at", "1", "-o", str(png)]) == 0
    assert capsys.readouterr().out == f"{png}: 6 frames in room at t=1 s\n"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", "--scene", str(TURNTABLE), "--at", "3", "-o", str(png)]) != 0  # after the last keyframe
    err = capsys.readouterr().err
    assert "t=3" in err and "Traceback" not in err


def test_primitives_are_drawn_in_their_colours(tmp_path: Path) -> None:
    """pybullet's R2D2: its blue body (0, 0, 0.8) and white legs, shaded, where only triads were."""
    import warnings

    from matplotlib.image import imread

    pybullet_data = pytest.importorskip("pybullet_data")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        tree = ft.load_urdf(Path(pybullet_data.getDataPath()) / "r2d2.urdf")

    def body_pixels(**options) -> int:
        path = tmp_path / "r2d2.png"
        ft.plot_frames(tree, **options).savefig(path, dpi=80)
        pixels = imread(path)[..., :3]
        return int(((pixels[..., 2] > 0.35) & (pixels[..., 0] < 0.1) & (pixels[..., 1] < 0.1)).sum())

    assert body_pixels() > 3000
    assert body_pixels(geometry=False) < 50  # the triads' blue has red and green in it
    fig = ft.plot_frames(tree)
    (solids,) = [c for c in fig.axes[0].collections if c.get_label() == "_geometry"]  # one collection for all
    shown = [g for f in tree for g in tree.geometry(f) if g.role == "visual" and g.shape != "mesh"]
    assert len(shown) >= 10 and len(solids.get_facecolor()) >= 12 * len(shown)
