"""``frametree import`` and ``frametree export``: formats by name, outputs never clobbered."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import frametree as ft
from frametree._cli import main

GLTF = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"name": "lab", "nodes": [0]}],
        "nodes": [{"name": "arm", "translation": [1, 0, 0], "rotation": [0, 0, 1, 0], "children": [1]},
                  {"name": "tool", "translation": [0, 2, 0]}]}


@pytest.fixture
def gltf(tmp_path: Path) -> Path:
    path = tmp_path / "lab.gltf"
    path.write_text(json.dumps(GLTF))
    return path


def test_import_prints_the_scene_or_writes_it_once(gltf: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["import", str(gltf)]) == 0
    printed = capsys.readouterr().out
    tree = ft.loads_scene(printed)
    # tool: (0, 2, 0) turned 180 deg about z is (0, -2, 0); plus (1, 0, 0)
    np.testing.assert_allclose(tree.pose("tool", relative_to="lab").translation, [1, -2, 0], atol=1e-15)
    out = tmp_path / "lab.yaml"
    assert main(["import", str(gltf), "-o", str(out)]) == 0
    assert capsys.readouterr().out == f"{out}: 3 frames from {gltf}\n"
    assert out.read_text() == printed
    out.write_text(printed.replace("frames:", "# mine\nframes:"))
    assert main(["import", str(gltf), "-o", str(out)]) == 2  # exists: pass --force (usage)
    assert capsys.readouterr().err == f"frametree import: {out} exists: pass --force to replace it\n"
    assert "# mine" in out.read_text()
    assert main(["import", str(gltf), "-o", str(out), "--force", "--root", "lab"]) == 0
    assert "# mine" in out.read_text()  # unchanged frames keep their text


def test_import_picks_the_format_by_name_or_flag(gltf: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["import", str(tmp_path / "x.txt")]) == 2  # say which with --format
    assert "cannot tell the format from the name: expected .bag, .db3, .glb, .gltf, .json, .mcap, .rrd, .urdf or a bag folder" \
        in capsys.readouterr().err
    listing = tmp_path / "frames.txt"
    listing.write_text("odom: \n  parent: 'map'\n")
    assert main(["import", str(listing), "--format", "tf-frames"]) == 0
    assert "odom:" in capsys.readouterr().out
    assert main(["import", str(listing), "--format", "tf-frames", "--root", "x"]) == 2
    assert "--root names the root frame of a glTF import" in capsys.readouterr().err
    broken = tmp_path / "broken.gltf"
    broken.write_text('{"asset": {"version": "2.0"}, "nodes": [{"children": [0]}]}')
    assert main(["import", str(broken)]) == 3
    assert capsys.readouterr().err == f"frametree: {broken}: nodes[0].children[0]: a node cannot be its own child\n"


def test_export_gltf_glb_and_tf_json(gltf: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = tmp_path / "lab.yaml"
    assert main(["import", str(gltf), "-o", str(scene)]) == 0
    tree = ft.load_scene(scene)
    for name in ("out.gltf", "out.glb"):
        assert main(["export", "--scene", str(scene), "-o", str(tmp_path / name)]) == 0
        back = ft.load_gltf(tmp_path / name)
        assert back.pose("tool", relative_to="lab").approx_equal(tree.pose("tool", relative_to="lab"), atol=1e-12)
    assert capsys.readouterr().out.splitlines()[-1] == f"{tmp_path / 'out.glb'}: 2 nodes from {scene}"
    assert main(["export", "--scene", str(scene), "-o", str(tmp_path / "out.glb")]) == 2
    assert main(["export", "--scene", str(scene), "--format", "tf-json", "--ros", "1", "--stamp", "1500000000"]) == 0
    first = json.loads(capsys.readouterr().out)["transforms"][0]
    assert first["header"] == {"seq": 0, "stamp": {"secs": 1, "nsecs": 500000000}, "frame_id": "lab"}
    assert main(["export", "--scene", str(scene), "-o", str(tmp_path / "tf.json")]) == 0
    assert ft.load_tf_json(tmp_path / "tf.json").parent("tool") == "arm"
    assert main(["export", "--scene", str(scene)]) == 2
    assert "say the format with --format" in capsys.readouterr().err
    assert main(["export", "--scene", str(scene), "--format", "tf-json", "-o", str(tmp_path / "x.gltf")]) == 2
