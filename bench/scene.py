"""Loading a scene file: ``frametree.load_scene`` against the YAML parse alone.

The file is a random tree written the way people write scenes: block style per frame,
flow style inside, short decimals, and the rotation forms of the schema in turn
(``wxyz`` quaternions, ``axis``/``angle`` and ``rpy`` in degrees, translation only),
with a little metadata. The baseline parses the very same text with ruamel.yaml's C
loader, ``YAML(typ="safe", pure=False).load``: what any loader must pay at least; and
(for information) ``compose`` alone, the C parse into nodes without building data.
"""

from __future__ import annotations

import tempfile
import tracemalloc
from pathlib import Path

import numpy as np

import frametree

from .report import Row, compare, skipped
from .sizes import Sizes
from .timing import measure
from .trees import random_tree

__all__ = ["rows", "scene_text", "LOAD_GOAL"]

LOAD_GOAL = 0.1  # times ruamel's C-based safe load of the same text
PEAK_GOAL = 2048  # bytes per frame of peak memory while loading
SMALLER = 20_000  # the other size the goal is set at (besides sizes.scene)


def _numbers(values: np.ndarray, digits: int) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values.tolist()) + "]"


def scene_text(n: int, seed: int = 50) -> str:
    """A version-1 scene file of a random ``n``-frame tree, as text."""
    tree = random_tree(n, seed=seed)
    rng = np.random.default_rng(seed + 1)
    translations = rng.uniform(-2.0, 2.0, size=(n, 3))
    quaternions = rng.normal(size=(n, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    axes = rng.normal(size=(n, 3))
    angles = rng.uniform(0.0, 180.0, size=n)
    rpys = rng.uniform(-180.0, 180.0, size=(n, 3))
    lines = [f"# a random scene of {n} frames, written by bench/scene.py", "frametree: 1",
             "units: {angle: deg, length: m}", "frames:", f"  {tree.names[0]}: {{}}"]
    for i in range(1, n):
        lines += [f"  {tree.names[i]}:", f"    parent: {tree.parent_names[i]}",
                  f"    translation: {_numbers(translations[i], 4)}"]
        form = i % 4
        if form == 0:
            lines.append(f"    rotation: {{wxyz: {_numbers(quaternions[i], 9)}}}")
        elif form == 1:
            lines.append(f"    rotation: {{axis: {_numbers(axes[i], 4)}, angle: {angles[i]:.3f}}}")
        elif form == 2:
            lines.append(f"    rotation: {{rpy: {_numbers(rpys[i], 3)}}}")
        if i % 10 == 0:
            lines.append(f"    metadata: {{mesh: meshes/part{i}.obj, mass: {i % 7 + 0.5}}}")
    return "\n".join(lines) + "\n"


def rows(sizes: Sizes) -> list[Row]:
    """The scene-load rows: at ``sizes.scene`` frames (and 20 000 when that is more), the
    load against ruamel's safe load and compose, and the peak memory while loading."""
    out: list[Row] = []
    for n in sorted({min(SMALLER, sizes.scene), sizes.scene}):
        out += _rows_at(n, sizes)
    return out


def _rows_at(n: int, sizes: Sizes) -> list[Row]:
    what = f"load a {n:,}-frame scene file (`load_scene`)"
    load_scene = getattr(frametree, "load_scene", None)
    if load_scene is None:
        return [skipped(what, "load_scene unavailable", f"≤ {LOAD_GOAL:g}×")]
    from ruamel.yaml import YAML

    _check_format(min(n, 1000))
    text = scene_text(n)
    tmp = tempfile.TemporaryDirectory()  # removed when the last closure below is dropped
    path = Path(tmp.name) / "random_scene.yaml"
    path.write_text(text)

    def load() -> frametree.FrameTree:
        tmp.name  # keeps the directory alive for as long as this function is
        return load_scene(path)

    ours = measure(load, repeat=sizes.slow_repeat, number=1, collect=True)
    yaml = YAML(typ="safe", pure=False)
    # load_scene pauses the garbage collector while it builds; the parse alone gets the same
    # favour (gc off, as timeit does), so the ratio is against the parser's best case.
    parse = measure(lambda: yaml.load(text), repeat=sizes.slow_repeat, number=1)
    compose = measure(lambda: yaml.compose(text), repeat=sizes.slow_repeat, number=1)
    what = f"{what}, {len(text.encode()) / 1e6:.1f} MB"
    tracemalloc.start()
    load()
    peak = tracemalloc.get_traced_memory()[1] / n
    tracemalloc.stop()
    return [compare(what, ours, 'ruamel.yaml `YAML(typ="safe", pure=False).load`', parse,
                    kind="floor", goal=LOAD_GOAL, profile=load),
            compare("same file, against composing YAML nodes only", ours,
                    'ruamel.yaml `YAML(typ="safe", pure=False).compose` (C parser, no construction)',
                    compose, kind="info"),
            Row(f"peak memory while loading the {n:,}-frame file", f"{peak:,.0f} B/frame",
                "the file's text", f"{len(text.encode()) / n:,.0f} B/frame", f"{peak / len(text.encode()) * n:.1f}× the text",
                f"< {PEAK_GOAL:,} B/frame", peak < PEAK_GOAL, "tracemalloc peak over one load_scene")]


def _check_format(n: int) -> None:
    """Refuse to time a loader that misreads an ``n``-frame file of this module's format."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "check.yaml"
        path.write_text(scene_text(n))
        tree = frametree.load_scene(path)
    if len(tree) != n:
        raise AssertionError(f"load_scene: expected {n} frames, got {len(tree)}")
