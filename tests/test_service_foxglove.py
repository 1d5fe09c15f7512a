"""``serve --foxglove PORT``: the service as a Foxglove WebSocket server, answered by a client
speaking the published protocol (``foxglove.websocket.v1``) by hand with websocket-client.

Oracles: the scene's numbers worked by hand (30 degrees about y, 100 cm out), scipy's
matrices for the samples posted, the protocol's documented binary framing unpacked here.
"""

from __future__ import annotations

import base64
import builtins
import json
import math
import shutil
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import jsonschema
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import frametree as ft
from frametree._cli import main
from service_helpers import ServiceProcess, free_port

websocket = pytest.importorskip("websocket", reason="websocket-client (a test dependency) is not installed")
pytest.importorskip("websockets", reason="websockets (the 'foxglove' extra) is not installed")

ROOT = Path(__file__).resolve().parents[1]
NS = 1_000_000_000


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[ServiceProcess, int]]:
    folder = tmp_path_factory.mktemp("foxglove")
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", folder / "scene.yaml")
    port = free_port()
    srv = ServiceProcess(folder / "scene.yaml", extra=["--foxglove", str(port)]).start()
    try:
        yield srv, port
    finally:
        srv.stop()


def connect(port: int, subprotocols: list[str] | None = None) -> Any:
    return websocket.create_connection(f"ws://127.0.0.1:{port}/", timeout=10,
                                       subprotocols=["foxglove.websocket.v1"] if subprotocols is None else subprotocols)


def message_data(ws: Any) -> tuple[int, int, dict[str, Any]]:
    """The next binary message: (subscription id, log time, decoded FrameTransforms), as the protocol frames it."""
    frame = ws.recv()
    assert isinstance(frame, bytes) and frame[0] == 0x01  # opcode: message data
    subscription, log_time = struct.unpack_from("<IQ", frame, 1)
    return subscription, log_time, json.loads(frame[13:])


def by_child(doc: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {tf["child_frame_id"]: tf for tf in doc["transforms"]}


def test_foxglove_sees_the_frames_and_their_changes(served: tuple[ServiceProcess, int]) -> None:
    srv, port = served
    ws = connect(port)
    try:
        info, advertise = json.loads(ws.recv()), json.loads(ws.recv())
        assert info["op"] == "serverInfo" and "json" in info["supportedEncodings"]
        channel = next(c for c in advertise["channels"] if c["topic"] == "/tf")
        assert (advertise["op"], channel["topic"], channel["encoding"], channel["schemaName"],
                channel["schemaEncoding"]) == ("advertise", "/tf", "json", "foxglove.FrameTransforms", "jsonschema")
        schema = json.loads(channel["schema"])
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
        subscription, log_time, doc = message_data(ws)
        jsonschema.validate(doc, schema)
        edges = by_child(doc)
        assert subscription == 7 and set(edges) == {"container", "prop"} and log_time > 1_600_000_000 * NS
        half = math.radians(30) / 2  # container: +30 degrees about y; prop 100 cm = 1 m along its z
        assert edges["container"]["parent_frame_id"] == "scene"
        np.testing.assert_allclose([edges["container"]["rotation"][k] for k in "xyzw"],
                                   [0, math.sin(half), 0, math.cos(half)], atol=1e-15)
        assert edges["prop"]["translation"] == {"x": 0.0, "y": 0.0, "z": 1.0}
        # an edit: the frame's new pose arrives
        assert httpx.put(srv.url + "/frames/prop", json={"parent": "container", "translation": [0, 50, 0]}
                         ).status_code == 200
        _, _, doc = message_data(ws)
        assert by_child(doc)["prop"]["translation"] == {"x": 0.0, "y": 0.5, "z": 0.0}
        # samples of a live frame arrive at their stamps, one message per stamp
        q = Rotation.from_rotvec([0, 0, 1.2]).as_quat()  # (x, y, z, w)
        reply = httpx.post(srv.url + "/samples", json={"declare": [{"frame": "arm", "parent": "container"}],
                                                       "samples": [
            {"frame": "arm", "stamp": 1_700_000_000.5, "translation": [10, 0, 0]},
            {"frame": "arm", "stamp": 1_700_000_001.25, "translation": [20, 0, 0],
             "rotation": {"xyzw": q.tolist()}}]})
        assert reply.status_code == 200, reply.text
        got = [message_data(ws) for _ in range(2)]
        assert [log for _, log, _ in got] == [1_700_000_000_500_000_000, 1_700_000_001_250_000_000]
        last = by_child(got[1][2])["arm"]
        assert last["timestamp"] == {"sec": 1_700_000_001, "nsec": 250_000_000}
        assert last["parent_frame_id"] == "container" and last["translation"]["x"] == pytest.approx(0.2, abs=1e-15)
        np.testing.assert_allclose([last["rotation"][k] for k in "xyzw"], q, atol=1e-15)
        # unsubscribed: nothing more
        ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [7]}))
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 8, "channelId": channel["id"]}]}))
        subscription, _, doc = message_data(ws)  # the tree again, for the new subscription
        assert subscription == 8 and set(by_child(doc)) == {"container", "prop", "arm"}
    finally:
        ws.close()


def test_a_client_without_the_subprotocol_is_closed(served: tuple[ServiceProcess, int]) -> None:
    _, port = served
    with pytest.raises(websocket.WebSocketException):
        ws = connect(port, subprotocols=[])
        ws.recv()  # closed with 1002: the client sees the close, no serverInfo


def test_serve_foxglove_refuses_what_it_cannot_do(tmp_path: Path) -> None:
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", tmp_path / "scene.yaml")
    srv = ServiceProcess(tmp_path / "scene.yaml", token="t", token_reads=True, extra=["--foxglove", str(free_port())])
    srv.start(wait=False)
    assert srv.proc is not None and srv.proc.wait(60) != 0
    assert "--foxglove: Foxglove's WebSocket protocol carries no token" in srv.log()
    taken = ServiceProcess(tmp_path / "scene.yaml")
    taken.start()
    try:
        busy = ServiceProcess(tmp_path / "scene.yaml", extra=["--foxglove", str(taken.port)])
        busy.start(wait=False)
        assert busy.proc is not None and busy.proc.wait(60) == 5
        assert f"--foxglove {taken.port}: address already in use" in busy.log()
    finally:
        taken.stop()


def test_a_missing_extra_is_one_line_naming_the_pip_install(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    real_import = builtins.__import__

    def no_websockets(name: str, *args: Any, **kwargs: Any) -> Any:
        level = kwargs.get("level", args[3] if len(args) > 3 else 0)
        if name.startswith("websockets") and level == 0:  # (not starlette's own .websockets)
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_websockets)
    shutil.copy(ROOT / "scenes" / "prop_in_container.yaml", tmp_path / "scene.yaml")
    with pytest.raises(ft.MissingExtraError) as err:
        ft.serve(tmp_path / "scene.yaml", port=free_port(), foxglove_port=free_port())  # before anything listens
    assert str(err.value) == "serve --foxglove needs the 'websockets' package: pip install 'frametree[foxglove]'"
    assert main(["serve", "--scene", str(tmp_path / "scene.yaml"), "--port", str(free_port()),
                 "--foxglove", str(free_port())]) == 6
    assert capsys.readouterr().err.endswith(f"frametree: {err.value}\n")


def test_serve_foxglove_without_the_extra_is_one_line_before_anything_else(tmp_path):
    import subprocess
    import sys

    scene = tmp_path / "scene.yaml"
    scene.write_text("frametree: 1\nframes:\n  a: {}\n")
    code = ("import sys\nfor m in ('websockets', 'websockets.asyncio', 'websockets.asyncio.server'):\n"
            "    sys.modules[m] = None\nfrom frametree._cli import main\n"
            f"sys.exit(main(['serve', '--scene', {str(scene)!r}, '--port', '0', '--foxglove', '0']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 6 and done.stdout == ""
    assert done.stderr.strip().splitlines() == [
        "frametree: serve --foxglove needs the 'websockets' package: pip install 'frametree[foxglove]'"]


GEOMETRY_SCENE = """\
frametree: 1
units: {length: cm}
frames:
  scene: {}
  table:
    parent: scene
    translation: [100, 0, 0]
    geometry:
      - {box: [120, 80, 4], translation: [0, 0, 72], color: [0.6, 0.4, 0.2]}
      - {mesh: {file: meshes/part.obj, scale: 10}}
      - {cylinder: {radius: 3, length: 70}, role: collision}
  lamp:
    parent: table
    geometry: {sphere: {radius: 5}}
"""
OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def test_foxglove_gets_the_scene_and_its_changes(tmp_path: Path) -> None:
    from test_formats_mcap_scene import as_protobuf  # Foxglove's own protobuf SceneUpdate

    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "part.obj").write_text(OBJ)
    scene = tmp_path / "scene.yaml"
    scene.write_text(GEOMETRY_SCENE)
    port = free_port()
    with ServiceProcess(scene, extra=["--foxglove", str(port)]) as srv:
        ws = connect(port)
        try:
            json.loads(ws.recv())
            channels = {c["topic"]: c for c in json.loads(ws.recv())["channels"]}
            assert set(channels) == {"/tf", "/scene", "/scene/collision"}
            for topic in ("/scene", "/scene/collision"):
                assert (channels[topic]["encoding"], channels[topic]["schemaName"],
                        channels[topic]["schemaEncoding"]) == ("json", "foxglove.SceneUpdate", "jsonschema")
            schema = json.loads(channels["/scene"]["schema"])

            def update() -> tuple[int, dict[str, Any]]:
                subscription, _, doc = message_data(ws)
                jsonschema.validate(doc, schema)
                as_protobuf(doc)
                return subscription, doc

            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 3, "channelId": channels["/scene"]["id"]},
                {"id": 4, "channelId": channels["/scene/collision"]["id"]}]}))
            got = dict(update() for _ in range(2))
            table, lamp = got[3]["entities"]
            assert (table["id"], table["frame_id"], table["frame_locked"], lamp["frame_id"]) == (
                "table", "table", True, "lamp")
            [box] = table["cubes"]
            assert [box["size"][k] for k in "xyz"] == pytest.approx([1.2, 0.8, 0.04], abs=1e-15)
            assert box["color"] == {"r": 0.6, "g": 0.4, "b": 0.2, "a": 1.0}
            [model] = table["models"]  # relative to the scene file, embedded
            assert base64.b64decode(model["data"]) == OBJ.encode() and model["media_type"] == "model/obj"
            assert [model["scale"][k] for k in "xyz"] == pytest.approx([0.1] * 3)
            assert [lamp["spheres"][0]["size"][k] for k in "xyz"] == pytest.approx([0.1] * 3)
            [cylinder] = got[4]["entities"][0]["cylinders"]
            assert [cylinder["size"][k] for k in "xyz"] == pytest.approx([0.06, 0.06, 0.7])
            # a frame without shapes, and a new pose alone (entities are locked to their frames): nothing on
            # the scene topics (the next messages are the deletion's)
            assert httpx.put(srv.url + "/frames/marker", json={"parent": "table"}).status_code in (200, 201)
            assert httpx.put(srv.url + "/frames/lamp", json={"parent": "table", "translation": [0, 0, 90]}
                             ).status_code == 200
            # a deleted frame: deleted on both topics
            assert httpx.delete(srv.url + "/frames/lamp").status_code in (200, 204)
            got = dict(update() for _ in range(2))
            assert all(d["entities"] == [] and [(x["type"], x["id"]) for x in d["deletions"]] == [(0, "lamp")]
                       for d in got.values())
            # the file edited (the table's box changed, the lamp back): their entities sent again
            scene.write_text(GEOMETRY_SCENE.replace("[120, 80, 4]", "[50, 50, 50]"))
            seen: dict[str, dict[str, Any]] = {}
            while set(seen) != {"table", "lamp"}:
                subscription, doc = update()
                assert all((x["type"], x["id"]) in ((1, ""), (0, "table"), (0, "lamp")) for x in doc["deletions"])
                if subscription == 3:
                    seen.update({e["id"]: e for e in doc["entities"]})
            assert [seen["table"]["cubes"][0]["size"][k] for k in "xyz"] == pytest.approx([0.5] * 3)
        finally:
            ws.close()
