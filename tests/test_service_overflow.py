"""A dual quaternion whose numbers fit in a double but whose translation does not
(``[1,0,0,0, 0,1e308,1e308,1e308]``: t = 2 d r* is inf) is refused where it enters, by the
one library check every entry point shares: ``Transform`` construction, JSON and packed
``POST /samples``, ``PUT /frames``, and the zenoh bus (bridge and ``BusMirror``). Nothing
holds inf afterwards, and the innocent writes that share a group commit with refused ones
are saved.

The oracle for "what the value means" is the translation of its 4x4 matrix, computed here
from the dual quaternion by hand (t = 2 d r*, Hamilton product written out).
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess, free_port, wait_until
from test_service_ingest_honest import _post, _some
from test_service_samples import HISTORY, served  # noqa: F401 (served: the fixture)

import frametree as ft

OVERFLOWING = [1.0, 0, 0, 0, 0, 1e308, 1e308, 1e308]
NOT_UNIT = [2.0, 0, 0, 0, 0, 1e308, 0, 0]  # finite after normalising (d = 5e307), t = 1e308: far beyond


def _translation_oracle(dq: list[float]) -> np.ndarray:
    """t = 2 d r* of a unit (w, x, y, z | dw, dx, dy, dz), the Hamilton product written out."""
    w, x, y, z, dw, dx, dy, dz = (float(v) for v in dq)
    with np.errstate(over="ignore", invalid="ignore"):
        return 2.0 * np.array([-dw * x + dx * w - dy * z + dz * y,
                               -dw * y + dx * z + dy * w - dz * x,
                               -dw * z - dx * y + dy * x + dz * w])


# --------------------------------------------------------------------------- the library
def test_the_library_refuses_a_dual_quaternion_whose_translation_overflows():
    assert not np.all(np.isfinite(_translation_oracle(OVERFLOWING)))  # what the value means
    for value in (OVERFLOWING, NOT_UNIT, [1.0, 0, 0, 0, 0, 0, 0, -6e149]):
        with pytest.raises(ft.TransformError, match=r"translation \(2 d r\*\) is within ±1e\+150"):
            ft.Transform.from_dual_quaternion(value)
    stack = np.tile([1.0, 0, 0, 0, 0, 0, 0, 0], (6, 1))
    stack[4] = OVERFLOWING
    with pytest.raises(ft.TransformError, match=r"\(item 4\): translation \[inf, inf, inf\]"):
        ft.Transform.from_dual_quaternion(stack)
    edge = [0.0, 0, 0, 1, 5e149, 0, 0, 0]  # a half turn about z, t = 2 d r* = (0, 0, -1e150): the bound itself
    assert np.array_equal(ft.Transform.from_dual_quaternion(edge).translation, _translation_oracle(edge))
    assert np.array_equal(ft.Transform.from_dual_quaternion(ft.Transform.from_translation(
        [1e150, -1e150, 1e150]).dual_quaternion).translation, [1e150, -1e150, 1e150])  # every constructor's bound


# --------------------------------------------------------------------------- POST /samples
@pytest.mark.parametrize("form", ["json", "packed"])
def test_posted_samples_that_overflow_are_refused_naming_the_sample(served, form):
    srv, client = served
    stamps, dq = _some(5)
    dq[3] = OVERFLOWING
    r = _post(srv, form, [("arm", stamps, dq)], [{"frame": "arm", "parent": "scene"}])
    assert r.status_code == 422, r.text
    assert r.json()["detail"].startswith("samples[0].dual_quaternions[3]")
    assert "translation" in r.json()["detail"]
    assert "arm" not in client
    fine = _post(srv, form, [("arm", *_some(5))], [{"frame": "arm", "parent": "scene"}])
    assert fine.status_code == 200, fine.text
    for path in ("/snapshot", "/viewer/snapshot", "/frames/arm"):  # everyone can still read
        assert httpx.get(srv.url + path, timeout=30).status_code == 200, path


def test_a_single_json_sample_that_overflows_is_refused(served):
    srv, client = served
    r = httpx.post(srv.url + "/samples", timeout=30, json={
        "declare": [{"frame": "arm", "parent": "scene"}],
        "samples": [{"frame": "arm", "stamp": 0.0, "translation": [1, 2, 3]},
                    {"frame": "arm", "stamp": 0.1, "dual_quaternion": {"real": OVERFLOWING[:4],
                                                                        "dual": OVERFLOWING[4:]}}]})
    assert r.status_code == 422 and r.json()["detail"].startswith("samples[1].dual_quaternion"), r.text
    assert "arm" not in client


# --------------------------------------------------------------------------- PUT /frames
def test_a_put_that_overflows_is_422_and_the_writes_beside_it_are_saved(served):
    srv, client = served
    bad = {"parent": "scene", "dual_quaternion": {"real": OVERFLOWING[:4], "dual": OVERFLOWING[4:]}}

    def put(k: int) -> httpx.Response:
        body = bad if k % 3 == 0 else {"parent": "scene", "translation": [k, 0, 0]}
        return httpx.put(f"{srv.url}/frames/f{k}", json=body, timeout=60)

    with ThreadPoolExecutor(16) as pool:  # many in flight at once: they share group commits
        replies = list(pool.map(put, range(60)))
    for k, r in enumerate(replies):  # the innocent first: on a shared commit they failed with the bad ones
        if k % 3:
            assert r.status_code in (200, 201), (k, r.text)
    for k, r in enumerate(replies):
        if k % 3 == 0:
            assert r.status_code == 422, (k, r.text)
            assert "dual_quaternion" in r.json()["detail"] and "translation" in r.json()["detail"]
    saved = ft.load_scene(srv.scene)
    for k in range(60):
        assert (f"f{k}" in saved) == (k % 3 != 0), k
        if k % 3:
            assert np.array_equal(saved.pose(f"f{k}", relative_to="scene").translation, [k, 0, 0])
    assert httpx.get(srv.url + "/viewer/snapshot", timeout=30).status_code == 200


# --------------------------------------------------------------------------- the bus
def test_bus_samples_that_overflow_are_refused_by_the_bridge_and_by_bus_mirrors(tmp_path):
    pytest.importorskip("zenoh", reason="the zenoh extra is not installed: pip install 'frametree[zenoh]'")
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    here = f"tcp/127.0.0.1:{free_port()}"
    with ServiceProcess(scene, extra=["--zenoh-listen", here, "--history", str(HISTORY)]) as srv, \
            ft.Client(srv.url) as client:
        bus = ft.Bus(listen=[f"tcp/127.0.0.1:{free_port()}"], connect=[here])
        try:
            wait_until(lambda: list(bus.session.info.peers_zid()), 10)
            mirror = bus.mirror()
            stamps, dq = _some(4)
            dq[2] = OVERFLOWING
            message = json.dumps({"parent": "scene", "samples": [{"stamps": stamps.tolist(),
                                                                  "dual_quaternions": dq.tolist()}]})
            wait_until(lambda: (bus.session.put(bus.key("samples", "arm"), message),
                                "ignored a bus message" in srv.log())[1], 10, interval=0.1)
            assert "translation" in srv.log() and "arm" not in client
            wait_until(lambda: mirror.rejected > 0, 10)
            assert "arm" not in mirror.tree()
            with pytest.raises(ft.TransformError, match="translation"):  # the publisher refuses it too
                bus.publish("arm", ft.Transform._wrap(dq), stamps, parent="scene")
            assert httpx.get(srv.url + "/viewer/snapshot", timeout=30).status_code == 200
            mirror.close()
        finally:
            bus.close()
