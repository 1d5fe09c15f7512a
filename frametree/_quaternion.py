"""Raw quaternion and dual-quaternion arithmetic on numpy arrays.

Everything here works on plain arrays whose last axis holds the components, so one
function serves one value (shape ``(4,)`` or ``(8,)``) and stacks (``(..., 4)``,
``(..., 8)``) alike. Nothing here validates: ``Transform`` does that once, at the
boundary. Conventions (see docs/conventions.md):

* quaternions are Hamilton, scalar first: ``(w, x, y, z)``; i² = j² = k² = ijk = −1;
* rotations are active: ``v' = r v r*``;
* a dual quaternion is ``σ = r + ε d`` stored as ``(r_w, r_x, r_y, r_z, d_w, d_x, d_y, d_z)``
  with ``d = ½ t r`` and ``t = 2 d r*``.

The Hamilton product is written down once, as a table of ``(out, left, right, sign)``
terms; the dual-quaternion product is derived from it, and both are evaluated either as
straight-line Python generated from the table (single values, where numpy's per-call
overhead dominates) or component-wise over contiguous rows (stacks, where arithmetic
dominates), adding the terms in the same order, so both give the same bits.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

# Hamilton product a*b: out[i] += sign * a[j] * b[k].
_HAMILTON = (
    (0, 0, 0, 1), (0, 1, 1, -1), (0, 2, 2, -1), (0, 3, 3, -1),
    (1, 0, 1, 1), (1, 1, 0, 1), (1, 2, 3, 1), (1, 3, 2, -1),
    (2, 0, 2, 1), (2, 1, 3, -1), (2, 2, 0, 1), (2, 3, 1, 1),
    (3, 0, 3, 1), (3, 1, 2, 1), (3, 2, 1, -1), (3, 3, 0, 1),
)
# (a_r + ε a_d)(b_r + ε b_d) = a_r b_r + ε (a_r b_d + a_d b_r), since ε² = 0.
_DUAL = (
    _HAMILTON
    + tuple((i + 4, j, k + 4, s) for i, j, k, s in _HAMILTON)
    + tuple((i + 4, j + 4, k, s) for i, j, k, s in _HAMILTON)
)

# a* b with a conjugated in the product: the terms of a's vector parts change sign.
_DUAL_CONJ_FIRST = tuple((i, j, k, s if j in (0, 4) else -s) for i, j, k, s in _DUAL)
_HAMILTON_CONJ_FIRST = tuple((i, j, k, s if j == 0 else -s) for i, j, k, s in _HAMILTON)


def _scalar_product(name: str, terms: tuple[tuple[int, int, int, int], ...], n: int):
    """The product of ``terms`` as straight-line Python on float sequences, generated from the table.

    For one value, numpy's per-call overhead costs more than the 64 multiplications, so
    single transforms use this. The terms are summed in table order, which is the order
    the stacked path of ``_product`` adds them in: both give the same bits.
    """
    def side(letter: str, index: int) -> str:
        return f"{letter}{index}"
    lines = []
    for out in range(n):
        expr = ""
        for i, j, k, s in terms:
            if i == out:
                term = f"{side('a', j)} * {side('b', k)}"
                expr = (("-" if s < 0 else "") + term) if not expr else f"{expr} {'+' if s > 0 else '-'} {term}"
        lines.append(expr)
    src = (f"def {name}(a, b):\n"
           f"    {', '.join(side('a', i) for i in range(n))}, = a\n"
           f"    {', '.join(side('b', i) for i in range(n))}, = b\n"
           f"    return ({', '.join(lines)},)\n")
    scope: dict[str, object] = {}
    exec(compile(src, f"<frametree generated {name}>", "exec"), scope)  # noqa: S102 - source built above
    fn = scope[name]
    fn.__doc__ = f"The table's product of two {n}-sequences of floats, as a tuple (single values)."
    return fn


qmul_scalar = _scalar_product("qmul_scalar", _HAMILTON, 4)
qmul_conj_first_scalar = _scalar_product("qmul_conj_first_scalar", _HAMILTON_CONJ_FIRST, 4)
dqmul_scalar = _scalar_product("dqmul_scalar", _DUAL, 8)


def dqconj_scalar(dq) -> tuple[float, ...]:
    """``σ*`` of one dual quaternion given as 8 floats (``dqconj``'s, as a tuple)."""
    w, x, y, z, dw, dx, dy, dz = dq
    return (w, -x, -y, -z, dw, -dx, -dy, -dz)


class _Ops(NamedTuple):
    """The elementary functions a formula written once for floats and arrays alike calls."""

    sqrt: Any
    atan2: Any
    sin: Any
    cos: Any
    where: Any


def _pick(condition: bool, yes: float, no: float) -> float:
    return yes if condition else no


#: The elementary functions for arrays and for floats.
ARRAYS = _Ops(np.sqrt, np.arctan2, np.sin, np.cos, np.where)
FLOATS = _Ops(math.sqrt, math.atan2, math.sin, math.cos, _pick)


_Q_CONJ = np.array([1.0, -1.0, -1.0, -1.0])
_DQ_CONJ = np.array([1.0, -1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0])


def _rows_product(terms, rows_a: np.ndarray, rows_b: np.ndarray, n: int) -> np.ndarray:
    """The product of ``terms`` on component-first rows ``(n, ...)``, broadcasting the rest."""
    out = np.empty((n,) + np.broadcast_shapes(rows_a.shape[1:], rows_b.shape[1:]))
    scratch = np.empty(out.shape[1:])
    xs, ys, outs = list(rows_a), list(rows_b), list(out)  # each row's view made once
    started = [False] * n
    multiply, add, subtract = np.multiply, np.add, np.subtract
    for i, j, k, s in terms:
        o = outs[i]
        if not started[i]:  # the first term is written, not added to zeros: no -0.0 lost
            started[i] = True
            multiply(xs[j], ys[k], out=o)
            if s < 0:
                np.negative(o, out=o)
            continue
        multiply(xs[j], ys[k], out=scratch)
        (add if s > 0 else subtract)(o, scratch, out=o)
    return out


def _product(terms, scalar, a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    if a.ndim == 1 and b.ndim == 1:
        return np.array(scalar(a.tolist(), b.tolist()))
    # component-first rows; free for a stack that is a view of rows (as products return)
    rows_a = np.ascontiguousarray(np.moveaxis(a, -1, 0))
    rows_b = np.ascontiguousarray(np.moveaxis(b, -1, 0))
    return np.moveaxis(_rows_product(terms, rows_a, rows_b, n), 0, -1)


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (..., 4)."""
    return _product(_HAMILTON, qmul_scalar, a, b, 4)


def qconj(q: np.ndarray) -> np.ndarray:
    """Quaternion conjugate ``q*`` (the inverse of a unit quaternion)."""
    return q * _Q_CONJ


def dqmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dual-quaternion product ``a * b`` of (..., 8) arrays."""
    return _product(_DUAL, dqmul_scalar, a, b, 8)


def dqmul_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dual-quaternion product ``a * b`` of component-first rows ``(8, ...)``."""
    return _rows_product(_DUAL, a, b, 8)


def dqmul_conj_first(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a* b``: ``inv(a) * b`` for unit dual quaternions."""
    return dqmul(dqconj(a), b)


def dqconj(dq: np.ndarray) -> np.ndarray:
    """Quaternion conjugate ``σ* = r* + ε d*``: the inverse of a unit dual quaternion."""
    return dq * _DQ_CONJ


def dq_from_rt(r: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``σ = r + ε ½ (0, t) r`` for unit quaternions ``r`` (..., 4) and translations (..., 3)."""
    r, t = np.broadcast_arrays(r, np.concatenate([np.zeros(t.shape[:-1] + (1,)), t], axis=-1))
    return np.concatenate([r, 0.5 * qmul(t, r)], axis=-1)


def dq_translation(dq: np.ndarray) -> np.ndarray:
    """Translation ``t = 2 d r*`` (vector part) of unit dual quaternions (..., 8)."""
    return 2.0 * qmul(dq[..., 4:], qconj(dq[..., :4]))[..., 1:]


def dq_normalize(dq: np.ndarray) -> np.ndarray:
    """Nearest unit dual quaternion: ``r = a/‖a‖``, ``d = b/‖a‖ − r (r·b)/‖a‖``.

    This keeps the translation ``2 d r*`` and restores ``r · d = 0``. The caller
    guarantees ``‖a‖ > 0``.
    """
    a, b = dq[..., :4], dq[..., 4:]
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    r = a / norm
    d = b / norm - r * (np.sum(r * b, axis=-1, keepdims=True) / norm)
    return np.concatenate([r, d], axis=-1)


def _matrix_entries(w, x, y, z):
    """The nine entries of the rotation matrix of ``(w, x, y, z)``, row by row.

    Written once for floats and arrays alike: single values and stacks share it.
    """
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return (
        1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
        2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
        2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    m = np.stack(_matrix_entries(*np.moveaxis(q, -1, 0)), axis=-1)
    return m.reshape(q.shape[:-1] + (3, 3))


def quat_to_matrix_scalar(q) -> tuple[float, ...]:
    """The nine entries, row by row, of the rotation matrix of one unit quaternion, the first
    four floats of ``q`` (a quaternion or a whole dual quaternion)."""
    return _matrix_entries(q[0], q[1], q[2], q[3])


# The two products below are ``qmul_scalar`` written out for their fixed inputs (a zero, a
# conjugate): the same terms in the table's order, so the same bits as the stacked path,
# without building the operand tuples nor the part that is thrown away.
def dq_translation_scalar(dq) -> tuple[float, float, float]:
    """``t = 2 d r*`` of one unit dual quaternion given as 8 floats."""
    w, x, y, z, dw, dx, dy, dz = dq
    return (2.0 * (dw * -x + dx * w + dy * -z - dz * -y),
            2.0 * (dw * -y - dx * -z + dy * w + dz * -x),
            2.0 * (dw * -z + dx * -y - dy * -x + dz * w))


def dq_from_rt_scalar(r, t) -> tuple[float, ...]:
    """``σ = r + ε ½ (0, t) r`` for one unit quaternion and translation given as floats."""
    w, x, y, z = r
    tx, ty, tz = t
    return (w, x, y, z, 0.5 * (0.0 * w - tx * x - ty * y - tz * z), 0.5 * (0.0 * x + tx * w + ty * z - tz * y),
            0.5 * (0.0 * y - tx * z + ty * w + tz * x), 0.5 * (0.0 * z + tx * y - ty * x + tz * w))


def quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation matrices (..., 3, 3), w >= 0.

    Picks the largest of ``w, x, y, z`` to divide by, which keeps the result accurate
    near 180° turns (Shepperd's method).
    """
    m = np.asarray(m, dtype=float)
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2], np.trace(m, axis1=1, axis2=2)], axis=-1)
    choice = np.argmax(diag, axis=-1)
    q = np.empty((m.shape[0], 4))  # x, y, z, w here; reordered at the end
    is_w = choice == 3
    if np.any(is_w):
        mw = m[is_w]
        q[is_w, 0] = mw[:, 2, 1] - mw[:, 1, 2]
        q[is_w, 1] = mw[:, 0, 2] - mw[:, 2, 0]
        q[is_w, 2] = mw[:, 1, 0] - mw[:, 0, 1]
        q[is_w, 3] = 1 + diag[is_w, 3]
    for i in range(3):
        sel = choice == i
        if not np.any(sel):
            continue
        j, k = (i + 1) % 3, (i + 2) % 3
        ms = m[sel]
        q[sel, i] = 1 - diag[sel, 3] + 2 * ms[:, i, i]
        q[sel, j] = ms[:, j, i] + ms[:, i, j]
        q[sel, k] = ms[:, k, i] + ms[:, i, k]
        q[sel, 3] = ms[:, k, j] - ms[:, j, k]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    wxyz = canonical_sign(q[:, [3, 0, 1, 2]])
    return wxyz.reshape(shape + (4,))


def canonical_sign(q: np.ndarray) -> np.ndarray:
    """``q`` or ``−q``, whichever has w > 0 (or, when w = 0, the first non-zero of x, y, z > 0)."""
    q = np.asarray(q, dtype=float)
    flat = q.reshape(-1, 4)
    lead = np.where(flat[:, 0] != 0, flat[:, 0],
                    np.where(flat[:, 1] != 0, flat[:, 1],
                             np.where(flat[:, 2] != 0, flat[:, 2], flat[:, 3])))
    return (flat * np.where(lead < 0, -1.0, 1.0)[:, None]).reshape(q.shape)


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Unit quaternions for turns of ``angle`` radians about unit ``axis`` (..., 3)."""
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Rotation vectors ``θ l`` (θ in [0, π]) of unit quaternions (..., 4)."""
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 0])
    # θ / sin(θ/2), with its limit 2 + θ²/12 near zero
    small = s < 1e-8
    scale = np.where(small, 2.0 + angle**2 / 12.0, angle / np.where(small, 1.0, s))
    return v * scale[..., None]


def quat_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternions of rotation vectors ``θ l`` (..., 3)."""
    angle = np.linalg.norm(rotvec, axis=-1)
    small = angle < 1e-8
    # sin(θ/2) / θ, with its limit 1/2 − θ²/48 near zero
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(0.5 * angle) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(0.5 * angle)[..., None], rotvec * scale[..., None]], axis=-1)


_AXES = {"x": 0, "y": 1, "z": 2}


def quat_from_euler(seq: str, angles: np.ndarray) -> np.ndarray:
    """Unit quaternions of Euler angles (..., 3) in radians, scipy's letter convention.

    Lowercase ``seq`` (e.g. ``"xyz"``) turns about fixed axes in the order written,
    so the result is ``q3 q2 q1``; uppercase (``"XYZ"``) turns about the moving axes,
    so it is ``q1 q2 q3``.
    """
    extrinsic = seq.islower()
    basis = np.eye(3)
    turns = [quat_from_axis_angle(basis[_AXES[c.lower()]], angles[..., n]) for n, c in enumerate(seq)]
    if extrinsic:
        turns = turns[::-1]
    q = turns[0]
    for turn in turns[1:]:
        q = qmul(q, turn)
    return q


def quat_to_euler(seq: str, q: np.ndarray) -> np.ndarray:
    """Euler angles (..., len(seq)) in radians of unit quaternions, scipy's letter convention.

    One or two letters give the turns about those axes; they describe ``q`` only when it
    is such a turn (the caller checks by rebuilding it).

    Bernardes & Viollet (2022), "Quaternion to Euler angles conversion: a direct,
    general and computationally efficient method", which is written for extrinsic
    sequences; an intrinsic sequence is the extrinsic one reversed, with its angles
    reversed. In gimbal lock the last extrinsic angle is set to zero.
    """
    extrinsic = seq.islower()
    axes = [_AXES[c.lower()] for c in seq]
    if not extrinsic:
        axes = axes[::-1]
    if len(axes) < 3:
        angles = _short_euler(axes, q)
        return angles if extrinsic else angles[..., ::-1]
    i, j, k = axes
    symmetric = i == k
    if symmetric:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2
    w = q[..., 0]
    qi, qj, qk = q[..., 1 + i], q[..., 1 + j], q[..., 1 + k]
    if symmetric:
        a, b, c, d = w, qi, qj, qk * sign
    else:
        a, b, c, d = w - qj, qi + qk * sign, qj + w, qk * sign - qi
    second = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum = np.arctan2(b, a)
    half_diff = np.arctan2(d, c)
    eps = 1e-7
    lock_zero = np.abs(second) <= eps
    lock_pi = np.abs(second - np.pi) <= eps
    locked = lock_zero | lock_pi
    first = np.where(lock_zero, 2.0 * half_sum,
                     np.where(lock_pi, -2.0 * half_diff, half_sum - half_diff))
    third = np.where(locked, 0.0, half_sum + half_diff)
    if not symmetric:
        third = third * sign
        second = second - np.pi / 2
    angles = np.stack([first, second, third], axis=-1)
    if not extrinsic:
        angles = angles[..., ::-1]
    return _wrap_angle(angles)


def _wrap_angle(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _short_euler(axes: list[int], q: np.ndarray) -> np.ndarray:
    """Angles (..., 1 or 2) of the extrinsic turns about ``axes`` that best give ``q``.

    Exact when ``q`` is such a turn (the caller checks). One axis ``a``: ``q = (cos, sin e_a)``
    of half the angle. Two, ``q = q_b(β) q_a(α)``: its components along ``1, e_a, e_b`` and
    ``e_b × e_a`` are ``cb·(ca, sa)`` and ``sb·(ca, sa)``, so ``α/2`` is the direction of the
    longer of the pairs ``(w, q_a)`` and ``(q_b, q_c)``, and then
    ``(cb, sb) = ca·(w, q_b) + sa·(q_a, q_c)``. A sign flip of any pair changes an angle by
    2π, which the wrap to [−π, π) removes.
    """
    w = q[..., 0]
    qa = q[..., 1 + axes[0]]
    if len(axes) == 1:
        return _wrap_angle(2.0 * np.arctan2(qa, w))[..., None]
    a, b = axes
    c = 3 - a - b
    sign = 1.0 if (b - a) % 3 == 2 else -1.0  # e_b × e_a = sign · e_c
    qb, qc = q[..., 1 + b], sign * q[..., 1 + c]
    first = np.hypot(w, qa) >= np.hypot(qb, qc)
    half_a = np.where(first, np.arctan2(qa, w), np.arctan2(qc, qb))
    ca, sa = np.cos(half_a), np.sin(half_a)
    half_b = np.arctan2(ca * qb + sa * qc, ca * w + sa * qa)
    return _wrap_angle(2.0 * np.stack([half_a, half_b], axis=-1))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def se3_exp(twist: np.ndarray) -> np.ndarray:
    """Unit dual quaternions (..., 8) of twists ``(ω, v)`` (..., 6), the matrix exponential's.

    ``t = v + b (ω × v) + c ω × (ω × v)`` with ``b = (1 − cos θ)/θ²`` and
    ``c = (θ − sin θ)/θ³``; for θ ≥ 1e-3 it is evaluated along the unit axis ``ω/θ``
    (coefficients ``bθ`` and ``cθ²``), so no power of a large θ overflows.
    """
    omega, v = twist[..., :3], twist[..., 3:]
    theta2 = np.sum(omega * omega, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < 1e-3
    safe = np.where(small, 1.0, theta)
    t2 = np.where(small, theta2, 0.0)
    # by their series when θ is small; (1 − cos θ)/θ = 2 sin²(θ/2)/θ and (θ − sin θ)/θ else
    b = np.where(small, 0.5 - t2 / 24.0 + t2**2 / 720.0, 2.0 * np.sin(0.5 * safe) ** 2 / safe)
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2**2 / 5040.0, (safe - np.sin(safe)) / safe)
    axis = omega / safe[..., None]
    wv = _cross(axis, v)
    t = v + b[..., None] * wv + c[..., None] * _cross(axis, wv)
    return dq_from_rt(quat_from_rotvec(omega), t)


def se3_log(dq: np.ndarray) -> np.ndarray:
    """Twists ``(ω, v)`` (..., 6) of unit dual quaternions (..., 8); ‖ω‖ ≤ π."""
    omega = quat_to_rotvec(dq[..., :4])
    t = dq_translation(dq)
    theta2 = np.sum(omega * omega, axis=-1)
    theta = np.sqrt(theta2)
    small = theta < 1e-3
    half = 0.5 * np.where(small, 1.0, theta)
    # (1 − (θ/2) cot(θ/2))/θ², by its series when θ is small; the half-angle form
    # avoids the cancellation in 1 − cos θ
    coef = np.where(
        small,
        1.0 / 12.0 + theta2 / 720.0 + theta2**2 / 30240.0,
        (1.0 - half * np.cos(half) / np.sin(half)) / (4.0 * half**2),
    )
    wt = _cross(omega, t)
    v = t - 0.5 * wt + coef[..., None] * _cross(omega, wt)
    return np.concatenate([omega, v], axis=-1)


def dq_relative_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``δ = ±a* b`` with ``w ≥ 0`` (the shorter way round), on component-first rows ``(8, N)``."""
    rel = _rows_product(_DUAL_CONJ_FIRST, a, b, 8)
    flip = rel[0] < 0
    if flip.any():
        rel[:, flip] *= -1.0
    return rel


def dq_sclerp_rows(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """ScLERP ``a (a* b)^s`` the shorter way round, on component-first rows ``(8, N)``."""
    return dq_screw_rows(a, dq_relative_rows(a, b), s)


def dq_screw_rows(a: np.ndarray, rel: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``a δ^s`` for ``δ = rel`` from ``dq_relative_rows(a, b)`` (rows ``(8, N)``; ``rel`` is overwritten).

    In closed form from ``δ = (cos h, sin h l) + ε (−p sin h, p cos h l + sin h m)``
    (``h`` half the screw angle, ``p`` half its pitch): ``δ^s`` turns by ``s h`` and
    slides by ``s p`` about the same axis; written with ``k = sin(s h) / sin h`` so
    that no axis is divided out::

        δ^s = (cos sh, k v) + ε (s k w_d, k v_d + w_d (k w − s cos sh) / sin² h · v)

    where ``(w, v) + ε (w_d, v_d) = δ``. Below ``sin h = 1e-6`` the series limits
    ``k = s (1 + (1 − s²) h² / 6)`` and ``s (s² − 1) / 3`` stand in.
    """
    w, v, wd, vd = rel[0], rel[1:4], rel[4], rel[5:8]
    sn = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    small = sn < 1e-6
    any_small = bool(small.any())
    cos_sh, k, safe = turn_scales(w, sn, s, small, any_small, ARRAYS)
    c = _screw_slide(w, s, small, any_small, cos_sh, k, safe, ARRAYS) * wd
    power = rel  # δ^s over δ, each part written once all that read it are done
    vd *= k
    vd += c * v
    np.multiply(s * k, wd, out=power[4])
    v *= k
    power[0] = cos_sh
    return dqmul_rows(a, power)


def dq_lerp_steps_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """What the linear interpolation keeps of each pair, on component-first rows ``(8, N)``:
    the turn ``±r₀* r₁`` (``w ≥ 0``, the shorter way round), the change of translation
    ``t₁ − t₀``, then 0 (for ``dq_lerp_scalar``)."""
    out = np.zeros_like(a)
    turn = out[:4]
    turn[:] = _rows_product(_HAMILTON_CONJ_FIRST, a[:4], b[:4], 4)
    flip = turn[0] < 0
    if flip.any():
        turn[:, flip] *= -1.0
    out[4:7] = dq_translation(b.T).T - dq_translation(a.T).T
    return out


def dq_lerp_rows(a: np.ndarray, step: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The linear interpolation (lerp of translations, SLERP of rotations) ``s`` of the way from
    ``a``, given each pair's ``step`` from ``dq_lerp_steps_rows``, on rows ``(8, N)`` (as
    ``dq_lerp_scalar``, term for term: the same bits)."""
    w, x, y, z = step[0], step[1], step[2], step[3]
    sn = np.sqrt(x * x + y * y + z * z)
    small = sn < 1e-6
    cos_sh, k, _ = turn_scales(w, sn, s, small, bool(small.any()), ARRAYS)
    u = np.stack([cos_sh, k * x, k * y, k * z])
    out = np.empty((8,) + u.shape[1:])
    out[:4] = _rows_product(_HAMILTON, a[:4], u, 4)
    d = _rows_product(_HAMILTON, a[4:], u, 4)
    rw, rx, ry, rz = out[0], out[1], out[2], out[3]
    hx, hy, hz = 0.5 * s * step[4], 0.5 * s * step[5], 0.5 * s * step[6]
    out[4] = d[0] - (hx * rx + hy * ry + hz * rz)
    out[5] = d[1] + hx * rw + hy * rz - hz * ry
    out[6] = d[2] + hy * rw + hz * rx - hx * rz
    out[7] = d[3] + hz * rw + hx * ry - hy * rx
    return out


def dq_lerp_scalar(a, step, s: float) -> tuple[float, ...]:
    """The linear interpolation (lerp of translations, SLERP of rotations) ``s`` of the way
    from ``a``, given the pair's ``step`` from ``dq_lerp_steps_rows`` (8 floats each).

    With ``u = (±r₀* r₁)^s`` and ``h = ½ s (t₁ − t₀)``, the pose ``(r₀ u, t₀ + s (t₁ − t₀))`` is
    ``σ = r₀ u + ε (d₀ u + (0, h) r₀ u)``, since ``d₀ = ½ (0, t₀) r₀``: two quaternion products
    and a cross product, where going through the translations would cost twice that.
    """
    w, x, y, z, tx, ty, tz, _ = step
    sn = math.sqrt(x * x + y * y + z * z)
    small = sn < 1e-6
    cos_sh, k, _ = turn_scales(w, sn, s, small, small, FLOATS)
    u = (cos_sh, k * x, k * y, k * z)
    rw, rx, ry, rz = qmul_scalar(a[:4], u)
    dw, dx, dy, dz = qmul_scalar(a[4:], u)
    hx, hy, hz = 0.5 * s * tx, 0.5 * s * ty, 0.5 * s * tz
    return (rw, rx, ry, rz, dw - (hx * rx + hy * ry + hz * rz), dx + hx * rw + hy * rz - hz * ry,
            dy + hy * rw + hz * rx - hx * rz, dz + hz * rw + hx * ry - hy * rx)


def dq_screw_scalar(a, rel, s: float) -> tuple[float, ...]:
    """``dq_screw_rows`` for one ``a`` and one ``δ = rel`` (8 floats each), and one ``s``."""
    w, x, y, z, wd, xd, yd, zd = rel
    sn = math.sqrt(x * x + y * y + z * z)
    small = sn < 1e-6
    cos_sh, k, safe = turn_scales(w, sn, s, small, small, FLOATS)
    c = _screw_slide(w, s, small, small, cos_sh, k, safe, FLOATS) * wd
    return dqmul_scalar(a, (cos_sh, k * x, k * y, k * z, s * k * wd, k * xd + c * x, k * yd + c * y, k * zd + c * z))


def turn_scales(w, sn, s, small, any_small: bool, ops: _Ops):
    """``(cos sh, k, safe)`` for the turn ``(w, v)^s = (cos sh, k v)`` of a unit quaternion with
    ``w ≥ 0``, ``sn = ‖v‖ = sin h``, written once for floats and arrays (``ops``) alike.

    ``k = sin(s h) / sin h``, by its series ``s (1 + (1 − s²) h² / 6)`` where ``small``;
    the series is only evaluated when ``any_small`` (both branches cost as much as the
    rest). ``safe`` is ``sn`` with 1 where ``small``.
    """
    h = ops.atan2(sn, w)
    sh = s * h
    cos_sh = ops.cos(sh)
    if not any_small:
        return cos_sh, ops.sin(sh) / sn, sn
    safe = ops.where(small, 1.0, sn)
    return cos_sh, ops.where(small, s * (1.0 + (1.0 - s * s) * (h * h) / 6.0), ops.sin(sh) / safe), safe


def _screw_slide(w, s, small, any_small: bool, cos_sh, k, safe, ops: _Ops):
    """``(k w − s cos sh) / sin² h`` of ``dq_screw_rows``, by its series ``s (s² − 1) / 3`` where ``small``."""
    c = (k * w - s * cos_sh) / (safe * safe)
    return ops.where(small, s * (s * s - 1.0) / 3.0, c) if any_small else c
