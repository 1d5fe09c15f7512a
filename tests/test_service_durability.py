"""Nothing acknowledged is lost; writers are serialised; readers see consistent trees.

Each test runs its own server on a loopback port and checks the file on disk with
``frametree.load_scene`` — a 2xx means the change is already there.
"""

from __future__ import annotations

import os
import subprocess
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess, free_port, wait_until

import frametree as ft


def test_every_2xx_is_on_disk_at_reply_time(scene):
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        for i in range(20):
            r = http.put(f"/frames/d{i}", json={"parent": "prop", "translation": [i, 0, 0]})
            assert r.status_code == 201
            tree = ft.load_scene(scene)  # read right after the reply, before anything else
            assert np.allclose(tree.transform(f"d{i}").translation, [i, 0, 0])
            r = http.delete(f"/frames/d{i - 1}") if i else None
            if r is not None:
                assert r.status_code == 204
                assert f"d{i - 1}" not in ft.load_scene(scene)


def test_comments_and_untouched_frames_survive_service_writes(scene):
    with ServiceProcess(scene) as srv, ft.Client(srv.url) as client:
        client.set_frame("cam", parent="prop", translation=[0, 0, 5])
        client.set_frame("prop", parent="container", translation=[0, 0, 200], metadata={"mesh": "prop.obj"})
        client.remove_frame("cam")
        text = scene.read_text()
    for line in ("# The seed example: a prop inside a container tilted about y.",
                 "units: {angle: deg, length: cm}   # the seed page works in centimetres",
                 "  scene: {}                       # the root",
                 "    rotation: {axis: [0, 1, 0], angle: 30}   # tilted 30 degrees"):
        assert line in text, line
    tree = ft.load_scene(scene)
    assert np.allclose(tree.pose("prop", relative_to="scene").translation, [100, 0, 200 * np.sqrt(3) / 2])
    assert "cam" not in tree


def test_restart_serves_exactly_what_was_saved(scene):
    with ServiceProcess(scene) as srv, ft.Client(srv.url) as client:
        for i in range(10):
            client.set_frame(f"r{i}", parent="prop" if i == 0 else f"r{i - 1}",
                             rotation={"rpy": [i, 2 * i, 3 * i]}, translation=[0.1 * i, 1 / 3, 2 / 7])
        client.remove_frame("r9")
        before_text = client.scene_text()
        before = {n: client.pose(n, "scene") for n in client.frames()}
    assert scene.read_text() == before_text
    saved = ft.load_scene(scene)
    with ServiceProcess(scene) as srv, ft.Client(srv.url) as client:
        assert client.scene_text() == scene.read_text() == before_text
        assert list(client.frames()) == list(saved) == list(before)
        for name in saved:
            # exactly what the file holds (JSON floats round-trip), and what the first server served
            assert client.pose_report(name, "scene") == ft.pose_report(saved, name, relative_to="scene")
            assert client.pose(name, "scene").approx_equal(before[name], atol=1e-12)
            assert client.frame(name).parent == saved.parent(name)


def test_sigkill_mid_stream_loses_no_acknowledged_write(scene):
    srv = ServiceProcess(scene).start()
    acked: dict[str, float] = {}
    lock = threading.Lock()
    stop = threading.Event()

    def writer(k: int) -> None:
        with httpx.Client(base_url=srv.url, timeout=10) as http:
            i = 0
            while not stop.is_set():
                name = f"w{k}_{i}"
                try:
                    r = http.put(f"/frames/{name}", json={"parent": "scene", "translation": [k, i, 0.5]})
                except httpx.HTTPError:
                    return  # the server is gone
                if r.status_code == 201:
                    with lock:
                        acked[name] = i
                i += 1

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    deadline = time.monotonic() + 20
    while len(acked) < 150 and time.monotonic() < deadline:
        time.sleep(0.01)
    srv.kill()  # SIGKILL while the writers are still sending
    stop.set()
    for t in threads:
        t.join(15)
    srv.stop()
    assert len(acked) >= 150
    tree = ft.load_scene(scene)  # loads: never a half-written file
    missing = [n for n in acked if n not in tree]
    assert not missing, f"{len(missing)} acknowledged writes lost, e.g. {missing[:5]}"
    for name, i in acked.items():
        k = int(name[1:].split("_")[0])
        assert np.allclose(tree.transform(name).translation, [k, i, 0.5])
    # and a restart serves it
    with ServiceProcess(scene) as again, ft.Client(again.url) as client:
        assert set(acked) <= set(client.frames())


def test_eight_clients_two_hundred_frames_each_lose_none(scene):
    n_clients, n_frames = 8, 200
    errors: list[str] = []
    with ServiceProcess(scene) as srv:
        def work(k: int) -> None:
            with ft.Client(srv.url) as client:
                for i in range(n_frames):
                    try:
                        info = client.set_frame(f"c{k}_{i}", parent="scene", translation=[k, i, 0])
                        assert info.created
                    except Exception as exc:  # noqa: BLE001 - reported below
                        errors.append(f"c{k}_{i}: {exc!r}")

        threads = [threading.Thread(target=work, args=(k,)) for k in range(n_clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        with ft.Client(srv.url) as client:
            served = client.frames()
            commits = client.health()["commits"]
    assert not errors, errors[:5]
    tree = ft.load_scene(scene)
    for k in range(n_clients):
        for i in range(n_frames):
            name = f"c{k}_{i}"
            assert name in served and name in tree, name
            assert np.array_equal(tree.transform(name).translation, [k, i, 0])
    assert len(tree) == 3 + n_clients * n_frames
    assert commits <= n_clients * n_frames  # (group commit may batch several writes per save)


def test_readers_see_only_consistent_trees(scene):
    """A frame whose place in the scene never changes, while the writer keeps moving it
    between parents (reparenting deletes move several frames in one change): every read
    must find it at (1, 1, 0) or not at all."""
    with ServiceProcess(scene) as srv:
        stop = threading.Event()
        seen: list[object] = []

        def reader() -> None:
            with httpx.Client(base_url=srv.url, timeout=10) as http:
                while not stop.is_set():
                    r = http.get("/pose", params={"frame": "leaf", "relative_to": "scene"})
                    if r.status_code == 200:
                        seen.append(tuple(np.round(r.json()["translation"], 9)))
                    else:
                        seen.append(r.json()["error"])

        readers = [threading.Thread(target=reader) for _ in range(3)]
        for t in readers:
            t.start()
        try:
            with ft.Client(srv.url) as client:
                for _ in range(25):
                    client.set_frame("mid", parent="scene", translation=[1, 0, 0])
                    client.set_frame("leaf", parent="mid", translation=[0, 1, 0])
                    client.remove_frame("mid", children="reparent")  # leaf keeps its place
                    client.remove_frame("leaf")
        finally:
            stop.set()
            for t in readers:
                t.join(10)
    assert seen
    assert set(seen) <= {(1.0, 1.0, 0.0), "unknown_frame"}, set(seen)
    assert (1.0, 1.0, 0.0) in seen


def _immutable(folder, on: bool) -> bool:
    """chattr +i/-i on ``folder`` (files cannot be created in it, even by root)."""
    try:
        out = subprocess.run(["chattr", "+i" if on else "-i", str(folder)], capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return out.returncode == 0


def test_a_save_that_fails_is_not_acknowledged_and_changes_nothing(scene):
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        before = scene.read_bytes()
        if not _immutable(scene.parent, True):
            pytest.skip("chattr +i is not available here")
        try:
            r = http.put("/frames/nope", json={"parent": "scene", "translation": [1, 2, 3]})
            assert r.status_code == 503 and r.json()["error"] == "scene_unavailable", r.text
            assert "could not save" in r.json()["detail"]
            assert http.get("/frames/nope").status_code == 404  # never visible
            assert scene.read_bytes() == before
        finally:
            _immutable(scene.parent, False)
        assert http.put("/frames/yes", json={"parent": "scene"}).status_code == 201
        assert "yes" in ft.load_scene(scene) and "nope" not in ft.load_scene(scene)
        assert http.get("/frames/nope").status_code == 404


# ------------------------------------------------------------------ outside writers, unloadable writes
def test_start_removes_what_killed_writers_left_and_nothing_else(scene):
    leftovers = [scene.with_name(".scene.yaml.ab12cd_4.tmp"), scene.with_name(".scene.yaml.zzzzzzzz.tmp")]
    others = [scene.with_name(".scene.yaml.notours.tmp"), scene.with_name(".notes.yaml.ab12cd_4.tmp"),
              scene.with_name("scene.yaml.ab12cd_4.tmp")]
    for path in leftovers + others:
        path.write_text(SEED_SCENE)
    with ServiceProcess(scene) as srv:
        assert [p.name for p in leftovers if p.exists()] == []
        assert all(p.exists() for p in others)
        assert srv.log().count("left by a writer that was killed") == 2


def test_an_edit_keeping_size_and_mtime_is_not_written_over(scene):
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        assert http.put("/frames/before", json={"parent": "scene"}).status_code == 201
        st = os.stat(scene)
        edited = scene.read_text().replace("translation: [0, 0, 100]", "translation: [0, 0, 300]")
        scene.write_text(edited)  # in place, same length; then the old mtime back, as `cp -p` would
        os.utime(scene, ns=(st.st_atime_ns, st.st_mtime_ns))
        assert http.put("/frames/after", json={"parent": "scene"}).status_code == 201
        final = ft.load_scene(scene)
        assert {"before", "after"} <= set(final)
        assert np.allclose(final.transform("prop").translation, [0, 0, 300])  # the person's edit stays
        assert http.get("/frames/prop").json()["transform"]["translation"] == [0, 0, 300]


@pytest.mark.parametrize("body", [b'{"parent": "scene", "metadata": {"m": "\\ud800"}}',
                                  b'{"parent": "scene", "metadata": {"m": 1e400}}'],
                         ids=["lone surrogate", "1e400"])
def test_a_write_that_would_not_load_back_is_refused_and_not_saved(scene, body):
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        before = scene.read_bytes()
        r = http.put("/frames/bad", content=body, headers={"content-type": "application/json"})
        assert 400 <= r.status_code < 500, r.text
        assert scene.read_bytes() == before
        assert http.get("/frames/bad").status_code == 404
        assert http.put("/frames/good", json={"parent": "scene"}).status_code == 201
    assert "good" in ft.SceneFile.open(scene).tree  # what a restart opens


@contextmanager
def _served_in_process(scene_file: ft.SceneFile) -> Iterator[str]:
    """``create_app`` on a real uvicorn server on loopback, in a thread (for a SceneFile made here)."""
    import uvicorn

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(ft.create_app(scene_file), host="127.0.0.1", port=port,
                                           log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run)
    thread.start()
    try:
        wait_until(lambda: server.started, timeout=20)
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(20)


def test_a_write_past_the_load_limit_is_refused_and_not_saved(scene):
    limit = len(SEED_SCENE) + 1500
    with _served_in_process(ft.SceneFile.open(scene, max_bytes=limit)) as url, \
            httpx.Client(base_url=url, timeout=30) as http:
        statuses = []
        for i in range(20):
            before = scene.read_bytes()
            r = http.put(f"/frames/box{i}", json={"parent": "scene", "metadata": {"note": "x" * 200}})
            statuses.append(r.status_code)
            if r.status_code != 201:
                assert r.status_code == 422 and "load limit" in r.json()["detail"], r.text
                assert scene.read_bytes() == before
                assert http.get(f"/frames/box{i}").status_code == 404
        assert 201 in statuses and 422 in statuses
        ft.SceneFile.open(scene, max_bytes=limit)  # what is there loads under the same limit
