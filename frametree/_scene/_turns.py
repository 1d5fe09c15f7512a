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
Factors = list[tuple[np.ndarray, float]]

_BASIS = np.eye(3)
_AXES = {"x": 0, "y": 1, "z": 2}
_QUARTER = math.pi / 2
_HALF = math.pi - 1e-9  # a half turn, give or take rounding: the shorter way is not defined there


def _written(model: _Pose, degrees: bool) -> tuple[str, Factors] | None:
    """The angles a pose is written with: ``(kind, factors)``; ``("none", [])`` for no rotation;
    ``None`` for an orientation form (quaternion, matrix, dual quaternion)."""
    form = model.pose_form
    if form in ("identity", "translation"):
        return "none", []
    scale = math.pi / 180 if degrees else 1.0
    rot = model.rotation
    if form == "rotation:axis_angle":
        axis = np.asarray(rot.axis, dtype=float)
        norm = float(np.linalg.norm(axis))
        return ("axis", [(axis / norm, rot.angle * scale)]) if norm > 0 else None
    if form == "rotation:rpy":
        r, p, y = (v * scale for v in rot.rpy)
        return "rpy", [(_BASIS[2], y), (_BASIS[1], p), (_BASIS[0], r)]
    if form == "rotation:euler":
        turns = [(_BASIS[_AXES[c.lower()]], a * scale) for c, a in zip(rot.sequence, rot.euler)]
        return "euler:" + rot.sequence, turns[::-1] if rot.sequence.islower() else turns
    return None


def _quaternion(factors: Factors) -> np.ndarray:
    """The written rotation's quaternion, its sign as the angles give it (never canonicalised)."""
    out = np.array([1.0, 0.0, 0.0, 0.0])
    for axis, angle in factors:
        out = q.qmul(out, q.quat_from_axis_angle(axis, angle))
    return out


def _about_one_axis(a: tuple[str, Factors], b: tuple[str, Factors]) -> tuple[float, np.ndarray] | None:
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
        (ua, angle_a), (ub, angle_b) = fa[0], fb[0]
        if np.linalg.norm(np.cross(ua, ub)) > 1e-12:
            return None
        return (angle_b if float(ua @ ub) > 0 else -angle_b) - angle_a, ua
    changed = [k for k, ((_, x), (_, y)) in enumerate(zip(fa, fb)) if x != y]
    if len(changed) != 1:
        return None
    k = changed[0]
    after = q.qconj(_quaternion(fa[k + 1:]))  # the turn is B* R(e, Δ) B: about B* e
    axis = q.qmul(q.qmul(after, np.concatenate([[0.0], fa[k][0]])), q.qconj(after))[1:]
    return fb[k][1] - fa[k][1], axis


def _steps(sample0: np.ndarray, sample1: np.ndarray, angle: float, axis: np.ndarray, method: str,
           n: int) -> np.ndarray | None:
    """The ``n - 1`` samples ``(n - 1, 8)`` between two, at fractions ``j / n`` of a turn of
    ``angle`` about ``axis`` (the frame's own at ``sample0``); ``None`` when ``sclerp`` has no
    screw for it (whole turns while the translation moves across the axis)."""
    r0, t0, t1 = sample0[:4], q.dq_translation(sample0), q.dq_translation(sample1)
    s = np.arange(1, n) / n
    turns = q.quat_from_axis_angle(axis, s * angle)  # (n - 1, 4)
    r = q.qmul(r0, turns)
    if method == "linear":
        t = t0 + s[:, None] * (t1 - t0)
    else:  # the screw: a turn about the line through p along axis, and a slide along it
        d = q.quat_to_matrix(r0).T @ (t1 - t0)  # the next keyframe's origin, in the frame at this one
        along = float(d @ axis) * axis
        across = d - along
        if abs(math.sin(angle / 2)) < 1e-9:  # whole turns: only a turn in place (and a slide) ends there
            if np.linalg.norm(across) > 1e-9 * max(1.0, float(np.linalg.norm(d))):
                return None
            p = np.zeros(3)
        else:  # (I - R) p = across, p across the axis: I - R is invertible there
            whole = np.eye(3) - q.quat_to_matrix(q.quat_from_axis_angle(axis, angle))
            p = np.linalg.lstsq(whole, across, rcond=None)[0]
        moved = np.einsum("nij,j->ni", np.eye(3) - q.quat_to_matrix(turns), p) + s[:, None] * along
        t = t0 + moved @ q.quat_to_matrix(r0).T
    return q.dq_from_rt(q.canonical_sign(r), t)


def _apart(a: tuple[str, Factors] | None, b: tuple[str, Factors] | None, ra: np.ndarray,
           rb: np.ndarray) -> float | None:
    """The angle, as written, from one pose to the next when at least one is written with angles
    (``None`` if neither is); ``ra``, ``rb`` their quaternions as read (an orientation form's own,
    its sign as written). More than a half turn when the written quaternions point apart."""
    if (a is None or a[0] == "none") and (b is None or b[0] == "none"):
        return None
    qa = ra if a is None else _quaternion(a[1])
    qb = rb if b is None else _quaternion(b[1])
    return 2.0 * math.acos(max(-1.0, min(1.0, float(qa @ qb))))


def _degrees(angle: float, degrees: bool) -> str:
    return f"{math.degrees(angle):.6g} deg" if degrees else f"{angle:.6g} rad"


def long_turns(keyframes: Sequence[KeyframeModel], stamps: np.ndarray, samples: Transform, method: str,
               degrees: bool) -> tuple[np.ndarray, Transform, list[tuple[int, str]]]:
    """A moving frame's stamps and samples with intermediate samples where its keyframes turn
    a half turn or more about one axis, and the keyframes refused (``(index, message)``)."""
    if method == "step" or len(keyframes) < 2:
        return stamps, samples, []
    written = [_written(k, degrees) for k in keyframes]
    dq = samples._dq
    pieces_t: list[np.ndarray] = [stamps[:1]]
    pieces_dq: list[np.ndarray] = [dq[:1]]
    problems: list[tuple[int, str]] = []
    for k in range(len(keyframes) - 1):
        a, b = written[k], written[k + 1]
        turn = _about_one_axis(a, b) if a is not None and b is not None else None
        if turn is not None and abs(turn[0]) >= _HALF:
            angle, axis = turn
            n = max(2, math.ceil(abs(angle) / _QUARTER - 1e-9))
            between = _steps(dq[k], dq[k + 1], angle, axis, method, n)
            if between is None:
                problems.append((k + 1, f"a sclerp turn of {_degrees(angle, degrees)} (whole turns) from the "
                                 f"keyframe before, while the translation moves across the axis: no screw does "
                                 f"both; write interpolation: linear, or intermediate keyframes"))
                continue
            pieces_t.append(stamps[k] + np.arange(1, n) / n * (stamps[k + 1] - stamps[k]))
            pieces_dq.append(between)
        elif turn is None:
            apart = _apart(a, b, dq[k, :4], dq[k + 1, :4])
            if apart is not None and apart >= _HALF:
                short = 2.0 * math.acos(min(1.0, abs(float(dq[k, :4] @ dq[k + 1, :4]))))
                problems.append((k + 1, f"turns {_degrees(apart, degrees)} from the keyframe before as written, "
                                 f"but not about one axis, so the {method} interpolation would take the shorter "
                                 f"way ({_degrees(short, degrees)}); write the turn as axis/angle keyframes "
                                 f"about one axis, or add intermediate keyframes less than a half turn apart"))
        pieces_t.append(stamps[k + 1:k + 2])
        pieces_dq.append(dq[k + 1:k + 2])
    if problems or len(pieces_t) == len(keyframes):
        return stamps, samples, problems
    return np.concatenate(pieces_t), Transform._wrap(np.concatenate(pieces_dq)), []


def written_turn_problems(items: Sequence[_Pose], frames: Sequence[str], stamps: np.ndarray,
                          transforms: Transform, degrees: bool) -> list[tuple[int, str]]:
    """Samples (one list, any frames, any order) of one frame that, as written with angles,
    turn a half turn or more from the one before: ``(index, message)`` each.

    Samples are orientations, interpolated the shorter way, and nothing is added between
    them (a stream holds what it is sent), so these are refused.
    """
    order = sorted(range(len(items)), key=lambda i: (frames[i], stamps[i]))
    rotations = transforms._dq[:, :4]
    problems = []
    for before, i in zip(order, order[1:]):
        if frames[before] != frames[i]:
            continue
        a, b = _written(items[before], degrees), _written(items[i], degrees)
        apart = _apart(a, b, rotations[before], rotations[i])
        if apart is not None and apart >= _HALF:
            problems.append((i, f"turns {_degrees(apart, degrees)} as written from the sample of frame "
                             f"{frames[i]!r} before it (t={float(stamps[before])!r}); samples are orientations, "
                             "interpolated the shorter way: send samples less than a half turn apart"))
    return problems
