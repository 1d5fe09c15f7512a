"""``GET /velocity`` against a real service on loopback, serving the turntable scene:
a quarter turn in 2 s (ω = π/4 rad/s about z), the cup 0.3 from the axis, so ``v = ω × r``."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import httpx
import numpy as np
from service_helpers import ServiceProcess

TURNTABLE = Path(__file__).resolve().parents[1] / "scenes" / "turntable.yaml"
W = math.pi / 4


def test_get_velocity_measured_and_expressed(tmp_path: Path) -> None:
    scene = tmp_path / "turntable.yaml"
    shutil.copy(TURNTABLE, scene)
    with ServiceProcess(scene) as srv, httpx.Client(base_url=srv.url, timeout=30) as http:
        reply = http.get("/velocity", params={"frame": "cup", "relative_to": "room", "at": "1"})
        assert reply.status_code == 200, reply.text
        body = reply.json()
        assert (body["frame"], body["relative_to"], body["expressed_in"], body["stamp"]) == ("cup", "room", "room", 1.0)
        a = W * 1.0
        np.testing.assert_allclose(body["linear"], np.cross([0, 0, W], [0.3 * math.cos(a), 0.3 * math.sin(a), 0]),
                                   atol=1e-12)
        np.testing.assert_allclose(body["angular"], [0, 0, W], atol=1e-12)
        in_cup = http.get("/velocity", params={"frame": "cup", "relative_to": "room", "expressed_in": "cup",
                                               "at": "0.5"}).json()
        np.testing.assert_allclose(in_cup["linear"], [0, 0.3 * W, 0], atol=1e-12)
        latest = http.get("/velocity", params={"frame": "cup", "relative_to": "room"}).json()
        assert latest["stamp"] == 2.0
        static = http.get("/velocity", params={"frame": "stand", "relative_to": "room"}).json()
        assert "stamp" not in static and static["linear"] == [0.0, 0.0, 0.0]
        assert http.get("/velocity", params={"frame": "cupp", "relative_to": "room"}).status_code == 404
        late = http.get("/velocity", params={"frame": "cup", "relative_to": "room", "at": "3"})
        assert late.status_code == 409 and "platter" in late.text
        assert http.get("/velocity", params={"frame": "cup", "relative_to": "room", "at": "nan"}).status_code == 422
