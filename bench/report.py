"""Rows of the results table and their Markdown rendering.

A row compares one frametree operation with a baseline. ``kind`` says how to read the
ratio: ``"faster"`` rows divide the baseline's time by frametree's (goal: at least so
many times faster); ``"floor"`` rows divide frametree's time by the baseline's (goal: at
most so many times the floor); ``"info"`` rows have no goal.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from .sizes import FULL, QUICK, Sizes
from .timing import Timing, format_seconds

__all__ = ["Row", "compare", "skipped", "render"]

_COLUMNS = ("what", "frametree", "baseline", "baseline time", "ratio", "goal", "verdict", "how timed")


@dataclass
class Row:
    """One line of the table, already formatted, plus what to profile if it misses."""

    what: str
    ours: str = ""
    baseline: str = ""
    baseline_time: str = ""
    ratio: str = ""
    goal: str = ""
    met: bool | None = None
    how: str = ""
    profile: Callable[[], object] | None = field(default=None, repr=False, compare=False)

    def cells(self) -> tuple[str, ...]:
        verdict = {True: "met", False: "**missed**", None: ""}[self.met]
        return (self.what, self.ours, self.baseline, self.baseline_time, self.ratio, self.goal,
                verdict, self.how)


def compare(what: str, ours: Timing, baseline: str, base: Timing, *, kind: str,
            goal: float | None = None, profile: Callable[[], object] | None = None) -> Row:
    """A row from two timings; ``kind`` is ``"faster"``, ``"floor"`` or ``"info"``."""
    if kind == "faster":
        value = base.best / ours.best
        ratio = f"{value:,.1f}× faster"
        met = None if goal is None else value >= goal
        goal_text = "" if goal is None else f"≥ {goal:g}× faster"
    elif kind in ("floor", "info"):
        value = ours.best / base.best
        ratio = f"{value:,.2f}× the baseline"
        met = None if goal is None else value <= goal
        goal_text = "" if goal is None else f"≤ {goal:g}×"
    else:
        raise ValueError(f"kind: expected 'faster', 'floor' or 'info', got {kind!r}")
    how = f"frametree {ours.describe()}; baseline {base.describe()}"
    return Row(what, format_seconds(ours.best), baseline, format_seconds(base.best), ratio,
               goal_text, met, how, profile)


def skipped(what: str, why: str, goal: str = "") -> Row:
    """A row that could not be measured in this run."""
    return Row(what, f"skipped: {why}", goal=goal)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"
    return [line(header), "| " + " | ".join("---" for _ in header) + " |", *map(line, rows)]


def render(header: Sequence[str], rows: Sequence[Row],
           extra_tables: Sequence[tuple[str, Sequence[str], Sequence[Sequence[str]]]] = ()) -> str:
    """The whole report: header lines, the main table, then any titled extra tables."""
    out = [*(f"{h}  " for h in header), "", *_table(_COLUMNS, [r.cells() for r in rows])]
    for title, columns, body in extra_tables:
        out += ["", title, "", *_table(columns, body)]
    return "\n".join(out) + "\n"


def section_main(module: str, doc: str | None, rows: Callable[[Sizes], Sequence[Row]], argv: list[str] | None, *,
                 quick: str = "the quick run's sizes") -> int:
    """``python -m bench.<module> [--quick]``: one section of ``python -m bench`` alone, as a table
    (``doc``: the module's docstring, whose first line describes it)."""
    from .machine import header_lines

    parser = argparse.ArgumentParser(prog=f"python -m bench.{module}", description=(doc or "").split("\n")[0])
    parser.add_argument("--quick", action="store_true", help=quick)
    args = parser.parse_args(argv)
    print(render(header_lines(), list(rows(QUICK if args.quick else FULL))), end="")
    return 0
