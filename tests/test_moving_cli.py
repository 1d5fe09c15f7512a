"""The command line with moving frames: ``where --at``, ``sample`` and ``tree``."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

TURNTABLE = Path(__file__).resolve().parents[1] / "scenes" / "turntable.yaml"
C45 = math.sqrt(2) / 2


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "frametree", *args], capture_output=True, text=True, timeout=120)


def test_where_at_a_time_and_its_json_stamp():
    proc = run("where", "cup", "--in", "room", "--scene", str(TURNTABLE), "--at", "1")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("cup in room at t=1 s")
    assert "(0.212132, 0.212132, 0.8) m" in proc.stdout and "45 deg about (0, 0, 1)" in proc.stdout
    proc = run("where", "cup", "--in", "room", "--scene", str(TURNTABLE), "--at", "0.5", "--format", "json")
    report = json.loads(proc.stdout)
    assert report["stamp"] == 0.5
    a = math.radians(22.5)
    np.testing.assert_allclose(report["translation"], [0.3 * math.cos(a), 0.3 * math.sin(a), 0.8], atol=1e-12)
    latest = json.loads(run("where", "cup", "--in", "room", "--scene", str(TURNTABLE), "--format", "json").stdout)
    assert latest["stamp"] == 2.0  # the latest time every moving frame on the path has data for
    static = json.loads(run("where", "stand", "--in", "room", "--scene", str(TURNTABLE), "--format", "json").stdout)
    assert "stamp" not in static


def test_where_outside_the_data_fails_cleanly():
    proc = run("where", "cup", "--in", "room", "--scene", str(TURNTABLE), "--at", "3")
    assert proc.returncode == 4 and proc.stdout == "" and "Traceback" not in proc.stderr
    assert "'platter'" in proc.stderr and "t=3.0" in proc.stderr and "future" in proc.stderr


def test_sample_as_csv_json_and_text():
    args = ("sample", "marker_sclerp", "--scene", str(TURNTABLE), "--in", "stand", "--from", "0", "--to", "2", "--step", "0.5")
    csv = run(*args, "--format", "csv").stdout.splitlines()
    assert csv[0] == "t,x,y,z,qw,qx,qy,qz" and len(csv) == 6
    rows = np.array([[float(v) for v in line.split(",")] for line in csv[1:]])
    np.testing.assert_array_equal(rows[:, 0], [0, 0.5, 1, 1.5, 2])
    angles = np.radians(45 * rows[:, 0])
    np.testing.assert_allclose(rows[:, 1:4], np.c_[0.3 * np.cos(angles), 0.3 * np.sin(angles), 0 * angles],
                               atol=1e-12)  # on the arc
    np.testing.assert_allclose(rows[:, 4], np.cos(angles / 2), atol=1e-12)
    data = json.loads(run(*args, "--format", "json").stdout)
    assert [s["stamp"] for s in data["samples"]] == [0, 0.5, 1, 1.5, 2]
    text = run(*args).stdout.splitlines()
    assert text[0].startswith("marker_sclerp in stand, t from 0 to 2 s every 0.5 s")
    assert text[3] == "t=1    t=(0.212132, 0.212132, 0)  45 deg about (0, 0, 1)"
    bad = run("sample", "cup", "--scene", str(TURNTABLE), "--in", "room", "--from", "1", "--to", "0", "--step", "0.5")
    assert bad.returncode == 2 and "expected --to >= --from" in bad.stderr


def test_tree_marks_moving_frames_and_their_time_range():
    out = run("tree", "--scene", str(TURNTABLE)).stdout
    assert "    platter  [moving, linear, 2 keyframes, t 0 to 2]" in out
    assert "marker_sclerp  [moving, sclerp, 2 keyframes, t 0 to 2]" in out
    assert "  stand  t=(0, 0, 0.8)\n" in out
