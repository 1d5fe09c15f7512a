"""The package looks finished: ``dir(frametree)`` lists the public names (those imported on
first use too) and no private helper, a type marker ships, and the licence file matches
the metadata. The oracle is the package's own ``__all__`` and the files on disk."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fresh(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip()


def test_dir_lists_every_public_name_before_any_is_loaded_and_nothing_private() -> None:
    shown = _fresh("import frametree; print(' '.join(dir(frametree)))").split()
    public = _fresh("import frametree; print(' '.join(frametree.__all__))").split()
    assert sorted(shown) == sorted(public)
    for lazy in ("load_urdf", "Client", "save_scene", "SceneFile", "Bus", "plot_frames", "serve"):
        assert lazy in shown
    assert not [name for name in shown if name.startswith("_") and name != "__version__"]


def test_every_name_dir_shows_resolves() -> None:
    missing = _fresh("import frametree\n"
                     "print(' '.join(n for n in dir(frametree) if not hasattr(frametree, n)))")
    assert missing == ""


def test_a_type_marker_and_the_licence_ship() -> None:
    assert (ROOT / "frametree" / "py.typed").exists()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["frametree"]
    assert project["project"]["license"] == "MIT" and "LICENSE" in project["project"]["license-files"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_type_checkers_see_every_name_imported_on_first_use() -> None:
    """The ``if TYPE_CHECKING:`` imports in ``frametree/__init__.py`` (what mypy and the API
    reference read) name exactly the names the lazy table imports on first use."""
    import ast

    import frametree

    tree = ast.parse((ROOT / "frametree" / "__init__.py").read_text())
    guarded = {alias.asname or alias.name
               for node in tree.body if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
               for stmt in node.body if isinstance(stmt, ast.ImportFrom) for alias in stmt.names}
    lazy = set(frametree._LAZY)
    assert guarded == lazy
    assert lazy <= set(frametree.__all__)


def test_the_plain_install_brings_the_fast_http_server_where_it_has_wheels() -> None:
    """``pip install .`` (the Quickstart) brings httptools and uvloop on Linux (x86_64, aarch64) and
    macOS, where both ship wheels, and asks for neither where a build could need a compiler (the
    service then runs on h11 and asyncio: tests/test_service_guard.py runs it so)."""
    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    wanted = {r.name: r for r in map(Requirement, project["project"]["dependencies"]) if r.name in ("httptools", "uvloop")}
    assert set(wanted) == {"httptools", "uvloop"}

    def where(system: str, machine: str, implementation: str = "CPython") -> set[str]:
        env = {"sys_platform": system, "platform_machine": machine, "platform_python_implementation": implementation}
        return {name for name, r in wanted.items() if r.marker is None or r.marker.evaluate(env)}

    for system, machine in (("linux", "x86_64"), ("linux", "aarch64"), ("darwin", "arm64"), ("darwin", "x86_64")):
        assert where(system, machine) == {"httptools", "uvloop"}, (system, machine)
    assert where("win32", "AMD64") == {"httptools"}  # uvloop has no Windows build
    assert where("linux", "armv7l") == where("linux", "x86_64", "PyPy") == set()
