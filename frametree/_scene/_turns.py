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
across the axis has no screw that does both: refused too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .. import _quaternion as q
from .._transform import Transform
from ._models import KeyframeModel, _Pose

__all__ = ["long_turns", "written_turn_problems"]

#: (unit axis, angle in radians) factors whose product, left to right, is the written rotation.
Factors = list[tuple[tuple[float, float, float], float]]
#: How a pose is written: ``(kind, factors)``, kind ``"axis"``, ``"rpy"``, ``"euler:<seq>"`` or
#: ``"none"`` (no rotation); ``None`` for an orientation form (quaternion, matrix, dual quaternion).
Written = tuple[str, Factors] | None

_BASIS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_AXES = {"x": 0, "y": 1, "z": 2}
_QUARTER = math.pi / 2
_HALF = math.pi - 1e-9  # a half turn, give or take rounding: the shorter way is not defined there
_ONE = (1.0, 0.0, 0.0, 0.0)

# The written forms in scalar Python, not numpy: this runs for every keyframe of a frame written
# with angles, and numpy's per-call cost on 3- and 4-vectors is many times the arithmetic's.


def _written(model: _Pose, degrees: bool) -> Written:
    """The angles ``model``'s pose is written with (see ``Written``)."""
    rot = model.rotation
    if rot is None:
        return ("none", []) if model.dual_quaternion is None and model.matrix is None else None
    scale = math.pi / 180 if degrees else 1.0
    if rot.angle is not None:
        x, y, z = rot.axis
        norm = math.sqrt(x * x + y * y + z * z)
        return ("axis", [((x / norm, y / norm, z / norm), rot.angle * scale)]) if norm > 0 else None
    if rot.rpy is not None:
        r, p, y = (v * scale for v in rot.rpy)
        return "rpy", [(_BASIS[2], y), (_BASIS[1], p), (_BASIS[0], r)]
    if rot.euler is not None:
        turns = [(_BASIS[_AXES[c.lower()]], a * scale) for c, a in zip(rot.sequence, rot.euler)]
        return "euler:" + rot.sequence, turns[::-1] if rot.sequence.islower() else turns
    return None


def _turn(axis: tuple[float, float, float], angle: float) -> tuple[float, float, float, float]:
    half = 0.5 * angle
    s = math.sin(half)
    return math.cos(half), s * axis[0], s * axis[1], s * axis[2]


def _quaternion(factors: Factors) -> tuple[float, ...]:
    """The written rotation's quaternion, its sign as the angles give it (never canonicalised)."""
    out: tuple[float, ...] = _ONE
    for axis, angle in factors:
        out = q.qmul_scalar(out, _turn(axis, angle))
    return out


def _about_one_axis(a: tuple[str, Factors], b: tuple[str, Factors]
                    ) -> tuple[float, tuple[float, float, float]] | None:
    """``(angle, axis)``: the written turn from ``a`` to ``b`` when it is one about a fixed axis,
    the axis in the frame's own coordinates at ``a``; ``None`` when it is not."""
    (kind_a, fa), (kind_b, fb) = a, b
    if kind_a == "none" and kind_b == "none":
        return None
    if kind_a == "none":
        kind_a, fa = kind_b, [(axis, 0.0) for axis, _ in fb]
    elif kind_b == "none":
        kind_b, fb = kind_a, [(axis, 0.0) for axis, _ in fa]
    if kind_a != kind_b:
        return None
    if kind_a == "axis":
        ((ax, ay, az), angle_a), ((bx, by, bz), angle_b) = fa[0], fb[0]
        if math.hypot(ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx) > 1e-12:
            return None
        return (angle_b if ax * bx + ay * by + az * bz > 0 else -angle_b) - angle_a, fa[0][0]
    changed = [k for k, ((_, x), (_, y)) in enumerate(zip(fa, fb)) if x != y]
    if len(changed) != 1:
        return None
    k = changed[0]
    w, x, y, z = _quaternion(fa[k + 1:])  # the turn is B* R(e, Δ) B: about B* e B
    after = (w, -x, -y, -z)
    axis = q.qmul_scalar(q.qmul_scalar(after, (0.0, *fa[k][0])), (w, x, y, z))[1:]
    return fb[k][1] - fa[k][1], axis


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


#: One moving frame for ``long_turns``: (its keyframes, stamps, samples, interpolation).
Moving = tuple[Sequence[KeyframeModel], np.ndarray, Transform, str]


def long_turns(frames: Sequence[Moving], degrees: bool
               ) -> tuple[list[tuple[np.ndarray, Transform]], list[tuple[int, int, str]]]:
    """Each moving frame's stamps and samples, with intermediate samples where its keyframes
    turn a half turn or more about one axis (computed for all frames together); and the
    keyframes refused, ``(frame's place in frames, keyframe, message)``."""
    tasks: list[tuple[int, int, float, tuple[float, float, float], int]] = []  # (frame, k, angle, axis, n)
    problems: list[tuple[int, int, str]] = []
    starts = np.cumsum([0, *(len(keyframes) for keyframes, _, _, _ in frames)]).tolist()
    quats, angled = _written_rotations([k for keyframes, _, _, _ in frames for k in keyframes],
                                       [samples for _, _, samples, _ in frames], degrees)
    for f, (keyframes, _, samples, method) in enumerate(frames):
        first = starts[f]
        if method == "step" or len(keyframes) < 2 or not angled[first:starts[f + 1]].any():
            continue  # orientations only (frametree's own saves, among others): the shorter way
        written = [_written(k, degrees) for k in keyframes]
        for k, (a, b) in enumerate(zip(written, written[1:])):
            turn = _about_one_axis(a, b) if a is not None and b is not None else None
            if turn is not None and abs(turn[0]) >= _HALF:
                tasks.append((f, k, turn[0], turn[1], max(2, math.ceil(abs(turn[0]) / _QUARTER - 1e-9))))
            elif turn is None and (angled[first + k] or angled[first + k + 1]):
                apart = _angle_between(quats[first + k], quats[first + k + 1])
                if apart >= _HALF:
                    dq = samples._dq
                    short = 2.0 * math.acos(min(1.0, abs(float(dq[k, :4] @ dq[k + 1, :4]))))
                    problems.append((f, k + 1, f"turns {_degrees(apart, degrees)} from the keyframe before as "
                                     f"written, but not about one axis, so the {method} interpolation would take "
                                     f"the shorter way ({_degrees(short, degrees)}); write the turn as axis/angle "
                                     "keyframes about one axis, or add intermediate keyframes less than a half "
                                     "turn apart"))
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


def _written_rotations(items: Sequence[_Pose], transforms: Sequence[Transform], degrees: bool
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Each pose's rotation as written ``(N, 4)``, its sign as the angles give it (an orientation
    form's own, as read from ``transforms``, stacks of them in order), and which are written with
    angles ``(N,)``: a form at a time in numpy. (No rotation reads as the identity.)"""
    quats = np.concatenate([tf._dq[:, :4] for tf in transforms]) if transforms else np.zeros((0, 4))
    angled = np.zeros(len(items), dtype=bool)
    groups: dict[str, tuple[list[int], list[list[float]], list[float]]] = {}
    for i, m in enumerate(items):
        rot = m.rotation
        if rot is None:
            continue
        if rot.angle is not None:
            key, numbers, angle = "axis", rot.axis, rot.angle
        elif rot.rpy is not None:
            key, numbers, angle = "xyz", rot.rpy, 0.0  # R = Rz(y) Ry(p) Rx(r): extrinsic x, y, z
        elif rot.euler is not None:
            key, numbers, angle = rot.sequence, rot.euler, 0.0
        else:
            continue
        group = groups.setdefault(key, ([], [], []))
        group[0].append(i)
        group[1].append(numbers)
        group[2].append(angle)
    scale = math.pi / 180 if degrees else 1.0
    for key, (idx, numbers, angles) in groups.items():
        rows = np.array(numbers, dtype=float)
        if key == "axis":
            quats[idx] = q.quat_from_axis_angle(rows / np.linalg.norm(rows, axis=1, keepdims=True),
                                                np.array(angles) * scale)
        else:
            quats[idx] = q.quat_from_euler(key, rows * scale)
        angled[idx] = True
    return quats, angled


def written_turn_problems(items: Sequence[_Pose], frames: Sequence[str], stamps: np.ndarray,
                          transforms: Transform, degrees: bool) -> list[tuple[int, str]]:
    """Samples (one list, any frames, any order) of one frame that, as written with angles,
    turn a half turn or more from the one before: ``(index, message)`` each.

    Samples are orientations, interpolated the shorter way, and nothing is added between
    them (a stream holds what it is sent), so these are refused.
    """
    quats, angled = _written_rotations(items, [transforms], degrees)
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
