"""Loading a trajectory file: ``frametree.load_scene`` of moving frames' keyframes against
the YAML parse alone.

Two shapes of file, each a world root, a static base and moving frames below it: 20
moving frames of ``sizes.samples / 20`` keyframes each, and one moving frame of
``sizes.samples`` keyframes. The keyframes are flow mappings in a block sequence, half
of the frames as the docs write them (``- {t: 0.01, translation: [...], rotation:
{axis: [0, 0, 1], angle: 12.5}}``, a turntable that turns on past a whole turn) and
half as ``save_scene`` writes them (``translation`` and ``rotation: {wxyz: [...]}``,
``interpolation: sclerp``). The baseline parses the very same text with ruamel.yaml's
C loader, ``YAML(typ="safe", pure=False).load``, in the same run (see ``scene``).
"""

from __future__ import annotations

import sys
import tempfile
import tracemalloc
from pathlib import Path

import numpy as np

import frametree

from .report import Row, compare, section_main, skipped
from .sizes import Sizes
from .timing import measure

__all__ = ["rows", "trajectory_text", "LOAD_GOAL", "SECONDS_GOAL", "PEAK_GOAL"]

LOAD_GOAL = 0.05  # times ruamel's C-based safe load of the same text
SECONDS_GOAL = 1.0  # at most, for the one frame of sizes.samples keyframes
PEAK_GOAL = 1024  # bytes per keyframe of peak memory while loading
_MOVING = 20  # moving frames of the first shape


def _numbers(values: np.ndarray, digits: int) -> str:
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values.tolist()) + "]"


def trajectory_text(frames: int, keyframes: int, seed: int = 60) -> str:
    """A version-1 scene file of ``frames`` moving frames of ``keyframes`` keyframes each."""
    rng = np.random.default_rng(seed)
    lines = [f"# {frames} moving frames of {keyframes} keyframes, written by bench/trajectory.py",
             "frametree: 1", "units: {angle: deg, length: m}", "frames:", "  world: {}",
             "  base:", "    parent: world", "    translation: [0.0, 0.0, 0.5]"]
    t = np.round(np.arange(keyframes) * 0.01, 2).tolist()
    for f in range(frames):
        path = np.cumsum(rng.normal(scale=0.01, size=(keyframes, 3)), axis=0)
        lines += [f"  mover{f}:", "    parent: base"]
        if f % 2 == 0:  # as the docs write them: a turntable, axis/angle in degrees
            angles = np.cumsum(rng.uniform(0.0, 2.0, size=keyframes))
            lines.append("    keyframes:")
            lines += [f"      - {{t: {t[k]:.2f}, translation: {_numbers(path[k], 4)}, "
                      f"rotation: {{axis: [0, 0, 1], angle: {angles[k]:.3f}}}}}" for k in range(keyframes)]
        else:  # as save_scene writes them: unit quaternions, a smooth random walk
            q = np.array([1.0, 0.0, 0.0, 0.0]) + np.cumsum(rng.normal(scale=0.002, size=(keyframes, 4)), axis=0)
            q /= np.linalg.norm(q, axis=1, keepdims=True)
            lines += ["    interpolation: sclerp", "    keyframes:"]
            lines += [f"      - {{t: {t[k]!r}, translation: {p!r}, rotation: {{wxyz: {r!r}}}}}"
                      for k, (p, r) in enumerate(zip(path.tolist(), q.tolist()))]
    return "\n".join(lines) + "\n"


def rows(sizes: Sizes) -> list[Row]:
    """The trajectory-file rows: ``_MOVING`` frames × ``sizes.samples / _MOVING`` keyframes
    and 1 × ``sizes.samples``, each against ruamel's safe load, and the peak memory."""
    total = sizes.samples
    return [*_rows_at(_MOVING, total // _MOVING, sizes), *_rows_at(1, total, sizes)]


def _rows_at(frames: int, keyframes: int, sizes: Sizes) -> list[Row]:
    n = frames * keyframes
    what = f"load a trajectory file of {frames} × {keyframes:,} keyframes (`load_scene`)"
    load_scene = getattr(frametree, "load_scene", None)
    if load_scene is None:
        return [skipped(what, "load_scene unavailable", f"≤ {LOAD_GOAL:g}×")]
    from ruamel.yaml import YAML

    text = trajectory_text(frames, keyframes)
    tmp = tempfile.TemporaryDirectory()  # removed when the last closure below is dropped
    path = Path(tmp.name) / "trajectory.yaml"
    path.write_text(text)

    def load() -> frametree.FrameTree:
        tmp.name  # keeps the directory alive for as long as this function is
        return load_scene(path)

    tree = load()
    if len(tree.samples(f"mover{frames - 1}")[0]) < keyframes:  # refuse to time a loader that misreads it
        raise AssertionError(f"load_scene: expected {keyframes} samples of mover{frames - 1}")
    ours = measure(load, repeat=sizes.slow_repeat, number=1, collect=True)
    yaml = YAML(typ="safe", pure=False)
    parse = measure(lambda: yaml.load(text), repeat=sizes.slow_repeat, number=1)  # (gc off: its best case)
    what = f"{what}, {len(text.encode()) / 1e6:.1f} MB"
    tracemalloc.start()
    load()
    peak = tracemalloc.get_traced_memory()[1] / n
    tracemalloc.stop()
    out = [compare(what, ours, 'ruamel.yaml `YAML(typ="safe", pure=False).load`', parse,
                   kind="floor", goal=LOAD_GOAL, profile=load)]
    if frames == 1:
        out.append(Row(f"same file, absolute time for {keyframes:,} keyframes", f"{ours.best:.3f} s", "", "", "",
                       f"< {SECONDS_GOAL:g} s", ours.best < SECONDS_GOAL, ours.describe()))
    out.append(Row(f"peak memory while loading the {frames} × {keyframes:,} file", f"{peak:,.0f} B/keyframe",
                   "the file's text", f"{len(text.encode()) / n:,.0f} B/keyframe",
                   f"{peak / len(text.encode()) * n:.1f}× the text", f"< {PEAK_GOAL:,} B/keyframe",
                   peak < PEAK_GOAL, "tracemalloc peak over one load_scene"))
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m bench.trajectory [--quick]``: this section alone, as a table."""
    return section_main("trajectory", __doc__, rows, argv)


if __name__ == "__main__":
    sys.exit(main())
