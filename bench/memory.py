"""Memory of a large tree: bytes per frame, and which part of the tree holds them.

Runs in a fresh interpreter (``python -m bench.memory N`` prints JSON) so that the
RSS delta is not blurred by what earlier rows allocated. The tree is built with
``FrameTree.from_frames`` and queried once with ``poses`` so its caches exist. Three
measures:

* tracemalloc: bytes still allocated after the build (the headline number);
* RSS delta of the process across the same build (a cross-check; it also counts
  freed-but-kept pages);
* a breakdown: the deep size (``sys.getsizeof`` over everything reachable, each object
  counted once) of the tree's structure (children and metadata, ``_graph``; networkx is
  built only when ``tree.graph`` is asked for, and is not held), then of
  each remaining attribute of the tree (the name index, the numpy arrays, ...). The
  frame names' strings are counted on their own: the caller made them and shares them.
"""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import time
import tracemalloc
from array import array
from pathlib import Path
from types import BuiltinFunctionType, FunctionType, ModuleType

import numpy as np

from .report import Row
from .sizes import Sizes

__all__ = ["rows", "measure_memory"]

MEMORY_GOAL = 2048  # bytes per frame


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _deep_size(obj: object, seen: set[int]) -> int:
    """Bytes of ``obj`` and everything it reaches that ``seen`` does not hold yet."""
    total, stack = 0, [obj]
    while stack:
        o = stack.pop()
        if id(o) in seen or isinstance(o, (type, ModuleType, FunctionType, BuiltinFunctionType)):
            continue
        seen.add(id(o))
        total += sys.getsizeof(o)
        stack.extend(gc.get_referents(o))
        if isinstance(o, np.ndarray) and o.base is not None:  # a view: count what it views
            stack.append(o.base)
    return total


def _category(value: object) -> str:
    if isinstance(value, (np.ndarray, array)):
        return "numpy / int arrays"
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, np.ndarray) for v in value):
        return "numpy / int arrays"
    if isinstance(value, dict):
        return "name index (dict)"
    if isinstance(value, list):
        return "name list / free lists"
    return "other"


def measure_memory(n: int) -> dict:
    """Build an ``n``-frame random tree and measure it (see the module docstring)."""
    import frametree

    from .trees import random_tree

    tree = random_tree(n, seed=60)
    names, parents, edges = tree.names, tree.parent_names, tree.edges
    root = names[0]

    gc.collect()
    rss0 = _rss()
    start = time.perf_counter()
    ft = frametree.FrameTree.from_frames(names, parents, edges)
    build = time.perf_counter() - start
    ft.poses(None, relative_to=root)
    gc.collect()
    rss = _rss() - rss0

    seen: set[int] = set()
    parts = [{"part": "frame names (str, shared with the caller)", "category": "names",
              "bytes": sum(_deep_size(name, seen) for name in ft)}]
    structure = ft._graph
    graph_bytes = _deep_size(structure, seen)
    parts.append({"part": "structure (children lists, metadata; `_graph`)",
                  "category": "structure", "bytes": graph_bytes})
    for attr, value in sorted(vars(ft).items()):
        if attr == "_graph":
            continue
        size = _deep_size(value, seen)
        if size:
            parts.append({"part": f"`{attr}` ({type(value).__name__})", "category": _category(value),
                          "bytes": size})
    del ft, structure, seen
    gc.collect()

    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    ft = frametree.FrameTree.from_frames(names, parents, edges)
    ft.poses(None, relative_to=root)
    gc.collect()
    traced, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"frames": n, "build_seconds": build, "rss_bytes": rss, "traced_bytes": traced - before,
            "traced_peak_bytes": peak - before, "parts": parts}


def rows(sizes: Sizes) -> tuple[list[Row], tuple[str, list[str], list[list[str]]]]:
    """The memory row and the breakdown table, measured in a child interpreter."""
    n = sizes.memory
    repo = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(repo), os.environ.get("PYTHONPATH")]))}
    out = subprocess.run([sys.executable, "-m", "bench.memory", str(n)], cwd=repo, env=env,
                         capture_output=True, text=True, check=True)
    m = json.loads(out.stdout)
    per = m["traced_bytes"] / n
    row = Row(f"memory of a {n:,}-frame tree (`from_frames` + one `poses`)",
              f"{per:,.0f} B/frame (tracemalloc)", "RSS delta of the same build",
              f"{m['rss_bytes'] / n:,.0f} B/frame", "", f"< {MEMORY_GOAL:,} B/frame",
              per < MEMORY_GOAL,
              f"build {m['build_seconds']:.2f} s; tracemalloc peak {m['traced_peak_bytes'] / n:,.0f} B/frame; "
              "names' strings excluded (the caller's)")
    parts = sorted(m["parts"], key=lambda p: -p["bytes"])
    total = sum(p["bytes"] for p in parts)
    body = [[p["part"], p["category"], f"{p['bytes'] / 1e6:,.1f} MB", f"{p['bytes'] / n:,.0f}",
             f"{100 * p['bytes'] / total:.0f} %"] for p in parts]
    body.append(["total (deep size)", "", f"{total / 1e6:,.1f} MB", f"{total / n:,.0f}", "100 %"])
    table = (f"Memory breakdown, {n:,}-frame tree (deep `sys.getsizeof`, each object counted once):",
             ["part", "category", "bytes", "bytes / frame", "share"], body)
    return [row], table


if __name__ == "__main__":
    print(json.dumps(measure_memory(int(sys.argv[1]))))
