"""``where --velocity`` and ``sample --velocity`` on the turntable scene, against ``v = ω × r``.

The platter turns a quarter in 2 s (ω = π/4 rad/s about z); the cup is 0.3 from the axis.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

TURNTABLE = Path(__file__).resolve().parents[1] / "scenes" / "turntable.yaml"
W = math.pi / 4


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "frametree", *args, "--scene", str(TURNTABLE)],
                          capture_output=True, text=True, timeout=120)


def rim(t: float) -> np.ndarray:
    """ω × r for the cup at ``t``, in the room's axes."""
    a = W * t
    return np.cross([0, 0, W], [0.3 * math.cos(a), 0.3 * math.sin(a), 0])


def test_where_velocity_text_and_json() -> None:
    proc = run("where", "cup", "--in", "room", "--at", "1", "--velocity")
    assert proc.returncode == 0, proc.stderr
    assert "velocity        of cup's origin, measured in room, in room's axes" in proc.stdout
    assert "  linear        (-0.166608, 0.166608, 0) m/s" in proc.stdout
    assert "  angular       (0, 0, 0.785398) rad/s" in proc.stdout
    report = json.loads(run("where", "cup", "--in", "room", "--at", "0.5", "--velocity", "--format", "json").stdout)
    assert report["velocity"]["measured_in"] == report["velocity"]["expressed_in"] == "room"
    np.testing.assert_allclose(report["velocity"]["linear"], rim(0.5), atol=1e-12)
    np.testing.assert_allclose(report["velocity"]["angular"], [0, 0, W], atol=1e-12)
    in_cup = json.loads(run("where", "cup", "--in", "room", "--at", "0.5", "--velocity", "--expressed-in", "cup",
                            "--format", "json").stdout)["velocity"]
    assert in_cup["expressed_in"] == "cup"
    np.testing.assert_allclose(in_cup["linear"], [0, 0.3 * W, 0], atol=1e-12)  # along the cup's y
    plain = json.loads(run("where", "cup", "--in", "room", "--at", "1", "--format", "json").stdout)
    assert "velocity" not in plain


def test_sample_velocity_csv_and_json() -> None:
    proc = run("sample", "cup", "--in", "room", "--step", "0.5", "--velocity", "--format", "csv")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "t,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz"
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(rows[:, 0], [0, 0.5, 1, 1.5, 2])
    for row in rows:
        np.testing.assert_allclose(row[8:11], rim(row[0]), atol=1e-12)
        np.testing.assert_allclose(row[11:], [0, 0, W], atol=1e-12)
    report = json.loads(run("sample", "cup", "--in", "room", "--velocity", "--format", "json").stdout)
    assert report["expressed_in"] == "room"
    for sample in report["samples"]:  # at the keyframes 0 and 2: the interval after, the last one at 2
        np.testing.assert_allclose(sample["linear"], rim(sample["stamp"]), atol=1e-12)
    text = run("sample", "cup", "--in", "room", "--step", "1", "--velocity").stdout
    assert "v=(-0.166608, 0.166608, 0) w=(0, 0, 0.785398) rad/s" in text


def test_expressed_in_needs_velocity_and_a_known_frame() -> None:
    proc = run("where", "cup", "--in", "room", "--expressed-in", "cup")
    assert proc.returncode == 2 and proc.stdout == ""
    assert "--expressed-in cup: expected --velocity with it" in proc.stderr and "Traceback" not in proc.stderr
    proc = run("sample", "cup", "--in", "room", "--velocity", "--expressed-in", "cupp")
    assert proc.returncode == 4 and "unknown frame 'cupp'" in proc.stderr and "Traceback" not in proc.stderr
