"""Run every section of the benchmark and assemble the report.

Sections run in a fixed order, each returning rows (the memory section also a
breakdown table). A section that fails becomes a row saying so, unless ``strict``.
"""

from __future__ import annotations

import importlib
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field

from . import batch, build, memory, query, reload, scene, single, startup
from .machine import header_lines
from .profiling import profile_text
from .report import Row, render, skipped
from .sizes import Sizes

__all__ = ["Results", "run"]

Table = tuple[str, list[str], list[list[str]]]


def _when_run(module: str) -> Callable[[Sizes], list[Row]]:
    """``bench.<module>.rows``, imported when run (``python -m bench.<module>`` must find it not yet imported)."""
    def rows(sizes: Sizes) -> list[Row]:
        return importlib.import_module(f".{module}", __package__).rows(sizes)
    return rows


_SECTIONS: tuple[tuple[str, Callable[[Sizes], object]], ...] = (
    ("startup", startup.rows),
    ("build", build.rows),
    ("one transform", single.rows),
    ("query", query.rows),
    ("poses", batch.rows),
    ("scene load", scene.rows),
    ("trajectory file load", _when_run("trajectory")),
    ("reload", reload.rows),
    ("moving frames", _when_run("temporal")),
    ("memory", memory.rows),
    ("live frames over the network", _when_run("stream")),
    ("service requests/s", _when_run("service_rps")),
    ("zenoh bus", _when_run("bus")),
    ("ROS bags", _when_run("bags")),
)


@dataclass
class Results:
    """What one run measured, and its Markdown report."""

    sizes: Sizes
    header: list[str]
    rows: list[Row] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    profiles: list[tuple[str, str]] = field(default_factory=list)
    seconds: float = 0.0

    def markdown(self) -> str:
        lines = [*self.header, f"Sizes: {self.sizes.name}; whole run {self.seconds:.0f} s. "
                 "Times are per operation (best repeat; queries and matmuls averaged over random "
                 "pairs). Query, batch and YAML-parse loops run with the garbage collector off, as "
                 "timeit does; frametree builds and loads with it on (`load_scene` pauses it itself)."]
        text = render(lines, self.rows, self.tables)
        for what, prof in self.profiles:
            text += f"\ncProfile of the frametree side of: {what}\n\n```\n{prof}\n```\n"
        return text


def _say(message: str, progress: bool) -> None:
    if progress:
        print(message, file=sys.stderr, flush=True)


def run(sizes: Sizes, *, strict: bool = False, profile: bool = False, progress: bool = False) -> Results:
    """Measure every section at ``sizes``.

    Parameters
    ----------
    strict : bool
        Let a failing section raise instead of turning into a row.
    profile : bool
        cProfile the frametree operation of every row that misses its goal.
    progress : bool
        Report each section on stderr as it starts.
    """
    start = time.perf_counter()
    results = Results(sizes, header_lines())
    for name, section in _SECTIONS:
        _say(f"[bench] {name} ...", progress)
        began = time.perf_counter()
        try:
            out = section(sizes)
        except Exception as exc:
            if strict:
                raise
            traceback.print_exc(file=sys.stderr)
            out = [skipped(f"{name} section", f"failed with {type(exc).__name__}: {exc}")]
        if isinstance(out, tuple):
            out, table = out
            results.tables.append(table)
        results.rows.extend(out)
        _say(f"[bench] {name} done in {time.perf_counter() - began:.1f} s", progress)
    if profile:
        for row in results.rows:
            if row.met is False and row.profile is not None:
                _say(f"[bench] profiling: {row.what}", progress)
                results.profiles.append((row.what, profile_text(row.profile, min_time=5 * sizes.min_time)))
    results.seconds = time.perf_counter() - start
    return results
