"""The web viewer's mesh files: ``GET /viewer/meshes/{frame}/{k}`` (the bytes of a file the
scene's geometry names, and nothing else), and the page drawing STL (ASCII and binary), OBJ,
Collada and GLB meshes in headless Chromium (tests/browser_helpers.py; without it those
tests skip and say why), each checked against a 4x4 oracle: its frame's pose times its origin
times its scale, and the box of the file's vertices (read here from the files this test writes)
moved by that matrix.
"""

from __future__ import annotations

import base64
import json
import os
import statistics
import struct
import time
import warnings
from pathlib import Path

import httpx
import numpy as np
import pytest
from browser_helpers import canvas_pixels, chromium, errors_in_log, needs_browser, open_viewer
from scipy.spatial.transform import Rotation
from service_helpers import ServiceProcess, wait_until

# --------------------------------------------------------------------------- the files
TETRA = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]])
FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def ascii_stl(v: np.ndarray) -> str:
    facets = "".join("facet normal 0 0 0\n outer loop\n" + "".join(f"  vertex {x} {y} {z}\n" for x, y, z in v[list(f)])
                     + " endloop\nendfacet\n" for f in FACES)
    return f"solid tetra\n{facets}endsolid tetra\n"


def binary_stl(v: np.ndarray) -> bytes:
    body = b"".join(struct.pack("<12fH", 0, 0, 0, *v[list(f)].ravel(), 0) for f in FACES)
    return b"\0" * 80 + struct.pack("<I", len(FACES)) + body


def obj(v: np.ndarray) -> str:
    return "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in FACES)


def dae(v: np.ndarray, meter: float) -> str:
    """A Collada file in centimetres (``meter``), z up, with one triangle mesh."""
    floats = " ".join(map(str, v.ravel()))
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="unit" meter="{meter}"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g" name="g"><mesh>
    <source id="p"><float_array id="pa" count="{v.size}">{floats}</float_array>
      <technique_common><accessor source="#pa" count="{len(v)}" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="vx"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="{len(FACES)}"><input semantic="VERTEX" source="#vx" offset="0"/>
      <p>{" ".join(str(i) for f in FACES for i in f)}</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n" name="n"><instance_geometry url="#g"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def gltf(meshes: list[np.ndarray]) -> tuple[dict, bytes]:
    """A glTF document with one mesh (of one triangle list) for each of ``meshes``, and its buffer."""
    blob, views, accessors, gl_meshes = b"", [], [], []
    for v in meshes:
        for data, target, kind, count, extra in (
                (v.astype("<f4").tobytes(), 34962, "VEC3", len(v), {"min": v.min(0).tolist(), "max": v.max(0).tolist()}),
                (np.array(FACES, "<u2").tobytes(), 34963, "SCALAR", 3 * len(FACES), {})):
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data), "target": target})
            accessors.append({"bufferView": len(views) - 1, "componentType": 5126 if kind == "VEC3" else 5123,
                              "count": count, "type": kind, **extra})
            blob += data + b"\0" * (-len(data) % 4)
        gl_meshes.append({"primitives": [{"attributes": {"POSITION": len(accessors) - 2},
                                          "indices": len(accessors) - 1}]})
    doc = {"asset": {"version": "2.0"}, "buffers": [{"byteLength": len(blob)}], "bufferViews": views,
           "accessors": accessors, "meshes": gl_meshes, "nodes": [{"mesh": i} for i in range(len(meshes))],
           "scenes": [{"nodes": list(range(len(meshes)))}], "scene": 0}
    return doc, blob


def glb(meshes: list[np.ndarray]) -> bytes:
    """A binary glTF with one mesh for each of ``meshes``."""
    doc, blob = gltf(meshes)
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  base:
    parent: world
    translation: [0.5, -0.2, 0.1]
    rotation: {rpy: [10, 20, 30]}
  ascii:
    parent: base
    translation: [0.3, 0.4, 0.5]
    rotation: {rpy: [-40, 15, 70]}
    geometry:
      - {box: [0.1, 0.1, 0.1]}
      - {mesh: {file: parts/ascii.stl, scale: [0.3, 0.2, 0.4]}, translation: [0.05, 0, 0.1],
         rotation: {rpy: [0, 90, 0]}, color: [1, 0, 1]}
  binary:
    parent: world
    translation: [-1, 0, 0]
    geometry: {mesh: {file: parts/binary.stl, scale: 0.25}, rotation: {rpy: [30, 0, -60]}}
  wavefront:
    parent: base
    translation: [0, 1, 0]
    rotation: {rpy: [0, 0, 45]}
    geometry: {mesh: {file: parts/tetra.obj, scale: [0.2, -0.1, 0.1]}, color: [0, 1, 1]}
  collada:
    parent: world
    translation: [0, -1, 0.2]
    geometry: {mesh: {file: parts/tetra.dae, scale: 2}, translation: [0.1, 0.2, 0.3]}
  gltf:
    parent: world
    translation: [1, 1, 0]
    rotation: {rpy: [0, -30, 0]}
    geometry:
      - {mesh: {file: "parts/two.glb#meshes/1", scale: 0.5}, color: [1, 1, 0]}
      - {mesh: {file: parts/binary.stl, scale: 0.1}, role: collision}
  embedded:
    parent: world
    translation: [0, -2, 0]
    geometry: {mesh: {file: parts/two.gltf, scale: 0.3}}
  left/tool:
    parent: world
    translation: [0, 2, 0]
    geometry: {mesh: {file: parts/binary.stl, scale: 0.1}}
  missing:
    parent: world
    geometry: {mesh: {file: parts/gone.stl}}
"""
DAE_METER = 0.01
VERTICES = {"ascii": TETRA, "binary": TETRA * [2, 1, 1] + 1, "wavefront": TETRA[:, ::-1], "collada": TETRA * 30,
            "gltf": TETRA - 0.5}
GLB_FIRST = TETRA * 0.2  # (the files' meshes/0: not drawn by frame gltf, drawn by embedded)
VERTICES["embedded"] = np.r_[GLB_FIRST, VERTICES["gltf"]]
VERTICES["left/tool"] = VERTICES["binary"]


def write_parts(folder: Path) -> Path:
    parts = folder / "parts"
    parts.mkdir()
    (parts / "ascii.stl").write_text(ascii_stl(VERTICES["ascii"]))
    (parts / "binary.stl").write_bytes(binary_stl(VERTICES["binary"]))
    (parts / "tetra.obj").write_text(obj(VERTICES["wavefront"]))
    (parts / "tetra.dae").write_text(dae(VERTICES["collada"], DAE_METER))
    (parts / "two.glb").write_bytes(glb([GLB_FIRST, VERTICES["gltf"]]))
    doc, blob = gltf([GLB_FIRST, VERTICES["gltf"]])  # (its buffer in a data: URI)
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    (parts / "two.gltf").write_text(json.dumps(doc))
    scene = folder / "meshes.yaml"
    scene.write_text(SCENE)
    return scene


def matrix(translation=(0, 0, 0), rpy=(0, 0, 0), scale=(1, 1, 1)) -> np.ndarray:
    """The 4x4 of a translation, URDF's roll-pitch-yaw (degrees) and a scale, in that order."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", rpy, degrees=True).as_matrix() @ np.diag(np.broadcast_to(scale, 3))
    m[:3, 3] = translation
    return m


BASE = matrix([0.5, -0.2, 0.1], [10, 20, 30])
#: frame -> its index in the frame's geometry, and the oracle: pose in world @ origin @ scale
EXPECTED = {
    "ascii": (1, BASE @ matrix([0.3, 0.4, 0.5], [-40, 15, 70]) @ matrix([0.05, 0, 0.1], [0, 90, 0], [0.3, 0.2, 0.4])),
    "binary": (0, matrix([-1, 0, 0]) @ matrix(rpy=[30, 0, -60], scale=0.25)),
    "wavefront": (0, BASE @ matrix([0, 1, 0], [0, 0, 45]) @ matrix(scale=[0.2, -0.1, 0.1])),
    "collada": (0, matrix([0, -1, 0.2]) @ matrix([0.1, 0.2, 0.3], scale=2)),
    "gltf": (0, matrix([1, 1, 0], [0, -30, 0]) @ matrix(scale=0.5)),
    "embedded": (0, matrix([0, -2, 0]) @ matrix(scale=0.3)),  # (the whole file: both its meshes)
    "left/tool": (0, matrix([0, 2, 0]) @ matrix(scale=0.1)),  # (a name with a slash, as a prefix gives)
}


def box(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    moved = (m @ np.c_[v, np.ones(len(v))].T).T[:, :3]
    return np.array([moved.min(0), moved.max(0)])


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    scene = write_parts(tmp_path_factory.mktemp("viewer-meshes"))
    with ServiceProcess(scene) as proc:
        yield proc


@pytest.fixture(scope="module")
def browser():
    yield from chromium()


# --------------------------------------------------------------------------- the route
def test_the_route_serves_the_files_the_geometry_names(server: ServiceProcess) -> None:
    parts = server.scene.parent / "parts"
    with httpx.Client(base_url=server.url) as http:
        for path, file, media in (("ascii/1", "ascii.stl", "model/stl"), ("binary/0", "binary.stl", "model/stl"),
                                  ("wavefront/0", "tetra.obj", "model/obj"),
                                  ("collada/0", "tetra.dae", "model/vnd.collada+xml"),
                                  ("gltf/0", "two.glb", "model/gltf-binary"), ("gltf/1", "binary.stl", "model/stl"),
                                  ("embedded/0", "two.gltf", "model/gltf+json"), ("left/tool/0", "binary.stl", "model/stl")):
            r = http.get(f"/viewer/meshes/{path}")
            assert r.status_code == 200, (path, r.text)
            assert r.content == (parts / file).read_bytes() and r.headers["content-type"] == media, path
            assert r.headers["x-content-type-options"] == "nosniff"


def test_the_route_refuses_what_the_geometry_does_not_name(server: ServiceProcess) -> None:
    with httpx.Client(base_url=server.url) as http:
        for path, code, words in (("ascii/0", "not_found", "meshes (1), got 0"),  # a box there
                                  ("ascii/2", "not_found", "got 2"), ("world/0", "not_found", "it has none"),
                                  ("nowhere/0", "unknown_frame", "'nowhere'"),
                                  ("missing/0", "not_found", "'parts/gone.stl' not found"),
                                  ("..%2F..%2Fmeshes.yaml/0", "unknown_frame", "no such frame"),
                                  ("ascii/-1", "not_found", "got -1")):
            r = http.get(f"/viewer/meshes/{path}")
            assert r.status_code == 404, (path, r.text)
            assert r.json()["error"] == code and words in r.json()["detail"], (path, r.json())
        assert http.get("/viewer/meshes/ascii/one").status_code == 422


def test_the_route_serves_no_other_file_the_scene_names(tmp_path: Path) -> None:
    """A mesh whose file is not a mesh file (here the scene file itself): a 415, not its bytes."""
    scene = write_parts(tmp_path)
    scene.write_text(SCENE + "  sneaky:\n    parent: world\n    geometry: {mesh: {file: meshes.yaml}}\n")
    with ServiceProcess(scene) as proc:
        r = httpx.get(proc.url + "/viewer/meshes/sneaky/0")
        assert r.status_code == 415 and r.json()["error"] == "unsupported_media_type", r.text
        assert ".stl, .obj, .dae, .gltf, .glb file, got 'meshes.yaml'" in r.json()["detail"]


def test_the_route_is_a_guarded_read(tmp_path: Path) -> None:
    scene = write_parts(tmp_path)
    with ServiceProcess(scene, token="s3cret", token_reads=True) as proc:
        assert httpx.get(proc.url + "/viewer/meshes/ascii/1").status_code == 401
        r = httpx.get(proc.url + "/viewer/meshes/ascii/1", headers={"Authorization": "Bearer s3cret"})
        assert r.status_code == 200 and r.content == (tmp_path / "parts" / "ascii.stl").read_bytes()


def test_the_route_refuses_a_file_over_the_limit(tmp_path: Path) -> None:
    """A (sparse) file one byte over the limit: a 413 naming the file and its size, nothing read."""
    from frametree._service.viewer import MAX_MESH_BYTES

    scene = write_parts(tmp_path)
    with open(tmp_path / "parts" / "binary.stl", "r+b") as f:
        f.truncate(MAX_MESH_BYTES + 1)
    with ServiceProcess(scene) as proc:
        r = httpx.get(proc.url + "/viewer/meshes/binary/0")
        assert r.status_code == 413 and r.json()["error"] == "too_large", r.text
        assert f"at most {MAX_MESH_BYTES} bytes" in r.json()["detail"] and f"{MAX_MESH_BYTES + 1}" in r.json()["detail"]
        assert httpx.get(proc.url + "/viewer/meshes/ascii/1").status_code == 200


def package_robot(tmp_path: Path) -> tuple[Path, Path]:
    """A URDF whose mesh is ``package://robot_pkg/...``, in a package far from it (so only a package
    path finds it), imported into a scene file; the scene and the package's folder."""
    import frametree as ft

    meshes = tmp_path / "ws" / "src" / "robot_pkg" / "meshes"
    meshes.mkdir(parents=True)
    (meshes / "link.stl").write_bytes(binary_stl(TETRA))
    (tmp_path / "robots").mkdir()
    urdf = tmp_path / "robots" / "robot.urdf"
    urdf.write_text('<robot name="r"><link name="link"><visual><geometry>'
                    '<mesh filename="package://robot_pkg/meshes/link.stl"/></geometry></visual></link></robot>')
    with pytest.warns(ft.GeometryWarning, match="package://robot_pkg/meshes/link.stl' not found"):
        tree = ft.load_urdf(urdf)  # (kept as written: the service finds it)
    scene = tmp_path / "robot.yaml"
    ft.save_scene(tree, scene)
    return scene, tmp_path / "ws" / "src"


def test_package_meshes_are_found_in_the_package_path(tmp_path: Path) -> None:
    """``serve --package-path`` (given twice, or joined as ROS_PACKAGE_PATH is; on main no such flag)."""
    scene, src = package_robot(tmp_path)
    for given in (["--package-path", str(tmp_path / "nowhere"), "--package-path", str(src)],
                  ["--package-path", f"{tmp_path / 'nowhere'}{os.pathsep}{src / 'robot_pkg'}"]):  # (the package itself)
        with ServiceProcess(scene, extra=given) as proc:
            r = httpx.get(proc.url + "/viewer/meshes/link/0")
            assert r.status_code == 200, r.text
            assert r.content == (src / "robot_pkg" / "meshes" / "link.stl").read_bytes()
            assert "not found" not in proc.log()  # (the scene's warning: the service finds it)


def test_a_package_mesh_not_found_is_a_404_naming_it_and_the_folders(tmp_path: Path) -> None:
    scene, _ = package_robot(tmp_path)
    with ServiceProcess(scene) as proc:
        r = httpx.get(proc.url + "/viewer/meshes/link/0")
        assert r.status_code == 404 and r.json()["error"] == "not_found", r.text
        assert r.json()["detail"] == (
            f"frame 'link': mesh 0: file 'package://robot_pkg/meshes/link.stl' not found (in the package folders "
            f"(none given: serve --package-path DIR), then in {tmp_path} and the folders above it)")
        assert httpx.get(proc.url + "/viewer/snapshot").status_code == 200  # (the scene is served all the same)
        assert "frame 'link': mesh 'package://robot_pkg/meshes/link.stl' not found; kept as written" in proc.log()
    with ServiceProcess(scene, extra=["--package-path", str(tmp_path / "nowhere")]) as proc:
        r = httpx.get(proc.url + "/viewer/meshes/link/0")
        assert r.status_code == 404 and f"in the package folders ({tmp_path / 'nowhere'}), then in" in r.json()["detail"]


def test_an_included_files_meshes_are_served_from_its_own_folder(tmp_path: Path) -> None:
    """A scene including ``parts/robot.yaml`` (``meshes/a.stl``: ``parts/meshes/a.stl``) and
    ``parts/arm.urdf``; on main the page was served ``meshes/a.stl`` beside the scene, the decoy."""
    (tmp_path / "parts" / "meshes").mkdir(parents=True)
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "a.stl").write_text(ascii_stl(TETRA))  # (the decoy)
    (tmp_path / "parts" / "meshes" / "a.stl").write_bytes(binary_stl(TETRA))
    (tmp_path / "parts" / "meshes" / "b.obj").write_text(obj(TETRA))
    (tmp_path / "parts" / "robot.yaml").write_text("frametree: 1\nframes:\n  link: {geometry: {mesh: {file: meshes/a.stl}}}\n")
    (tmp_path / "parts" / "arm.urdf").write_text('<robot name="a"><link name="arm"><visual><geometry>'
                                                 '<mesh filename="meshes/b.obj"/></geometry></visual></link></robot>')
    scene = tmp_path / "scene.yaml"
    scene.write_text("frametree: 1\nframes:\n  world: {}\n  mount: {parent: world, include: {file: parts/robot.yaml, "
                     "prefix: r/}}\n  arm_mount: {parent: world, include: {file: parts/arm.urdf, prefix: a/}}\n")
    with ServiceProcess(scene) as proc:
        for path, file in (("r/link/0", "parts/meshes/a.stl"), ("a/arm/0", "parts/meshes/b.obj")):
            r = httpx.get(f"{proc.url}/viewer/meshes/{path}")
            assert r.status_code == 200 and r.content == (tmp_path / file).read_bytes(), (path, r.text)


# --------------------------------------------------------------------------- the page
COLOURS = {"magenta": lambda r, g, b: r > 90 and b > 90 and g < 50 and abs(r - b) < 30,
           "cyan": lambda r, g, b: g > 90 and b > 90 and r < 50 and abs(g - b) < 30,
           "yellow": lambda r, g, b: r > 90 and g > 90 and b < 50 and abs(r - g) < 30}


def count(image, test) -> int:
    return sum(n for n, rgb in image.getcolors(maxcolors=1 << 22) if test(*rgb))


def loaded(driver, n: int, timeout: float = 20) -> dict:
    wait_until(lambda: driver.execute_script("return window.frametreeViewer.meshes().loading === 0 && "
                                             "window.frametreeViewer.shapes().filter(s => s.shape === 'mesh' "
                                             f"&& s.status !== 'loading').length >= {n}"), timeout=timeout)
    time.sleep(0.3)  # (the rebuild after the last one)
    return driver.execute_script("return window.frametreeViewer.meshes()")


@needs_browser
def test_meshes_are_drawn_in_their_frames_at_their_scale(browser, server: ServiceProcess) -> None:
    browser.get_log("browser")
    open_viewer(browser, server.url + "/")
    counts = loaded(browser, 9)
    assert counts == {"loading": 0, "loaded": 8, "failed": 1}, counts
    meshes = [s for s in browser.execute_script("return window.frametreeViewer.shapes()") if s["shape"] == "mesh"]
    by_frame = {(s["frame"], s["role"]): s for s in meshes}
    assert by_frame[("missing", "visual")]["status"] == "failed"
    assert any("parts/gone.stl" in e and "404" in e for e in errors_in_log(browser))  # logged, not fatal
    for frame, (index, oracle) in EXPECTED.items():
        s = by_frame[(frame, "visual")]
        assert (s["index"], s["status"], s["visible"]) == (index, "loaded", True), s
        drawn = np.array(s["matrix"]).reshape(4, 4).T  # (column-major)
        np.testing.assert_allclose(drawn, oracle, atol=1e-6, err_msg=frame)
        unit = DAE_METER if frame == "collada" else 1.0  # (the Collada file's unit)
        np.testing.assert_allclose(np.array(s["box"]), box(oracle, VERTICES[frame] * unit), atol=1e-5, err_msg=frame)
    assert by_frame[("ascii", "visual")]["color"] == [1, 0, 1] and by_frame[("binary", "visual")]["color"] is None
    # on the screen: the coloured meshes' colours (no triad is magenta, cyan or yellow), gone with them
    pixels = {name: count(canvas_pixels(browser), test) for name, test in COLOURS.items()}
    assert all(n > 100 for n in pixels.values()), pixels
    # collision meshes: hidden until their toggle is on; visual ones hidden by theirs
    assert by_frame[("gltf", "collision")]["visible"] is False
    browser.execute_script("window.frametreeViewer.show('collision', true); window.frametreeViewer.show('visual', false)")
    time.sleep(0.3)
    image = canvas_pixels(browser)
    assert all(count(image, test) < 20 for test in COLOURS.values())
    shown = {(s["frame"], s["role"]): s for s in browser.execute_script("return window.frametreeViewer.shapes()")
             if s["shape"] == "mesh"}
    collision = shown[("gltf", "collision")]
    assert collision["visible"] and not any(s["visible"] for (f, role), s in shown.items() if role == "visual")
    oracle = matrix([1, 1, 0], [0, -30, 0]) @ matrix(scale=0.1)
    np.testing.assert_allclose(np.array(collision["matrix"]).reshape(4, 4).T, oracle, atol=1e-6)
    np.testing.assert_allclose(np.array(collision["box"]), box(oracle, VERTICES["binary"]), atol=1e-5)
    browser.execute_script("window.frametreeViewer.show('collision', false); window.frametreeViewer.show('visual', true)")
    # the loaders and the files came from the service, nothing from elsewhere
    fetched = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert [u for u in fetched if not u.startswith(server.url + "/")] == []
    local = {u.removeprefix(server.url + "/") for u in fetched}
    assert {"viewer/vendor/three/addons/loaders/GLTFLoader.js", "viewer/meshes/gltf/0", "viewer/meshes/collada/0"} <= local


@needs_browser
def test_a_moved_frame_moves_its_mesh(browser, server: ServiceProcess) -> None:
    open_viewer(browser, server.url + "/")
    loaded(browser, 9)
    r = httpx.put(server.url + "/frames/binary", json={"parent": "world", "translation": [-1, 0.5, 0.25]})
    assert r.status_code == 200, r.text
    oracle = matrix([-1, 0.5, 0.25]) @ matrix(rpy=[30, 0, -60], scale=0.25)

    def moved() -> bool:
        s = next(s for s in browser.execute_script("return window.frametreeViewer.shapes()")
                 if s["frame"] == "binary" and s["shape"] == "mesh")
        return s["matrix"] is not None and np.allclose(np.array(s["matrix"]).reshape(4, 4).T, oracle, atol=1e-6)
    wait_until(moved, timeout=10)


@needs_browser
def test_an_imported_gltfs_meshes_are_drawn_from_the_glb(browser, tmp_path: Path) -> None:
    """``load_gltf`` keeps each node's mesh as ``<the .glb>#meshes/<i>``: the page draws mesh i of it."""
    import frametree as ft

    write_parts(tmp_path)
    doc, blob = gltf([GLB_FIRST, VERTICES["gltf"]])
    doc["nodes"] = [{"name": "first", "mesh": 0, "translation": [0.5, 0, 0]},
                    {"name": "second", "mesh": 1, "scale": [2, 2, 2]}]
    text = json.dumps(doc).encode() + b" " * (-len(json.dumps(doc)) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    (tmp_path / "nodes.glb").write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks)
    tree = ft.load_gltf(tmp_path / "nodes.glb")
    assert [g.file for f in ("first", "second") for g in tree.geometry(f)] == [
        f"{tmp_path / 'nodes.glb'}#meshes/0", f"{tmp_path / 'nodes.glb'}#meshes/1"]
    scene = tmp_path / "nodes.yaml"
    ft.save_scene(tree, scene)
    with ServiceProcess(scene) as proc:
        open_viewer(browser, proc.url + "/")
        assert loaded(browser, 2) == {"loading": 0, "loaded": 2, "failed": 0}
        drawn = {s["frame"]: s for s in browser.execute_script("return window.frametreeViewer.shapes()")}
    for frame, oracle, v in (("first", matrix([0.5, 0, 0]), GLB_FIRST), ("second", matrix(scale=2), VERTICES["gltf"])):
        np.testing.assert_allclose(np.array(drawn[frame]["box"]), box(oracle, v), atol=1e-5, err_msg=frame)


ANTIALIASED = "return document.getElementById('scene').getContext('webgl2').getContextAttributes().antialias"


@needs_browser
def test_a_robot_with_meshes_is_drawn_and_its_frame_time_measured(browser, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """pybullet's KUKA iiwa (its links' .obj meshes), imported with its visuals; frame time reported."""
    import frametree as ft

    pybullet_data = pytest.importorskip("pybullet_data")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        tree = ft.load_urdf(os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf"))
    scene = tmp_path / "kuka.yaml"
    ft.save_scene(tree, scene, angle_unit="rad")
    n_meshes = sum(g.shape == "mesh" for f in tree.frames_with_geometry() for g in tree.geometry(f))
    assert n_meshes >= 8
    with ServiceProcess(scene) as proc:
        open_viewer(browser, proc.url + "/")
        t0 = time.perf_counter()
        counts = loaded(browser, n_meshes)
        took = time.perf_counter() - t0
        assert counts["failed"] == 0 and counts["loaded"] >= 1, counts
        shapes = [s for s in browser.execute_script("return window.frametreeViewer.shapes()") if s["shape"] == "mesh"]
        assert all(s["status"] == "loaded" for s in shapes)
        orange = lambda r, g, b: r > 180 and 90 < g < 170 and b < 70  # noqa: E731  (the URDF's link colour)
        assert count(canvas_pixels(browser), orange) > 1000
        assert browser.execute_script(ANTIALIASED) is True  # (8 meshes: drawn antialiased)
        n = 60
        out = browser.execute_async_script(f"window.frametreeViewer.measure({n}).then(arguments[0])")
        orbit = browser.execute_async_script(f"window.frametreeViewer.measure({n}, false).then(arguments[0])")
        browser.execute_script("window.frametreeViewer.show('visual', false)")
        bare = browser.execute_async_script(f"window.frametreeViewer.measure({n}).then(arguments[0])")
        assert len(out["intervals"]) == n and len(orbit["intervals"]) == n and len(bare["intervals"]) == n
    with capsys.disabled():
        print(f"\nKUKA iiwa, {n_meshes} meshes ({counts['loaded']} files): read and drawn within {took:.2f} s; "
              f"every pose redrawn each frame: {statistics.median(out['intervals']):.1f} ms a frame (median; work "
              f"{statistics.median(out['work']):.1f} ms); the camera orbiting: "
              f"{statistics.median(orbit['intervals']):.1f} ms a frame; without the meshes (visual off): "
              f"{statistics.median(bare['intervals']):.1f} ms a frame")


def snake_urdf(kuka: str, path: Path, links: int = 50) -> Path:
    """A ``links``-link robot made of pybullet's KUKA iiwa: its base, then its links 1..7 over and
    over, each with its own joint's origin, axis and limits (link 7 to the next link 1: 0.126 m
    up, its flange), every mesh a ``package://kuka_iiwa/meshes/...`` (found with --package-path)."""
    import xml.etree.ElementTree as ET

    iiwa = ET.parse(os.path.join(kuka, "model.urdf")).getroot()
    link = {e.get("name"): e for e in iiwa.findall("link")}
    joint = {e.get("name"): e for e in iiwa.findall("joint")}
    robot = ET.Element("robot", name="snake")
    robot.extend(iiwa.findall("material"))

    def add_link(i: int, j: int) -> None:
        copy = ET.fromstring(ET.tostring(link[f"lbr_iiwa_link_{j}"]))
        copy.set("name", f"l{i}")
        for mesh in copy.iter("mesh"):
            mesh.set("filename", "package://kuka_iiwa/" + mesh.get("filename"))
        robot.append(copy)

    add_link(0, 0)
    for i in range(1, links):
        j = (i - 1) % 7 + 1
        add_link(i, j)
        copy = ET.fromstring(ET.tostring(joint[f"lbr_iiwa_joint_{j}"]))
        copy.set("name", f"j{i}")
        copy.find("parent").set("link", f"l{i - 1}")
        copy.find("child").set("link", f"l{i}")
        if j == 1 and i > 1:
            copy.find("origin").set("xyz", "0 0 0.126")
        robot.append(copy)
    path.write_bytes(ET.tostring(robot))
    return path


@needs_browser
def test_a_50_link_robot_with_meshes_is_drawn_and_its_frame_time_measured(browser, tmp_path: Path,
                                                                          capsys: pytest.CaptureFixture[str]) -> None:
    """50 links of the iiwa's meshes (100 files: visual .obj, collision .stl), found through
    ``serve --package-path``, curled by its joints; frame time reported (docs/benchmarks.md)."""
    import frametree as ft

    pybullet_data = pytest.importorskip("pybullet_data")
    urdf = snake_urdf(os.path.join(pybullet_data.getDataPath(), "kuka_iiwa"), tmp_path / "snake.urdf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)  # (package:// not found here: the service finds them)
        tree = ft.load_urdf(urdf)
    links = [f for f in tree.frames_with_geometry() if any(g.shape == "mesh" for g in tree.geometry(f))]
    assert len(links) == 50 and len(tree.joints()) == 49
    bends = {2: 0.8, 4: 0.5, 6: 0.5}  # (radians: the chain curled into a coil some 3 m across)
    tree.set_joint_positions({f"j{i}": bends.get((i - 1) % 7 + 1, 0.05) for i in range(1, 50)})
    scene = tmp_path / "snake.yaml"
    ft.save_scene(tree, scene, angle_unit="rad")
    n_meshes = sum(g.shape == "mesh" for f in links for g in tree.geometry(f))
    assert n_meshes == 100
    browser.get("about:blank")
    browser.get_log("browser")  # (an earlier page's, its service gone)
    with ServiceProcess(scene, extra=["--package-path", pybullet_data.getDataPath()]) as proc:
        open_viewer(browser, proc.url + "/")
        t0 = time.perf_counter()
        counts = loaded(browser, n_meshes, timeout=120)
        took = time.perf_counter() - t0
        assert counts == {"loading": 0, "loaded": n_meshes, "failed": 0}, counts
        shapes = [s for s in browser.execute_script("return window.frametreeViewer.shapes()") if s["shape"] == "mesh"]
        assert len(shapes) == n_meshes and all(s["status"] == "loaded" for s in shapes)
        assert {s["frame"] for s in shapes if s["visible"]} == set(links)  # (the visual ones; collisions hidden)
        image = canvas_pixels(browser)
        orange = lambda r, g, b: r > 180 and 90 < g < 170 and b < 70  # noqa: E731  (the URDF's link colours)
        blue = lambda r, g, b: r > 60 and b >= r + 30 and r + 10 <= g <= b - 10  # noqa: E731  (0.5, 0.7, 1, lit)
        shown = count(image, orange), count(image, blue)
        assert shown[0] > 1000 and shown[1] > 5000, shown
        assert browser.execute_script(ANTIALIASED) is False  # (50 meshes: not, as for 1 000 frames)
        n = 30
        browser.set_script_timeout(180)  # (software WebGL on a busy machine: a second a frame or more)
        try:
            out = browser.execute_async_script(f"window.frametreeViewer.measure({n}).then(arguments[0])")
            orbit = browser.execute_async_script(f"window.frametreeViewer.measure({n}, false).then(arguments[0])")
            browser.execute_script("window.frametreeViewer.show('visual', false)")
            bare = browser.execute_async_script(f"window.frametreeViewer.measure({n}).then(arguments[0])")
        finally:
            browser.set_script_timeout(30)
        assert len(out["intervals"]) == n and len(orbit["intervals"]) == n and len(bare["intervals"]) == n
        image = canvas_pixels(browser)  # (those colours were the meshes': gone with them, but for the triads' blends)
        hidden = count(image, orange), count(image, blue)
        assert hidden[0] < shown[0] / 10 and hidden[1] < shown[1] / 5, (shown, hidden)
        assert errors_in_log(browser) == []
    with capsys.disabled():
        print(f"\n50-link robot (the iiwa's meshes), {n_meshes} meshes: read and drawn within {took:.2f} s; every "
              f"pose redrawn each frame: {statistics.median(out['intervals']):.1f} ms a frame (median; 95th "
              f"percentile {sorted(out['intervals'])[int(0.95 * n)]:.1f} ms; work {statistics.median(out['work']):.1f}"
              f" ms); the camera orbiting: {statistics.median(orbit['intervals']):.1f} ms a frame (work "
              f"{statistics.median(orbit['work']):.1f} ms); without the meshes (visual off): "
              f"{statistics.median(bare['intervals']):.1f} ms a frame")
