"""``serve --rerun URL``: the service streaming to a real rerun receiver on loopback.

The receiver is rerun's own relay (``python -m rerun --serve-relay``, the CLI in the
``rerun-sdk`` wheel), saving what it receives as it comes (``--save FILE``; ``rerun
download`` of a relay waits for the logger to hang up). That file is read, while the
service still runs, with rerun's own reader (``rerun.chunk.RrdReader``): the float32
``Transform3D`` rows, and frametree's float64 record through ``load_rrd``.

Oracles: 4x4 matrices from scipy of what was posted (the container 30 degrees about y,
samples in centimetres), never the code under test.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from service_helpers import ServiceProcess, free_port, wait_until

rr = pytest.importorskip("rerun", reason="rerun-sdk (the 'rerun' extra) is not installed")

import frametree as ft  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STAMPS = [1_700_000_000.5, 1_700_000_001.25, 1_700_000_002.0]
STAMPS_NS = [1_700_000_000_500_000_000, 1_700_000_001_250_000_000, 1_700_000_002_000_000_000]
#: the relay's file is read while it is written: it has no footer yet
pytestmark = pytest.mark.filterwarnings("ignore:RRD file has no footer")
ROTVECS = [[0, 0, 0.3], [0.4, 0, 1.2], [0, -0.7, 0.1]]
SHIFTS = [[10, 0, 0], [20, 5, 0], [0, 0, -30]]  # centimetres


def matrix(rotvec: Any, translation: Any) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    out[:3, 3] = translation
    return out


CONTAINER = matrix([0, np.radians(30), 0], [0, 0, 0])


def start_relay(port: int, save: Path, log: Path) -> subprocess.Popen[bytes]:
    """A rerun relay on loopback ``port`` (in a session of its own: ``python -m rerun`` runs the binary
    as its child), saving what it gets to ``save`` as it comes, once it listens."""
    with open(log, "ab") as out:
        proc = subprocess.Popen([sys.executable, "-m", "rerun", "--serve-relay", "--port", str(port),
                                 "--save", str(save)], stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    wait_until(lambda: listening(port), timeout=30, interval=0.2)
    return proc


def stop_relay(proc: subprocess.Popen[bytes]) -> None:
    """The relay and the binary it runs, stopped."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(30)


@pytest.fixture
def relay(tmp_path: Path) -> Iterator[str]:
    """A rerun relay on a free loopback port, saving what it gets to ``tmp_path/relay.rrd``: its gRPC URL."""
    port = free_port()
    proc = start_relay(port, tmp_path / "relay.rrd", tmp_path / "relay.log")
    try:
        yield f"rerun+http://127.0.0.1:{port}/proxy"
    finally:
        stop_relay(proc)


def listening(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
    except OSError:
        return False
    return True


def arrived(file: Path) -> bool:
    """Whether the relay's recording ``file`` holds the PUT prop (0.5 m along y) and the three samples of arm."""
    try:
        prop, arm = transform_rows(file, "/frames/prop"), transform_rows(file, "/frames/arm")
    except (OSError, ValueError, RuntimeError):  # not there yet, or a message half written
        return False
    return None in prop and prop[None][0][1] > 0.4 and len(arm) == len(STAMPS)


def transform_rows(file: Path, entity: str) -> dict[int | None, tuple[np.ndarray, np.ndarray, str]]:
    """The float32 ``Transform3D`` rows of ``entity`` in ``file``, by nanosecond stamp (``None``: static):
    (translation, quaternion (x, y, z, w), parent frame)."""
    import pyarrow as pa

    out: dict[int | None, tuple[np.ndarray, np.ndarray, str]] = {}
    for chunk in rr.chunk.RrdReader(str(file)).stream():
        batch = chunk.to_record_batch()
        if batch.schema.metadata.get(b"rerun:entity_path", b"").decode() != entity \
                or "Transform3D:translation" not in batch.schema.names:
            continue
        stamps = batch.column("time").cast(pa.int64()).to_pylist() if "time" in batch.schema.names \
            else [None] * batch.num_rows
        for stamp, t, q, parent in zip(stamps, *(batch.column("Transform3D:" + n).to_pylist()
                                                   for n in ("translation", "quaternion", "parent_frame"))):
            out[stamp] = np.asarray(t[0], dtype=float), np.asarray(q[0], dtype=float), parent[0]
    return out


def test_the_viewer_gets_the_tree_its_changes_and_samples(relay: str, tmp_path: Path) -> None:
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", tmp_path / "scene.yaml")
    with ServiceProcess(tmp_path / "scene.yaml", extra=["--rerun", relay]) as srv:
        reply = httpx.post(srv.url + "/samples", json={"declare": [{"frame": "arm", "parent": "container"}],
                                                       "samples": [
            {"frame": "arm", "stamp": stamp, "translation": shift,
             "rotation": {"xyzw": Rotation.from_rotvec(v).as_quat().tolist()}}
            for stamp, v, shift in zip(STAMPS, ROTVECS, SHIFTS)]})
        assert reply.status_code == 200, reply.text
        assert httpx.put(srv.url + "/frames/prop", json={"parent": "container", "translation": [0, 50, 0]}
                         ).status_code == 200
        file = tmp_path / "relay.rrd"
        wait_until(lambda: arrived(file), timeout=60, interval=0.5)  # while the service runs
    # the float32 rows rerun shows: each frame's edge in its parent, in metres
    rows = transform_rows(file, "/frames/container")
    np.testing.assert_allclose(Rotation.from_quat(rows[None][1]).as_matrix(), CONTAINER[:3, :3], atol=1e-6)
    assert rows[None][2] == "scene" and transform_rows(file, "/frames/scene")[None][2] == "tf#/"
    np.testing.assert_allclose(transform_rows(file, "/frames/prop")[None][0], [0, 0.5, 0], atol=1e-7)
    arm = transform_rows(file, "/frames/arm")
    assert sorted(arm) == STAMPS_NS
    for stamp, v, shift in zip(STAMPS_NS, ROTVECS, SHIFTS):
        t, q, parent = arm[stamp]
        assert parent == "container"
        np.testing.assert_allclose(t, np.asarray(shift) / 100, atol=1e-7)
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), matrix(v, [0, 0, 0])[:3, :3], atol=1e-6)
    # frametree's float64 record: the tree back, its poses exact at the samples
    tree = ft.load_rrd(file)
    assert tree.parent("arm") == "container" and tree.parent("container") == "scene"
    for stamp, v, shift in zip(STAMPS, ROTVECS, SHIFTS):
        want = CONTAINER @ matrix(v, np.asarray(shift) / 100)
        np.testing.assert_allclose(tree.pose("arm", relative_to="scene", at=stamp).as_matrix(), want, atol=1e-12)
    np.testing.assert_allclose(tree.pose("prop", relative_to="scene").as_matrix(),
                               CONTAINER @ matrix([0, 0, 0], [0, 0.5, 0]), atol=1e-12)


def test_no_viewer_never_stops_the_service(tmp_path: Path) -> None:
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", tmp_path / "scene.yaml")
    nobody = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    with ServiceProcess(tmp_path / "scene.yaml", extra=["--rerun", nobody]) as srv:
        reply = httpx.post(srv.url + "/samples", json={
            "declare": [{"frame": "arm", "parent": "container"}],
            "samples": [{"frame": "arm", "stamp": 1.0, "translation": [1, 2, 3]}]})
        assert reply.status_code == 200, reply.text
        assert httpx.put(srv.url + "/frames/prop", json={"parent": "container"}).status_code == 200
        assert httpx.get(srv.url + "/frames/arm").status_code == 200
        srv.stop()
    assert "Application shutdown complete" in srv.log() and srv.log().count("streaming the frames to rerun") == 1


def test_serve_rerun_refuses_what_it_cannot_do(tmp_path: Path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text("frametree: 1\nframes:\n  a: {}\n")
    serve = [sys.executable, "-m", "frametree", "serve", "--scene", str(scene), "--port", "0", "--rerun"]
    done = subprocess.run([*serve, "http://127.0.0.1:9876/proxy"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert "--rerun: expected a rerun gRPC URL" in done.stderr and "got 'http://127.0.0.1:9876/proxy'" in done.stderr
    with pytest.raises(ft.FrameTreeError, match="--rerun: expected a rerun gRPC URL"):  # before anything listens
        ft.serve(scene, port=free_port(), rerun_url="rerun+http://127.0.0.1/proxy")  # (no port)
    code = ("import sys\nsys.modules['rerun'] = None\nfrom frametree._cli import main\n"
            f"sys.exit(main(['serve', '--scene', {str(scene)!r}, '--port', '0', '--rerun', "
            "'rerun+http://127.0.0.1:9876/proxy']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 6 and done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        "frametree: serve --rerun needs the 'rerun-sdk' package: pip install 'frametree[rerun]'"]


def entities_cleared(file: Path) -> set[str]:
    """The entities ``file`` holds a static ``Clear`` for."""
    return {chunk.to_record_batch().schema.metadata[b"rerun:entity_path"].decode()
            for chunk in rr.chunk.RrdReader(str(file)).stream()
            if any(n.startswith("Clear:") for n in chunk.to_record_batch().schema.names)}


def test_deletes_reloads_and_stamps_from_zero(relay: str, tmp_path: Path) -> None:
    scene = tmp_path / "scene.yaml"
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", scene)
    file = tmp_path / "relay.rrd"
    with ServiceProcess(scene, extra=["--rerun", relay]) as srv:
        reply = httpx.post(srv.url + "/samples", json={"declare": [{"frame": "arm", "parent": "scene"}], "samples": [
            {"frame": "arm", "stamp": stamp, "translation": [100 * stamp, 0, 0]} for stamp in (0.0, 0.5, 1.5)]})
        assert reply.status_code == 200, reply.text
        assert httpx.delete(srv.url + "/frames/prop").status_code in (200, 204)
        wait_until(lambda: "/frames/prop" in entities_cleared(file) and len(transform_rows(file, "/frames/arm")) == 3,
                   timeout=60, interval=0.5)
        # the file edited by someone else: the whole tree again, the frame the edit removed cleared
        scene.write_text("frametree: 1\nunits: {length: cm}\nframes:\n  scene: {}\n"
                         "  box:\n    parent: scene\n    translation: [0, 0, 250]\n")
        wait_until(lambda: None in transform_rows(file, "/frames/box")
                   and "/frames/container" in entities_cleared(file),
                   timeout=60, interval=0.5)
    # a duration timeline (seconds from 0): the samples, and after the reload the held ones again with
    # 30 rows a second of the linear interpolation between them (x = t metres, as posted)
    arm = transform_rows(file, "/frames/arm")
    assert {0, 500_000_000, 1_500_000_000} <= set(arm) and len(arm) > 30
    for stamp, (t, q, parent) in arm.items():
        assert parent == "scene" and stamp is not None and 0 <= stamp <= 1_500_000_000
        np.testing.assert_allclose(t, [stamp / 1e9, 0, 0], atol=1e-6)
        np.testing.assert_allclose(q, [0, 0, 0, 1], atol=1e-7)
    np.testing.assert_allclose(transform_rows(file, "/frames/box")[None][0], [0, 0, 2.5], atol=1e-7)
    import pyarrow as pa

    kinds = {chunk.to_record_batch().schema.field("time").type for chunk in rr.chunk.RrdReader(str(file)).stream()
             if "time" in chunk.to_record_batch().schema.names}
    assert kinds == {pa.duration("ns")}


def static_x(file: Path, entity: str, axis: int = 0) -> float | None:
    """The x (``axis`` 0; 2: z) of ``entity``'s newest static transform in ``file`` (``None``: none yet, or
    the file not there)."""
    try:
        row = transform_rows(file, entity).get(None)
    except (OSError, ValueError, RuntimeError):
        return None
    return None if row is None else float(row[0][axis])


def test_a_viewer_that_goes_away_and_comes_back(tmp_path: Path) -> None:
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", tmp_path / "scene.yaml")
    port = free_port()
    first = start_relay(port, tmp_path / "first.rrd", tmp_path / "relay.log")
    second = None
    try:
        with ServiceProcess(tmp_path / "scene.yaml", extra=["--rerun", f"rerun+http://127.0.0.1:{port}/proxy"]) as srv:
            wait_until(lambda: static_x(tmp_path / "first.rrd", "/frames/prop") == 0, timeout=60, interval=0.5)
            stop_relay(first)
            for x in (10, 20):  # nobody listening: the service goes on
                assert httpx.put(srv.url + "/frames/prop", json={"parent": "container", "translation": [x, 0, 0]}
                                 ).status_code == 200
            assert httpx.get(srv.url + "/frames/prop").json()["transform"]["translation"] == [x, 0, 0]
            second = start_relay(port, tmp_path / "second.rrd", tmp_path / "relay.log")
            assert httpx.put(srv.url + "/frames/prop", json={"parent": "container", "translation": [30, 0, 0]}
                             ).status_code == 200
            # the new viewer gets the whole tree as it is (the prop at 30 cm), then the changes (the PUT
            # may reach it before the whole tree does, when the new sink connects before the next check)
            wait_until(lambda: (static_x(tmp_path / "second.rrd", "/frames/prop") or 0) > 0.29
                       and static_x(tmp_path / "second.rrd", "/frames/container") is not None, timeout=60,
                       interval=0.5)
            wait_until(lambda: "answers again" in srv.log(), timeout=30)
            assert srv.log().count("is not there") == 1
    finally:
        for proc in (first, second):
            if proc is not None:
                stop_relay(proc)


def static_components(file: Path, entity: str) -> dict[str, Any]:
    """The static components ``entity`` holds in ``file`` (each one's newest row), by column name."""
    out: dict[str, Any] = {}
    try:
        for chunk in rr.chunk.RrdReader(str(file)).stream():
            batch = chunk.to_record_batch()
            if batch.schema.metadata.get(b"rerun:entity_path", b"").decode() == entity and "time" not in \
                    batch.schema.names:
                out.update({name: batch.column(name).to_pylist()[-1] for name in batch.schema.names
                            if not name.startswith("rerun.")})
    except (OSError, ValueError, RuntimeError):  # not there yet, or a message half written
        return {}
    return out


def shape_chunks(file: Path, entity: str) -> int:
    """How many chunks of ``entity`` in ``file`` hold a shape (``Boxes3D``)."""
    return sum(1 for chunk in rr.chunk.RrdReader(str(file)).stream()
               if chunk.to_record_batch().schema.metadata.get(b"rerun:entity_path", b"").decode() == entity
               and "Boxes3D:half_sizes" in chunk.to_record_batch().schema.names)


def test_the_viewer_gets_the_geometry_and_loses_a_deleted_frames(relay: str, tmp_path: Path) -> None:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "part.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "scene.yaml").write_text(
        "frametree: 1\nunits: {length: cm}\nframes:\n  scene: {}\n  table:\n    parent: scene\n    geometry:\n"
        "      - {box: [120, 80, 4], translation: [0, 0, 72], color: [0.6, 0.4, 0.2]}\n"
        "      - {mesh: {file: meshes/part.obj}, role: collision}\n")
    file = tmp_path / "relay.rrd"
    box, obj = "/frames/table/geometry/visual/0", "/frames/table/geometry/collision/0"
    with ServiceProcess(tmp_path / "scene.yaml", extra=["--rerun", relay]) as srv:
        wait_until(lambda: "Asset3D:blob" in static_components(file, obj), timeout=60, interval=0.5)
        # a new pose alone: the frame's transform again, not its shapes (they live in its named frame)
        assert httpx.put(srv.url + "/frames/table", json={"parent": "scene", "translation": [0, 0, 10]}
                         ).status_code == 200
        wait_until(lambda: (static_x(file, "/frames/table", axis=2) or 0) > 0.09, timeout=60, interval=0.5)
        assert shape_chunks(file, box) == 1
        assert httpx.delete(srv.url + "/frames/table").status_code in (200, 204)
        wait_until(lambda: {box, obj} <= entities_cleared(file), timeout=60, interval=0.5)
    shape = static_components(file, box)
    np.testing.assert_allclose(shape["Boxes3D:half_sizes"], [[0.6, 0.4, 0.02]], atol=1e-7)
    assert shape["Boxes3D:colors"] == [0x996633FF] and shape["CoordinateFrame:frame"] == ["table"]
    assert bytes(static_components(file, obj)["Asset3D:blob"][0]) == b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
