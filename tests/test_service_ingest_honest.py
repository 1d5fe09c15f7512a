"""``POST /samples`` replies tell what was stored, in both forms (JSON and packed), against a
real service on loopback; the zenoh bridge takes bus samples by the same rules.

* An empty stack names its frame: for a frame that is not live it is refused exactly as a
  stack of one sample of it is (and the batch's declarations are not taken); for a live
  frame it is 0 samples accepted, no change, no event.
* A batch the history window would cut at once (a sample older than the window before the
  frame's newest sample, held or in the batch, a new frame's first batch too) is refused
  whole, so an accepted batch is held whole: ``accepted`` equals the samples the snapshot
  holds afterwards, read independently, and the rule itself is checked against the
  window's definition on random batches.
"""

from __future__ import annotations

import json

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess, free_port, wait_until
from test_service_packed import MEDIA, _body, _dq, _turning
from test_service_samples import HISTORY, served, served_arm  # noqa: F401 (the fixtures)

import frametree as ft

FORMS = ["json", "packed"]


def _post(srv, form: str, stacks: list[tuple[str, np.ndarray, np.ndarray]], declare: list[dict] = ()) -> httpx.Response:
    """``stacks`` of ``(frame, stamps (N,), dual quaternions (N, 8))`` as one body of the given form."""
    if form == "json":
        return httpx.post(srv.url + "/samples", timeout=30, json={"declare": list(declare), "samples": [
            {"frame": f, "stamps": np.asarray(t).tolist(), "dual_quaternions": np.asarray(dq).tolist()}
            for f, t, dq in stacks]})
    header = {"declare": list(declare), "samples": [{"frame": f, "count": len(t)} for f, t, _ in stacks]}
    blocks = [b for _, t, dq in stacks for b in (np.asarray(t, float), np.asarray(dq, float).reshape(-1, 8))]
    return httpx.post(srv.url + "/samples", content=_body(header, *blocks), headers={"Content-Type": MEDIA},
                      timeout=30)


def _state(srv, client) -> tuple[dict, str]:
    """The snapshot (without the instance) and the file's text."""
    snap = client.snapshot()
    return {k: v for k, v in snap.items() if k != "instance"}, srv.scene.read_text()


def _held(client, frame: str) -> tuple[np.ndarray, np.ndarray] | None:
    """The stamps and dual quaternions the snapshot holds for ``frame`` (``None``: no such frame)."""
    item = next((f for f in client.snapshot()["frames"] if f["name"] == frame), None)
    if item is None:
        return None
    return np.asarray(item["stamps"], float), np.asarray(item["dual_quaternions"], float).reshape(-1, 8)


def _some(n: int, t0: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    stamps, xyz, wxyz = _turning(n, t0=t0, dt=0.1, seed=seed)
    return stamps, _dq(xyz, wxyz)


NONE = (np.empty(0), np.empty((0, 8)))


# --------------------------------------------------------------------------- empty stacks
@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("frame, status, error, says", [
    ("nobody", 404, "unknown_frame", "samples[1]: unknown frame 'nobody'"),
    ("prop", 422, "invalid", "samples[1]: frame 'prop' is not a live frame"),  # a frame of the file
])
def test_an_empty_stack_of_a_frame_that_is_not_live_is_refused_as_a_full_one(served_arm, form, frame, status,
                                                                            error, says):
    srv, client = served_arm  # (its live frame arm holds one sample, at t=0)
    before = _state(srv, client)
    other = [{"frame": "other", "parent": "scene"}]  # declared in the same body: not taken either
    arm = ("arm", *_some(3, t0=1.0))
    full = _post(srv, form, [arm, (frame, *_some(1, t0=1.0))], other)
    empty = _post(srv, form, [arm, (frame, *NONE)], other)
    assert (full.status_code, full.json()["error"]) == (status, error)
    assert (empty.status_code, empty.json()) == (full.status_code, full.json())  # the same reply, word for word
    assert empty.json()["detail"].startswith(says)
    assert _state(srv, client) == before
    assert "other" not in client and "nobody" not in client


@pytest.mark.parametrize("form", FORMS)
def test_empty_stacks_alone_of_an_unknown_frame_create_nothing(served_arm, form):
    srv, client = served_arm
    before = _state(srv, client)
    r = _post(srv, form, [("ghost", *NONE), ("ghost", *NONE)])
    assert (r.status_code, r.json()["error"], r.json()["frame"]) == (404, "unknown_frame", "ghost")
    assert r.json()["detail"].startswith("samples[0]: unknown frame 'ghost'")
    assert _state(srv, client) == before and "ghost" not in client


@pytest.mark.parametrize("form", FORMS)
def test_an_empty_stack_of_a_live_frame_is_0_accepted_no_change_no_event(served, form):
    srv, client = served
    stamps, dq = _some(5)
    client.add_samples([{"frame": "arm", "stamps": stamps.tolist(), "dual_quaternions": dq.tolist()}],
                       declare=[{"frame": "arm", "parent": "scene"}])
    before = _state(srv, client)
    with client.events(timeout=10) as stream:
        r = _post(srv, form, [("arm", *NONE), ("arm", *NONE)], [{"frame": "arm", "parent": "scene"}])
        assert r.status_code == 200 and r.json() == {"accepted": 0, "seq": before[0]["seq"]}
        assert _state(srv, client) == before
        marker = client.add_samples(declare=[{"frame": "marker", "parent": "scene"}])
        (event,) = stream.take(1)  # the next event is the marker's: the empty batch made none
    assert (event.seq, event.kind, event.data["declared"][0]["frame"]) == (marker["seq"], "samples", "marker")
    assert marker["seq"] == before[0]["seq"] + 1


def test_the_client_sends_an_empty_stack_and_says_0(served):
    srv, client = served
    client.add_samples(declare=[{"frame": "arm", "parent": "scene"}])
    empty = ft.Transform.from_dual_quaternion(np.empty((0, 8)))
    before = _state(srv, client)
    assert client.add_samples(client.sample_list("arm", empty, []))["accepted"] == 0
    assert _state(srv, client) == before
    with pytest.raises(ft.UnknownFrameError, match=r"samples\[0\]: unknown frame 'ghost'"):
        client.add_samples(client.sample_list("ghost", empty, []))
    assert _state(srv, client) == before


# --------------------------------------------------------------------------- the history window
@pytest.mark.parametrize("form", FORMS)
def test_a_first_batch_longer_than_the_window_is_refused_whole(served, form):
    srv, client = served
    before = _state(srv, client)
    stamps, dq = _some(200)  # 0 to 19.9 s, at 10 Hz: four times the window
    r = _post(srv, form, [("arm", stamps, dq)], [{"frame": "arm", "parent": "scene"}])
    assert (r.status_code, r.json()["error"]) == (422, "invalid")
    assert r.json()["detail"].startswith("samples[0].stamps[0]: frame 'arm': a sample at t=0.0 is older than "
                                         "the history window allows")
    assert _state(srv, client) == before and "arm" not in client  # not declared either
    keep = stamps >= stamps[-1] - HISTORY  # what the window holds, by its definition
    r = _post(srv, form, [("arm", stamps[keep], dq[keep])], [{"frame": "arm", "parent": "scene"}])
    held_stamps, held_dq = _held(client, "arm")
    assert r.status_code == 200 and r.json()["accepted"] == len(held_stamps) == int(keep.sum()) == 50
    assert np.array_equal(held_stamps, stamps[keep])
    assert np.allclose(held_dq, dq[keep], atol=1e-12)


@pytest.mark.parametrize("form", FORMS)
def test_a_batch_that_would_push_its_own_samples_out_is_refused(served, form):
    srv, client = served
    stamps, dq = _some(41)  # 0 to 4 s
    assert _post(srv, form, [("arm", stamps, dq)], [{"frame": "arm", "parent": "scene"}]).json()["accepted"] == 41
    before = _state(srv, client)
    # 3.5 is within the window of the held newest (4.0), not of this batch's own (10.0)
    r = _post(srv, form, [("arm", np.array([3.5, 10.0]), dq[:2])])
    assert (r.status_code, r.json()["error"]) == (422, "invalid")
    assert r.json()["detail"].startswith("samples[0].stamps[0]: frame 'arm': a sample at t=3.5 is older")
    assert "at t=10.0, in this batch" in r.json()["detail"]
    assert _state(srv, client) == before
    r = _post(srv, form, [("arm", np.array([5.0, 10.0]), dq[:2])])  # within the new window: all of it kept
    assert r.status_code == 200 and r.json()["accepted"] == 2
    held_stamps, held_dq = _held(client, "arm")
    assert held_stamps.tolist() == [5.0, 10.0]  # the held ones aged out, as the window says
    assert np.allclose(held_dq, dq[:2], atol=1e-12)


@pytest.mark.parametrize("form", FORMS)
def test_accepted_is_what_the_snapshot_holds_on_random_batches(served, form):
    """Random batches of new and live frames, some spanning more than the window: each is
    refused (nothing changes) exactly when the window's definition says one of its samples
    would go at once, else every sample sent is held afterwards."""
    srv, client = served
    rng = np.random.default_rng(7)
    outcomes = {200: 0, 422: 0}
    for k in range(24):
        frame = rng.choice(["a", "b", f"new{k}"])
        held = _held(client, frame)
        newest = held[0][-1] if held is not None and len(held[0]) else 0.0
        n = int(rng.integers(1, 30))
        stamps = np.sort(newest + rng.uniform(-HISTORY, 2 * HISTORY, n))
        wxyz = rng.normal(0, 1, (n, 4))
        dq = _dq(rng.normal(0, 1, (n, 3)), wxyz / np.linalg.norm(wxyz, axis=1, keepdims=True))
        before = _state(srv, client)
        r = _post(srv, form, [(frame, stamps, dq)], [{"frame": frame, "parent": "scene"}])
        top = max(stamps[-1], newest if held is not None else -np.inf)
        assert r.status_code == (422 if stamps[0] < top - HISTORY else 200), (k, r.text)
        outcomes[r.status_code] += 1
        if r.status_code == 422:
            assert "older than the history window" in r.json()["detail"]
            assert _state(srv, client) == before
            continue
        got_stamps, got_dq = _held(client, frame)
        where = np.searchsorted(got_stamps, stamps)
        assert np.array_equal(got_stamps[np.minimum(where, len(got_stamps) - 1)], stamps)  # every one held
        assert r.json()["accepted"] == n == int(np.isin(stamps, got_stamps).sum())
        assert np.allclose(got_dq[where] * np.sign(got_dq[where, :1]), dq * np.sign(dq[:, :1]), atol=1e-12)
    assert min(outcomes.values()) >= 3, outcomes  # both ways were tried


# --------------------------------------------------------------------------- the bus bridge
def test_the_bus_bridge_takes_samples_by_the_same_rules(tmp_path):
    pytest.importorskip("zenoh", reason="the zenoh extra is not installed: pip install 'frametree[zenoh]'")
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    here = f"tcp/127.0.0.1:{free_port()}"
    with ServiceProcess(scene, extra=["--zenoh-listen", here, "--history", str(HISTORY)]) as srv, \
            ft.Client(srv.url) as client:
        bus = ft.Bus(listen=[f"tcp/127.0.0.1:{free_port()}"], connect=[here])
        try:
            wait_until(lambda: list(bus.session.info.peers_zid()), 10)

            def put(frame: str, samples: list) -> None:
                bus.session.put(bus.key("samples", frame), json.dumps({"parent": "scene", "samples": samples}))

            def until_logged(send, text: str) -> None:
                wait_until(lambda: (send(), text in srv.log())[1], 10, interval=0.1)

            stamps, dq = _some(200)  # 20 s: four times the window
            long = [{"stamps": stamps.tolist(), "dual_quaternions": dq.tolist()}]
            until_logged(lambda: put("ghost", []), "ignored bus samples of 'ghost': none, and it is not a live frame")
            until_logged(lambda: put("long", long), "ignored bus samples of 'long'")
            assert "older than the history window" in srv.log()
            assert "ghost" not in client and "long" not in client
            fine = [{"stamps": stamps[:20].tolist(), "dual_quaternions": dq[:20].tolist()}]
            bus.publish("fine", ft.Transform.from_dual_quaternion(dq[:20]), stamps[:20], parent="scene")
            wait_until(lambda: "fine" in client, 10)
            assert np.array_equal(_held(client, "fine")[0], stamps[:20])
            before = _state(srv, client)
            with client.events(timeout=10) as stream:
                put("fine", [])  # a live frame's empty message: nothing changes, no event
                put("marker", fine)  # then one that does (after it on the same session)
                (event,) = stream.take(1)
            assert event.data["declared"][0]["frame"] == "marker" and event.seq == before[0]["seq"] + 1
            assert np.array_equal(_held(client, "fine")[0], stamps[:20])
        finally:
            bus.close()
