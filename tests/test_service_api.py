"""Every endpoint of the service, against a real server on a loopback port.

Oracles are written here: the seed's pose (50, 0, 86.60) from the README's
conventions, transforms built with ``frametree.Transform``, and the file on disk read
back with ``frametree.load_scene``.
"""

from __future__ import annotations

import numpy as np
import pytest

import frametree as ft

SQRT3_2 = np.sqrt(3) / 2


@pytest.fixture(scope="module")
def client(server):
    with ft.Client(server.url) as c:
        yield c


def on_disk(server) -> ft.FrameTree:
    return ft.load_scene(server.scene)


# --------------------------------------------------------------------------- reads
def test_health(http):
    r = http.get("/health")
    assert r.status_code == 200
    assert r.json()["status"] == "ok"


def test_frames_lists_names_and_parents(http):
    frames = http.get("/frames").json()["frames"]
    assert frames[:3] == [{"name": "scene", "parent": None}, {"name": "container", "parent": "scene"},
                          {"name": "prop", "parent": "container"}]


def test_get_frame(http):
    body = http.get("/frames/container").json()
    assert body["name"] == "container" and body["parent"] == "scene"
    assert "prop" in body["children"]
    rot = body["transform"]["rotation"]
    assert rot["w"] == pytest.approx(np.cos(np.radians(15))) and rot["y"] == pytest.approx(np.sin(np.radians(15)))
    assert body["transform"]["translation"] == [0, 0, 0]
    assert http.get("/frames/prop").json()["metadata"] == {"mesh": "prop.obj"}


def test_pose_has_the_where_json_shape(http, server):
    r = http.get("/pose", params={"frame": "prop", "relative_to": "scene"})
    assert r.status_code == 200
    body = r.json()
    assert set(body) == {"frame", "relative_to", "translation", "rotation", "dual_quaternion", "matrix", "path"}
    assert body["frame"] == "prop" and body["relative_to"] == "scene"
    assert body["translation"] == pytest.approx([50, 0, 100 * SQRT3_2], abs=1e-9)
    assert body["dual_quaternion"]["dual"] == pytest.approx([0, 12.940952255, 0, 48.296291314], abs=1e-8)
    assert np.allclose(body["matrix"], [[SQRT3_2, 0, 0.5, 50], [0, 1, 0, 0], [-0.5, 0, SQRT3_2, 100 * SQRT3_2],
                                        [0, 0, 0, 1]])
    assert body["path"] == ["scene", "container", "prop"]
    # the same JSON as the library's report of the file (which the CLI prints)
    assert body == ft.pose_report(on_disk(server), "prop", relative_to="scene")


def test_transform_points(http):
    r = http.post("/transform", json={"points": [[0, 0, 100], [0, 0, 0]], "from_frame": "container",
                                      "to_frame": "scene"})
    assert r.status_code == 200
    assert np.allclose(r.json()["points"], [[50, 0, 100 * SQRT3_2], [0, 0, 0]])
    one = http.post("/transform", json={"points": [1, 2, 3], "from_frame": "scene", "to_frame": "scene"})
    assert one.json()["points"] == [1, 2, 3]


def test_scene_is_the_file_exactly(http, server):
    r = http.get("/scene")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("application/yaml")
    assert r.content == server.scene.read_bytes()


def test_openapi_spec_is_served_and_no_page_loads_a_cdn(http):
    # the HTML pages (/docs, /redoc) would load their JavaScript from a CDN: they are off
    for page in ("/docs", "/redoc"):
        assert http.get(page).status_code == 404, page
    spec = http.get("/openapi.json").json()
    for path in ("/health", "/frames", "/frames/{name}", "/pose", "/transform", "/scene", "/events"):
        assert path in spec["paths"], path
    assert {"get", "put", "delete"} <= set(spec["paths"]["/frames/{name}"])


# --------------------------------------------------------------------------- writes
def test_put_creates_201_then_replaces_200_and_is_on_disk(http, server):
    body = {"parent": "prop", "translation": [1, 2, 3], "rotation": {"axis": [0, 0, 1], "angle": 90},
            "metadata": {"kind": "camera"}}
    r = http.put("/frames/cam1", json=body)
    assert r.status_code == 201, r.text
    assert r.json()["created"] is True
    disk = on_disk(server)  # a 2xx means it is in the file already
    assert disk.parent("cam1") == "prop" and disk.metadata("cam1") == {"kind": "camera"}
    want = ft.Transform.from_axis_angle([0, 0, 1], 90, degrees=True, translation=[1, 2, 3])
    assert disk.transform("cam1").approx_equal(want)

    r = http.put("/frames/cam1", json={"parent": "container", "translation": [4, 5, 6]})
    assert r.status_code == 200 and r.json()["created"] is False
    disk = on_disk(server)
    assert disk.parent("cam1") == "container" and disk.metadata("cam1") == {}
    assert np.allclose(disk.transform("cam1").translation, [4, 5, 6])
    assert np.allclose(disk.transform("cam1").rotation, [1, 0, 0, 0])


def test_put_every_pose_form(http, server):
    tf = ft.Transform.from_rpy([0.1, 0.2, 0.3], translation=[1, -2, 3])
    m = tf.as_matrix().tolist()
    dq = tf.dual_quaternion.tolist()
    q = tf.rotation.tolist()
    bodies = {
        "f_matrix": {"matrix": m},
        "f_dq": {"dual_quaternion": {"real": dq[:4], "dual": dq[4:]}},
        "f_wxyz": {"translation": [1, -2, 3], "rotation": {"wxyz": q}},
        "f_xyzw": {"translation": [1, -2, 3], "rotation": {"xyzw": q[1:] + q[:1]}},
        "f_named": {"translation": [1, -2, 3], "rotation": dict(zip("wxyz", q))},
        "f_rpy_rad": {"translation": [1, -2, 3], "rotation": {"rpy": [0.1, 0.2, 0.3]}, "units": {"angle": "rad"}},
        "f_rpy_deg": {"translation": [1, -2, 3], "rotation": {"rpy": np.degrees([0.1, 0.2, 0.3]).tolist()}},
        "f_euler": {"translation": [1, -2, 3], "rotation": {"euler": [0.1, 0.2, 0.3], "sequence": "xyz"},
                    "units": {"angle": "rad"}},
        "f_rotm": {"translation": [1, -2, 3], "rotation": {"matrix": tf.as_rotation_matrix().tolist()}},
    }
    for name, body in bodies.items():
        r = http.put(f"/frames/{name}", json={"parent": "scene", **body})
        assert r.status_code == 201, (name, r.text)
    disk = on_disk(server)
    for name in bodies:
        assert disk.transform(name).approx_equal(tf, atol=1e-9), name


def test_delete_204_and_children_modes(http, server):
    for name, parent, t in (("d_a", "scene", [1, 0, 0]), ("d_b", "d_a", [0, 1, 0]), ("d_c", "d_b", [0, 0, 1])):
        assert http.put(f"/frames/{name}", json={"parent": parent, "translation": t}).status_code == 201
    r = http.delete("/frames/d_a")
    assert r.status_code == 409 and r.json()["error"] == "has_children"
    r = http.delete("/frames/d_b", params={"children": "reparent"})
    assert r.status_code == 204 and r.content == b""
    disk = on_disk(server)
    assert "d_b" not in disk and disk.parent("d_c") == "d_a"
    assert np.allclose(disk.pose("d_c", relative_to="scene").translation, [1, 1, 1])  # kept its place
    assert http.delete("/frames/d_a", params={"children": "delete"}).status_code == 204
    disk = on_disk(server)
    assert "d_a" not in disk and "d_c" not in disk
    assert http.get("/frames/d_c").status_code == 404


def test_frame_names_with_slashes_and_unicode(client, server):
    client.set_frame("arm/link 1", parent="scene", translation=[1, 0, 0])
    client.set_frame("kamera-ü", parent="arm/link 1", translation=[0, 1, 0])
    assert client.frame("kamera-ü").parent == "arm/link 1"
    assert np.allclose(client.pose("kamera-ü", "scene").translation, [1, 1, 0])
    assert "kamera-ü" in on_disk(server)
    client.remove_frame("arm/link 1", children="delete")
    assert "kamera-ü" not in client.frames()


def test_put_same_value_leaves_file_bytes_alone(http, server):
    before = server.scene.read_bytes()
    r = http.put("/frames/container", json={"parent": "scene", "rotation": {"axis": [0, 1, 0], "angle": 30}})
    assert r.status_code == 200
    # an unchanged frame keeps its authored form; other frames changed by earlier tests stay too
    assert b"rotation: {axis: [0, 1, 0], angle: 30}" in server.scene.read_bytes()
    assert server.scene.read_bytes() == before


# --------------------------------------------------------------------------- the Python client
def test_client_mirrors_the_library(client, server):
    tree = on_disk(server)
    assert client.pose("prop", "scene").approx_equal(tree.pose("prop", relative_to="scene"), atol=1e-12)
    assert client.pose("prop", relative_to="scene").approx_equal(tree.pose("prop", relative_to="scene"))
    frames = client.frames()
    assert list(frames) == list(tree) and frames["prop"] == "container"
    info = client.frame("prop")
    assert info.parent == "container" and info.metadata == {"mesh": "prop.obj"}
    assert info.transform.approx_equal(tree.transform("prop"))
    pts = np.array([[0, 0, 100.0], [1, 2, 3]])
    assert np.allclose(client.transform_points(pts, "container", "scene"),
                       tree.transform_points(pts, "container", "scene"))
    assert np.allclose(client.transform_points([0, 0, 100], "container", "scene"), [50, 0, 100 * SQRT3_2])
    assert client.scene_text() == server.scene.read_text()
    assert "prop" in client and "nope" not in client


def test_client_set_frame_with_a_transform_is_exact(client, server):
    tf = ft.Transform.from_axis_angle([1, 2, 3], 0.7, translation=[0.1, 0.2, 0.3])
    info = client.set_frame("c_exact", parent="scene", transform=tf, metadata={"a": [1, 2]})
    assert info.created is True and info.parent == "scene"
    assert client.frame("c_exact").transform.approx_equal(tf, atol=1e-15)
    assert on_disk(server).transform("c_exact").approx_equal(tf, atol=1e-12)
    assert client.set_frame("c_exact", parent="scene", transform=tf).created is False
    root = client.set_frame("c_root")
    assert root.parent is None and root.transform.approx_equal(ft.Transform.identity())
    client.remove_frame("c_root")
    client.remove_frame("c_exact")
    assert "c_exact" not in on_disk(server)


def test_client_raises_the_library_exceptions(client):
    with pytest.raises(ft.UnknownFrameError, match="nope") as err:
        client.pose("nope", "scene")
    assert isinstance(err.value, KeyError) and err.value.status == 404
    with pytest.raises(ft.UnknownFrameError, match="ghost"):
        client.set_frame("x_orphan", parent="ghost")
    with pytest.raises(ft.CycleError, match="container"):
        client.set_frame("container", parent="prop")
    with pytest.raises(ft.FrameHasChildrenError) as err:
        client.remove_frame("container")
    assert err.value.children == ["prop"] or "prop" in err.value.children
    with pytest.raises(ft.SceneError, match="non-zero quaternion|zero"):
        client.set_frame("x_bad", parent="scene", rotation={"wxyz": [0, 0, 0, 0]})
    with pytest.raises(ft.SceneError):
        client.set_frame("x_bad", parent="scene", translation=[1, 2])
    with pytest.raises(ft.TransformError):
        client.transform_points([[1, 2]], "scene", "prop")
    client.set_frame("island")
    try:
        with pytest.raises(ft.NoPathError, match="island"):
            client.pose("island", "scene")
    finally:
        client.remove_frame("island")
    with pytest.raises(ft.FrameTreeError) as err:
        ft.Client("http://127.0.0.1:9", timeout=2).frames()  # nothing listens on the discard port
    assert err.value.status is None


# --------------------------------------------------------------------------- HEAD, odd names
def test_head_answers_like_get_without_a_body(http):
    for path in ("/health", "/frames", "/frames/prop", "/scene", "/openapi.json",
                 "/pose?frame=prop&relative_to=scene", "/frames/ghost"):
        got, head = http.get(path), http.head(path)
        assert head.status_code == got.status_code, (path, head.status_code)
        assert head.headers["content-type"] == got.headers["content-type"], path
        assert int(head.headers["content-length"]) == len(got.content), path
        assert head.content == b"", path
    events = http.head("/events")  # a stream: its headers, then the reply ends
    assert events.status_code == 200 and events.headers["content-type"].startswith("text/event-stream")
    assert events.content == b""
    assert http.head("/transform").status_code == 405  # POST only


def test_client_addresses_frames_named_dot_and_dot_dot(client, server, http):
    assert client.set_frame(".", parent="scene", translation=[1, 0, 0]).created is True
    assert client.set_frame("..", parent=".", translation=[0, 2, 0]).created is True
    assert client.frame(".").children == [".."]
    assert client.frame("..").parent == "."
    assert np.allclose(client.pose("..", "scene").translation, [1, 2, 0])
    disk = on_disk(server)
    assert disk.parent("..") == "." and disk.parent(".") == "scene"
    assert http.get("/frames/%2E%2E").json()["name"] == ".."  # the escape the client sends
    client.remove_frame(".", children="delete")
    assert "." not in client.frames() and ".." not in on_disk(server)
