"""``python -m bench.wait`` runs end to end at a tiny size (no timing assertions: only that it reports)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # bench/ is a folder of the repository, not an installed package
    sys.path.insert(0, str(ROOT))

from bench import wait  # noqa: E402


def test_the_wait_bench_measures_every_kind_of_wait() -> None:
    results = wait.run(3)
    assert list(results) == ["mirror, sync", "mirror, asyncio", "HTTP wait="]
    assert all(len(values) == 3 for values in results.values())
