"""Queries at a time over paths with dynamic edges.

A frame's cached pose is kept in its anchor's frame (its nearest dynamic ancestor, or
its root). Between two frames, the dynamic edges that matter are those of the anchors
on either side below their common top; each is interpolated at the requested times
(all edges of one interpolation method in one vectorised call), then composed with the
cached static stretches between them, up each side::

    tf_p_x = E_k(t) W(p_{k-1}) ... W(p_1) E_1(t) W(x)

where ``E_j`` is dynamic edge ``j`` at time ``t``, ``p_j`` its parent, ``W`` a cached
pose in its anchor and ``p = p_k`` the parent of the side's top dynamic frame. The two
tops share an anchor, so ``tf_r_x = inv(tf_q_r) * tf_q_p * tf_p_x`` with ``tf_q_p``
a cached static query (skipped when ``p = q``, so a frame's pose in its own parent at
a sample's stamp is that sample, to the bit).

The composition is written once (``_along``, ``_between``) over an ``_Algebra``: at one
time every value is 8 plain floats and every product the generated scalar one (numpy's
per-call cost would be most of the query); at many times they are rows ``(8, N)``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .. import _quaternion as q
from .._errors import ExtrapolationError, FrameTreeError, NoPathError
from .._interpolate import interpolate_rows
from .._transform import Transform
from . import cache
from .common import _IDENTITY
from .history import seconds

if TYPE_CHECKING:
    from .store import FrameStore

__all__ = ["latest_time", "pose", "poses", "times_of"]

_TOGETHER = 4096  # edges x times up to which all edges are interpolated in one call
_CHUNK = 16384  # times taken through every edge at once: bounds the temporaries of a huge batch (smaller
# chunks were measured slower at 10^4 times: numpy's per-call cost outweighs the cache they save)


def times_of(at: Any, what: str = "at") -> tuple[np.ndarray, bool]:
    """``at`` (seconds: a number or a 1-D array) as a 1-D float array, and whether it was one number."""
    arr = seconds(at, what)
    return np.atleast_1d(arr), arr.ndim == 0


def _chain(tree: FrameStore, i: int) -> list[int]:
    """The dynamic frames whose edges lie between ``i`` and its root, nearest first."""
    anchor, parent, dynamic = tree._anchor, tree._parent, tree._dynamic
    chain = []
    a = anchor[i]
    while a in dynamic:
        chain.append(a)
        a = anchor[parent[a]]
    return chain


def _edges(tree: FrameStore, ids: list[int], r: int, names: list[str], ref: str) -> tuple[list[list[int]], list[int]]:
    """Each frame's chain (``r``'s last) cut at the common top, and the dynamic edges they hold."""
    root = tree._root
    for i, name in zip(ids, names):
        if root[i] != root[r]:
            raise NoPathError(name, ref, (tree._names[root[i]], tree._names[root[r]]))
    chains = [_chain(tree, i) for i in (*ids, r)]
    common, shortest = 0, min(map(len, chains))
    while common < shortest and len({c[-1 - common] for c in chains}) == 1:
        common += 1
    chains = [c[:len(c) - common] for c in chains]
    if len(chains) == 2:  # two paths up one tree share only their top, cut above: no edge twice
        return chains, chains[0] + chains[1]
    return chains, list(dict.fromkeys(d for c in chains for d in c))


_PATHS = 4096  # paths kept at most between two changes of the tree


def path_of(tree: FrameStore, i: int, r: int) -> tuple[list[list[int]], list[int]]:
    """``_edges`` of the one frame ``i`` against ``r``, kept until the tree next changes (a
    program asking for one pose at every message asks for the same few paths)."""
    if tree._paths_version != tree._version or len(tree._paths) >= _PATHS:
        tree._paths = {}
        tree._paths_version = tree._version
    found = tree._paths.get((i, r))
    if found is None:
        names = tree._names
        found = tree._paths[i, r] = _edges(tree, [i], r, [names[i]], names[r])
    return found


def _label(tree: FrameStore, d: int) -> tuple[str, str]:
    return tree._names[d], tree._names[tree._parent[d]]


def _latest(tree: FrameStore, edges: list[int]) -> float | None:
    """tf2's latest common time: the newest time every edge has data for (``None``: no edges).

    The newest time all edges have reached is the earliest of their last stamps; when an
    edge's data begins after it (beyond the extrapolation allowed), they share no time
    and, as in tf2, there is no answer: ``ExtrapolationError`` of kind "no overlap".
    """
    spans = []
    for d in edges:
        span = tree._dynamic[d].time_range()
        if span is None:
            raise ExtrapolationError(ExtrapolationError.NO_DATA, *_label(tree, d), None, None)
        spans.append(span)
    if not spans:
        return None
    latest = min(last for _, last in spans)
    start = max(range(len(spans)), key=lambda k: spans[k][0])
    if spans[start][0] - tree.extrapolation > latest:
        ranges = [(*_label(tree, d), span) for d, span in zip(edges, spans)]
        raise ExtrapolationError(ExtrapolationError.NO_OVERLAP, *ranges[start][:2], None, spans[start],
                                 ranges=ranges)
    return latest


def _evaluate(tree: FrameStore, edges: list[int], times: np.ndarray) -> dict[int, np.ndarray]:
    """Each dynamic edge at ``times`` (sorted, checked), as rows ``(8, N)``.

    Few times: one vectorised call per interpolation method for all edges together
    (numpy's per-call cost dominates); else one call per edge, right after its look-up.
    """
    dynamic = tree._dynamic
    if len(times) * len(edges) > _TOGETHER:
        return {d: dynamic[d].values(times) for d in edges}
    groups: dict[str, list[int]] = {}
    out = {}
    for d in edges:
        if dynamic[d].batched:
            groups.setdefault(dynamic[d].interpolation, []).append(d)
        else:  # a joint: its positions are interpolated, then made edges
            out[d] = dynamic[d].values(times)
    n = len(times)
    for method, group in groups.items():
        looked = [dynamic[d].rows(times) for d in group]
        values = interpolate_rows(np.concatenate([a for a, _, _ in looked], axis=1),
                                  np.concatenate([b for _, b, _ in looked], axis=1),
                                  np.concatenate([s for _, _, s in looked]), method)
        for k, d in enumerate(group):
            out[d] = values[:, k * n:(k + 1) * n]
    return out


class _Algebra(NamedTuple):
    """How ``_along`` and ``_between`` multiply, invert and read a cached pose."""

    mul: Callable[[Any, Any], Any]
    conj: Callable[[Any], Any]
    world: Callable[[FrameStore, int], Any]


def _along(tree: FrameStore, chain: list[int], x: int, values: dict[int, Any], alg: _Algebra) -> tuple[int, Any]:
    """``(p, tf_p_x)``: ``p`` the parent of the chain's top dynamic frame, ``x`` and ``None`` for no chain.

    ``tf_p_x`` is as ``values`` are: 8 floats at one time, rows (8, N) at many. A cached
    pose of an anchor (the identity) is not multiplied in.
    """
    if not chain:
        return x, None
    parent, anchor, mul, world = tree._parent, tree._anchor, alg.mul, alg.world
    acc = values[chain[0]]  # in chain[0]'s parent
    if anchor[x] != x:
        acc = mul(acc, world(tree, x))
    for below, d in zip(chain, chain[1:]):  # on to the next anchor up
        p = parent[below]
        if anchor[p] != p:
            acc = mul(world(tree, p), acc)
        acc = mul(values[d], acc)
    return parent[chain[-1]], acc


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a * b`` of single (8,) values or rows (8, N); a single exact identity times rows is the rows."""
    if a.ndim != b.ndim:
        single = a if a.ndim == 1 else b
        if single[0] == 1.0 and not single[1:].any():
            return b if a is single else a
        return q.dqmul_rows(a[:, None] if a is single else a, b[:, None] if b is single else b)
    return q.dqmul(a, b) if a.ndim == 1 else q.dqmul_rows(a, b)


def _conj(a: np.ndarray) -> np.ndarray:
    """The inverse of a single (8,) value or of rows (8, N)."""
    return q.dqconj(a) if a.ndim == 1 else a * _DQ_CONJ_ROWS


_DQ_CONJ_ROWS = q.dqconj(np.ones(8))[:, None]
_ROWS = _Algebra(_mul, _conj, cache.world_of)
_FLOATS = _Algebra(q.dqmul_scalar, q.dqconj_scalar, lambda tree, k: cache.world_of(tree, k).tolist())


def _between(tree: FrameStore, i: int, r: int, chain_i: list[int], chain_r: list[int],
             values: dict[int, Any], alg: _Algebra) -> Any:
    """``tf_r_i``: both sides up their chains, joined by the static stretch between their tops.

    8 floats with ``_FLOATS``; with ``_ROWS`` (8,) on a static path, else rows (8, N).
    """
    p_i, tf_pi_i = _along(tree, chain_i, i, values, alg)
    p_r, tf_pr_r = _along(tree, chain_r, r, values, alg)
    out = tf_pi_i
    if p_i != p_r:  # the tops share an anchor: a cached static pose joins them
        static = alg.mul(alg.conj(alg.world(tree, p_r)), alg.world(tree, p_i))
        out = static if out is None else alg.mul(static, out)
    if tf_pr_r is not None:
        out = alg.conj(tf_pr_r) if out is None else alg.mul(alg.conj(tf_pr_r), out)
    return _IDENTITY.copy() if out is None else out


def _asked(tree: FrameStore, edges: list[int], at: Any, what: str) -> float | np.ndarray | None:
    """The time ``at`` asks for as one float (not yet checked: ``value_at`` checks it edge by
    edge), or the array of many times, checked against every edge's data. ``None`` asks for
    the latest common time; ``None`` again on a static path."""
    if at is None:
        return _latest(tree, edges)
    if type(at) is float and at - at == 0.0:  # the hot case, a finite float (inf - inf is NaN): no numpy
        return at
    times, single = times_of(at, what)
    if single:
        return float(times[0])
    tolerance, dynamic = tree.extrapolation, tree._dynamic
    for d in edges:
        dynamic[d].check(times, tolerance, *_label(tree, d))
    return times


def _times(tree: FrameStore, edges: list[int], at: Any, what: str) -> tuple[np.ndarray | None, bool]:
    """The times ``at`` asks for as an array (``None`` on a static path asked for the latest
    time) and whether that is one time; checked against every edge's data."""
    asked = _asked(tree, edges, at, what)
    if not isinstance(asked, float):
        return asked, asked is None
    times = np.array([asked])
    tolerance, dynamic = tree.extrapolation, tree._dynamic
    for d in edges:
        dynamic[d].check(times, tolerance, *_label(tree, d))
    return times, True


def _once(tree: FrameStore, edges: list[int], t: float | None) -> dict[int, Any]:
    """Each edge's value at the one time ``t`` (checked), as 8 floats (none on a static path)."""
    if t is None:  # a static path asked for its latest time: no edges
        return {}
    dynamic, names, parent, tolerance = tree._dynamic, tree._names, tree._parent, tree.extrapolation
    return {d: dynamic[d].value_at(t, tolerance, names[d], names[parent[d]]) for d in edges}


def _stacked(tree: FrameStore, ids: list[int], r: int, chains: list[list[int]], edges: list[int],
             times: np.ndarray) -> list[np.ndarray]:
    """``tf_r_i`` rows ``(8, N)`` for each of ``ids`` at the N ``times``.

    The times are taken in sorted order (the samples' look-ups then walk memory forwards),
    ``_CHUNK`` at a time (the temporaries of one chunk stay bounded).
    """
    n = len(times)
    order = None
    if n > 1 and np.any(times[1:] < times[:-1]):
        order = np.argsort(times, kind="stable")
        times = times[order]
    outs = [np.empty((8, n)) for _ in ids]
    step = max(1, _CHUNK if n * len(edges) > _TOGETHER else n)
    for start in range(0, n, step):
        part = slice(start, start + step)
        values = _evaluate(tree, edges, times[part])
        for out, i, chain in zip(outs, ids, chains):
            got = _between(tree, i, r, chain, chains[-1], values, _ROWS)
            out[:, part] = got if got.ndim == 2 else got[:, None]
    if order is not None:
        for k, out in enumerate(outs):
            outs[k] = np.empty_like(out)
            outs[k][:, order] = out
    return outs


def _leg(tree: FrameStore, i: int, r: int, at: Any, what: str = "at") -> np.ndarray:
    """``tf_r_i`` at ``at``: (8,) for one time, (N, 8) for N."""
    chains, edges = path_of(tree, i, r)
    asked = _asked(tree, edges, at, what)
    if isinstance(asked, np.ndarray):
        return _stacked(tree, [i], r, chains, edges, asked)[0].T
    return np.array(_between(tree, i, r, chains[0], chains[1], _once(tree, edges, asked), _FLOATS))


def pose(tree: FrameStore, i: int, r: int, at: Any, source_at: Any, fixed: str | None) -> Transform:
    """``tf_r_i`` at ``at``; with ``fixed``, tf2's time travel (``i`` at ``source_at`` through ``fixed``)."""
    if fixed is None:
        if source_at is not None:
            raise FrameTreeError("source_at: a second time needs the frame taken as not moving; give fixed=")
        return Transform._wrap(_leg(tree, i, r, at))
    f = tree._id(fixed)
    tf_r_f = _leg(tree, f, r, at)
    tf_f_i = _leg(tree, i, f, at if source_at is None else source_at, "source_at")
    if tf_r_f.ndim == 2 and tf_f_i.ndim == 2 and len(tf_r_f) != len(tf_f_i):
        raise FrameTreeError(f"at and source_at: expected as many times in each (or one), "
                             f"got {len(tf_r_f)} and {len(tf_f_i)}")
    return Transform._wrap(q.dqmul(tf_r_f, tf_f_i))


def poses(tree: FrameStore, ids: list[int], names: list[str], r: int, ref: str,
          at: Any) -> Transform | list[Transform]:
    """``tf_r_x`` for every frame of ``ids``: a stack, at one time ``at`` (``None``: their
    latest common time); a list of stacks, one per frame, at an array of times."""
    chains, edges = _edges(tree, ids, r, names, ref)
    asked = _asked(tree, edges, at, "at")
    if isinstance(asked, np.ndarray):
        return [Transform._wrap(rows.T) for rows in _stacked(tree, ids, r, chains, edges, asked)]
    values = _once(tree, edges, asked)
    return Transform._wrap(np.array([_between(tree, i, r, chain, chains[-1], values, _FLOATS)
                                     for i, chain in zip(ids, chains)], dtype=float).reshape(-1, 8))


def latest_time(tree: FrameStore, i: int, r: int) -> float | None:
    """tf2's latest common time on the path from ``r`` to ``i``; ``None`` on a static path."""
    names = tree._names
    return _latest(tree, _edges(tree, [i], r, [names[i]], names[r])[1])
