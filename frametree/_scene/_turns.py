"""Keyframes a half turn or more apart: honoured, or refused where they cannot be.

A moving frame's samples are orientations, and between two of them the tree turns the
shorter way (SLERP, ScLERP). A file's keyframes may say more than the orientations: the
*angles* they are written with (``axis``/``angle``, ``rpy``, ``euler``) say how far the
frame turns, ``angle: 0`` then ``angle: 270`` about one axis being three quarters of a
turn, not a quarter back. So, between consecutive keyframes (not for ``step``):

* when the written rotations differ by a turn about one fixed axis (two ``axis``/``angle``
  about one axis, or the same ``rpy``/``euler`` with one angle changed, or either of those
  beside a keyframe without a rotation) by a half turn or more, intermediate samples are
  added, at most a quarter turn apart and at equal steps of time, on the motion the
  interpolation makes of that turn (``linear``: the angle at a constant rate and the
  translation on the line; ``sclerp``: the screw that turns by that angle and ends at the
  next keyframe). The tree then turns the way the file says, and holds those samples (a
  save that rewrites the frame writes them, and they load back the same);
* when at least one of the two is written with angles and, as written, they are a half
  turn or more apart, but not about one axis, there is no one motion that says: the pair
  is refused, located, saying what the tree would do and how to write it;
* quaternions, matrices and dual quaternions are orientations only (``q`` and ``-q`` are
  one rotation): between two of them the shorter way is what they say.

Samples sent to a service (``written_turn_problems``) get no intermediate samples: a stream
holds what it is sent. Two samples of one frame in one list written with angles a half turn
or more apart are refused instead.

``sclerp`` across whole turns (a multiple of 360 degrees) while the translation moves
across the axis has no screw that does both: refused too. So is a turn of more than 1000
whole turns between two keyframes (``_MOST_TURN``): its samples would not fit in memory.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import _quaternion as q
from .._transform import Transform

if TYPE_CHECKING:
    from ._models import _Pose

__all__ = ["Written", "long_turns", "written_turn_problems"]

_AXES = {"x": 0, "y": 1, "z": 2}
_QUARTER = math.pi / 2
_HALF = math.pi - 1e-9  # a half turn, give or take rounding: the shorter way is not defined there
_MOST_TURN = 2000 * math.pi + 1e-6  # the longest turn between two keyframes honoured (4000 samples between)
_BASIS = np.eye(3)


@dataclass(frozen=True)
class Written:
    """How poses write their rotations, one row a pose (a keyframe, a sample).

    ``kinds``: ``"axis"``, ``"rpy"``, ``"euler:<sequence>"``, ``"none"`` (no rotation) or
    ``""`` (an orientation form: a quaternion, a matrix, a dual quaternion); ``numbers``
    ``(N, 3)``: the axis, or the three angles as written (``rpy``, ``euler``), else 0;
    ``angles`` ``(N,)``: the axis's angle, else 0. Angles in the file's unit.
    """

    kinds: list[str]
    numbers: np.ndarray
    angles: np.ndarray

    @classmethod
    def of(cls, items: Sequence[_Pose]) -> Written:
        """How validated poses (``_models``) write their rotations."""
        kinds: list[str] = []
        numbers: list[list[float]] = []
        angles: list[float] = []
        for m in items:
            rot = m.rotation
            row, angle = [0.0, 0.0, 0.0], 0.0
            if rot is None:
                kind = "none" if m.dual_quaternion is None and m.matrix is None else ""
            elif rot.angle is not None:
                kind, row, angle = "axis", rot.axis, rot.angle
            elif rot.rpy is not None:
                kind, row = "rpy", rot.rpy
            elif rot.euler is not None:
                kind, row = "euler:" + rot.sequence, rot.euler
            else:
                kind = ""
            kinds.append(kind)
            numbers.append(row)
            angles.append(angle)
        return cls(kinds, np.array(numbers, dtype=float).reshape(-1, 3), np.array(angles, dtype=float))

    @classmethod
    def uniform(cls, kind: str, numbers: np.ndarray, angles: np.ndarray | None = None) -> Written:
        """``len(numbers)`` poses all written in one ``kind`` (``numbers``: ``(N, 3)``, or ``(N, 0)``)."""
        n = len(numbers)
        rows = numbers if numbers.shape[1:] == (3,) else np.zeros((n, 3))
        return cls([kind] * n, rows, np.zeros(n) if angles is None else angles)

    @classmethod
    def concatenate(cls, parts: Sequence[Written]) -> Written:
        """The rows of ``parts``, in order."""
        return cls([k for p in parts for k in p.kinds], np.concatenate([np.zeros((0, 3)), *(p.numbers for p in parts)]),
                   np.concatenate([np.zeros(0), *(p.angles for p in parts)]))


def _sequence(kind: str) -> str:
    """The Euler sequence of an ``rpy`` or ``euler:<sequence>`` kind (``rpy``: extrinsic ``xyz``)."""
    return "xyz" if kind == "rpy" else kind[6:]


@dataclass(frozen=True)
class _Rows:
    """``Written`` as arrays, angles in radians: ``code`` -1 an orientation form, 0 none, 1 axis,
    2 and on one per Euler kind; ``unit`` ``(N, 3)`` the axis made unit; ``factors`` ``(N, 3)``
    the angles of the turns whose product, left to right, is the rotation (an axis: its one
    angle first); ``basis`` ``(N, 3)`` the axis (0, 1, 2 for x, y, z) of each factor."""

    code: np.ndarray
    unit: np.ndarray
    factors: np.ndarray
    basis: np.ndarray
    codes: dict[str, int]  # each kind's code

    @classmethod
    def of(cls, written: Written, degrees: bool) -> _Rows:
        scale = math.pi / 180 if degrees else 1.0
        n = len(written.kinds)
        codes = {"": -1, "none": 0, "axis": 1}
        for kind in dict.fromkeys(written.kinds):
            codes.setdefault(kind, len(codes) - 1)
        code = np.fromiter(map(codes.__getitem__, written.kinds), np.int64, n)
        unit = np.zeros((n, 3))
        factors = np.zeros((n, 3))
        basis = np.zeros((n, 3), dtype=np.int64)
        axis = np.flatnonzero(code == 1)
        rows = written.numbers[axis]
        norm = np.sqrt(np.sum(rows * rows, axis=1))
        code[axis[norm == 0]] = -1  # (refused when converted: no turn to speak of)
        unit[axis] = rows / np.where(norm == 0, 1.0, norm)[:, None]
        factors[axis, 0] = written.angles[axis] * scale
        for kind, c in codes.items():
            if c < 2:
                continue
            idx = np.flatnonzero(code == c)
            seq = _sequence(kind)
            order = [2, 1, 0] if seq.islower() else [0, 1, 2]  # extrinsic: the last written turns first
            factors[idx] = written.numbers[idx][:, order] * scale
            basis[idx] = [_AXES[seq[j].lower()] for j in order]
        return cls(code, unit, factors, basis, codes)


def _turns_between(rows: _Rows, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For pairs of rows ``a[i]``, ``b[i]``: whether the written turn from the first to the second
    is one about a fixed axis, its angle and that axis, in the frame's own coordinates at the
    first ``(P,)``, ``(P,)``, ``(P, 3)``.

    It is when both are written with angles (or one has no rotation: it turns by zero about
    the other's axes), in one kind: two axis/angle about one axis (either way along it), or
    one rpy/Euler sequence with exactly one angle changed, the axis then that factor's axis
    seen from the frame (``B* e B``, ``B`` the product of the factors after it).
    """
    ca, cb = rows.code[a], rows.code[b]
    kind = np.where(ca == 0, cb, ca)
    ok = (ca >= 0) & (cb >= 0) & (kind > 0) & (kind == np.where(cb == 0, ca, cb))
    turn = np.zeros(len(a))
    axis = np.zeros((len(a), 3))
    for pick, one in ((np.flatnonzero(ok & (kind == 1)), _axis_turns), (np.flatnonzero(ok & (kind >= 2)), _euler_turns)):
        if len(pick):
            ok[pick], turn[pick], axis[pick] = one(rows, a[pick], b[pick], ca[pick] == 0, cb[pick] == 0)
    return ok, turn, axis


def _axis_turns(rows: _Rows, a: np.ndarray, b: np.ndarray, none_a: np.ndarray, none_b: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_turns_between`` for pairs written as axis/angle (or one side with no rotation)."""
    ua = np.where(none_a[:, None], rows.unit[b], rows.unit[a])
    ub = np.where(none_b[:, None], rows.unit[a], rows.unit[b])
    fa = np.where(none_a, 0.0, rows.factors[a, 0])
    fb = np.where(none_b, 0.0, rows.factors[b, 0])
    cross = np.cross(ua, ub)
    parallel = np.sqrt(np.sum(cross * cross, axis=1)) <= 1e-12
    return parallel, np.where(np.sum(ua * ub, axis=1) > 0, fb, -fb) - fa, ua


def _euler_turns(rows: _Rows, a: np.ndarray, b: np.ndarray, none_a: np.ndarray, none_b: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_turns_between`` for pairs written as one rpy or Euler sequence (or one side with no
    rotation): exactly one angle changed."""
    fa = np.where(none_a[:, None], 0.0, rows.factors[a])
    fb = np.where(none_b[:, None], 0.0, rows.factors[b])
    changed = fa != fb
    k = np.argmax(changed, axis=1)
    pick = np.arange(len(a))
    basis = np.where(none_a[:, None], rows.basis[b], rows.basis[a])
    turns = [q.quat_from_axis_angle(_BASIS[basis[:, j]], fa[:, j]) for j in range(3)]
    after = np.stack([q.qmul(turns[1], turns[2]), turns[2], np.tile([1.0, 0.0, 0.0, 0.0], (len(a), 1))])[k, pick]
    e = np.concatenate([np.zeros((len(a), 1)), _BASIS[basis[pick, k]]], axis=1)
    seen = q.qmul(q.qmul(q.qconj(after), e), after)[:, 1:]
    return np.sum(changed, axis=1) == 1, fb[pick, k] - fa[pick, k], seen


def _steps(first: np.ndarray, second: np.ndarray, angle: np.ndarray, axis: np.ndarray, n: np.ndarray,
           screw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples between pairs of samples ``first``, ``second`` ``(P, 8)``: pair ``i`` gets
    ``n[i] - 1`` of them, at fractions ``j / n[i]`` of a turn of ``angle[i]`` about unit
    ``axis[i]`` (the frame's own at ``first[i]``), in pair order, ``(sum(n) - P, 8)``; with them,
    which pairs have no screw (``screw[i]``: sclerp) for their turn: whole turns while the
    translation moves across the axis.

    ``linear``: the angle at a constant rate, the translation on the line. ``sclerp``: the
    screw that turns by ``angle`` about a line along ``axis`` through ``p`` and slides along
    it, ending at ``second``; ``p`` solves ``(I - R) p = across``, which across the axis is
    ``p = (across + cot(angle / 2) axis x across) / 2``.
    """
    pair = np.repeat(np.arange(len(n)), n - 1)
    s = np.concatenate([np.arange(1, k) / k for k in n.tolist()])
    theta = s * angle[pair]
    w = axis[pair]
    r0, t0, t1 = first[:, :4], q.dq_translation(first), q.dq_translation(second)
    r = q.qmul(r0[pair], q.quat_from_axis_angle(w, theta))
    t = t0[pair] + s[:, None] * (t1 - t0)[pair]
    rotate = q.quat_to_matrix(r0)  # (P, 3, 3)
    d = np.einsum("pji,pj->pi", rotate, t1 - t0)  # the next origin, in the frame at the first
    along = np.sum(d * axis, axis=1, keepdims=True) * axis
    across = d - along
    half = 0.5 * angle
    whole = np.abs(np.sin(half)) < 1e-9  # whole turns: only a turn in place (and a slide) ends there
    stuck = screw & whole & (np.linalg.norm(across, axis=1) > 1e-9 * np.maximum(1.0, np.linalg.norm(d, axis=1)))
    cot = np.divide(np.cos(half), np.sin(half), out=np.zeros_like(half), where=~whole)
    p = 0.5 * (across + cot[:, None] * np.cross(axis, across))
    p_k = p[pair]
    moved = p_k - (np.cos(theta)[:, None] * p_k + np.sin(theta)[:, None] * np.cross(w, p_k)) + s[:, None] * along[pair]
    on_screw = screw[pair]
    t[on_screw] = t0[pair][on_screw] + np.einsum("nij,nj->ni", rotate[pair][on_screw], moved[on_screw])
    return q.dq_from_rt(q.canonical_sign(r), t), stuck


def _angle_between(qa: np.ndarray, qb: np.ndarray) -> float:
    """The turn from ``qa`` to ``qb`` as their signs give it, in ``[0, 2π]``: more than a half
    turn when they point apart."""
    return 2.0 * math.acos(max(-1.0, min(1.0, float(qa @ qb))))


def _degrees(angle: float, degrees: bool) -> str:
    return f"{math.degrees(angle):.6g} deg" if degrees else f"{angle:.6g} rad"


#: One moving frame for ``long_turns``: (how its keyframes are written, stamps, samples, interpolation).
Moving = tuple[Written, np.ndarray, Transform, str]


def long_turns(frames: Sequence[Moving], degrees: bool
               ) -> tuple[list[tuple[np.ndarray, Transform]], list[tuple[int, int, str]]]:
    """Each moving frame's stamps and samples, with intermediate samples where its keyframes
    turn a half turn or more about one axis (computed for all frames together); and the
    keyframes refused, ``(frame's place in frames, keyframe, message)``."""
    problems: list[tuple[int, int, str]] = []
    starts = np.cumsum([0, *(len(stamps) for _, stamps, _, _ in frames)]).tolist()
    written = Written.concatenate([w for w, _, _, _ in frames])
    arrays = _Rows.of(written, degrees)
    quats, angled = _written_rotations(written, [samples for _, _, samples, _ in frames], degrees, arrays)
    pairs = [np.arange(starts[f], starts[f + 1] - 1) for f, (_, _, _, method) in enumerate(frames)
             if method != "step" and starts[f + 1] - starts[f] >= 2 and angled[starts[f]:starts[f + 1]].any()]
    # (frames of orientations only, frametree's own saves among them, take the shorter way: no pairs)
    a = np.concatenate(pairs) if pairs else np.zeros(0, dtype=np.int64)
    b = a + 1
    frame_of = np.searchsorted(np.array(starts), a, side="right") - 1
    ok, turn, axis = _turns_between(arrays, a, b)
    apart = 2.0 * np.arccos(np.clip(np.einsum("ij,ij->i", quats[a], quats[b]), -1.0, 1.0))
    for i in np.flatnonzero(~ok & (angled[a] | angled[b]) & (apart >= _HALF)).tolist():
        f = int(frame_of[i])
        k = int(a[i]) - starts[f]
        method, dq = frames[f][3], frames[f][2]._dq
        short = 2.0 * math.acos(min(1.0, abs(float(dq[k, :4] @ dq[k + 1, :4]))))
        problems.append((f, k + 1, f"turns {_degrees(float(apart[i]), degrees)} from the keyframe before as "
                         f"written, but not about one axis, so the {method} interpolation would take "
                         f"the shorter way ({_degrees(short, degrees)}); write the turn as axis/angle "
                         "keyframes about one axis, or add intermediate keyframes less than a half "
                         "turn apart"))
    for i in np.flatnonzero(ok & ~(np.abs(turn) <= _MOST_TURN)).tolist():
        f = int(frame_of[i])
        problems.append((f, int(a[i]) - starts[f] + 1, f"turns {_degrees(float(turn[i]), degrees)} from the keyframe "
                         f"before, expected at most {_degrees(_MOST_TURN, degrees)} either way (1000 whole turns); "
                         "add intermediate keyframes"))
    long = np.flatnonzero(ok & (np.abs(turn) >= _HALF) & (np.abs(turn) <= _MOST_TURN))
    tasks = [(int(frame_of[i]), int(a[i]) - starts[int(frame_of[i])], float(turn[i]), axis[i],
              max(2, math.ceil(abs(float(turn[i])) / _QUARTER - 1e-9))) for i in long.tolist()]
    out = [(stamps, samples) for _, stamps, samples, _ in frames]
    if not tasks:
        return out, problems
    first = np.array([frames[f][2]._dq[k] for f, k, _, _, _ in tasks])
    second = np.array([frames[f][2]._dq[k + 1] for f, k, _, _, _ in tasks])
    n = np.array([task[4] for task in tasks])
    screw = np.array([frames[f][3] == "sclerp" for f, _, _, _, _ in tasks])
    between, stuck = _steps(first, second, np.array([task[2] for task in tasks]),
                            np.array([task[3] for task in tasks]), n, screw)
    for i in np.flatnonzero(stuck).tolist():
        f, k, angle = tasks[i][:3]
        problems.append((f, k + 1, f"a sclerp turn of {_degrees(angle, degrees)} (whole turns) from the keyframe "
                         "before, while the translation moves across the axis: no screw does both; write "
                         "interpolation: linear, or intermediate keyframes"))
    ends = np.cumsum(n - 1).tolist()
    by_frame: dict[int, list[tuple[int, np.ndarray]]] = {}
    for i, (f, k, _, _, _) in enumerate(tasks):
        by_frame.setdefault(f, []).append((k, np.arange(ends[i] - (n[i] - 1), ends[i])))
    for f, added in by_frame.items():
        stamps, samples = out[f]
        cuts = [0, *(k + 1 for k, _ in added), len(stamps)]
        pieces_t, pieces_dq = [], []
        for j, (lo, hi) in enumerate(zip(cuts, cuts[1:])):
            pieces_t.append(stamps[lo:hi])
            pieces_dq.append(samples._dq[lo:hi])
            if j < len(added):
                k, rows = added[j]
                pieces_t.append(stamps[k] + (rows - rows[0] + 1) / (len(rows) + 1) * (stamps[k + 1] - stamps[k]))
                pieces_dq.append(between[rows])
        out[f] = (np.concatenate(pieces_t), Transform._wrap(np.concatenate(pieces_dq)))
    return out, problems


def _written_rotations(written: Written, transforms: Sequence[Transform], degrees: bool,
                       rows: _Rows | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each pose's rotation as written ``(N, 4)``, its sign as the angles give it (an orientation
    form's own, as read from ``transforms``, stacks of them in order), and which are written with
    angles ``(N,)``: a kind at a time in numpy. (No rotation reads as the identity.) ``rows``:
    ``_Rows.of(written, degrees)``, if made already."""
    quats = np.concatenate([tf._dq[:, :4] for tf in transforms]) if transforms else np.zeros((0, 4))
    rows = _Rows.of(written, degrees) if rows is None else rows
    scale = math.pi / 180 if degrees else 1.0
    angled = rows.code >= 1
    axis = np.flatnonzero(rows.code == 1)
    if len(axis):
        quats[axis] = q.quat_from_axis_angle(rows.unit[axis], rows.factors[axis, 0])
    for kind, code in rows.codes.items():
        if code >= 2:
            idx = np.flatnonzero(rows.code == code)
            quats[idx] = q.quat_from_euler(_sequence(kind), written.numbers[idx] * scale)
    return quats, angled


def written_turn_problems(items: Sequence[_Pose], frames: Sequence[str], stamps: np.ndarray,
                          transforms: Transform, degrees: bool) -> list[tuple[int, str]]:
    """Samples (one list, any frames, any order) of one frame that, as written with angles,
    turn a half turn or more from the one before: ``(index, message)`` each.

    Samples are orientations, interpolated the shorter way, and nothing is added between
    them (a stream holds what it is sent), so these are refused.
    """
    quats, angled = _written_rotations(Written.of(items), [transforms], degrees)
    if not angled.any():
        return []
    codes: dict[str, int] = {}
    frame_codes = np.fromiter((codes.setdefault(f, len(codes)) for f in frames), np.int64, len(frames))
    order = np.lexsort((stamps, frame_codes))
    before, after = order[:-1], order[1:]
    dots = np.einsum("ij,ij->i", quats[before], quats[after])
    bad = np.flatnonzero((frame_codes[before] == frame_codes[after]) & (angled[before] | angled[after])
                         & (dots <= math.cos(_HALF / 2)))
    problems = []
    for k in bad.tolist():
        i, j = int(after[k]), int(before[k])
        apart = _angle_between(quats[j], quats[i])
        problems.append((i, f"turns {_degrees(apart, degrees)} as written from the sample of frame "
                         f"{frames[i]!r} before it (t={float(stamps[j])!r}); samples are orientations, "
                         "interpolated the shorter way: send samples less than a half turn apart"))
    return problems
