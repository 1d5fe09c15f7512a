"""What a query imports: ``frametree where`` on a plain scene file, and ``load_scene``.

The issue's goal is a query in under 2x the time of ``python -c "import numpy"`` (timed
in ``bench/``, not here); what this file checks is the cause that must not come back:
the service, the YAML round-trip machinery (ruamel, pydantic) and networkx's algorithms
are not imported to answer a query on a plain file, nor on a file of moving frames'
keyframes in the shapes frametree saves and the docs write. The oracle is the interpreter's own
``-X importtime`` list of every module imported.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("pydantic", "ruamel", "networkx", "fastapi", "starlette", "uvicorn", "httpx", "zenoh", "matplotlib",
         "scipy", "mcap", "rosbags", "rerun", "rerun_bindings", "pyarrow", "datafusion", "trimesh")
#: frametree's own parts a query on a scene file has no use for (the foreign formats' readers took
#: 70 ms of every command's start when the CLI's table of file kinds imported them)
UNUSED = ("frametree._formats", "frametree._service", "frametree._ros2", "frametree._client", "xml.", "urllib.request")


def _imported(*args: str) -> set[str]:
    proc = subprocess.run([sys.executable, "-X", "importtime", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return {line.rsplit("|", 1)[1].strip() for line in proc.stderr.splitlines() if line.startswith("import time:")}


@pytest.mark.parametrize("args", [
    ("-m", "frametree", "where", "prop", "--in", "scene", "--scene", "scenes/prop_in_container.yaml"),
    ("-c", "import frametree; frametree.load_scene('scenes/prop_in_container.yaml')"),
    ("-m", "frametree", "where", "cup", "--in", "room", "--at", "1", "--scene", "scenes/turntable.yaml"),
    ("-c", "import frametree; frametree.load_scene('scenes/turntable.yaml')"),
])
def test_a_query_on_a_plain_file_imports_nothing_heavy(args: tuple[str, ...]) -> None:
    _assert_nothing_heavy(_imported(*args))


def _assert_nothing_heavy(modules: set[str]) -> None:
    assert "numpy" in modules and "frametree._scene._bulk" in modules  # the list is read at all
    heavy = sorted(m for m in modules if m.split(".")[0] in HEAVY or m == "numpy.ma" or m.startswith("numpy.ma.")
                   or m.startswith(UNUSED))
    assert not heavy, f"a query imported {heavy[:10]}"  # (numpy.ma: np.unique imports it, 10-15 ms)


#: Moving frames as ``save_scene`` writes them.
SAVED = """frametree: 1
units: {angle: deg, length: m}
frames:
  world: {}
  a:
    parent: world
    interpolation: sclerp
    keyframes:
      - {t: 0.0, translation: [0.0, 0.0, 0.0], rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}}
      - {t: 1.5, translation: [1.0, 2.0, 3.0], rotation: {wxyz: [0.9659258262890683, 0.0, 0.0, 0.25881904510252074]}}
  b:
    parent: a
    translation: [1.0, 0.0, 0.0]
    rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}
"""


def test_a_query_on_a_saved_keyframed_file_imports_nothing_heavy(tmp_path: Path) -> None:
    path = tmp_path / "moving.yaml"
    path.write_text(SAVED)
    _assert_nothing_heavy(_imported("-m", "frametree", "where", "b", "--in", "world", "--at", "1", "--scene", str(path)))


def test_the_careful_path_still_loads_what_it_needs() -> None:
    """A file the fast path leaves alone (anchors) is read by ruamel and pydantic, imported then."""
    script = ("import frametree, sys\n"
              "t = frametree.loads_scene('frametree: 1\\nframes:\\n  w: &r {}\\n  a: {parent: w}\\n')\n"
              "assert 'ruamel' in sys.modules and 'pydantic' in sys.modules\n")
    assert "ruamel.yaml" in _imported("-c", script)
