"""The viewer's time line, fixed and followed frames (frames' shapes drawn in the fixed
frame too), trails, fading live frames, toggles and speed, in headless Chromium
(tests/browser_helpers.py) against a real service.

Poses the page draws are read back through ``window.frametreeViewer`` (a frame's matrix
in the fixed frame, column-major) and compared with 4x4 matrix products worked from the
scene files' numbers, never with the page's own arithmetic.
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from browser_helpers import (chromium, errors_in_log, needs_browser, open_viewer,
                             serve_copy, viewer_frames)
from service_helpers import ServiceProcess, wait_until

ROOT = Path(__file__).resolve().parents[1]
ARM = ROOT / "scenes" / "robot_arm.yaml"
TURNTABLE = ROOT / "scenes" / "turntable.yaml"

pytestmark = needs_browser


def tr(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = [x, y, z]
    return m


def rz(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    return m


def cup_in_room(t: float) -> np.ndarray:
    """scenes/turntable.yaml by hand: the stand 0.8 up, the platter turning 45 degrees a second
    about z from t = 0 to 2 (held at its ends), the cup 0.3 out on the platter's x axis."""
    return tr(0, 0, 0.8) @ rz(45 * min(max(t, 0), 2)) @ tr(0.3, 0, 0)


def drawn(driver, name: str) -> np.ndarray:
    """The pose the page draws ``name`` at, in its fixed frame (4x4)."""
    values = viewer_frames(driver)[name]["matrix"]
    return np.array(values).reshape(4, 4).T  # (three.js: column-major)


def js(driver, script: str):
    return driver.execute_script("return " + script)


@pytest.fixture(scope="module")
def turntable_server(tmp_path_factory: pytest.TempPathFactory):
    yield from serve_copy(tmp_path_factory, TURNTABLE)


@pytest.fixture(scope="module")
def arm_server(tmp_path_factory: pytest.TempPathFactory):
    yield from serve_copy(tmp_path_factory, ARM)


# --------------------------------------------------------------------------- the time line
@pytest.fixture(scope="module")
def browser():
    yield from chromium()


def test_scrubbing_by_a_click_moves_the_cup_to_its_pose_then(browser, turntable_server: ServiceProcess) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    browser.get_log("browser")
    open_viewer(browser, turntable_server.url + "/")
    assert js(browser, "window.frametreeViewer.time()")["live"] is True
    assert np.allclose(drawn(browser, "cup"), cup_in_room(2), atol=1e-6)  # live: the newest keyframe
    slider = browser.find_element(By.ID, "time-slider")
    for share in (0.25, 0.6):  # a real click on the time line, a quarter and 60 % along it
        ActionChains(browser).move_to_element_with_offset(slider, int((share - 0.5) * slider.size["width"]), 0) \
            .click().perform()
        wait_until(lambda: js(browser, "window.frametreeViewer.time()")["live"] is False, timeout=5)
        at = js(browser, "window.frametreeViewer.time().at")
        assert abs(at - 2 * share) < 0.1  # (where on the track the click lands, give or take the thumb)
        wait_until(lambda: js(browser, "window.frametreeViewer.time().drawnAt") == at, timeout=5, interval=0.02)
        wait_until(lambda: np.allclose(drawn(browser, "cup"), cup_in_room(at), atol=1e-6), timeout=5, interval=0.02)
        # the pose panel says the same as GET /pose at that time
        js(browser, "window.frametreeViewer.select('cup')")
        wait_until(lambda: (js(browser, "window.frametreeViewer.state.pose") or {}).get("frame") == "cup", timeout=5)
        want = httpx.get(turntable_server.url + "/pose", params={"frame": "cup", "relative_to": "room",
                                                                "at": at}).json()
        assert js(browser, "window.frametreeViewer.state.pose")["translation"] == pytest.approx(want["translation"])
    # back to live with the button
    browser.find_element(By.ID, "time-live").click()
    wait_until(lambda: js(browser, "window.frametreeViewer.time()")["live"] is True, timeout=5)
    wait_until(lambda: np.allclose(drawn(browser, "cup"), cup_in_room(2), atol=1e-6), timeout=5, interval=0.02)
    assert errors_in_log(browser) == []


def test_play_advances_time_pause_holds_it_and_the_end_is_live(browser, turntable_server: ServiceProcess) -> None:
    from selenium.webdriver.common.by import By

    open_viewer(browser, turntable_server.url + "/")
    js(browser, "window.frametreeViewer.setTime(0)")
    js(browser, "window.frametreeViewer.setSpeed(0.25)")
    browser.find_element(By.ID, "time-play").click()
    assert js(browser, "window.frametreeViewer.time().playing") is True
    # the time shown and the edges drawn move forward, and the cup with them, as the library says
    wait_until(lambda: (js(browser, "window.frametreeViewer.time().drawnAt") or 0) > 0.05, timeout=10, interval=0.02)
    first = js(browser, "window.frametreeViewer.time()")
    wait_until(lambda: js(browser, "window.frametreeViewer.time().drawnAt") > first["drawnAt"], timeout=10,
               interval=0.02)
    browser.find_element(By.ID, "time-play").click()  # pause
    time_ = js(browser, "window.frametreeViewer.time()")
    assert time_["playing"] is False and time_["live"] is False
    wait_until(lambda: js(browser, "window.frametreeViewer.time().drawnAt") == time_["at"], timeout=5, interval=0.02)
    assert np.allclose(drawn(browser, "cup"), cup_in_room(time_["at"]), atol=1e-6)
    time.sleep(0.3)
    assert js(browser, "window.frametreeViewer.time().at") == time_["at"]  # paused: time holds
    # played at 4x to the newest time: the live edge again
    js(browser, "window.frametreeViewer.setSpeed(4)")
    js(browser, "window.frametreeViewer.play()")
    wait_until(lambda: js(browser, "window.frametreeViewer.time()")["live"], timeout=10, interval=0.02)
    assert js(browser, "window.frametreeViewer.time().playing") is False
    with pytest.raises(Exception, match="speed"):
        js(browser, "window.frametreeViewer.setSpeed(3)")


# --------------------------------------------------------------------------- fixed and followed frames
def edge_matrices(path: Path) -> dict[str, tuple[str | None, np.ndarray]]:
    """Each frame's parent and edge (4x4) as the file has them, read by the library."""
    import frametree as ft

    tree = ft.load_scene(path)
    return {n: (tree.parent(n), tree.transform(n).as_matrix()) for n in tree}


def in_root(edges: dict, name: str) -> np.ndarray:
    m = np.eye(4)
    while name is not None:
        parent, edge = edges[name]
        m = edge @ m
        name = parent
    return m


def test_poses_are_drawn_in_the_fixed_frame(browser, arm_server: ServiceProcess) -> None:
    edges = edge_matrices(ARM)
    open_viewer(browser, arm_server.url + "/")
    assert js(browser, "window.frametreeViewer.fixedFrame()") == "world"
    assert np.allclose(drawn(browser, "gripper_tip"), in_root(edges, "gripper_tip"), atol=1e-6)
    js(browser, "window.frametreeViewer.setFixed('tool0')")
    wait_until(lambda: np.allclose(drawn(browser, "tool0"), np.eye(4), atol=1e-9), timeout=5, interval=0.02)
    tool0 = np.linalg.inv(in_root(edges, "tool0"))
    for name in ("world", "gripper_tip", "camera_optical_frame"):
        assert np.allclose(drawn(browser, name), tool0 @ in_root(edges, name), atol=1e-6), name
    # chosen in the panel's list
    browser.execute_script("const s = document.getElementById('fixed-frame'); s.value = 'camera_link';"
                           "s.dispatchEvent(new Event('change'));")
    wait_until(lambda: np.allclose(drawn(browser, "camera_link"), np.eye(4), atol=1e-9), timeout=5, interval=0.02)
    js(browser, "window.frametreeViewer.setFixed(null)")


def test_a_moving_fixed_frame_holds_its_children_still(browser, turntable_server: ServiceProcess) -> None:
    open_viewer(browser, turntable_server.url + "/")
    js(browser, "window.frametreeViewer.setFixed('platter')")
    for t in (0.5, 1.5):
        browser.execute_async_script(f"window.frametreeViewer.setTime({t}).then(arguments[0])")
        assert np.allclose(drawn(browser, "cup"), tr(0.3, 0, 0), atol=1e-6)  # on the platter, whatever the time
        assert np.allclose(drawn(browser, "room"), np.linalg.inv(tr(0, 0, 0.8) @ rz(45 * t)), atol=1e-6)
    js(browser, "window.frametreeViewer.setFixed(null)")
    js(browser, "window.frametreeViewer.setTime(null)")


def test_the_camera_follows_the_followed_frame(browser, turntable_server: ServiceProcess) -> None:
    open_viewer(browser, turntable_server.url + "/")
    rect = js(browser, "document.getElementById('scene').getBoundingClientRect().toJSON()")
    centre = (rect["x"] + rect["width"] / 2, rect["y"] + rect["height"] / 2)
    browser.execute_script("const s = document.getElementById('follow-frame'); s.value = 'cup';"
                           "s.dispatchEvent(new Event('change'));")
    for t in (0, 1, 2):
        browser.execute_async_script(f"window.frametreeViewer.setTime({t}).then(arguments[0])")
        wait_until(lambda: np.allclose(js(browser, "window.frametreeViewer.target()"), cup_in_room(t)[:3, 3],
                                       atol=1e-6), timeout=5, interval=0.02)
        where = js(browser, "window.frametreeViewer.screenOf('cup')")
        assert math.hypot(where["x"] - centre[0], where["y"] - centre[1]) < 1.0, (t, where, centre)
    js(browser, "window.frametreeViewer.setFollow(null)")
    js(browser, "window.frametreeViewer.setTime(null)")


FIXED_SHAPES_SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  lift:
    parent: world
    translation: [0, 0, 1]
    rotation: {rpy: [90, 0, 0]}
  crate:
    parent: world
    translation: [0.5, 0, 0]
    rotation: {rpy: [0, 0, 90]}
    geometry: {box: [0.2, 0.2, 0.2], translation: [0, 0.1, 0], color: [1, 0, 1]}
  other: {}
  ball:
    parent: other
    translation: [0, 0, 2]
    geometry: {sphere: {radius: 0.3}, color: [0, 1, 1]}
"""


def shape_pose(driver, frame: str):
    """The pose the page draws ``frame``'s one shape at, in its fixed frame (4x4), or None if hidden."""
    (shape,) = [s for s in js(driver, "window.frametreeViewer.shapes()") if s["frame"] == frame]
    return None if shape["matrix"] is None else np.array(shape["matrix"]).reshape(4, 4).T  # (column-major)


def test_shapes_are_drawn_in_the_fixed_frame_and_hidden_under_another_root(browser, tmp_path: Path) -> None:
    """Each shape at (the fixed frame in its root)^-1 (its frame in the root) (its origin in the
    frame), worked by hand as 4x4 products from the scene's numbers; a frame under another root
    than the fixed frame's is not drawn, nor are its shapes."""
    rx90 = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    lift, crate, box = tr(0, 0, 1) @ rx90, tr(0.5, 0, 0) @ rz(90), tr(0, 0.1, 0)
    scene = tmp_path / "fixed-shapes.yaml"
    scene.write_text(FIXED_SHAPES_SCENE)
    with ServiceProcess(scene) as proc:
        browser.get_log("browser")
        open_viewer(browser, proc.url + "/")
        wait_until(lambda: js(browser, "window.frametreeViewer.state.drawn === window.frametreeViewer.state.seq"),
                   timeout=5)
        # the first root, world, is fixed: the crate's box at crate @ box, the ball (under other) hidden
        assert np.allclose(shape_pose(browser, "crate"), crate @ box, atol=1e-6)
        assert shape_pose(browser, "ball") is None
        assert js(browser, "document.getElementById('show-geometry').hidden") is False
        # fixed in lift: the box at lift^-1 @ crate @ box
        browser.execute_script("window.frametreeViewer.setFixed('lift')")
        want = np.linalg.inv(lift) @ crate @ box
        wait_until(lambda: np.allclose(shape_pose(browser, "crate"), want, atol=1e-6), timeout=5)
        # fixed in other: the ball 2 up, the crate hidden
        browser.execute_script("window.frametreeViewer.setFixed('other')")
        wait_until(lambda: shape_pose(browser, "crate") is None, timeout=5)
        assert np.allclose(shape_pose(browser, "ball"), tr(0, 0, 2), atol=1e-6)
        assert errors_in_log(browser) == []

# --------------------------------------------------------------------------- trails
def test_the_trail_is_the_cups_arc_over_the_window(browser, turntable_server: ServiceProcess) -> None:
    open_viewer(browser, turntable_server.url + "/")
    browser.execute_async_script("window.frametreeViewer.setTime(1.5).then(arguments[0])")
    browser.execute_async_script("window.frametreeViewer.setTrail('cup', 1).then(arguments[0])")
    trail = js(browser, "window.frametreeViewer.trail()")
    assert trail["frame"] == "cup" and trail["fixed"] == "room"
    assert trail["times"][0] == pytest.approx(0.5) and trail["times"][-1] == pytest.approx(1.5)
    assert len(trail["points"]) == len(trail["times"]) > 10
    for t, p in zip(trail["times"], trail["points"]):
        assert p == pytest.approx(cup_in_room(t)[:3, 3], abs=1e-6)
    # the window reaches back before the first keyframe: the trail starts there
    browser.execute_async_script("window.frametreeViewer.setTrail('cup', 5).then(arguments[0])")
    assert js(browser, "window.frametreeViewer.trail().times[0]") == 0
    # in the platter nothing moves between the two: no trail
    browser.execute_async_script("window.frametreeViewer.setFixed('platter').then(arguments[0])")
    assert js(browser, "window.frametreeViewer.trail().points") == []
    js(browser, "window.frametreeViewer.setFixed(null)")
    js(browser, "window.frametreeViewer.setTrail(null)")
    js(browser, "window.frametreeViewer.setTime(null)")


# --------------------------------------------------------------------------- live frames that go quiet
def test_a_live_frame_that_stops_fades_and_says_how_old_its_last_sample_is(browser, turntable_server) -> None:
    from selenium.webdriver.common.by import By

    open_viewer(browser, turntable_server.url + "/")
    js(browser, "window.frametreeViewer.setFadeTimeout(1.5)")

    def send(stamp: float) -> None:
        r = httpx.post(turntable_server.url + "/samples", json={
            "declare": [{"frame": "beacon", "parent": "stand"}],
            "samples": [{"frame": "beacon", "stamp": stamp, "translation": [0, 0, 0.5]}]})
        assert r.status_code == 200, r.text

    send(10.0)
    wait_until(lambda: "beacon" in viewer_frames(browser), timeout=5, interval=0.02)
    beacon = viewer_frames(browser)["beacon"]
    assert beacon["stale"] is False and beacon["age"] < 1.5 and beacon["label"] == "beacon"
    assert not viewer_frames(browser)["cup"]["stale"]  # a keyframed frame never fades
    # quiet for longer than the timeout: faded, its label and tooltip give its age
    wait_until(lambda: viewer_frames(browser)["beacon"]["stale"], timeout=10, interval=0.05)
    beacon = viewer_frames(browser)["beacon"]
    assert beacon["age"] > 1.5 and beacon["label"].startswith("beacon (") and beacon["label"].endswith(" s ago)")
    row = browser.find_element(By.CSS_SELECTOR, '#tree li[data-frame="beacon"]')
    assert "stale" in row.get_attribute("class")
    assert "last sample" in row.get_attribute("title") and "t = 10 s" in row.get_attribute("title")
    # a page opened now learns the age from the snapshot
    open_viewer(browser, turntable_server.url + "/")
    assert viewer_frames(browser)["beacon"]["age"] > 1.5
    js(browser, "window.frametreeViewer.setFadeTimeout(1.5)")
    wait_until(lambda: viewer_frames(browser)["beacon"]["stale"], timeout=5, interval=0.05)
    assert viewer_frames(browser)["beacon"]["age"] > 1.5
    # a new sample brings it back
    send(11.0)
    wait_until(lambda: not viewer_frames(browser)["beacon"]["stale"], timeout=5, interval=0.02)
    assert httpx.delete(turntable_server.url + "/frames/beacon").status_code == 204


def test_the_snapshot_gives_a_live_frames_age(turntable_server: ServiceProcess) -> None:
    sent = time.monotonic()
    r = httpx.post(turntable_server.url + "/samples", json={
        "declare": [{"frame": "pinger", "parent": "room"}],
        "samples": [{"frame": "pinger", "stamp": 1.0, "translation": [0, 0, 0]}]})
    assert r.status_code == 200, r.text
    time.sleep(0.3)
    snap = httpx.get(turntable_server.url + "/viewer/snapshot").json()
    frames = {f["name"]: f for f in snap["frames"]}
    assert 0.3 <= frames["pinger"]["age"] <= time.monotonic() - sent
    assert frames["pinger"]["live"] is True and "live" not in frames["platter"]
    assert snap["history"] == 10.0  # serve's default window
    assert httpx.delete(turntable_server.url + "/frames/pinger").status_code == 204


def test_a_static_live_frame_never_fades(browser, turntable_server: ServiceProcess) -> None:
    """A static live frame (one pose, no samples) is not a live frame the page times: the
    snapshot does not mark it, so a page opened after it came does not fade it."""
    r = httpx.post(turntable_server.url + "/samples", json={
        "declare": [{"frame": "marker", "parent": "stand", "static": True}],
        "samples": [{"frame": "marker", "stamp": 1.0, "translation": [0, 0, 0.2]}]})
    assert r.status_code == 200, r.text
    snap = httpx.get(turntable_server.url + "/viewer/snapshot").json()
    marker = next(f for f in snap["frames"] if f["name"] == "marker")
    assert "live" not in marker and "age" not in marker
    open_viewer(browser, turntable_server.url + "/")
    js(browser, "window.frametreeViewer.setFadeTimeout(0.2)")
    time.sleep(0.5)
    js(browser, "window.frametreeViewer.checkAges()")
    marker = viewer_frames(browser)["marker"]
    assert marker["drawn"] and not marker["stale"] and marker["label"] == "marker"
    js(browser, "window.frametreeViewer.setFadeTimeout(15)")
    assert httpx.delete(turntable_server.url + "/frames/marker").status_code == 204


# --------------------------------------------------------------------------- toggles
def label_pixels(driver) -> int:
    return js(driver, "(() => { const c = document.getElementById('labels');"
                      "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
                      "let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i]) n++; return n; })()")


def test_axes_and_names_are_toggled(browser, arm_server: ServiceProcess) -> None:
    from browser_helpers import canvas_pixels

    def red(image) -> int:
        return sum(n for n, (r, g, b) in image.getcolors(maxcolors=1 << 20) if r > 170 and g < 110 and b < 110)

    open_viewer(browser, arm_server.url + "/")
    wait_until(lambda: js(browser, "window.frametreeViewer.state.drawn === window.frametreeViewer.state.seq"),
               timeout=5)
    assert red(canvas_pixels(browser)) > 30 and label_pixels(browser) > 100
    for box in ("axes", "names"):
        browser.execute_script(f"document.querySelector('#show input[data-show={box}]').click()")
    time.sleep(0.3)
    assert red(canvas_pixels(browser)) == 0 and label_pixels(browser) == 0
    assert js(browser, "document.getElementById('show-geometry').hidden") is True  # (nothing to draw yet)
    for box in ("axes", "names"):
        js(browser, f"window.frametreeViewer.setShown('{box}', true)")


# --------------------------------------------------------------------------- speed
def big_scene(path: Path, frames: int, moving: int) -> Path:
    """``frames`` frames in a random tree (each below one drawn before it), ``moving`` of them
    keyframed (a turn about z in two seconds)."""
    rng = np.random.default_rng(7)
    lines = ["frametree: 1", "units: {angle: deg, length: m}", "frames:", "  f0: {}"]
    for i in range(1, frames):
        parent = int(rng.integers(0, i))
        x, y, z = (float(v) for v in np.round(rng.normal(0, 0.3, 3), 3))
        if i <= moving:
            lines.append(f"  f{i}: {{parent: f{parent}, keyframes: [{{t: 0, translation: [{x}, {y}, {z}]}}, "
                         f"{{t: 2, translation: [{x}, {y}, {z}], rotation: {{axis: [0, 0, 1], angle: 90}}}}]}}")
        else:
            lines.append(f"  f{i}: {{parent: f{parent}, translation: [{x}, {y}, {z}]}}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_thousand_frames_draw_and_play(browser, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No timed assertion: the frame times are printed (docs/benchmarks.md keeps them)."""
    with ServiceProcess(big_scene(tmp_path / "big.yaml", 1000, 100)) as proc:
        open_viewer(browser, proc.url + "/")
        assert len(js(browser, "window.frametreeViewer.state.names")) == 1000
        n = 120
        out = browser.execute_async_script(f"window.frametreeViewer.measure({n}).then(arguments[0])")
        assert len(out["intervals"]) == n and all(v > 0 for v in out["intervals"])
        orbit = browser.execute_async_script(f"window.frametreeViewer.measure({n}, false).then(arguments[0])")
        assert len(orbit["intervals"]) == n
        # playing: the animation loop advances and new edges keep coming
        js(browser, "window.frametreeViewer.setSpeed(0.25)")
        before = js(browser, "[window.frametreeViewer.state.frameCount, window.frametreeViewer.state.timed]")
        js(browser, "window.frametreeViewer.play()")
        time.sleep(3)
        after = js(browser, "[window.frametreeViewer.state.frameCount, window.frametreeViewer.state.timed]")
        js(browser, "window.frametreeViewer.pause()")
        assert after[0] > before[0] and after[1] > before[1]
        assert errors_in_log(browser) == []
    with capsys.disabled():
        med, p95 = statistics.median(out["intervals"]), sorted(out["intervals"])[int(0.95 * n)]
        print(f"\n1000 frames, every pose redrawn each frame: {med:.1f} ms a frame (median; 95th percentile "
              f"{p95:.1f} ms; work {statistics.median(out['work']):.1f} ms) over {n} frames; the camera "
              f"orbiting: {statistics.median(orbit['intervals']):.1f} ms a frame; playing 100 "
              f"moving of them: {(after[0] - before[0]) / 3:.0f} frames/s drawn, {(after[1] - before[1]) / 3:.0f} "
              "edge updates/s")
