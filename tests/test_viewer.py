"""The web viewer at ``/``, in a real browser: headless Chromium driven by selenium
(tests/browser_helpers.py; without Chromium these tests skip and say why). The
file-serving tests at the top need no browser. One browser and one service serve the
whole module (a few seconds to start). The time line, fixed and followed frames, trails,
fading and speed are tested in tests/test_viewer_time.py.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from browser_helpers import (chromium, canvas_pixels, errors_in_log, needs_browser,
                             open_viewer, serve_copy, viewer_frames)
from service_helpers import SEED_SCENE, ServiceProcess, wait_until

ROOT = Path(__file__).resolve().parents[1]
ARM = ROOT / "scenes" / "robot_arm.yaml"
TURNTABLE = ROOT / "scenes" / "turntable.yaml"


#: The vendored three.js add-ons the page imports (from the package's examples/jsm).
ADDONS = ("addons/controls/OrbitControls.js", "addons/loaders/STLLoader.js", "addons/loaders/OBJLoader.js",
          "addons/loaders/ColladaLoader.js", "addons/loaders/collada/ColladaParser.js",
          "addons/loaders/collada/ColladaComposer.js", "addons/loaders/TGALoader.js", "addons/loaders/GLTFLoader.js",
          "addons/utils/BufferGeometryUtils.js", "addons/utils/SkeletonUtils.js")


def page_modules() -> set[str]:
    """The page's own script modules: app.js and every module it imports, transitively."""
    from frametree._service.viewer import STATIC

    found, todo = set(), ["app.js"]
    while todo:
        name = todo.pop()
        if name in found:
            continue
        found.add(name)
        text = (STATIC / name).read_text()
        todo += [m for m in re.findall(r'^import [^;]*? from "\./([\w-]+\.js)";', text, re.M)]
    return found


# --------------------------------------------------------------------------- without a browser
@pytest.fixture(scope="module")
def arm_server(tmp_path_factory: pytest.TempPathFactory):
    yield from serve_copy(tmp_path_factory, ARM)


@pytest.fixture(scope="module")
def token_server(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("viewer-token") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path, token="s3cret", token_reads=True) as proc:
        yield proc


def test_page_and_vendored_three_are_served(arm_server: ServiceProcess) -> None:
    with httpx.Client(base_url=arm_server.url) as http:
        page = http.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert '<script type="importmap">' in page.text
        csp = page.headers["content-security-policy"]
        assert "connect-src 'self'" in csp and "'sha256-" in csp and "unsafe-inline" not in csp
        for path in (*(f"viewer/{m}" for m in sorted(page_modules())), "viewer/vendor/three/three.module.js",
                     "viewer/vendor/three/three.core.js", *(f"viewer/vendor/three/{a}" for a in ADDONS)):
            r = http.get("/" + path)
            assert r.status_code == 200, path
            assert r.headers["content-type"].startswith("text/javascript"), path
        assert "three" in http.get("/viewer/vendor/three/README.md").text
        assert http.get("/viewer/vendor/three/LICENSE").text.startswith("The MIT License")
        for outside in ("/viewer/..%2Fviewer.py", "/viewer/%2E%2E/%2E%2E/app.py", "/viewer/"):
            assert http.get(outside).status_code == 404, outside


def test_every_file_the_page_loads_is_in_the_repository() -> None:
    """The page's files are package data; a file git ignores would be missing from a checkout."""
    import json
    import subprocess

    from frametree._service.viewer import STATIC

    page = (STATIC / "index.html").read_text()
    imports = json.loads(re.search(r'<script type="importmap">(.*?)</script>', page, re.S).group(1))["imports"]
    assert imports == {"three": "./viewer/vendor/three/three.module.js", "three/addons/": "./viewer/vendor/three/addons/"}
    modules = page_modules()
    assert {"app.js", "model.js", "view.js", "timeline.js", "geometry.js", "shapes.js", "meshes.js"} <= modules
    needed = {"index.html", *modules, "viewer.css", "vendor/three/LICENSE", "vendor/three/README.md",
              "vendor/three/three.module.js", "vendor/three/three.core.js",  # (the module imports the core)
              *(f"vendor/three/{a}" for a in ADDONS)}
    for addon in ADDONS:  # (each imports "three" or files of this list)
        text = (STATIC / "vendor" / "three" / addon).read_text()
        for imported in re.findall(r"^import [^;]*? from '([^']+)';", text, re.M | re.S):
            target = (Path(addon).parent / imported).as_posix() if imported.startswith(".") else imported
            assert imported == "three" or os.path.normpath(target) in ADDONS, (addon, imported)
    assert all((STATIC / f).is_file() for f in needed)
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("git is not installed, or this is not a git checkout")
    tracked = subprocess.run(["git", "ls-files", "--", str(STATIC)], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    shipped = {Path(ROOT / t).relative_to(STATIC).as_posix() for t in tracked}
    assert needed <= shipped, sorted(needed - shipped)


def test_snapshot_is_every_frame_with_its_edge(arm_server: ServiceProcess) -> None:
    import frametree as ft

    tree = ft.load_scene(ARM)
    with httpx.Client(base_url=arm_server.url) as http:
        snap = http.get("/viewer/snapshot").json()
        names = [f["name"] for f in http.get("/frames").json()["frames"]]
    assert [f["name"] for f in snap["frames"]] == names
    assert snap["length_unit"] == "m" and isinstance(snap["seq"], int)
    by_name = {f["name"]: f for f in snap["frames"]}
    for name in tree:
        assert by_name[name]["parent"] == tree.parent(name)
        # the edge, rebuilt from the snapshot's numbers, is the scene's edge
        edge = ft.Transform.from_quaternion(by_name[name]["rotation"], translation=by_name[name]["translation"])
        assert edge.approx_equal(tree.transform(name))


def test_snapshot_seq_is_the_last_event_it_holds(arm_server: ServiceProcess) -> None:
    """A page that joined /events before fetching the snapshot skips exactly the events it holds."""
    with httpx.Client(base_url=arm_server.url) as http:
        before = http.get("/viewer/snapshot").json()["seq"]
        assert before == http.get("/health").json()["events"]
        assert http.put("/frames/probe", json={"parent": "tool0", "translation": [1, 2, 3]}).status_code == 201
        snap = http.get("/viewer/snapshot").json()
        assert snap["seq"] == http.get("/health").json()["events"] == before + 1
        assert snap["frames"][-1] == {"name": "probe", "parent": "tool0", "translation": [1.0, 2.0, 3.0],
                                      "rotation": [1.0, 0.0, 0.0, 0.0]}
        assert http.delete("/frames/probe").status_code == 204
        assert http.get("/viewer/snapshot").json()["seq"] == before + 2


def test_token_guards_the_snapshot_not_the_page(token_server: ServiceProcess) -> None:
    with httpx.Client(base_url=token_server.url) as http:
        assert http.get("/").status_code == 200  # the page holds no scene data
        assert http.get("/viewer/app.js").status_code == 200
        assert http.get("/viewer/snapshot").status_code == 401
        assert "prop" not in http.get("/viewer/snapshot").text
        ok = http.get("/viewer/snapshot", headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 200 and [f["name"] for f in ok.json()["frames"]] == ["scene", "container", "prop"]


@pytest.fixture(scope="module")
def turntable_server(tmp_path_factory: pytest.TempPathFactory):
    yield from serve_copy(tmp_path_factory, TURNTABLE)


def test_snapshot_gives_moving_frames_their_time_range(turntable_server: ServiceProcess) -> None:
    # the keyframes of scenes/turntable.yaml: t = 0 and t = 2 for each moving frame
    snap = httpx.get(turntable_server.url + "/viewer/snapshot").json()
    spans = {f["name"]: f.get("time_range", "static") for f in snap["frames"]}
    assert spans == {"room": "static", "stand": "static", "platter": [0.0, 2.0], "cup": "static",
                     "marker_linear": [0.0, 2.0], "marker_sclerp": [0.0, 2.0]}
    # a moving frame's edge there is its newest sample: a quarter turn about z
    platter = next(f for f in snap["frames"] if f["name"] == "platter")
    assert platter["translation"] == pytest.approx([0, 0, 0], abs=1e-12)
    assert platter["rotation"] == pytest.approx([np.sqrt(0.5), 0, 0, np.sqrt(0.5)], abs=1e-12)


def test_viewer_edges_are_each_moving_frames_edge_at_a_time(turntable_server: ServiceProcess) -> None:
    """scenes/turntable.yaml by hand: the platter turns 45 degrees a second about z from t = 0 to 2;
    after t = 2 its last keyframe holds (the frame is marked clamped)."""
    def edges(**params) -> dict:
        r = httpx.get(turntable_server.url + "/viewer/edges", params=params)
        assert r.status_code == 200, r.text
        return {e["name"]: e for e in r.json()["edges"]}

    half = np.radians(45) / 2
    at1 = edges(at=1)
    assert sorted(at1) == ["marker_linear", "marker_sclerp", "platter"]
    assert at1["platter"]["rotation"] == pytest.approx([np.cos(half), 0, 0, np.sin(half)], abs=1e-12)
    assert at1["marker_linear"]["translation"] == pytest.approx([0.15, 0.15, 0], abs=1e-12)
    assert not any(e["clamped"] for e in at1.values())
    late, newest = edges(at=5), edges()
    assert late["platter"]["clamped"] is True and newest["platter"]["clamped"] is False
    assert late["platter"]["rotation"] == pytest.approx([np.sqrt(0.5), 0, 0, np.sqrt(0.5)], abs=1e-12)
    assert newest["platter"]["rotation"] == pytest.approx(late["platter"]["rotation"], abs=1e-12)
    assert httpx.get(turntable_server.url + "/viewer/edges", params={"at": "nan"}).status_code == 422


# --------------------------------------------------------------------------- in the browser
@pytest.fixture(scope="module")
def browser():
    yield from chromium()


@needs_browser
def test_page_loads_draws_and_lists_every_frame(browser, arm_server: ServiceProcess) -> None:
    browser.get_log("browser")  # (start from an empty log)
    open_viewer(browser, arm_server.url + "/")
    names = [f["name"] for f in httpx.get(arm_server.url + "/frames").json()["frames"]]
    assert browser.execute_script("return window.frametreeViewer.state.names") == names
    listed = browser.execute_script("return [...document.querySelectorAll('#tree li')].map(li => li.dataset.frame)")
    assert sorted(listed) == sorted(names)
    wait_until(lambda: browser.execute_script("const s = window.frametreeViewer.state; return s.drawn === s.seq"),
               timeout=5)
    image = canvas_pixels(browser)
    colors = image.getcolors(maxcolors=1 << 20)
    assert colors is not None and len(colors) > 20  # not one flat colour

    def count(test) -> int:
        return sum(n for n, rgb in colors if test(*rgb))

    assert count(lambda r, g, b: r > 170 and g < 110 and b < 110) > 30  # x axes, red
    assert count(lambda r, g, b: g > 120 and r < 110 and b < 110) > 30  # y axes, green
    assert count(lambda r, g, b: b > 170 and r < 110 and g < 150) > 30  # z axes, blue
    assert errors_in_log(browser) == []
    # everything the page fetched (its modules, three.js, the snapshot, the stream) came from the service
    fetched = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert {f"viewer/{m}" for m in page_modules()} <= {u.removeprefix(arm_server.url + "/") for u in fetched}
    assert [u for u in fetched if not u.startswith(arm_server.url + "/")] == []


@needs_browser
def test_the_page_places_frames_where_the_worked_example_says(browser, arm_server: ServiceProcess) -> None:
    open_viewer(browser, arm_server.url + "/")
    tip = viewer_frames(browser)["gripper_tip"]["origin"]
    assert tip == pytest.approx([-0.11, 0.195, 1.532], abs=1e-5)


@needs_browser
def test_clicking_a_frame_shows_its_pose(browser, arm_server: ServiceProcess) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    open_viewer(browser, arm_server.url + "/")
    canvas = browser.find_element(By.ID, "scene")
    rect = browser.execute_script("return document.getElementById('scene').getBoundingClientRect().toJSON()")
    where = browser.execute_script("return window.frametreeViewer.screenOf('forearm_link')")
    # selenium offsets are from the element's centre
    dx, dy = where["x"] - (rect["x"] + rect["width"] / 2), where["y"] - (rect["y"] + rect["height"] / 2)
    ActionChains(browser).move_to_element_with_offset(canvas, int(dx), int(dy)).click().perform()
    wait_until(lambda: browser.execute_script("return window.frametreeViewer.state.pose"), timeout=5)
    state = browser.execute_script("return window.frametreeViewer.state")
    assert state["selected"] == "forearm_link" and state["ref"] == "world"
    want = httpx.get(arm_server.url + "/pose", params={"frame": "forearm_link", "relative_to": "world"}).json()
    assert state["pose"] == want
    shown = browser.find_element(By.ID, "pose").text
    assert "forearm_link" in shown and "translation" in shown and "world" in shown

    # another reference frame, picked in the panel: the numbers of GET /pose again
    browser.execute_script("const s = document.getElementById('pose-ref'); s.value = 'tool0';"
                           "s.dispatchEvent(new Event('change'));")
    wait_until(lambda: (browser.execute_script("return window.frametreeViewer.state.pose") or {})
               .get("relative_to") == "tool0", timeout=5)
    want = httpx.get(arm_server.url + "/pose", params={"frame": "forearm_link", "relative_to": "tool0"}).json()
    assert browser.execute_script("return window.frametreeViewer.state.pose") == want


@needs_browser
def test_find_a_frame_by_name(browser, arm_server: ServiceProcess) -> None:
    from selenium.webdriver.common.by import By

    open_viewer(browser, arm_server.url + "/")
    browser.find_element(By.ID, "search").send_keys("camera")
    listed = [li.text for li in browser.find_elements(By.CSS_SELECTOR, "#tree li")]
    assert listed == ["camera_link", "camera_optical_frame"]
    browser.find_elements(By.CSS_SELECTOR, "#tree li")[1].click()
    wait_until(lambda: browser.execute_script("return window.frametreeViewer.state.selected")
               == "camera_optical_frame", timeout=5)


@needs_browser
def test_a_put_moves_the_frame_in_the_open_page(browser, arm_server: ServiceProcess) -> None:
    open_viewer(browser, arm_server.url + "/")
    r = httpx.put(arm_server.url + "/frames/gripper_tip", json={"parent": "tool0", "translation": [0, 0, 0.25]})
    assert r.status_code == 200, r.text
    wait_until(lambda: viewer_frames(browser)["gripper_tip"]["translation"] == [0, 0, 0.25], timeout=1.0,
               interval=0.02)
    # a new frame appears, in the order GET /frames gives
    r = httpx.put(arm_server.url + "/frames/marker", json={"parent": "world", "translation": [0.5, 0, 0]})
    assert r.status_code == 201, r.text
    names = [f["name"] for f in httpx.get(arm_server.url + "/frames").json()["frames"]]
    wait_until(lambda: browser.execute_script("return window.frametreeViewer.state.names") == names, timeout=1.0,
               interval=0.02)
    assert viewer_frames(browser)["marker"]["origin"] == pytest.approx([0.5, 0, 0])
    assert httpx.delete(arm_server.url + "/frames/marker").status_code == 204
    wait_until(lambda: "marker" not in viewer_frames(browser), timeout=1.0, interval=0.02)


@needs_browser
def test_an_edit_of_the_file_moves_the_frame(browser, arm_server: ServiceProcess) -> None:
    open_viewer(browser, arm_server.url + "/")
    text = arm_server.scene.read_text()
    edited = text.replace("  base_link:\n    parent: world\n    translation: [0, 0, 0.8]",
                          "  base_link:\n    parent: world\n    translation: [0, 0, 0.9]")
    assert edited != text
    arm_server.scene.write_text(edited)
    wait_until(lambda: viewer_frames(browser)["base_link"]["translation"] == [0, 0, 0.9], timeout=5,
               interval=0.02)
    assert errors_in_log(browser) == []


@needs_browser
def test_reads_that_need_a_token_show_nothing_without_it(browser, token_server: ServiceProcess) -> None:
    open_viewer(browser, token_server.url + "/", status="needs-token")
    assert browser.execute_script("return window.frametreeViewer.state.names") == []
    body = browser.execute_script("return document.body.innerText")
    assert "container" not in body and "prop" not in body
    # the token in the address's fragment (never sent to the server) opens it
    open_viewer(browser, token_server.url + "/#token=s3cret")
    assert browser.execute_script("return window.frametreeViewer.state.names") == ["scene", "container", "prop"]
    # a wrong one typed in the field closes it again
    from selenium.webdriver.common.by import By

    browser.find_element(By.ID, "token").send_keys("wrong\n")
    wait_until(lambda: browser.execute_script("return window.frametreeViewer.state.status") == "needs-token",
               timeout=5)
    assert browser.execute_script("return window.frametreeViewer.state.names") == []


@needs_browser
def test_the_time_slider_moves_the_turntable(browser, turntable_server: ServiceProcess) -> None:
    """Hand-worked from scenes/turntable.yaml's keyframes: the stand is 0.8 up; the platter turns
    0 -> 90 degrees about z from t = 0 to t = 2, the cup 0.3 out on its x axis; marker_linear
    goes from (0.3, 0, 0) to (0, 0.3, 0) in the stand on the straight line."""
    r45 = 0.3 * np.sqrt(0.5)

    def origins() -> dict:
        return {n: f["origin"] for n, f in viewer_frames(browser).items()}

    browser.get_log("browser")  # (start from an empty log)
    open_viewer(browser, turntable_server.url + "/")
    time = browser.execute_script("return window.frametreeViewer.time()")
    assert time["range"] == [0, 2] and time["live"] is True
    assert browser.execute_script("return document.getElementById('time').hidden") is False
    assert origins()["cup"] == pytest.approx([0, 0.3, 0.8], abs=1e-6)  # live: the newest keyframe, t = 2

    # the slider dragged to its first notch: the first keyframe, t = 0
    browser.execute_script("const s = document.getElementById('time-slider'); s.value = 0;"
                           "s.dispatchEvent(new Event('input'));")
    wait_until(lambda: origins()["cup"] == pytest.approx([0.3, 0, 0.8], abs=1e-6), timeout=5, interval=0.02)
    assert browser.execute_script("return window.frametreeViewer.time().at") == 0
    assert origins()["marker_linear"] == pytest.approx([0.3, 0, 0.8], abs=1e-6)

    # half-way, t = 1: the cup on the arc at 45 degrees; the linear marker on the chord
    browser.execute_script("return window.frametreeViewer.setTime(1)")
    wait_until(lambda: origins()["cup"] == pytest.approx([r45, r45, 0.8], abs=1e-6), timeout=5, interval=0.02)
    assert origins()["marker_linear"] == pytest.approx([0.15, 0.15, 0.8], abs=1e-6)
    assert origins()["marker_sclerp"] == pytest.approx([r45, r45, 0.8], abs=1e-6)

    # the pose panel shows the pose at that time
    browser.execute_script("window.frametreeViewer.select('cup')")
    wait_until(lambda: (browser.execute_script("return window.frametreeViewer.state.pose") or {})
               .get("frame") == "cup", timeout=5)
    pose = browser.execute_script("return window.frametreeViewer.state.pose")
    assert pose["translation"] == pytest.approx([r45, r45, 0.8], abs=1e-6)
    assert "t=1 s" in browser.execute_script("return document.getElementById('pose-frame').textContent")

    # back to live, the last notch
    browser.execute_script("const s = document.getElementById('time-slider'); s.value = s.max;"
                           "s.dispatchEvent(new Event('input'));")
    wait_until(lambda: origins()["cup"] == pytest.approx([0, 0.3, 0.8], abs=1e-6), timeout=5, interval=0.02)
    assert browser.execute_script("return window.frametreeViewer.time().live") is True
    assert errors_in_log(browser) == []


@needs_browser
def test_streamed_samples_reach_the_slider_and_the_live_scene(browser, turntable_server: ServiceProcess) -> None:
    open_viewer(browser, turntable_server.url + "/")
    r = httpx.post(turntable_server.url + "/samples", json={
        "declare": [{"frame": "probe", "parent": "stand"}],
        "samples": [{"frame": "probe", "stamp": 0.5, "translation": [1, 0, 0]},
                    {"frame": "probe", "stamp": 1.5, "translation": [2, 0, 0]}]})
    assert r.status_code == 200, r.text
    # a new live frame: the time line spans every moving frame's data, the keyframes' [0, 2] too
    wait_until(lambda: browser.execute_script("return window.frametreeViewer.time().moving.probe") == [0.5, 1.5],
               timeout=5, interval=0.02)
    assert browser.execute_script("return window.frametreeViewer.time().range") == [0, 2]
    assert viewer_frames(browser)["probe"]["origin"] == pytest.approx([2, 0, 0.8])  # its newest sample
    r = httpx.post(turntable_server.url + "/samples", json={
        "samples": [{"frame": "probe", "stamp": 3.0, "translation": [3, 0, 0]}]})
    assert r.status_code == 200, r.text
    wait_until(lambda: browser.execute_script("return window.frametreeViewer.time().range") == [0, 3],
               timeout=5, interval=0.02)
    wait_until(lambda: viewer_frames(browser)["probe"]["origin"] == pytest.approx([3, 0, 0.8]), timeout=5,
               interval=0.02)


@needs_browser
def test_no_slider_without_moving_frames(browser, arm_server: ServiceProcess) -> None:
    open_viewer(browser, arm_server.url + "/")
    assert browser.execute_script("return window.frametreeViewer.time().range") is None
    assert browser.execute_script("return document.getElementById('time').hidden") is True


@needs_browser
@pytest.mark.skipif(not os.environ.get("FRAMETREE_SCREENSHOT"), reason="set FRAMETREE_SCREENSHOT=path.png to write one")
def test_write_the_docs_screenshot(browser, tmp_path: Path) -> None:
    """``FRAMETREE_SCREENSHOT=docs/images/viewer.png pytest tests/test_viewer.py -k screenshot`` remakes
    the documentation's picture of the viewer."""
    scene = tmp_path / "robot_arm.yaml"
    scene.write_text(ARM.read_text())
    with ServiceProcess(scene) as proc:
        open_viewer(browser, proc.url + "/")
        browser.execute_script("window.frametreeViewer.select('gripper_tip')")
        wait_until(lambda: browser.execute_script("return window.frametreeViewer.state.pose"), timeout=5)
        time.sleep(0.3)  # (the pose panel's text and the marker drawn)
        browser.save_screenshot(os.environ["FRAMETREE_SCREENSHOT"])


# --------------------------------------------------------------------------- geometry
SHAPES_SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  crate:
    parent: world
    geometry:
      - {box: [0.6, 0.6, 0.6], color: [1, 0, 1]}
      - {box: [0.8, 0.8, 0.8], role: collision}
  ball:
    parent: world
    translation: [1.2, 0, 0]
    geometry: {sphere: {radius: 0.3}, color: [0, 1, 1, 1]}
  pole:
    parent: world
    translation: [0, 1.2, 0]
    geometry: {cylinder: {radius: 0.2, length: 0.8}, translation: [0, 0, 0.4], color: [1, 1, 0]}
"""


@pytest.fixture(scope="module")
def shapes_server(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("viewer-shapes") / "shapes.yaml"
    path.write_text(SHAPES_SCENE)
    with ServiceProcess(path) as proc:
        yield proc


def test_snapshot_gives_frames_their_geometry(shapes_server: ServiceProcess) -> None:
    snap = httpx.get(shapes_server.url + "/viewer/snapshot").json()
    by_name = {f["name"]: f for f in snap["frames"]}
    assert "geometry" not in by_name["world"]
    assert by_name["crate"]["geometry"] == [
        {"shape": "box", "size": [0.6, 0.6, 0.6], "role": "visual", "name": None, "rgba": [1.0, 0.0, 1.0, 1.0],
         "translation": [0.0, 0.0, 0.0], "rotation": [1.0, 0.0, 0.0, 0.0]},
        {"shape": "box", "size": [0.8, 0.8, 0.8], "role": "collision", "name": None, "rgba": None,
         "translation": [0.0, 0.0, 0.0], "rotation": [1.0, 0.0, 0.0, 0.0]}]
    (pole,) = by_name["pole"]["geometry"]
    assert (pole["shape"], pole["size"], pole["translation"]) == ("cylinder", [0.2, 0.8], [0.0, 0.0, 0.4])


def color_count(image, test) -> int:
    return sum(n for n, rgb in image.getcolors(maxcolors=1 << 22) if test(*rgb))


def magenta(r, g, b):
    return r > 90 and b > 90 and g < 50 and abs(r - b) < 30


def cyan(r, g, b):
    return g > 90 and b > 90 and r < 50 and abs(g - b) < 30


def yellow(r, g, b):
    return r > 90 and g > 90 and b < 50 and abs(r - g) < 30


def orange_wire(r, g, b):
    return r > 200 and 90 < g < 160 and b < 60


def drawn(driver) -> None:
    wait_until(lambda: driver.execute_script("const s = window.frametreeViewer.state; return s.drawn === s.seq "
                                             "&& !document.hidden"), timeout=5)
    time.sleep(0.2)  # (the frame after the last rebuild)


@needs_browser
def test_primitives_are_drawn_in_their_frames_with_their_colours(browser, shapes_server: ServiceProcess) -> None:
    browser.get_log("browser")
    open_viewer(browser, shapes_server.url + "/")
    drawn(browser)
    shapes = browser.execute_script("return window.frametreeViewer.shapes()")
    assert [(s["frame"], s["shape"], s["role"], s["visible"]) for s in shapes] == [
        ("crate", "box", "visual", True), ("crate", "box", "collision", False), ("ball", "sphere", "visual", True),
        ("pole", "cylinder", "visual", True)]
    image = canvas_pixels(browser)
    assert color_count(image, magenta) > 500 and color_count(image, cyan) > 500 and color_count(image, yellow) > 300
    # each colour where its frame is: around the crate's and the ball's origins on the screen
    rect = browser.execute_script("return document.getElementById('scene').getBoundingClientRect().toJSON()")
    for frame, test in (("crate", magenta), ("ball", cyan)):
        at = browser.execute_script(f"return window.frametreeViewer.screenOf('{frame}')")
        x, y = int(at["x"] - rect["x"]), int(at["y"] - rect["y"])
        window = image.crop((x - 12, y - 12, x + 13, y + 13))
        assert color_count(window, test) > 0.5 * 25 * 25, frame
    assert color_count(image, orange_wire) < 20  # collisions hidden by default

    # the toggles: visual off, collision on, then axes off
    browser.execute_script("window.frametreeViewer.show('visual', false); window.frametreeViewer.show('collision', true)")
    drawn(browser)
    image = canvas_pixels(browser)
    assert color_count(image, magenta) < 20 and color_count(image, cyan) < 20
    assert color_count(image, orange_wire) > 100
    assert browser.execute_script("return document.getElementById('show-visual').checked") is False
    browser.execute_script("window.frametreeViewer.show('axes', false); window.frametreeViewer.show('collision', false)")
    drawn(browser)
    image = canvas_pixels(browser)
    assert color_count(image, lambda r, g, b: r > 170 and g < 110 and b < 110) < 20  # no red x axes
    browser.execute_script("window.frametreeViewer.show('axes', true); window.frametreeViewer.show('visual', true)")
    assert errors_in_log(browser) == []


@needs_browser
def test_a_real_robot_is_drawn_in_its_colours(browser, tmp_path: Path) -> None:
    """pybullet's R2D2, imported with its visuals: its body's blue (0, 0, 0.8) around base_link, where
    no triad colour is (the z axes' blue has green in it)."""
    import warnings

    import frametree as ft

    pybullet_data = pytest.importorskip("pybullet_data")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ft.GeometryWarning)
        tree = ft.load_urdf(os.path.join(pybullet_data.getDataPath(), "r2d2.urdf"))
    scene = tmp_path / "r2d2.yaml"
    ft.save_scene(tree, scene, angle_unit="rad")
    with ServiceProcess(scene) as proc:
        open_viewer(browser, proc.url + "/")
        drawn(browser)
        image = canvas_pixels(browser)
        rect = browser.execute_script("return document.getElementById('scene').getBoundingClientRect().toJSON()")
        at = browser.execute_script("return window.frametreeViewer.screenOf('base_link')")
    body = lambda r, g, b: b > 80 and r < 40 and g < 40  # noqa: E731
    assert color_count(image, body) > 2000
    x, y = int(at["x"] - rect["x"]), int(at["y"] - rect["y"])
    assert color_count(image.crop((x - 15, y - 15, x + 16, y + 16)), body) > 0.5 * 31 * 31
    white = lambda r, g, b: min(r, g, b) > 150 and max(r, g, b) - min(r, g, b) < 12 and (r, g, b) != (255, 255, 255)  # noqa: E731
    assert color_count(image, white) > 500  # the legs: white, shaded grey


def test_a_put_keeps_the_frames_geometry_in_the_file(shapes_server: ServiceProcess) -> None:
    import frametree as ft

    r = httpx.put(shapes_server.url + "/frames/ball", json={"parent": "world", "translation": [1.2, 0, 0.1]})
    assert r.status_code == 200, r.text
    wait_until(lambda: "0.1]" in shapes_server.scene.read_text(), timeout=5)
    saved = ft.load_scene(shapes_server.scene)
    assert saved.geometry("ball") == (ft.Geometry("sphere", (0.3,), material=ft.Material(rgba=(0, 1, 1, 1))),)
    assert saved.geometry("crate") == ft.loads_scene(SHAPES_SCENE).geometry("crate")
    snap = httpx.get(shapes_server.url + "/viewer/snapshot").json()
    assert next(f for f in snap["frames"] if f["name"] == "ball")["geometry"][0]["shape"] == "sphere"
