"""``POST /poses`` with ``"velocity": true`` against a real service on loopback.

Oracle: central differences of the poses the same service gives (``POST /poses`` at
``t ± h``, within an interval, where every interpolation is smooth): the origin's velocity
``(p(t+h) − p(t−h)) / 2h`` and the angular velocity from ``R(t+h) R(t−h)ᵀ``, in the
reference's axes, turned into ``expressed_in``'s by its own pose at ``t``. And each twist
is the one ``GET /velocity`` gives (to rounding: a stack of times is worked out together).
"""

from __future__ import annotations

from pathlib import Path

import httpx
import numpy as np
from scipy.spatial.transform import Rotation
from service_helpers import ServiceProcess

SCENE = """\
frametree: 1
units: {angle: deg, length: m}
frames:
  room: {}
  cart:
    parent: room
    keyframes:
      - {t: 0, translation: [0, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 2, translation: [1, 0.5, 0], rotation: {axis: [0, 0, 1], angle: 60}}
      - {t: 4, translation: [2, 0, 0.3], rotation: {axis: [1, 0, 1], angle: 100}}
  mast:
    parent: cart
    translation: [0.2, 0, 1]
    rotation: {axis: [0, 1, 0], angle: 20}
  arm:
    parent: mast
    interpolation: sclerp
    keyframes:
      - {t: 0, translation: [0, 0, 0], rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 4, translation: [0.5, 0, 0.2], rotation: {axis: [0, 1, 1], angle: 120}}
  tip:
    parent: arm
    translation: [0.4, 0.1, 0]
  eye:
    parent: room
    translation: [3, 0, 1]
    rotation: {axis: [1, 1, 0], angle: 40}
"""

TIMES = [0.7, 1.3, 2.9, 3.5]
H = 1e-5


def matrices(body: dict) -> dict[str, np.ndarray]:
    """Each frame's poses of a reply as 4×4 matrices ``(N, 4, 4)``, from its unit dual quaternions."""
    out = {}
    for item in body["poses"]:
        dq = np.atleast_2d(np.asarray(item["dual_quaternion"], dtype=float))
        real, dual = dq[:, :4], dq[:, 4:]
        rot = Rotation.from_quat(real[:, [1, 2, 3, 0]]).as_matrix()
        # t = 2 d r*, in (w, x, y, z): the vector part of 2 (d ⊗ conj(r))
        w1, v1 = dual[:, 0], dual[:, 1:]
        w2, v2 = real[:, 0], -real[:, 1:]
        t = 2 * (w1[:, None] * v2 + w2[:, None] * v1 + np.cross(v1, v2))
        m = np.tile(np.eye(4), (len(dq), 1, 1))
        m[:, :3, :3], m[:, :3, 3] = rot, t
        out[item["frame"]] = m
    return out


def differenced(before: np.ndarray, after: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(linear, angular)`` ``(N, 3)`` of poses ``h`` before and after, in the reference's axes."""
    linear = (after[:, :3, 3] - before[:, :3, 3]) / (2 * H)
    turn = after[:, :3, :3] @ np.swapaxes(before[:, :3, :3], 1, 2)
    return linear, Rotation.from_matrix(turn).as_rotvec() / (2 * H)


def test_post_poses_velocity_matches_central_differences_and_get_velocity(tmp_path: Path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    frames = ["tip", "arm", "cart", "eye", "mast"]
    cases = [("room", None), ("eye", None), ("tip", None), ("eye", "arm"), ("cart", "room")]
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        for relative_to, expressed_in in cases:
            ask = {"frames": frames, "relative_to": relative_to, "at": TIMES, "velocity": True,
                   **({"expressed_in": expressed_in} if expressed_in else {})}
            reply = http.post("/poses", json=ask)
            assert reply.status_code == 200, reply.text
            body = reply.json()
            assert body["expressed_in"] == (expressed_in or relative_to)
            around = [http.post("/poses", json={"frames": [*frames, expressed_in or relative_to],
                                                "relative_to": relative_to, "at": [t + d for t in TIMES]}).json()
                      for d in (-H, H)]
            before, after = matrices(around[0]), matrices(around[1])
            axes = matrices(http.post("/poses", json={"frames": [expressed_in or relative_to],
                                                      "relative_to": relative_to, "at": TIMES}).json())
            turn_back = np.swapaxes(axes[expressed_in or relative_to][:, :3, :3], 1, 2)
            for item in body["poses"]:
                name = item["frame"]
                linear, angular = differenced(before[name], after[name])
                want_v = np.einsum("nij,nj->ni", turn_back, linear)
                want_w = np.einsum("nij,nj->ni", turn_back, angular)
                np.testing.assert_allclose(item["linear"], want_v, atol=1e-6, err_msg=f"{name} in {relative_to}")
                np.testing.assert_allclose(item["angular"], want_w, atol=1e-6, err_msg=f"{name} in {relative_to}")
                for k, t in enumerate(TIMES):  # the twist GET /velocity gives (one time, not a stack: to rounding)
                    one = http.get("/velocity", params={"frame": name, "relative_to": relative_to, "at": str(t),
                                                        **({"expressed_in": expressed_in} if expressed_in else {})})
                    np.testing.assert_allclose(one.json()["linear"], item["linear"][k], rtol=0, atol=1e-14)
                    np.testing.assert_allclose(one.json()["angular"], item["angular"][k], rtol=0, atol=1e-14)
        # one time (and the latest common one): one vector each, and the poses as without velocity
        one = http.post("/poses", json={"frames": ["tip", "eye"], "relative_to": "room", "at": 1.0,
                                        "velocity": True}).json()
        plain = http.post("/poses", json={"frames": ["tip", "eye"], "relative_to": "room", "at": 1.0}).json()
        assert [p["dual_quaternion"] for p in one["poses"]] == [p["dual_quaternion"] for p in plain["poses"]]
        assert len(one["poses"][0]["linear"]) == 3 and one["poses"][1]["linear"] == [0.0, 0.0, 0.0]
        assert "expressed_in" not in plain and "linear" not in plain["poses"][0]
        latest = http.post("/poses", json={"frames": ["tip"], "relative_to": "room", "velocity": True})
        assert latest.status_code == 200 and len(latest.json()["poses"][0]["angular"]) == 3


def test_post_poses_velocity_refuses_bad_requests(tmp_path: Path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        def post(**body: object) -> httpx.Response:
            return http.post("/poses", json={"frames": ["tip"], "relative_to": "room", "at": 1.0, **body})

        bad = post(velocity="yes")
        assert bad.status_code == 422 and bad.json()["detail"] == 'velocity: expected true or false, got "yes"'
        alone = post(expressed_in="tip")
        assert alone.status_code == 422 and alone.json()["detail"].startswith("expressed_in: expected it only beside")
        unknown = post(velocity=True, expressed_in="tpi")
        assert unknown.status_code == 404 and "tpi" in unknown.text
        late = post(velocity=True, at=9.0)
        assert late.status_code == 409
        typo = post(velocty=True)
        assert typo.status_code == 422 and "velocty" in typo.text
