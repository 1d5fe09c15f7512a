"""Covariances over HTTP, on a real service on loopback: a scene file's ``covariance:``, live
samples that carry theirs (``POST /samples``), and ``POST /poses`` with ``"covariance"``.

Oracle: pytransform3d's ``concat_globally_uncertain_transforms`` folded along the path, the
static edge built from the file's numbers, the moving one from the samples with
``pq_slerp``, its covariance blended by hand as the docs say (``(1 − s) Σ₀ + s Σ₁``).
"""

from __future__ import annotations

import os
from pathlib import Path

import httpx
import numpy as np
import pytest
from service_helpers import ServiceProcess, wait_until

pt = pytest.importorskip("pytransform3d")
from pytransform3d.rotations import matrix_from_axis_angle  # noqa: E402
from pytransform3d.transformations import pq_slerp, transform_from, transform_from_pq  # noqa: E402
from pytransform3d.uncertainty import concat_globally_uncertain_transforms  # noqa: E402

SCENE = """\
# a mast with a calibrated mount
frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  mast:
    parent: world
    translation: [1, 2, 0]
    rotation: {axis: [0, 0, 1], angle: 90}
    covariance: {sigma: [0.01, 0.02, 0.03, 0.1, 0.2, 0.3]}
"""
MAST = (transform_from(matrix_from_axis_angle([0, 0, 1, np.pi / 2]), [1, 2, 0]),
        np.diag(np.square([0.01, 0.02, 0.03, 0.1, 0.2, 0.3])))


def random_cov(rng: np.random.Generator, size: float = 0.05) -> np.ndarray:
    a = rng.normal(size=(6, 6)) * size
    return a @ a.T + np.eye(6) * size**2 * 0.1


def test_live_samples_carry_covariances_into_post_poses(tmp_path: Path) -> None:
    rng = np.random.default_rng(30)
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    stamps = [0.0, 1.0, 2.0, 3.0]
    pqs = [np.r_[rng.normal(size=3), q / np.linalg.norm(q)] for q in np.abs(rng.normal(size=(4, 4)))]
    covs = [random_cov(rng) for _ in stamps]
    singles = [{"frame": "arm", "stamp": t, "translation": pq[:3].tolist(), "rotation": {"wxyz": pq[3:].tolist()},
                "covariance": cov.tolist()} for t, pq, cov in zip(stamps[:2], pqs[:2], covs[:2])]
    dq = [[*pq[3:], *(0.5 * _qmul(np.r_[0, pq[:3]], pq[3:]))] for pq in pqs[2:]]
    stack = {"frame": "arm", "stamps": stamps[2:], "dual_quaternions": dq, "covariances": [c.tolist() for c in covs[2:]]}
    times = [0.5, 1.25, 2.0, 2.75]
    with ServiceProcess(scene, extra=["--history", "100"]) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        sent = http.post("/samples", json={"declare": [{"frame": "arm", "parent": "mast"}],
                                           "samples": [*singles, stack]})
        assert sent.status_code == 200, sent.text

        def check() -> None:
            body = http.post("/poses", json={"frames": ["arm", "mast"], "relative_to": "world", "at": times,
                                             "covariance": "fourth"}).json()
            arm, mast = body["poses"]
            np.testing.assert_allclose(mast["covariance"], [MAST[1]] * len(times), atol=1e-15)
            for k, t in enumerate(times):
                j = min(int(t), 2)
                s = t - j
                edge = transform_from_pq(pq_slerp(pqs[j], pqs[j + 1], s))
                mean, cov = concat_globally_uncertain_transforms(edge, (1 - s) * covs[j] + s * covs[j + 1], *MAST)
                np.testing.assert_allclose(arm["covariance"][k], cov, rtol=1e-9, atol=1e-14)
                got = np.asarray(arm["dual_quaternion"][k])
                np.testing.assert_allclose(_matrix(got), mean, atol=1e-9)

        check()
        # the scene file edited by hand (and reloaded): the live frame keeps its samples' covariances
        os.replace(_written(tmp_path / "edit.yaml", SCENE + "  lamp:\n    parent: world\n"), scene)
        wait_until(lambda: "lamp" in http.get("/frames").text, timeout=10)
        check()
        plain = http.post("/poses", json={"frames": ["arm"], "relative_to": "world", "at": 0.5}).json()
        assert "covariance" not in plain["poses"][0]


def test_bad_covariances_over_http_are_refused_by_place(tmp_path: Path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        bad = http.post("/samples", json={"declare": [{"frame": "arm", "parent": "mast"}], "samples": [
            {"frame": "arm", "stamp": 0.0, "covariance": {"sigma": [1, 1, 1, 1, 1]}},
            {"frame": "arm", "stamps": [1.0], "dual_quaternions": [[1, 0, 0, 0, 0, 0, 0, 0]],
             "covariance": (-np.eye(6)).tolist()}]})
        assert bad.status_code == 422, bad.text
        problems = {tuple(p["location"]): p["message"] for p in bad.json()["problems"]}
        assert problems[("samples", 0, "covariance", "sigma")] == "expected 6 standard deviations, got [1, 1, 1, 1, 1]"
        assert problems[("samples", 1, "covariance")].startswith("expected a positive semi-definite matrix")
        assert http.get("/frames").json().get("arm") is None  # all or nothing: not even declared
        order = http.post("/poses", json={"frames": ["mast"], "relative_to": "world", "covariance": "second"})
        assert order.status_code == 422 and "covariance: expected true, false" in order.json()["detail"]


def _written(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (w, x, y, z) quaternions (an independent one, for the dual part ½ t r)."""
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.r_[w1 * w2 - v1 @ v2, w1 * v2 + w2 * v1 + np.cross(v1, v2)]


def _matrix(dq: np.ndarray) -> np.ndarray:
    real, dual = dq[:4], dq[4:]
    t = 2 * _qmul(dual, real * np.array([1, -1, -1, -1]))[1:]
    w, x, y, z = real
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return transform_from(rot, t)


def test_a_static_live_frame_takes_its_last_samples_covariance(tmp_path: Path) -> None:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    cov = np.diag([1e-4] * 3 + [1e-2] * 3)
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        sent = http.post("/samples", json={"declare": [{"frame": "tag", "parent": "mast", "static": True}], "samples": [
            {"frame": "tag", "stamp": 0.0, "translation": [0, 0, 1]},
            {"frame": "tag", "stamp": 1.0, "translation": [0, 0, 2], "covariance": {"diagonal": np.diag(cov).tolist()}}]})
        assert sent.status_code == 200, sent.text
        body = http.post("/poses", json={"frames": ["tag"], "relative_to": "mast", "covariance": True}).json()
        np.testing.assert_allclose(body["poses"][0]["covariance"], cov, atol=1e-18)
