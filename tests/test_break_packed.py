"""Hostile packed ``POST /samples`` bodies against a real service on loopback.

Every bad body gets a 4xx ``{"error", "detail"}`` and changes nothing (the snapshot is
the same before and after); odd but valid bodies (stamps out of order, repeated, -0.0,
chunked transfer, Content-Type parameters) are taken as their JSON twins are. Bodies are
built by hand from the documented layout, not with the library's packer.
"""

from __future__ import annotations

import json
import struct

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess

import frametree as ft

MEDIA = "application/x-frametree-samples"
ONE = np.array([[1.0, 0, 0, 0, 0, 0, 0, 0]])


def _raw(head: bytes, *blocks: np.ndarray, size: int | None = None) -> bytes:
    payload = b"".join(np.asarray(b, "<f8").tobytes() for b in blocks)
    return b"FTS1" + struct.pack("<I", len(head) if size is None else size) + head + payload


def _body(header: object, *blocks: np.ndarray) -> bytes:
    return _raw(json.dumps(header).encode(), *blocks)


def _arm(count: int, frame: str = "arm") -> dict:
    return {"declare": [{"frame": frame, "parent": "prop"}], "samples": [{"frame": frame, "count": count}]}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    path = tmp_path_factory.mktemp("packed") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path) as srv:
        yield srv


def _post(srv: ServiceProcess, body: bytes, media: str = MEDIA) -> httpx.Response:
    return httpx.post(srv.url + "/samples", content=body, headers={"Content-Type": media}, timeout=60)


def _snapshot(srv: ServiceProcess) -> dict:
    snap = httpx.get(srv.url + "/snapshot", timeout=30).json()
    return {k: v for k, v in snap.items() if k != "instance"}


BAD = {
    "header length past the end": _raw(b'{"samples":[]}', size=1000),
    "header length 2**32-1": _raw(b"", size=2**32 - 1),
    "header length zero": _raw(b""),
    "header cut short": _raw(b'{"samples":[]}', size=5),
    "header nested 10^5 deep (list)": _raw(b"[" * 100_000 + b"]" * 100_000),
    "header nested 10^5 deep (in declare)": _raw(b'{"declare":' + b"[" * 100_000 + b"]" * 100_000 + b"}"),
    "small header nested 5000 deep": _raw(b'{"declare":' + b"[" * 5000 + b"]" * 5000 + b"}"),
    "duplicate keys": _raw(b'{"samples":[],"samples":[{"frame":"arm","count":0}]}'),
    "duplicate keys in an entry": _raw(b'{"declare":[{"frame":"arm","parent":"prop"}],'
                                       b'"samples":[{"frame":"arm","count":1,"count":1}]}', [0.0], ONE),
    "NaN as a count": _raw(b'{"samples":[{"frame":"arm","count":NaN}]}'),
    "lone surrogate frame name": _raw(b'{"declare":[{"frame":"arm","parent":"prop"}],'
                                      b'"samples":[{"frame":"\\ud800","count":1}]}', [0.0], ONE),
    "lone surrogate parent": _raw(b'{"declare":[{"frame":"arm","parent":"\\udc00"}]}'),
    "header not UTF-8": _raw(b'{"samples":[{"frame":"\xff","count":0}]}'),
    "header with a BOM": _raw(b'\xef\xbb\xbf{"samples":[]}'),
    "header a list": _body([1, 2]),
    "header a string": _body("samples"),
    "bad magic": b"FTS2" + _body({})[4:],
    "empty body": b"",
    "frame a number": _body({"samples": [{"frame": 1, "count": 1}]}, [0.0], ONE),
    "frame a list": _body({"samples": [{"frame": ["arm"], "count": 0}]}),
    "count negative": _body({"samples": [{"frame": "arm", "count": -1}]}),
    "count 10^30": _body({"samples": [{"frame": "arm", "count": 10**30}]}),
    "counts that wrap a uint64": _body({"samples": [{"frame": "arm", "count": 2**63}] * 2}),
    "counts that wrap with a negative": _body({"samples": [{"frame": "arm", "count": 2**64 - 1},
                                                           {"frame": "arm", "count": -(2**64 - 2)}]}, [0.0], ONE),
    "count a float": _body({"samples": [{"frame": "arm", "count": 1.0}]}, [0.0], ONE),
    "count a bool": _body({"samples": [{"frame": "arm", "count": True}]}, [0.0], ONE),
    "count 10^6 with no payload": _body(_arm(10**6)),
    "payload one byte long": _body(_arm(1), [0.0], ONE) + b"x",
    "payload one sample short": _body(_arm(2), [0.0], ONE),
    "infinite stamp": _body(_arm(1), [np.inf], ONE),
    "NaN stamp": _body(_arm(2), [0.0, np.nan], np.repeat(ONE, 2, 0)),
    "zero dual quaternion": _body(_arm(1), [0.0], np.zeros((1, 8))),
    "denormal dual quaternion": _body(_arm(1), [0.0], [[5e-324, 0, 0, 0, 0, 0, 0, 0]]),
    "infinite dual part": _body(_arm(1), [0.0], [[1, 0, 0, 0, np.inf, 0, 0, 0]]),
    "unknown frame after a good one": _body({"declare": [{"frame": "arm", "parent": "prop"}],
                                             "samples": [{"frame": "arm", "count": 1}, {"frame": "nope", "count": 1}]},
                                            [0.0], ONE, [0.0], ONE),
    "a file frame": _body({"samples": [{"frame": "prop", "count": 1}]}, [0.0], ONE),
    "declare below itself": _body({"declare": [{"frame": "arm", "parent": "arm"}]}),
    "declare twice, two parents": _body({"declare": [{"frame": "arm", "parent": "prop"},
                                                     {"frame": "arm", "parent": "scene"}]}),
    "declare a file frame": _body({"declare": [{"frame": "prop", "parent": "scene"}]}),
    "declare a bool": _body({"declare": [True]}),
    "declare an object": _body({"declare": {"frame": "arm"}}),
    "unknown header key": _body({"samples": [], "units": {"angle": "deg"}}),
    "an entry with an extra key": _body({"samples": [{"frame": "arm", "count": 0, "stamp": 1}]}),
}


@pytest.mark.parametrize("name", list(BAD))
def test_a_bad_packed_body_is_a_located_4xx_and_changes_nothing(server, name):
    before = _snapshot(server)
    r = _post(server, BAD[name])
    assert 400 <= r.status_code < 500, (r.status_code, r.text[:300])
    body = r.json()
    assert isinstance(body["error"], str) and isinstance(body["detail"], str) and body["detail"]
    assert "Traceback" not in r.text
    assert _snapshot(server) == before


def test_empty_stacks_of_an_unknown_frame_are_refused_as_in_json(server):
    """10^6 entries of zero samples of an unknown frame: no hang, refused as one sample of
    it would be (an empty stack names its frame, as the JSON form's does), nothing changes."""
    before = _snapshot(server)
    r = _post(server, _body({"samples": [{"frame": "nope", "count": 0}] * 10**6}))
    assert (r.status_code, r.json()["error"], r.json()["frame"]) == (404, "unknown_frame", "nope")
    assert r.json()["detail"].startswith("samples[0]: unknown frame 'nope'")
    assert _snapshot(server) == before


def test_deep_or_duplicated_headers_are_refused_as_a_json_body_is(server):
    """The header is JSON and is read as a JSON body is: 400 malformed_json, not a 500
    (a recursion error) nor the last of two keys silently."""
    for name in ("header nested 10^5 deep (list)", "small header nested 5000 deep", "duplicate keys"):
        r = _post(server, BAD[name])
        assert (r.status_code, r.json()["error"]) == (400, "malformed_json"), (name, r.text[:200])
    r = _post(server, BAD["lone surrogate frame name"])
    assert (r.status_code, r.json()["error"]) == (422, "invalid_frame")


@pytest.mark.parametrize("media", [MEDIA, MEDIA.upper(), f"{MEDIA}; charset=binary", f"{MEDIA} ; v=1"])
def test_content_type_parameters_and_case_do_not_matter(server, media):
    frame = f"ct{abs(hash(media)) % 10**6}"
    r = _post(server, _body(_arm(1, frame), [1.0], ONE), media=media)
    assert r.status_code == 200 and r.json()["accepted"] == 1


def test_a_packed_body_with_the_json_media_type_is_refused_as_json(server):
    before = _snapshot(server)
    r = _post(server, _body(_arm(1, "jsonish"), [1.0], ONE), media="application/json")
    assert (r.status_code, r.json()["error"]) == (400, "malformed_json")
    assert _snapshot(server) == before


def test_chunked_transfer_without_a_length_is_taken_whole(server):
    stamps = np.arange(500) / 100  # within the 10 s history window
    body = _body(_arm(500, "chunked"), stamps, np.repeat(ONE, 500, 0))

    def pieces():
        for k in range(0, len(body), 1000):
            yield body[k:k + 1000]

    r = httpx.post(server.url + "/samples", content=pieces(), headers={"Content-Type": MEDIA}, timeout=60)
    assert r.request.headers.get("transfer-encoding") == "chunked" and "content-length" not in r.request.headers
    assert r.status_code == 200 and r.json()["accepted"] == 500
    snap = next(f for f in _snapshot(server)["frames"] if f["name"] == "chunked")
    assert snap["stamps"] == stamps.tolist()


def test_a_chunked_body_over_the_limit_is_413_and_changes_nothing(server):
    before = _snapshot(server)
    head = json.dumps(_arm(500_000, "huge")).encode()

    def pieces():
        yield b"FTS1" + struct.pack("<I", len(head)) + head
        for _ in range(40):  # 40 MiB, over the 32 MiB limit
            yield bytes(1 << 20)

    try:
        r = httpx.post(server.url + "/samples", content=pieces(), headers={"Content-Type": MEDIA}, timeout=60)
    except httpx.HTTPError:  # the server may close the connection before all of it is sent
        pass
    else:
        assert (r.status_code, r.json()["error"]) == (413, "too_large")
    assert _snapshot(server) == before


def test_stamps_out_of_order_repeated_and_signed_zero_are_kept_as_the_library_keeps_them(server):
    """Within one batch: sorted; of equal stamps the last wins (-0.0 equals 0.0), as
    ``FrameTree.set_transform`` does; the denormal stamp is a stamp of its own."""
    stamps = np.array([3.0, 1.0, 2.0, 1.0, 0.0, -0.0, 5e-324])
    xs = np.arange(len(stamps), dtype=float)
    dq = np.zeros((len(stamps), 8))
    dq[:, 0] = 1.0
    dq[:, 5] = xs / 2  # dual x = t_x / 2 for an identity rotation
    r = _post(server, _body(_arm(len(stamps), "odd"), stamps, dq))
    assert r.status_code == 200
    snap = next(f for f in _snapshot(server)["frames"] if f["name"] == "odd")
    tree = ft.FrameTree()
    tree.add_frame("prop")
    tree.add_frame("odd", "prop")
    tree.make_dynamic("odd")
    tree.set_transform("odd", ft.Transform.from_components(np.column_stack([xs, 0 * xs, 0 * xs])), stamp=stamps)
    want_t, want = tree.samples("odd")
    assert snap["stamps"] == want_t.tolist()
    # oracle by hand: 0.0 then -0.0 -> the -0.0 one (x=5); 1.0 twice -> x=3
    assert [round(2 * d[5]) for d in snap["dual_quaternions"]] == [5, 6, 3, 2, 0]
    assert np.allclose(snap["dual_quaternions"], want.dual_quaternion)
