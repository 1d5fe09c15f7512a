"""``plot_frames`` and ``frametree plot``: mesh files (the ``meshes`` extra) and trails.

Oracles: the KUKA iiwa's links are placed by 4x4 products of its URDF's joint origins,
read here with ElementTree and scipy, and its OBJ vertices are read here line by line
(neither by frametree nor by trimesh); a trail of a frame turning about z is the circle
its radius gives; the glTF and STL files are written here, byte by byte.
"""

from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib", reason="the plot extra is not installed (pip install 'frametree[plot]')")
pytest.importorskip("trimesh", reason="the meshes extra is not installed (pip install 'frametree[meshes]')")

import frametree as ft  # noqa: E402
from frametree._cli import main  # noqa: E402
from frametree._mesh_files import MAX_FACES, decimate  # noqa: E402
from frametree._plot import TRAIL_COLOR  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402


def pixels_of(fig) -> np.ndarray:
    """The figure as (rows, columns, rgb) floats, drawn at its own dpi."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba(), dtype=float)[..., :3] / 255


def screen(fig, points: np.ndarray) -> np.ndarray:
    """Where 3-D ``points`` (n, 3) are drawn: (n, 2) as (row, column) of ``pixels_of``."""
    ax = fig.axes[0]
    x, y, _ = proj3d.proj_transform(*np.asarray(points, dtype=float).T, ax.get_proj())
    display = ax.transData.transform(np.stack([x, y], axis=1))
    height = fig.canvas.get_width_height()[1]
    return np.stack([height - display[:, 1], display[:, 0]], axis=1).round().astype(int)


def corners_of(solids) -> np.ndarray:
    """A Poly3DCollection's 3-D corners (n, 3), as matplotlib keeps them."""
    return np.asarray(solids._faces, dtype=float).reshape(-1, 3)


def near(mask: np.ndarray, places: np.ndarray, reach: int = 2) -> np.ndarray:
    """For each (row, column), whether ``mask`` holds within ``reach`` pixels of it."""
    out = []
    for r, c in places:
        window = mask[max(r - reach, 0):r + reach + 1, max(c - reach, 0):c + reach + 1]
        out.append(bool(window.any()))
    return np.array(out)


def stl(path: Path, corners: np.ndarray) -> None:
    """A binary STL of triangles ``corners`` (m, 3, 3), written by hand."""
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(corners)))
        for tri in corners:
            f.write(struct.pack("<12fH", 0, 0, 0, *tri.ravel(), 0))


def cube(side: float, centre=(0, 0, 0)) -> np.ndarray:
    """A cube's 12 triangles (12, 3, 3)."""
    v = (np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float) - 0.5) * side + centre
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return v[np.array(faces)]


# --------------------------------------------------------------------------- a real robot
KUKA = None
ORANGE = (1.0, 0.423529411765, 0.0392156862745)


def kuka_urdf() -> Path:
    pybullet_data = pytest.importorskip("pybullet_data")
    return Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"


def origin_matrix(element) -> np.ndarray:
    m = np.eye(4)
    if element is not None:
        m[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in element.get("rpy", "0 0 0").split()]).as_matrix()
        m[:3, 3] = [float(v) for v in element.get("xyz", "0 0 0").split()]
    return m


def kuka_links_by_hand() -> dict[str, tuple[np.ndarray, Path, tuple[float, ...]]]:
    """Each link with a visual mesh: its pose in the root at joint positions 0 (4x4 products
    of the joints' origins), its visual's origin times that, its OBJ file, its colour."""
    urdf = kuka_urdf()
    robot = ET.parse(urdf).getroot()
    colours = {m.get("name"): tuple(float(v) for v in m.find("color").get("rgba").split())
               for m in robot.findall("material") if m.find("color") is not None}
    parent = {j.find("child").get("link"): (j.find("parent").get("link"), origin_matrix(j.find("origin")))
              for j in robot.findall("joint")}
    out = {}
    for link in robot.findall("link"):
        name, pose = link.get("name"), np.eye(4)
        while name in parent:
            up, m = parent[name]
            pose = m @ pose
            name = up
        visual = link.find("visual")
        if visual is None or visual.find("geometry/mesh") is None:
            continue
        file = urdf.parent / visual.find("geometry/mesh").get("filename")
        out[link.get("name")] = (pose @ origin_matrix(visual.find("origin")), file,
                                 colours[visual.find("material").get("name")][:3])
    return out


def obj_vertices(path: Path) -> np.ndarray:
    return np.array([[float(v) for v in line.split()[1:4]] for line in path.read_text().splitlines()
                     if line.startswith("v ")])


def orange_mask(px: np.ndarray) -> np.ndarray:
    """Pixels of the iiwa's orange, shaded (each channel times one factor) or not."""
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    ratio = g / np.maximum(r, 1e-9)
    return (r > 0.3) & (ratio > 0.3) & (ratio < 0.55) & (b < 0.12 * r + 0.02)


@pytest.fixture(scope="module")
def kuka() -> ft.FrameTree:
    with warnings.catch_warnings():
        warnings.simplefilter("error", ft.GeometryWarning)  # every mesh is found
        return ft.load_urdf(kuka_urdf())


def test_a_real_robot_is_drawn_in_its_link_colours_where_its_links_are(kuka: ft.FrameTree) -> None:
    links = kuka_links_by_hand()
    assert len(links) == 8
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no mesh left out
        fig = ft.plot_frames(kuka, max_labels=0, axis_length=0.01)
    px = pixels_of(fig)
    orange = orange_mask(px)
    assert orange.sum() > 400
    for name in ("lbr_iiwa_link_3", "lbr_iiwa_link_6"):  # the orange ones, each drawn alone (nothing hides it)
        pose, file, colour = links[name]
        assert colour == pytest.approx(ORANGE)
        alone = ft.plot_frames(kuka, relative_to="lbr_iiwa_link_0", frames=[name], max_labels=0, axis_length=0.01)
        seen = orange_mask(pixels_of(alone))
        vertices = obj_vertices(file)[::10]
        assert near(seen, screen(alone, vertices @ pose[:3, :3].T + pose[:3, 3])).mean() > 0.97
        wrong = links["lbr_iiwa_link_1"][0]  # (the same vertices placed as another link is: elsewhere)
        assert near(seen, screen(alone, vertices @ wrong[:3, :3].T + wrong[:3, 3])).mean() < 0.3
    # and only with the meshes: without geometry, no orange anywhere
    bare = orange_mask(pixels_of(ft.plot_frames(kuka, max_labels=0, axis_length=0.01, geometry=False)))
    assert bare.sum() == 0


def test_the_meshes_span_what_the_urdf_says(kuka: ft.FrameTree) -> None:
    placed = []
    for pose, file, _ in kuka_links_by_hand().values():
        vertices = obj_vertices(file)
        placed.append(vertices @ pose[:3, :3].T + pose[:3, 3])
    every = np.concatenate(placed)
    fig = ft.plot_frames(kuka, max_labels=0)
    (solids,) = [c for c in fig.axes[0].collections if c.get_label() == "_geometry"]
    drawn = corners_of(solids)
    assert drawn.min(axis=0) == pytest.approx(every.min(axis=0), abs=1e-6)
    assert drawn.max(axis=0) == pytest.approx(every.max(axis=0), abs=1e-6)


# --------------------------------------------------------------------------- files and warnings
def scene_with_mesh(folder: Path, mesh: str = "parts/cube.stl") -> Path:
    (folder / "parts").mkdir(parents=True, exist_ok=True)
    stl(folder / "parts" / "cube.stl", cube(100.0))  # in mm, scaled 0.001 below
    scene = folder / "scene.yaml"
    scene.write_text("frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  world: {}\n"
                     "  part:\n    parent: world\n    translation: [0.5, 0, 0]\n"
                     f"    geometry: {{mesh: {{file: {mesh}, scale: 0.001}}, color: [0, 0.8, 0]}}\n"
                     "  crate:\n    parent: world\n    translation: [0, 0.5, 0]\n"
                     "    geometry: {box: [0.1, 0.1, 0.1], color: [0.9, 0.9, 0]}\n")
    return scene


def green(px: np.ndarray) -> int:
    return int(((px[..., 1] > 0.3) & (px[..., 0] < 0.05) & (px[..., 2] < 0.05)).sum())


def yellow(px: np.ndarray) -> int:
    return int(((px[..., 0] > 0.35) & (np.abs(px[..., 0] - px[..., 1]) < 0.03) & (px[..., 2] < 0.05)).sum())


def test_cli_finds_meshes_beside_the_scene_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    from matplotlib.image import imread

    scene = scene_with_mesh(tmp_path / "robot")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the mesh path is the scene file's, not the working folder's
    assert main(["plot", "--scene", str(scene), "-o", "with.png", "--dpi", "80"]) == 0
    assert "warning" not in capsys.readouterr().err
    px = imread(elsewhere / "with.png")[..., :3]
    assert green(px) > 100 and yellow(px) > 100  # the cube mesh and the box primitive, in their colours
    fig = ft.plot_frames(ft.load_scene(scene), mesh_dir=scene.parent)
    (solids,) = [c for c in fig.axes[0].collections if c.get_label() == "_geometry"]
    corners = corners_of(solids)
    # the mesh: 100 mm times 0.001 = a 10 cm cube at (0.5, 0, 0)
    mesh = corners[corners[:, 0] > 0.25]
    assert mesh.min(axis=0) == pytest.approx([0.45, -0.05, -0.05]) and \
        mesh.max(axis=0) == pytest.approx([0.55, 0.05, 0.05])


def test_a_mesh_not_found_is_a_warning_naming_it_and_the_rest_is_drawn(tmp_path: Path) -> None:
    scene = scene_with_mesh(tmp_path, mesh="parts/gone.stl")
    with pytest.warns(ft.GeometryWarning, match="not found"):
        tree = ft.load_scene(scene)  # (the scene file's own warning)
    with pytest.warns(ft.GeometryWarning) as caught:
        fig = ft.plot_frames(tree, mesh_dir=scene.parent)
    (message,) = [str(w.message) for w in caught]
    assert "frame 'part': mesh 'parts/gone.stl' not found" in message and str(tmp_path) in message
    assert yellow(pixels_of(fig)) > 100


def test_a_file_that_is_not_a_mesh_is_a_warning(tmp_path: Path) -> None:
    (tmp_path / "junk.stl").write_bytes(b"solid nothing\nthis is not an stl\n")
    tree = ft.FrameTree()
    tree.add_frame("w")
    tree.set_geometry("w", [ft.Geometry("mesh", file="junk.stl"), ft.Geometry("box", (1, 1, 1))])
    with pytest.warns(ft.GeometryWarning, match="frame 'w': mesh 'junk.stl' not drawn"):
        fig = ft.plot_frames(tree, mesh_dir=tmp_path)
    (solids,) = [c for c in fig.axes[0].collections if c.get_label() == "_geometry"]
    assert len(solids.get_facecolor()) == 12  # the box


def test_without_trimesh_meshes_are_left_out_with_one_warning(tmp_path: Path) -> None:
    scene = scene_with_mesh(tmp_path)
    (tmp_path / "parts" / "two.stl").write_bytes((tmp_path / "parts" / "cube.stl").read_bytes())
    text = scene.read_text().replace("  crate:", "  other:\n    parent: world\n"
                                     "    geometry: {mesh: {file: parts/two.stl}}\n  crate:")
    scene.write_text(text)
    out = tmp_path / "x.png"
    code = ("import sys; sys.modules['trimesh'] = None\n"
            "from frametree._cli import main\n"
            f"sys.exit(main(['plot', '--scene', {str(scene)!r}, '-o', {str(out)!r}, '--dpi', '80']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert lines == ["frametree: warning: plot: drawing meshes needs the 'trimesh' package: "
                     "pip install 'frametree[meshes]'; 2 meshes not drawn"]
    from matplotlib.image import imread

    px = imread(out)[..., :3]
    assert yellow(px) > 100 and green(px) == 0  # the box is drawn, the meshes are not


def racecar_cone() -> Path:
    pybullet_data = pytest.importorskip("pybullet_data")
    return Path(pybullet_data.getDataPath()) / "racecar" / "meshes" / "cone.dae"


def test_a_collada_mesh_is_drawn_where_pycollada_is_installed() -> None:
    pytest.importorskip("collada", reason="trimesh reads Collada with pycollada")
    tree = ft.FrameTree()
    tree.add_frame("w")
    tree.set_geometry("w", [ft.Geometry("mesh", file=str(racecar_cone()), material=ft.Material(rgba=(0, 0.8, 0, 1)))])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = ft.plot_frames(tree, max_labels=0)
    assert green(pixels_of(fig)) > 100


def test_without_pycollada_a_collada_mesh_is_a_warning_naming_it() -> None:
    code = ("import json, sys, warnings; sys.modules['collada'] = None\n"
            "import frametree as ft\n"
            "tree = ft.FrameTree(); tree.add_frame('w')\n"
            f"tree.set_geometry('w', [ft.Geometry('mesh', file={str(racecar_cone())!r})])\n"
            "with warnings.catch_warnings(record=True) as caught:\n"
            "    warnings.simplefilter('always')\n"
            "    ft.plot_frames(tree)\n"
            "print(json.dumps([str(w.message) for w in caught]))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    (message,) = json.loads(done.stdout)
    assert message.startswith("plot: frame 'w': mesh ") and "cone.dae' not drawn" in message
    assert "pycollada" in message


def glb(path: Path, meshes: list[np.ndarray]) -> None:
    """A .glb holding one mesh per entry of ``meshes`` (each (m, 3, 3) triangles), written by hand."""
    blob, doc = b"", {"asset": {"version": "2.0"}, "buffers": [], "bufferViews": [], "accessors": [],
                      "meshes": [], "nodes": [], "scenes": [{"nodes": []}], "scene": 0}
    for k, corners in enumerate(meshes):
        points = corners.reshape(-1, 3).astype("<f4")
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": points.nbytes})
        doc["accessors"].append({"bufferView": k, "componentType": 5126, "count": len(points), "type": "VEC3",
                                 "min": points.min(axis=0).tolist(), "max": points.max(axis=0).tolist()})
        doc["meshes"].append({"name": "part", "primitives": [{"attributes": {"POSITION": k}}]})
        doc["nodes"].append({"mesh": k, "translation": [100.0, 0, 0]})  # (a node's pose: not the mesh's)
        doc["scenes"][0]["nodes"].append(k)
        blob += points.tobytes()
    doc["buffers"].append({"byteLength": len(blob)})
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(blob), 0x004E4942) + blob
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)


def test_a_gltf_mesh_reference_draws_that_mesh_alone(tmp_path: Path) -> None:
    glb(tmp_path / "two.glb", [cube(1.0), cube(2.0, centre=(0, 0, 5))])  # both named "part"
    tree = ft.FrameTree()
    tree.add_frame("w")
    tree.add_frame("a", "w", ft.Transform.from_translation([10, 0, 0]))
    tree.set_geometry("a", [ft.Geometry("mesh", file="two.glb#meshes/1")])
    fig = ft.plot_frames(tree, mesh_dir=tmp_path)
    (solids,) = [c for c in fig.axes[0].collections if c.get_label() == "_geometry"]
    corners = corners_of(solids)
    assert len(solids.get_facecolor()) == 12
    assert corners.min(axis=0) == pytest.approx([9, -1, 4]) and corners.max(axis=0) == pytest.approx([11, 1, 6])
    tree.set_geometry("a", [ft.Geometry("mesh", file="two.glb#meshes/2")])
    with pytest.warns(ft.GeometryWarning, match=r"meshes/2.*expected a mesh index below 2"):
        ft.plot_frames(tree, mesh_dir=tmp_path)


def test_a_large_mesh_is_decimated_keeping_its_shape() -> None:
    # a UV sphere of radius 2 with 320 000 triangles
    rows, cols = 400, 400
    theta, phi = np.meshgrid(np.linspace(0, math.pi, rows + 1), np.linspace(0, 2 * math.pi, cols + 1), indexing="ij")
    vertices = 2 * np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = (i * (cols + 1) + j).ravel()
    faces = np.concatenate([np.stack([a, a + cols + 1, a + cols + 2], 1), np.stack([a, a + cols + 2, a + 1], 1)])
    assert len(faces) == 320_000
    kept_vertices, kept_faces = decimate(vertices, faces)
    assert 0.5 * MAX_FACES < len(kept_faces) <= MAX_FACES
    used = kept_vertices[np.unique(kept_faces)]
    cell = 4 / np.sqrt(MAX_FACES)  # at most the starting grid's cell
    assert np.abs(np.linalg.norm(used, axis=1) - 2).max() < cell
    assert used.min(axis=0) == pytest.approx([-2, -2, -2], abs=cell) and \
        used.max(axis=0) == pytest.approx([2, 2, 2], abs=cell)
    small = faces[:100]
    assert decimate(vertices, small)[1] is small  # (a small mesh as it is)


# --------------------------------------------------------------------------- trails
R = 0.5


def turning() -> ft.FrameTree:
    """``arm`` turns about world z, 90 degrees a second for 4 s (keyframes each second);
    ``tip`` rides 0.5 out on its x axis, so it goes round the circle of radius 0.5."""
    tree = ft.FrameTree()
    tree.add_frame("world")
    angles = np.radians([0, 90, 180, 270, 360])
    quats = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, np.sin(angles / 2)], axis=1)
    tree.add_frame("arm", "world", ft.Transform.from_quaternion(quats), stamp=np.arange(5.0))
    tree.add_frame("tip", "arm", ft.Transform.from_translation([R, 0, 0]))
    return tree


def trail_lines(fig) -> list[np.ndarray]:
    found = [c for c in fig.axes[0].collections if c.get_label() == "_trails"]
    return [np.asarray(s, dtype=float) for c in found for s in c._segments3d]


def test_a_trail_follows_the_circle_through_the_keyframes() -> None:
    fig = ft.plot_frames(turning(), trail=(0, 4), at=1, max_labels=0)
    (path,) = trail_lines(fig)  # the tip's: arm turns about its own origin, which stays put
    assert np.linalg.norm(path[:, :2], axis=1) == pytest.approx(np.full(len(path), R), abs=1e-12)
    assert path[:, 2] == pytest.approx(np.zeros(len(path)), abs=1e-12)
    for corner in ([0, R, 0], [-R, 0, 0], [0, -R, 0]):  # the keyframes' own stamps are among the points
        assert np.linalg.norm(path - corner, axis=1).min() < 1e-12
    assert path[0] == pytest.approx([R, 0, 0]) and path[-1] == pytest.approx([R, 0, 0], abs=1e-12)
    assert "trail t=0 to 4 s" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    # its pixels lie along the circle drawn by hand
    px = pixels_of(fig)
    purple = np.all(np.abs(px - to_rgb(TRAIL_COLOR)) < 0.12, axis=-1)
    angles = np.linspace(0, 2 * math.pi, 72, endpoint=False)
    circle = np.stack([R * np.cos(angles), R * np.sin(angles), 0 * angles], axis=1)
    assert near(purple, screen(fig, circle)).mean() > 0.9
    plain = pixels_of(ft.plot_frames(turning(), at=1, max_labels=0))
    assert np.all(np.abs(plain - to_rgb(TRAIL_COLOR)) < 0.12, axis=-1).sum() == 0
    assert purple.sum() > 200


def test_a_quarter_trail_and_bad_spans() -> None:
    (path,) = trail_lines(ft.plot_frames(turning(), trail=(0.5, 1.5), max_labels=0))
    ends = [R * np.array([math.cos(a), math.sin(a), 0]) for a in (math.pi / 4, 3 * math.pi / 4)]
    assert path[0] == pytest.approx(ends[0]) and path[-1] == pytest.approx(ends[1])
    assert not trail_lines(ft.plot_frames(turning(), trail=(0, 4), frames=["world", "arm"], max_labels=0))
    for span in [(2, 1), (1, 1), (0, math.nan), (0,), "0:1"]:
        with pytest.raises(ft.FrameTreeError, match="trail: expected"):
            ft.plot_frames(turning(), trail=span)  # type: ignore[arg-type]
    with pytest.raises(ft.ExtrapolationError):
        ft.plot_frames(turning(), trail=(0, 9))


TURNTABLE = Path(__file__).resolve().parents[1] / "scenes" / "turntable.yaml"


def test_cli_trail_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from matplotlib.image import imread

    png = tmp_path / "t.png"
    assert main(["plot", "--scene", str(TURNTABLE), "--at", "1", "--trail", "0:2", "-o", str(png)]) == 0
    assert capsys.readouterr().out == f"{png}: 6 frames in room at t=1 s\n"
    px = imread(png)[..., :3]
    assert np.all(np.abs(px - to_rgb(TRAIL_COLOR)) < 0.12, axis=-1).sum() > 100


@pytest.mark.parametrize("span", ["2:1", "1:1", "1", "a:2", "0:nan", ":2", "0:inf"])
def test_cli_bad_trail_is_one_usage_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], span: str) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["plot", "--scene", str(TURNTABLE), "--trail", span, "-o", str(tmp_path / "x.png")])
    assert exc.value.code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "argument --trail: expected START:END" in line and repr(span) in line
    assert not list(tmp_path.iterdir())


def test_cli_trail_outside_the_data_is_exit_4(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", "--scene", str(TURNTABLE), "--trail", "0:5", "-o", str(tmp_path / "x.png")]) == 4
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("frametree: cannot look up frame 'platter'") and "at t=5.0: " in line  # the time typed
