"""The package's rooms and the direction of their imports (docs/development.md, "The shape of the package").

Read from the source with ``ast``, so an import inside a function or under ``TYPE_CHECKING``
counts too: the algebra imports nothing of the rest, the frame graph only the algebra and
itself, the formats nothing of the edges to the world, and the frame graph's modules do not
import each other in a circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "frametree"
ALGEBRA = {"_quaternion", "_transform", "_interpolate", "_uncertainty", "_inputs", "_errors", "_names",
           "_metadata", "_geometry", "_tessellate"}
EDGES = ("_cli", "_service", "_client", "_async_client", "_mirror", "_busmirror", "_bus", "_ros2", "_http", "_wire")


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _imports(module: str) -> set[str]:
    """The frametree modules ``module`` imports (relative imports, resolved to modules where they name one)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")[: len(package.split(".")) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                out.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in MODULES else target)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("frametree."))
    out.discard(module)
    return out


def _room(module: str) -> str:
    return module.split(".")[1] if module.count(".") else ""


def _cycle(modules: set[str]) -> list[str] | None:
    """A cycle of imports among ``modules``, or ``None``."""
    graph = {m: _imports(m) & modules for m in modules}
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> list[str] | None:
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n):] + [n]
            if n not in state:
                found = visit(n, path + [n])
                if found:
                    return found
        state[m] = 2
        return None

    for m in sorted(modules):
        if m not in state:
            found = visit(m, [m])
            if found:
                return found
    return None


def test_the_rooms_are_found() -> None:
    assert {"frametree._quaternion", "frametree._graph.tree", "frametree._graph.store", "frametree._scene._load",
            "frametree._service.app"} <= set(MODULES)


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _room(m) in ALGEBRA))
def test_the_algebra_imports_only_the_algebra(module: str) -> None:
    outward = sorted(m for m in _imports(module) if _room(m) not in ALGEBRA)
    assert not outward, f"{module} imports {outward}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _room(m) == "_graph"))
def test_the_frame_graph_imports_only_itself_and_the_algebra(module: str) -> None:
    outward = sorted(m for m in _imports(module) if _room(m) not in ALGEBRA | {"_graph"})
    assert not outward, f"{module} imports {outward}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _room(m) in ("_scene", "_formats")))
def test_the_formats_do_not_import_the_edges(module: str) -> None:
    outward = sorted(m for m in _imports(module) if _room(m).startswith(EDGES))
    assert not outward, f"{module} imports {outward}"


def test_the_frame_graph_has_no_import_cycle() -> None:
    assert _cycle({m for m in MODULES if _room(m) == "_graph"}) is None


def test_a_cycle_is_found() -> None:
    """The cycle finder itself, on two modules known to import each other today (``_load`` and ``_include``)."""
    found = _cycle({"frametree._scene._load", "frametree._scene._include"})
    if found is None:
        pytest.skip("no known cycle left to find")
    assert set(found) == {"frametree._scene._load", "frametree._scene._include"}
