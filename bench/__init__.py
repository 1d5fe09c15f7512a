"""The frametree benchmark: ``python -m bench`` (``--quick`` for a smoke run).

In one run, on one machine, it times frametree against pytransform3d's
``TransformManager(check=False)`` and against the numpy floor (4×4 matmuls), and
prints a Markdown table of absolute times and ratios against the goals of the
speed-and-scale issue. Modules, one per thing measured:

``build``   building trees (vs pytransform3d, with prepared transforms and constructing
          them from translations and quaternions; ``add_frame`` vs ``from_frames``)
``single``  one transform at a time (construct, compose, invert, apply, as_matrix) vs one matmul
``query``   single ``pose`` queries on random pairs, also right after edits
``batch``   ``poses`` of every frame vs N batched matmuls
``scene``   ``load_scene`` vs the YAML parse alone
``trajectory``  ``load_scene`` of moving frames' keyframes vs the YAML parse alone
``memory``  bytes per frame of a large tree and what holds them

and the shared parts: ``trees`` (random trees for both libraries), ``timing``,
``report``, ``machine``, ``sizes``, ``profiling``, ``run``.
"""

from .run import Results, run
from .sizes import FULL, QUICK, TINY, Sizes

__all__ = ["run", "Results", "Sizes", "FULL", "QUICK", "TINY"]
