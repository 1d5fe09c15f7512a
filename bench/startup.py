"""Starting the CLI: ``frametree where`` on the seed file against ``python -c "import numpy"``.

Both run as fresh processes of the same interpreter, interleaved, best of several, with
``OPENBLAS_CORETYPE`` and ``OPENBLAS_L2_SIZE`` unset for both (they slow numpy's import),
and ``PYTHONDONTWRITEBYTECODE`` too: numpy's bytecode was written when it was installed,
and frametree's is written by the warm-up run, as on any machine that has run it once
(with it set, every run would compile frametree's sources again, about 40 ms).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from .report import Row, compare
from .sizes import Sizes
from .timing import Timing

__all__ = ["rows", "STARTUP_GOAL"]

STARTUP_GOAL = 2.0  # times `python -c "import numpy"`
_SEED = Path(__file__).resolve().parent.parent / "scenes" / "prop_in_container.yaml"


def _best(commands: list[list[str]], repeat: int) -> list[Timing]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "PYTHONDONTWRITEBYTECODE")}
    times: list[list[float]] = [[] for _ in commands]
    for _ in range(repeat):
        for i, command in enumerate(commands):
            start = time.perf_counter()
            subprocess.run(command, env=env, stdout=subprocess.DEVNULL, check=True)
            times[i].append(time.perf_counter() - start)
    return [Timing(min(t), sorted(t)[len(t) // 2], repeat, 1) for t in times]


def rows(sizes: Sizes) -> list[Row]:
    """The startup row."""
    where = [sys.executable, "-m", "frametree", "where", "prop", "--in", "scene", "--scene", str(_SEED)]
    numpy = [sys.executable, "-c", "import numpy"]
    _best([where, numpy], 1)  # warm the file cache and the bytecode
    ours, base = _best([where, numpy], max(5, 3 * sizes.repeat))
    return [compare("`frametree where` on the seed file (a fresh process)", ours,
                    '`python -c "import numpy"`', base, kind="floor", goal=STARTUP_GOAL)]
