"""The ``frametree`` command, run as a subprocess, errors included.

Oracles: the seed numbers (a +30° turn about y applied to (0, 0, 100)) computed here
with trigonometry, and 4x4 matrices written in the test.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SEED = ROOT / "scenes" / "prop_in_container.yaml"

C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))
# tf_scene_container: a +30° turn about y; tf_container_prop: a move to (0, 0, 100).
M_SCENE_CONTAINER = np.array([[C30, 0, S30, 0], [0, 1, 0, 0], [-S30, 0, C30, 0], [0, 0, 0, 1]])
M_CONTAINER_PROP = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 100], [0, 0, 0, 1.0]])


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "frametree", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def assert_clean_failure(proc: subprocess.CompletedProcess[str], code: int, *needles: str) -> None:
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    for needle in needles:
        assert needle in proc.stderr, proc.stderr


def assert_refused(path: Path, args: Sequence[str], code: int, *needles: str) -> subprocess.CompletedProcess[str]:
    """``frametree *args`` fails cleanly with ``code`` and leaves ``path`` byte for byte as it was."""
    before = path.read_bytes()
    proc = run(*args)
    assert_clean_failure(proc, code, *needles)
    assert path.read_bytes() == before
    return proc


def test_where_text_prints_the_seed_answer() -> None:
    proc = run("where", "prop", "--in", "scene", "--scene", str(SEED))
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "(50, 0, 86.6025)" in out
    assert "scene -> container -> prop" in out
    assert "30 deg about (0, 1, 0)" in out
    assert "w=0.965926 x=0 y=0.258819 z=0" in out
    assert "0, 30, 0 deg" in out  # roll, pitch, yaw


def test_where_json_matches_the_matrix_oracle() -> None:
    proc = run("where", "prop", "--in", "scene", "--scene", str(SEED), "--format", "json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    m_scene_prop = M_SCENE_CONTAINER @ M_CONTAINER_PROP
    assert report["frame"] == "prop" and report["relative_to"] == "scene"
    assert report["path"] == ["scene", "container", "prop"]
    np.testing.assert_allclose(report["translation"], [100 * S30, 0, 100 * C30], atol=1e-12)
    np.testing.assert_allclose(report["matrix"], m_scene_prop, atol=1e-12)
    rot = report["rotation"]
    np.testing.assert_allclose([rot["w"], rot["x"], rot["y"], rot["z"]],
                               [math.cos(math.radians(15)), 0, math.sin(math.radians(15)), 0], atol=1e-12)
    dq = report["dual_quaternion"]
    np.testing.assert_allclose(dq["real"], [rot["w"], rot["x"], rot["y"], rot["z"]])
    # d = ½ t r, written out by hand for t = (0, tx, 0, tz) and r = (c, 0, s, 0)
    c, s = math.cos(math.radians(15)), math.sin(math.radians(15))
    tx, tz = 100 * S30, 100 * C30
    np.testing.assert_allclose(dq["dual"], [0, 0.5 * (tx * c - tz * s), 0, 0.5 * (tz * c + tx * s)], atol=1e-12)
    np.testing.assert_allclose(dq["dual"], [0, 12.940952255126, 0, 48.296291314453], atol=1e-9)


def test_where_walks_edges_backwards_as_inverses() -> None:
    proc = run("where", "scene", "--in", "prop", "--scene", str(SEED), "--format", "json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    np.testing.assert_allclose(report["matrix"], np.linalg.inv(M_SCENE_CONTAINER @ M_CONTAINER_PROP), atol=1e-12)
    assert report["path"] == ["prop", "container", "scene"]


def test_where_frame_in_itself_is_identity() -> None:
    proc = run("where", "prop", "--in", "prop", "--scene", str(SEED), "--format", "json")
    assert proc.returncode == 0
    np.testing.assert_allclose(json.loads(proc.stdout)["matrix"], np.eye(4))


def test_unknown_frame_is_one_line_and_exit_4() -> None:
    proc = run("where", "propp", "--in", "scene", "--scene", str(SEED))
    assert_clean_failure(proc, 4, "'propp'")
    assert len(proc.stderr.strip().splitlines()) == 1


def test_missing_file_is_one_line_and_exit_3(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    proc = run("where", "prop", "--in", "scene", "--scene", str(missing))
    assert_clean_failure(proc, 3, "nope.yaml")
    assert len(proc.stderr.strip().splitlines()) == 1


def test_broken_file_names_the_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("frametree: 1\nframes:\n  scene: {}\n  prop:\n    parent: scene\n    translaton: [0, 0, 1]\n")
    proc = run("where", "prop", "--in", "scene", "--scene", str(bad))
    assert_clean_failure(proc, 3, "bad.yaml:6:", "translaton")


def test_no_path_between_roots_exit_4(tmp_path: Path) -> None:
    scene = tmp_path / "two.yaml"
    scene.write_text("frametree: 1\nframes:\n  a: {}\n  b: {}\n")
    proc = run("where", "a", "--in", "b", "--scene", str(scene))
    assert_clean_failure(proc, 4, "'a'", "'b'", "no path")


def test_usage_error_exit_2() -> None:
    proc = run("where", "prop", "--scene", str(SEED), "--inn", "scene")
    assert proc.returncode == 2
    assert "--inn" in proc.stderr


def test_check_reports_every_problem(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "frametree: 1\n"
        "frames:\n"
        "  scene: {}\n"
        "  a:\n"
        "    parent: nowhere\n"
        "  b:\n"
        "    parent: scene\n"
        "    rotation: {wxyz: [0, 0, 0, 0]}\n"
    )
    proc = run("check", str(SEED), str(bad))
    assert proc.returncode == 1
    assert "prop_in_container.yaml: ok, 3 frames" in proc.stdout
    lines = proc.stdout.strip().splitlines()  # findings on stdout, as linters print them
    assert proc.stderr == ""
    assert any(line.startswith(f"{bad}:5:") and "nowhere" in line for line in lines), lines
    assert any(line.startswith(f"{bad}:8:") and "'b'" in line for line in lines), lines
    assert "Traceback" not in proc.stderr


def test_check_ok_exit_0() -> None:
    proc = run("check", *map(str, sorted((ROOT / "scenes").glob("*.yaml"))))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""


def test_tree_prints_the_hierarchy() -> None:
    proc = run("tree", "--scene", str(SEED), "--in", "scene")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "scene"
    assert lines[1].startswith("  container  t=(0, 0, 0)  30 deg about (0, 1, 0)")
    assert lines[2].startswith("    prop  t=(0, 0, 100)")
    assert "in scene: t=(50, 0, 86.6025)" in lines[2]


def test_graph_dot_and_mermaid() -> None:
    dot = run("graph", "--scene", str(SEED), "--format", "dot")
    assert dot.returncode == 0
    assert '"scene" -> "container";' in dot.stdout and '"container" -> "prop";' in dot.stdout
    mermaid = run("graph", "--scene", str(SEED), "--format", "mermaid")
    assert mermaid.returncode == 0
    assert mermaid.stdout.startswith("graph TD")
    assert 'f0["scene"]' in mermaid.stdout and "f0 --> f1" in mermaid.stdout


def test_schema_is_json_schema() -> None:
    proc = run("schema")
    assert proc.returncode == 0
    schema = json.loads(proc.stdout)
    assert "frames" in schema["properties"]
    assert "frametree" in schema["required"]


@pytest.fixture
def seed_copy(tmp_path: Path) -> Path:
    path = tmp_path / "scene.yaml"
    shutil.copyfile(SEED, path)
    return path


def test_set_translation_keeps_rotation_and_the_rest_of_the_file(seed_copy: Path) -> None:
    before = seed_copy.read_text()
    proc = run("set", "container", "--scene", str(seed_copy), "--translation", "1", "2", "3")
    assert proc.returncode == 0, proc.stderr
    after = seed_copy.read_text()
    # the prop's entry and every comment are untouched
    prop_block = before[before.index("  prop:"):]
    assert prop_block in after
    for line in before.splitlines():
        if line.strip().startswith("#"):
            assert line in after
    report = json.loads(run("where", "container", "--in", "scene", "--scene", str(seed_copy),
                            "--format", "json").stdout)
    expected = M_SCENE_CONTAINER.copy()
    expected[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(report["matrix"], expected, atol=1e-12)


def test_set_rotation_in_file_units_and_add_frame(seed_copy: Path) -> None:
    proc = run("set", "lid", "--scene", str(seed_copy), "--parent", "container", "--translation", "0", "0", "10",
               "--rotation", "{axis: [1, 0, 0], angle: 90}", "--metadata", "{mesh: lid.obj}")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(run("where", "lid", "--in", "container", "--scene", str(seed_copy),
                            "--format", "json").stdout)
    rx90 = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 10], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(report["matrix"], rx90, atol=1e-12)
    assert "lid.obj" in seed_copy.read_text()


def test_set_bad_rotation_changes_nothing(seed_copy: Path) -> None:
    assert_refused(seed_copy, ["set", "prop", "--scene", str(seed_copy), "--rotation", "{wxyz: [0, 0, 0, 0]}"], 2, "--rotation",
                   "non-zero quaternion")


def test_rm_refuses_with_children_then_deletes(seed_copy: Path) -> None:
    before = seed_copy.read_bytes()
    proc = run("rm", "container", "--scene", str(seed_copy))
    assert_clean_failure(proc, 4, "'container'", "children")
    assert seed_copy.read_bytes() == before
    proc = run("rm", "container", "--scene", str(seed_copy), "--children", "reparent")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(run("where", "prop", "--in", "scene", "--scene", str(seed_copy),
                            "--format", "json").stdout)
    np.testing.assert_allclose(report["translation"], [100 * S30, 0, 100 * C30], atol=1e-9)
    assert report["path"] == ["scene", "prop"]


def test_console_script_is_installed() -> None:
    exe = shutil.which("frametree", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("frametree console script not installed next to this Python")
    proc = subprocess.run([exe, "where", "prop", "--in", "scene", "--scene", str(SEED)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "(50, 0, 86.6025)" in proc.stdout


def test_serve_on_a_busy_port_exits_5_without_a_traceback() -> None:
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = run("serve", "--scene", str(SEED), "--port", str(port))
    assert proc.returncode == 5, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "address already in use" in proc.stderr


def test_serve_refuses_an_impossible_port() -> None:
    proc = run("serve", "--scene", str(SEED), "--port", "99999")
    assert proc.returncode == 2
    assert "expected a port number from 0 to 65535" in proc.stderr


def test_set_a_new_frame_needs_a_parent(seed_copy: Path) -> None:
    assert_refused(seed_copy, ["set", "lamp", "--scene", str(seed_copy), "--translation", "1", "2", "3"], 4, "'lamp'", "--parent")


def test_rm_with_children_delete_says_how_many_went(seed_copy: Path) -> None:
    proc = run("rm", "container", "--scene", str(seed_copy), "--children", "delete")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("removed 'container' and 1 frame(s) below it")


def _limited_memory(megabytes: int):
    """A ``preexec_fn`` capping the child's address space, so a blow-up fails instead of swapping."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (megabytes << 20, megabytes << 20))
    return limit


def test_tree_of_a_200000_deep_chain_is_linear_in_output(tmp_path: Path) -> None:
    import frametree as ft

    depth = 200_000
    names = [f"f{i}" for i in range(depth)]
    steps = np.tile([0.0, 0.0, 1.0], (depth, 1))
    steps[0] = 0.0  # the root has no pose
    chain = ft.FrameTree.from_frames(names, [None, *names[:-1]], ft.Transform.from_translation(steps))
    path = tmp_path / "chain.yaml"
    ft.save_scene(chain, path)
    proc = subprocess.run([sys.executable, "-m", "frametree", "tree", str(path)], capture_output=True,
                          text=True, timeout=600, preexec_fn=_limited_memory(3072))
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert len(lines) == depth
    assert lines[0] == "f0"
    assert lines[1] == "  f1  t=(0, 0, 1)"
    # the indentation stops growing: the deepest frame shows its depth as a number
    assert lines[-1].lstrip() == f"[{depth - 1}] f{depth - 1}  t=(0, 0, 1)"
    assert max(map(len, lines)) < 100
    assert len(proc.stdout) < 100 * depth


def test_tree_prints_siblings_in_order_below_their_parent(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("frametree: 1\nframes:\n  r: {parent: null}\n  a: {parent: r}\n  b: {parent: r}\n"
                    "  a1: {parent: a}\n  s: {parent: null}\n")
    proc = run("tree", "--scene", str(path))
    assert proc.returncode == 0, proc.stderr
    assert [line.split("  t=")[0] for line in proc.stdout.splitlines()] == ["r", "  a", "    a1", "  b", "s"]
    lines = run("tree", "--scene", str(path), "--in", "a1").stdout.splitlines()
    assert lines[0] == "r  | in a1: t=(0, 0, 0)" and lines[2] == "    a1  t=(0, 0, 0)"
    assert lines[4] == "s  | no path to a1"


GRAPH_NAMES = ["wörld", "a\\", 'q"x#1<b>&`c`']


@pytest.fixture
def odd_names(tmp_path: Path) -> Path:
    path = tmp_path / "odd.yaml"
    frames = "".join(f"  {json.dumps(name)}: {{parent: {json.dumps(GRAPH_NAMES[0])}}}\n" for name in GRAPH_NAMES[1:])
    path.write_text(f"frametree: 1\nframes:\n  {json.dumps(GRAPH_NAMES[0])}: {{parent: null}}\n{frames}",
                    encoding="utf-8")
    return path


def test_graph_dot_writes_utf8_with_dot_quoting(odd_names: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "frametree", "graph", str(odd_names)], capture_output=True,
                          timeout=120, env={**__import__("os").environ, "LC_ALL": "C", "PYTHONIOENCODING": "ascii"})
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout.decode("utf-8")
    assert "\\u00f6" not in text
    assert '"wörld" -> "a\\\\";' in text  # a backslash doubled, so it cannot end the string
    assert '"wörld" -> "q\\"x#1<b>&`c`";' in text
    dot = shutil.which("dot")
    if dot is None:
        return
    # Graphviz itself, where installed, draws each name as it is
    svg = subprocess.run([dot, "-Tsvg"], input=proc.stdout, capture_output=True, timeout=60, check=True).stdout
    from xml.etree import ElementTree

    labels = [el.text for el in ElementTree.fromstring(svg).iter("{http://www.w3.org/2000/svg}text")]
    assert sorted(labels) == sorted(GRAPH_NAMES)


def test_graph_mermaid_labels_use_entity_codes(odd_names: Path) -> None:
    proc = run("graph", "--scene", str(odd_names), "--format", "mermaid")
    assert proc.returncode == 0, proc.stderr
    assert 'f0["wörld"]' in proc.stdout
    assert 'f2["q#quot;x#35;1#lt;b#gt;#amp;#96;c#96;"]' in proc.stdout


# --- set and rm say what they did, and only what they did -------------------------------


@pytest.mark.parametrize("flag, value", [
    ("--rotation", "{axis: [0, 1, 0], angle: 30}\ntranslation: [9, 9, 9]"),
    ("--rotation", "{wxyz: [1, 0, 0, 0]}\r\nparent: null"),
    ("--metadata", "{a: 1}\u2028parent: null"),
    ("--matrix", "x"),
])
def test_set_flag_values_cannot_inject_keys(seed_copy: Path, flag: str, value: str) -> None:
    assert_refused(seed_copy, ["set", "prop", "--scene", str(seed_copy), flag, value], 2, flag, "one line of YAML flow")


def test_set_flag_value_with_a_second_key_on_its_line_is_a_yaml_error(seed_copy: Path) -> None:
    assert_refused(seed_copy, ["set", "prop", "--scene", str(seed_copy), "--rotation",
                               "{wxyz: [1, 0, 0, 0]}, translation: [9, 9, 9]"], 2, "--rotation")


def test_set_with_nothing_to_change_is_a_usage_error(seed_copy: Path) -> None:
    proc = assert_refused(seed_copy, ["set", "prop", "--scene", str(seed_copy)], 2, "nothing to change", "--translation")
    assert "updated" not in proc.stdout


def test_set_to_the_values_it_has_says_unchanged_and_writes_nothing(seed_copy: Path) -> None:
    before = seed_copy.read_bytes()
    proc = run("set", "prop", "--scene", str(seed_copy), "--parent", "container", "--translation", "0", "0", "100")
    assert proc.returncode == 0, proc.stderr
    assert "unchanged" in proc.stdout and "updated" not in proc.stdout
    assert seed_copy.read_bytes() == before


def test_set_parent_empty_says_the_pose_was_dropped(seed_copy: Path) -> None:
    proc = run("set", "prop", "--scene", str(seed_copy), "--parent", "")
    assert proc.returncode == 0, proc.stderr
    assert "now a root" in proc.stdout and "t=(0, 0, 100)" in proc.stdout and "dropped" in proc.stdout
    tree = run("tree", "--scene", str(seed_copy)).stdout.splitlines()
    assert "prop" in tree  # a root of its own, with no pose


def test_rm_root_reparent_says_which_children_lost_their_pose(seed_copy: Path) -> None:
    proc = run("rm", "scene", "--scene", str(seed_copy), "--children", "reparent")
    assert proc.returncode == 0, proc.stderr
    assert "'container'" in proc.stdout and "dropped" in proc.stdout
    # a child whose edge was the identity loses nothing, and nothing is said
    proc = run("rm", "container", "--scene", str(seed_copy), "--children", "reparent")
    assert proc.returncode == 0, proc.stderr
    assert "dropped" in proc.stdout  # prop hung 100 up in container
    assert "became" in proc.stdout


def test_set_on_a_missing_file_creates_a_scene_file(tmp_path: Path) -> None:
    path = tmp_path / "new.yaml"
    proc = run("set", "world", "--scene", str(path), "--parent", "")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"created {path}: added 'world'"
    proc = run("set", "arm", "--scene", str(path), "--parent", "world", "--translation", "1", "2", "3")
    assert proc.returncode == 0, proc.stderr
    text = path.read_text()
    assert text.startswith("frametree: 1\n") and "units:" in text and "length: m" in text and "angle: deg" in text
    assert run("check", str(path)).returncode == 0
    report = json.loads(run("where", "arm", "--in", "world", "--scene", str(path), "--format", "json").stdout)
    np.testing.assert_allclose(report["translation"], [1, 2, 3])


def test_set_on_a_missing_file_with_a_bad_frame_creates_nothing(tmp_path: Path) -> None:
    path = tmp_path / "new.yaml"
    proc = run("set", "arm", "--scene", str(path), "--parent", "world")
    assert_clean_failure(proc, 4, "'world'")
    assert not path.exists()
