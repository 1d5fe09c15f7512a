"""Packed samples (``application/x-frametree-samples``) into a real service on loopback:
the same samples as the JSON forms, the same errors for bad bodies (and nothing
changed), packed events and snapshots, and a mirror following them.

Bodies are built here by hand from the documented layout (magic, uint32 header length,
JSON header, float64 little-endian stamps then dual quaternions per entry), not with the
library's packer, so the wire format itself is what is tested.
"""

from __future__ import annotations

import json
import struct

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_service_samples import HISTORY, _oracle, served, served_arm  # noqa: F401 (the fixtures)

import frametree as ft

MEDIA = "application/x-frametree-samples"


def _body(header: dict, *blocks: np.ndarray, magic: bytes = b"FTS1") -> bytes:
    head = json.dumps(header).encode()
    return magic + struct.pack("<I", len(head)) + head + b"".join(np.asarray(b, "<f8").tobytes() for b in blocks)


def _dq(xyz: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
    """Unit dual quaternions by hand: real part q, dual part 1/2 (0, t) q."""
    w, x, y, z = wxyz.T
    tx, ty, tz = xyz.T
    dual = 0.5 * np.column_stack([-tx * x - ty * y - tz * z, tx * w + ty * z - tz * y,
                                  -tx * z + ty * w + tz * x, tx * y - ty * x + tz * w])
    return np.column_stack([wxyz, dual])


def _turning(n: int, t0: float = 0.0, dt: float = 0.01, seed: int = 0):
    rng = np.random.default_rng(seed)
    stamps = t0 + dt * np.arange(n)
    xyz = np.cumsum(rng.normal(0, 0.5, (n, 3)), axis=0)
    xyzw = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.02, (n, 3)), axis=0)).as_quat()
    return stamps, xyz, np.column_stack([xyzw[:, 3], xyzw[:, :3]])


def _post(srv, body: bytes, media: str = MEDIA) -> httpx.Response:
    return httpx.post(srv.url + "/samples", content=body, headers={"Content-Type": media}, timeout=30)


def _same_sign(dq: np.ndarray) -> np.ndarray:
    return dq * np.sign(dq[..., :1])


# --------------------------------------------------------------------------- good bodies
def test_a_packed_batch_holds_what_was_sent_and_interpolates_like_an_oracle(served):
    srv, client = served
    stamps, xyz, wxyz = _turning(300)
    header = {"declare": [{"frame": "arm", "parent": "prop"}],
              "samples": [{"frame": "arm", "count": 100}, {"frame": "arm", "count": 200}]}
    dq = _dq(xyz, wxyz)
    r = _post(srv, _body(header, stamps[:100], dq[:100], stamps[100:], dq[100:]))
    assert r.status_code == 200 and r.json()["accepted"] == 300
    snap = next(f for f in client.snapshot()["frames"] if f["name"] == "arm")
    assert snap["stamps"] == stamps.tolist()  # exact: no float went through text on the way in
    assert np.array_equal(np.asarray(snap["dual_quaternions"]), dq)
    at = np.random.default_rng(1).uniform(stamps[0], stamps[-1], 25)
    pos, rot = _oracle(stamps, xyz, wxyz, at)
    got = client.pose("arm", "prop", at=at)
    assert np.allclose(got.translation, pos, atol=1e-9)
    assert np.allclose(got.as_matrix()[:, :3, :3], rot, atol=1e-9)


def test_client_add_samples_packs_stacks_and_agrees_with_the_per_sample_form(served, monkeypatch):
    srv, client = served
    stamps, xyz, wxyz = _turning(60)
    sent = []
    real = httpx.Client.request

    def spy(self, method, url, **kwargs):
        sent.append((kwargs.get("headers") or {}).get("Content-Type"))
        return real(self, method, url, **kwargs)

    monkeypatch.setattr(httpx.Client, "request", spy)
    tf = ft.Transform.from_quaternion(wxyz, translation=xyz)
    client.add_samples(client.sample_list("a", tf, stamps), declare=[{"frame": "a", "parent": "scene"}])
    assert sent[-1] == MEDIA  # stacks go packed
    singles = [{"frame": "b", "stamp": float(t), "translation": p.tolist(), "rotation": {"wxyz": q.tolist()}}
               for t, p, q in zip(stamps, xyz, wxyz)]
    client.add_samples(singles, declare=[{"frame": "b", "parent": "scene"}])
    assert sent[-1] is None  # per-sample dicts go as JSON
    at = np.linspace(stamps[0], stamps[-1], 40)
    assert np.all(client.pose("a", "b", at=at).approx_equal(ft.Transform.identity(40)))


def test_a_non_unit_dual_quaternion_is_taken_as_the_json_stack_takes_it(served):
    srv, client = served
    client.add_samples(declare=[{"frame": "a", "parent": "scene"}, {"frame": "b", "parent": "scene"}])
    raw = np.array([[2.0, 0, 0, 0, 0, 1, 2, 3], [0, 0, 3, 4, 1, 0, 0, 0]])  # not unit, not r.d = 0
    stamps = np.array([1.0, 2.0])
    packed = _post(srv, _body({"samples": [{"frame": "a", "count": 2}]}, stamps, raw))
    as_json = httpx.post(srv.url + "/samples", json={"samples": [
        {"frame": "b", "stamps": stamps.tolist(), "dual_quaternions": raw.tolist()}]})
    assert (packed.status_code, as_json.status_code) == (200, 200)
    frames = {f["name"]: f for f in client.snapshot()["frames"]}
    a, b = np.asarray(frames["a"]["dual_quaternions"]), np.asarray(frames["b"]["dual_quaternions"])
    assert np.array_equal(a, b)
    assert np.allclose(np.linalg.norm(a[:, :4], axis=1), 1) and np.allclose(np.sum(a[:, :4] * a[:, 4:], axis=1), 0)


def test_a_large_packed_batch_is_taken_whole(served):
    srv, client = served  # big enough to be checked in a worker thread, not on the event loop
    n = 40_000
    stamps = np.linspace(0, HISTORY * 0.9, n)
    xyz = np.column_stack([stamps, np.zeros(n), np.zeros(n)])
    reply = client.add_samples(client.sample_list("arm", ft.Transform.from_translation(xyz), stamps),
                               declare=[{"frame": "arm", "parent": "scene"}])
    assert reply["accepted"] == n
    at = np.random.default_rng(2).uniform(0, HISTORY * 0.9, 50)
    assert np.allclose(client.pose("arm", "scene", at=at).translation[:, 0], at, atol=1e-9)


# --------------------------------------------------------------------------- bad bodies
GOOD = (np.array([0.1, 0.2, 0.3]), np.tile([1.0, 0, 0, 0, 0, 0.5, 0, 0], (3, 1)))


def _nan_at(which: int, row: int, col: int | None = None):
    t, dq = GOOD[0].copy(), GOOD[1].copy()
    if which == 0:
        t[row] = np.nan
    else:
        dq[row, col] = np.nan if col is not None else 0.0
    return t, dq


def _zero_row(row: int):
    t, dq = GOOD[0].copy(), GOOD[1].copy()
    dq[row, :4] = 0.0
    return t, dq


def _entries(n: int = 3) -> dict:
    return {"samples": [{"frame": "arm", "count": 1}, {"frame": "arm", "count": n}]}


ONE = (np.array([0.05]), np.array([[1.0, 0, 0, 0, 0, 0, 0, 0]]))
BAD = [
    ("wrong content type", _body(_entries(), *ONE, *GOOD), "application/octet-stream", 415,
     "unsupported_media_type", "application/x-frametree-samples"),
    ("bad magic", _body(_entries(), *ONE, *GOOD, magic=b"FTS9"), MEDIA, 400, "malformed_json", "FTS1"),
    ("no header", b"FTS1", MEDIA, 400, "malformed_json", "header length"),
    ("header longer than the body", b"FTS1" + struct.pack("<I", 999) + b"{}", MEDIA, 400, "malformed_json",
     "header of 999 bytes"),
    ("header not JSON", b"FTS1" + struct.pack("<I", 3) + b"{x}", MEDIA, 400, "malformed_json", "UTF-8 JSON"),
    ("header not an object", _body([1]), MEDIA, 400, "malformed_json", "expected a JSON object"),  # type: ignore[arg-type]
    ("unknown header key", _body({"samples": [], "units": {}}), MEDIA, 422, "invalid_request", "unknown key"),
    ("count not a count", _body({"samples": [{"frame": "arm", "count": -1}]}), MEDIA, 422, "invalid_frame",
     "samples[0]"),
    ("truncated payload", _body(_entries(), *ONE, *GOOD)[:-8], MEDIA, 422, "invalid_frame",
     "expected 288 bytes of float64 payload"),
    ("payload too long", _body(_entries(), *ONE, *GOOD) + b"\0" * 72, MEDIA, 422, "invalid_frame",
     "got 360"),
    ("NaN stamp", _body(_entries(), *ONE, *_nan_at(0, 2)), MEDIA, 422, "invalid_frame", "samples[1].stamps[2]"),
    ("NaN number", _body(_entries(), *ONE, *_nan_at(1, 1, 6)), MEDIA, 422, "invalid_frame",
     "samples[1].dual_quaternions[1]"),
    ("zero quaternion", _body(_entries(), *ONE, *_zero_row(2)), MEDIA, 422, "invalid_frame",
     "samples[1].dual_quaternions[2]"),
    ("unknown frame", _body({"samples": [{"frame": "nobody", "count": 1}]}, *ONE), MEDIA, 404, "unknown_frame",
     "nobody"),
    ("a file frame", _body({"samples": [{"frame": "prop", "count": 1}]}, *ONE), MEDIA, 422, "invalid",
     "not a live frame"),
    ("too many samples", _body({"samples": [{"frame": "arm", "count": 10**6}]}), MEDIA, 413, "too_large",
     "at most"),
    ("older than the window", _body({"samples": [{"frame": "arm", "count": 1}]}, np.array([-100.0]), ONE[1]),
     MEDIA, 422, "invalid", "older than the history window"),
]


@pytest.mark.parametrize("what, body, media, status, code, says", BAD, ids=[b[0] for b in BAD])
def test_a_bad_packed_body_gets_the_error_table_and_changes_nothing(served_arm, what, body, media, status, code,
                                                                   says):
    srv, client = served_arm
    before_file, before = srv.scene.read_text(), client.snapshot()
    r = _post(srv, body, media)
    assert (r.status_code, r.json()["error"]) == (status, code), r.text
    assert says in r.json()["detail"], r.json()["detail"]
    after = client.snapshot()
    assert after["frames"] == before["frames"] and after["seq"] == before["seq"]
    assert srv.scene.read_text() == before_file


def test_the_zero_quaternion_gets_the_json_stacks_message(served):
    srv, client = served
    client.add_samples(declare=[{"frame": "arm", "parent": "scene"}])
    packed = _post(srv, _body(_entries(), *ONE, *_zero_row(2))).json()
    as_json = httpx.post(srv.url + "/samples", json={"samples": [
        {"frame": "arm", "stamps": [0.3], "dual_quaternions": [[0, 0, 0, 0, 0, 0.5, 0, 0]]}]}).json()
    assert packed["error"] == as_json["error"] == "invalid_frame"
    assert "non-zero real part" in packed["detail"] and "non-zero real part" in as_json["detail"]


# --------------------------------------------------------------------------- events and snapshots
def test_events_carry_the_samples_in_either_form(served):
    srv, client = served
    stamps, xyz, wxyz = _turning(50)
    dq = _dq(xyz, wxyz)
    with client.events(timeout=10) as as_json, client.events(timeout=10, packed=True) as packed:
        _post(srv, _body({"declare": [{"frame": "arm", "parent": "scene"}],
                          "samples": [{"frame": "arm", "count": 50}]}, stamps, dq)).raise_for_status()
        one, two = next(as_json), next(packed)
    assert "frames" in one.data and "packed" in two.data and "frames" not in two.data
    assert one.data["frames"]["arm"]["stamps"] == stamps.tolist()
    for event in (one, two):
        t, tf = event.samples()["arm"]
        assert np.array_equal(t, stamps) and np.array_equal(tf.dual_quaternion, dq)
        assert event.data["count"] == 50 and event.data["stamp"] == stamps[-1]


def test_the_packed_snapshot_is_the_json_snapshot(served):
    srv, client = served
    stamps, xyz, wxyz = _turning(80)
    client.add_samples(client.sample_list("arm", ft.Transform.from_quaternion(wxyz, translation=xyz), stamps),
                       declare=[{"frame": "arm", "parent": "prop", "interpolation": "sclerp"}])
    plain = client.snapshot()
    packed = httpx.get(srv.url + "/snapshot", params={"samples": "packed"}).json()
    from frametree._packed import decode_frames
    for a, b in zip(plain["frames"], packed["frames"]):
        assert (a["name"], a["parent"]) == (b["name"], b["parent"])
        if "stamps" in a:
            t, dq = decode_frames(b["packed"])[a["name"]]
            assert b["interpolation"] == a["interpolation"] == "sclerp"
            assert t.tolist() == a["stamps"] and dq.tolist() == a["dual_quaternions"]
        else:
            assert a == b


def test_a_mirror_following_1e5_packed_samples_answers_as_the_service(served):
    srv, client = served
    frames = ["base", "wheel_l", "wheel_r", "camera"]
    declare = [{"frame": "base", "parent": "scene"}, {"frame": "wheel_l", "parent": "base"},
               {"frame": "wheel_r", "parent": "base"},
               {"frame": "camera", "parent": "base", "interpolation": "sclerp"}]
    per, step = 25_000, 2500
    tracks = {f: _turning(per, dt=HISTORY / per, seed=i) for i, f in enumerate(frames)}

    def send(k: int) -> dict:
        stacks = [s for f in frames for s in client.sample_list(
            f, ft.Transform.from_quaternion(tracks[f][2][k:k + step], translation=tracks[f][1][k:k + step]),
            tracks[f][0][k:k + step])]
        return client.add_samples(stacks, declare=declare if k == 0 else ())

    for k in range(0, per // 2, step):  # half before the mirror starts (its snapshot), half after (events)
        send(k)
    with client.mirror() as mirror:
        for k in range(per // 2, per, step):
            reply = send(k)
        assert mirror.wait(reply["seq"], timeout=30)
        at = np.random.default_rng(7).uniform(0.001, HISTORY * 0.999, 100)
        for frame, ref in [("camera", "scene"), ("wheel_l", "wheel_r"), ("prop", "camera")]:
            there = client.pose(frame, ref, at=at)
            here = mirror.pose(frame, relative_to=ref, at=at)
            assert np.allclose(_same_sign(there.dual_quaternion), _same_sign(here.dual_quaternion), atol=1e-12)
        pos, rot = _oracle(*tracks["base"], at)
        got = mirror.pose("base", relative_to="scene", at=at)
        assert np.allclose(got.translation, pos, atol=1e-9) and np.allclose(got.as_matrix()[:, :3, :3], rot, atol=1e-9)
        assert mirror.snapshots == 1  # one snapshot, then only events
