"""The command line's one grammar, its messages in the CLI's own words, and every exit code of
the table in ``frametree --help``, each run as a subprocess.

Oracles: pytransform3d's ``UrdfTransformManager`` for the Panda's hand (the URDF inside the
pybullet wheel, as in test_formats_urdf.py), 4x4 matrices and angles worked by hand, and the
help text's own table.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SEED = ROOT / "scenes" / "prop_in_container.yaml"
TURNTABLE = ROOT / "scenes" / "turntable.yaml"
C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))


def run(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    full = {**os.environ, **(env or {})}
    return subprocess.run([sys.executable, "-m", "frametree", *args], capture_output=True, text=True, cwd=cwd,
                          env=full, timeout=120)


def one_line_failure(proc: subprocess.CompletedProcess[str], code: int, *needles: str) -> None:
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    for needle in needles:
        assert needle in proc.stderr, proc.stderr


@pytest.fixture
def seed(tmp_path: Path) -> Path:
    path = tmp_path / "scene.yaml"
    shutil.copyfile(SEED, path)
    return path


# --- posing a Panda, as a new user would ------------------------------------------------


def test_a_new_user_poses_a_panda_from_the_cli(tmp_path: Path) -> None:
    urdf = pytest.importorskip("pytransform3d.urdf")
    pybullet_data = pytest.importorskip("pybullet_data")
    source = os.path.join(pybullet_data.getDataPath(), "franka_panda", "panda.urdf")
    scene = tmp_path / "panda.yaml"
    assert run("import", source, "-o", str(scene)).returncode == 0
    degrees = {"panda_joint1": 30, "panda_joint2": -45, "panda_joint3": 10, "panda_joint4": -120,
               "panda_joint5": 20, "panda_joint6": 90, "panda_joint7": 45}
    joints = [a for name, value in degrees.items() for a in ("--joint", f"{name}={value}")]
    joints[-1] = "panda_link7=45"  # the frame a joint moves names it too
    proc = run("set", "--scene", str(scene), *joints, "--joint", "panda_finger_joint1=0.02", "--units", "deg")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{scene}: set panda_joint1=30 deg, panda_joint2=-45 deg")
    report = json.loads(run("where", "panda_hand", "--scene", str(scene), "--format", "json").stdout)
    assert report["relative_to"] == "panda_link0"  # --in defaults to the frame's root

    tm = urdf.UrdfTransformManager()
    with open(source) as f:
        tm.load_urdf(f.read())
    for name, value in degrees.items():
        tm.set_joint(name, math.radians(value))
    np.testing.assert_allclose(report["matrix"], tm.get_transform("panda_hand", "panda_link0"), atol=1e-9)
    finger = json.loads(run("where", "panda_leftfinger", "--in", "panda_hand", "--scene", str(scene),
                            "--format", "json").stdout)
    np.testing.assert_allclose(finger["translation"], [0, 0.02, 0.0584], atol=1e-12)


def test_where_joint_poses_one_query_and_leaves_the_file(tmp_path: Path) -> None:
    scene = tmp_path / "arm.yaml"
    scene.write_text("frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  base: {}\n"
                     "  upper:\n    parent: base\n    joint: {type: revolute, axis: [0, 0, 1], name: shoulder}\n"
                     "  fore:\n    parent: upper\n    translation: [1, 0, 0]\n"
                     "    joint: {type: revolute, axis: [0, 0, 1], name: elbow, limits: [-90, 90]}\n"
                     "  tip:\n    parent: fore\n    translation: [1, 0, 0]\n")
    before = scene.read_bytes()
    proc = run("where", "tip", "--scene", str(scene), "--joint", "shoulder=30", "--joint", "elbow=-45",
               "--format", "json")
    assert proc.returncode == 0, proc.stderr
    # by hand: tip = Rz(30) (1, 0, 0) + Rz(30 - 45) (1, 0, 0)
    a, b = math.radians(30), math.radians(-15)
    np.testing.assert_allclose(json.loads(proc.stdout)["translation"],
                               [math.cos(a) + math.cos(b), math.sin(a) + math.sin(b), 0], atol=1e-12)
    assert scene.read_bytes() == before
    one_line_failure(run("where", "tip", "--scene", str(scene), "--joint", "elbow=100"), 4,
                     "--joint elbow=100", "-90 to 90 deg", "pass --clamp")
    clamped = run("where", "tip", "--scene", str(scene), "--joint", "elbow=100", "--clamp", "--format", "json")
    np.testing.assert_allclose(json.loads(clamped.stdout)["translation"], [1, 1, 0], atol=1e-12)
    one_line_failure(run("where", "tip", "--scene", str(scene), "--joint", "elbo=1"), 4, "'elbo'",
                     "did you mean 'elbow'")
    one_line_failure(run("where", "tip", "--scene", str(scene), "--joint", "elbow"), 2, "--joint",
                     "NAME=NUMBER")


def test_set_joint_position_says_the_flag_to_type(tmp_path: Path) -> None:
    scene = tmp_path / "arm.yaml"
    text = ("frametree: 1\nunits: {angle: deg, length: m}\nframes:\n  base: {}\n  arm:\n    parent: base\n"
            "    joint: {type: revolute, axis: [0, 0, 1], limits: [-90, 90]}\n")
    scene.write_text(text)
    proc = run("set", "arm", "--scene", str(scene), "--joint-position", "120")
    one_line_failure(proc, 4, "pass --clamp")
    assert "clamp=True" not in proc.stderr
    assert scene.read_text() == text


# --- one grammar --------------------------------------------------------------------------


def test_the_old_file_first_spellings_work_with_a_one_line_note(seed: Path) -> None:
    proc = run("tree", str(seed))
    assert proc.returncode == 0 and proc.stdout.startswith("scene\n")
    assert proc.stderr == "frametree: note: 'tree FILE' is the old spelling; write 'tree --scene FILE'\n"
    proc = run("set", str(seed), "lamp", "--parent", "scene")
    assert proc.returncode == 0 and "added 'lamp'" in proc.stdout
    assert "write 'set FRAME --scene FILE'" in proc.stderr
    one_line_failure(run("set", str(seed), "x", "--scene", str(seed), "--parent", "scene"), 2, "given twice")


def test_the_scene_defaults_to_the_environment_then_frametree_yaml_here(tmp_path: Path) -> None:
    shutil.copyfile(SEED, tmp_path / "frametree.yaml")
    here = run("where", "prop", "--in", "scene", cwd=tmp_path)
    assert here.returncode == 0 and "(50, 0, 86.6025) cm" in here.stdout
    named = run("where", "stand", cwd=tmp_path, env={"FRAMETREE_SCENE": str(TURNTABLE)})
    assert named.returncode == 0 and named.stdout.startswith("stand in room")
    (tmp_path / "frametree.yaml").unlink()
    one_line_failure(run("where", "prop", cwd=tmp_path, env={"FRAMETREE_SCENE": ""}), 2, "--scene FILE",
                     "FRAMETREE_SCENE", "frametree init")


def test_init_then_set_builds_a_scene_from_nothing(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    proc = run("init", str(path), "--root", "world", "--units", "rad")
    assert proc.returncode == 0, proc.stderr
    assert "units: {angle: rad, length: m}" in path.read_text()
    assert run("set", "base", "--parent", "world", "--translation", "0", "0", "1", "--rotation",
               "{axis: [0, 0, 1], angle: 1.5707963267948966}", "--scene", str(path)).returncode == 0
    report = json.loads(run("where", "base", "--scene", str(path), "--format", "json").stdout)
    np.testing.assert_allclose(report["matrix"], [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]],
                               atol=1e-12)
    one_line_failure(run("init", str(path)), 2, "exists", "--force")
    fresh = tmp_path / "fresh.yaml"  # set on a file that is not there: its first frame is the root
    proc = run("set", "world", "--scene", str(fresh))
    assert proc.returncode == 0 and proc.stdout.strip() == f"created {fresh}: added 'world' (a root)"


def test_tree_at_a_time_and_sample_over_the_data(tmp_path: Path) -> None:
    tree = run("tree", "--scene", str(TURNTABLE), "--at", "1", "--in", "room").stdout
    assert "platter  [moving, linear, 2 keyframes, t 0 to 2]  t=(0, 0, 0)  45 deg about (0, 0, 1)" in tree
    proc = run("sample", "marker_sclerp", "--in", "stand", "--scene", str(TURNTABLE), "--format", "csv")
    assert proc.returncode == 0, proc.stderr
    rows = [line.split(",") for line in proc.stdout.splitlines()[1:]]
    assert [float(r[0]) for r in rows] == [0.0, 2.0]  # the keyframes' own times, over their span
    np.testing.assert_allclose([float(v) for v in rows[1][1:4]], [0, 0.3, 0], atol=1e-12)
    one_line_failure(run("sample", "cup", "--in", "room", "--scene", str(TURNTABLE), "--to", "3", "--step", "1"),
                     4, "--to", "data from t=0 to t=2 s")


# --- messages in the CLI's words ---------------------------------------------------------


def test_rm_names_the_children_flag(seed: Path) -> None:
    one_line_failure(run("rm", "container", "--scene", str(seed)), 4, "--children delete", "--children reparent")


def test_a_malformed_rotation_is_a_usage_error_naming_the_flag(seed: Path) -> None:
    before = seed.read_bytes()
    proc = run("set", "prop", "--scene", str(seed), "--rotation", "{axis: [0, 1, 0], angle: 30")
    one_line_failure(proc, 2, "--rotation", "YAML syntax")
    assert seed.read_bytes() == before


def test_check_prints_its_findings_on_stdout(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("frametree: 1\nframes:\n  a: {parent: nowhere}\n")
    proc = run("check", str(bad))
    assert proc.returncode == 1 and proc.stderr == ""
    assert proc.stdout.startswith(f"{bad}:3:") and "nowhere" in proc.stdout


# --- the exit codes, as the help's table says ---------------------------------------------


def test_the_help_lists_the_exit_codes_tested_here() -> None:
    text = run("--help").stdout
    table = text[text.index("Exit codes:"):]
    assert [int(c) for c in re.findall(r"^  (\d+) ", table, re.M)] == [0, 1, 2, 3, 4, 5, 6, 130]
    assert "--scene FILE" in text and "FRAMETREE_SCENE" in text


def test_exit_0_1_2_3_4(tmp_path: Path, seed: Path) -> None:
    assert run("where", "prop", "--scene", str(seed)).returncode == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("frametree: 1\nframes:\n  a: {parent: nowhere}\n")
    assert run("check", str(bad)).returncode == 1
    out = tmp_path / "out.yaml"
    out.write_text("x")
    one_line_failure(run("import", str(ROOT / "tests" / "data" / "nope.urdf"), "-o", str(out)), 2, str(out),
                     "pass --force")
    one_line_failure(run("where", "prop", "--scene", str(bad)), 3, "bad.yaml:3:")
    one_line_failure(run("where", "lamp", "--scene", str(seed)), 4, "'lamp'")


def test_exit_5_a_busy_port_in_one_line(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = run("serve", "--scene", str(SEED), "--port", str(port))
    assert proc.returncode == 5 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == (f"frametree serve: --port {port}: address already in use on 127.0.0.1 "
                                   f"(another server?); pick a free one, e.g. --port {port + 1}")


def test_exit_6_and_130_from_the_one_place_errors_are_mapped(tmp_path: Path) -> None:
    code = ("import sys\nsys.modules['matplotlib'] = None\nfrom frametree._cli import main\n"
            f"sys.exit(main(['plot', '--scene', {str(SEED)!r}, '-o', {str(tmp_path / 'x.png')!r}]))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 6 and "Traceback" not in proc.stderr, proc.stderr
    code = ("import sys\nimport frametree as ft\nfrom frametree._cli import main\n"
            "def interrupted(*a, **k):\n    raise KeyboardInterrupt\nft.load_scene = interrupted\n"
            f"sys.exit(main(['where', 'prop', '--scene', {str(SEED)!r}]))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 130 and "Traceback" not in proc.stderr


# --- serve on a new file; completion -----------------------------------------------------


def test_serve_starts_a_new_file_and_prints_its_urls(tmp_path: Path) -> None:
    with socket.socket() as free:
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    path = tmp_path / "live.yaml"
    proc = subprocess.Popen([sys.executable, "-m", "frametree", "serve", "--scene", str(path), "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first, second = proc.stdout.readline(), proc.stdout.readline()
    finally:
        proc.terminate()
        proc.communicate(timeout=60)
    assert first.startswith(f"created {path}: an empty scene")
    assert second.startswith(f"serving {path}: viewer http://127.0.0.1:{port}/  API http://127.0.0.1:{port}/frames")
    assert "frames: {}" in path.read_text()


def test_completion_offers_commands_flags_choices_and_the_scenes_frames() -> None:
    def complete(*words: str) -> list[str]:
        proc = run("__complete", str(len(words)), *words)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout.split()

    assert complete("wh") == ["where"]
    assert "--joint" in complete("where", "--")
    assert complete("where", "--format", "") == ["text", "json"]
    assert complete("where", "prop", "--scene", str(SEED), "--in", "") == ["scene", "container", "prop"]
    assert complete("set", "--scene", str(SEED), "c") == ["container"]
    assert complete("completion", "") == ["bash", "zsh", "fish"]
    for shell in ("bash", "zsh", "fish"):
        assert "__complete" in run("completion", shell).stdout


_SHELL_RUNS = {  # each shell completing "frametree where prop --scene SEED --in <TAB>"
    "bash": 'source {script}; COMP_WORDS=(frametree where prop --scene {seed} --in ""); COMP_CWORD=6; _frametree; '
            'printf "%s\\n" "${{COMPREPLY[@]}}"',
    "zsh": 'compdef() {{ : }}; compadd() {{ shift; print -l -- "$@" }}; source {script}; '
           'words=(frametree where prop --scene {seed} --in ""); CURRENT=7; _frametree',
    "fish": "source {script}; complete -C'frametree where prop --scene {seed} --in '",
}


@pytest.mark.parametrize("shell", sorted(_SHELL_RUNS))
def test_each_shell_script_completes_frame_names_through_the_cli(tmp_path: Path, shell: str) -> None:
    if shutil.which(shell) is None:
        pytest.skip(f"no {shell} here")
    shim = tmp_path / "frametree"  # the console script, for this Python and this checkout
    shim.write_text(f'#!/bin/sh\nexec {sys.executable} -m frametree "$@"\n')
    shim.chmod(0o755)
    script = tmp_path / f"frametree.{shell}"
    script.write_text(run("completion", shell).stdout)
    env = {**os.environ, "PATH": f"{tmp_path}{os.pathsep}{os.environ['PATH']}"}
    proc = subprocess.run([shell, "-c", _SHELL_RUNS[shell].format(script=script, seed=SEED)], capture_output=True,
                          text=True, timeout=120, env=env)
    assert sorted(proc.stdout.split()) == ["container", "prop", "scene"], (proc.stdout, proc.stderr)
