"""How big and how often: the full run (the issue's sizes), ``--quick``, and a tiny smoke size."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Sizes", "FULL", "QUICK", "TINY"]


@dataclass(frozen=True)
class Sizes:
    """Tree sizes and repeat counts for one run.

    ``small`` is the tree compared with pytransform3d (whose build is roughly quadratic),
    ``large`` the tree for queries, batch poses and bulk builds, ``scene`` the frames in
    the scene file, ``memory`` the tree whose bytes per frame are counted. ``pairs`` is
    how many random query pairs one timed loop walks through. Fast rows keep ``repeat``
    repeats of at least ``min_time`` seconds; slow ones (builds, loads) ``slow_repeat``
    single runs. ``samples`` is the samples per dynamic edge and ``times`` the times
    of one batched query in the moving-frame rows.
    """

    name: str
    small: int
    large: int
    scene: int
    memory: int
    pairs: int
    repeat: int
    slow_repeat: int
    min_time: float
    samples: int = 100_000
    times: int = 10_000


FULL = Sizes("full", small=500, large=100_000, scene=100_000, memory=1_000_000,
             pairs=4096, repeat=7, slow_repeat=3, min_time=0.2)
QUICK = Sizes("quick", small=150, large=20_000, scene=10_000, memory=100_000,
              pairs=1024, repeat=3, slow_repeat=2, min_time=0.05,
              samples=20_000, times=2_000)
TINY = Sizes("tiny", small=20, large=300, scene=100, memory=1_000,
             pairs=32, repeat=1, slow_repeat=1, min_time=0.0,
             samples=200, times=20)
