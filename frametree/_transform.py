"""Rigid transforms as unit dual quaternions: ``Transform``.

Conventions (docs/conventions.md repeats them for users):

* quaternions are Hamilton, stored scalar first ``(w, x, y, z)``; rotations are active
  (``v' = r v r*``) about right-handed axes;
* a transform "rotate by r, then translate by t" is ``σ = r + ε ½ t r``, stored as 8
  numbers, real ``(w, x, y, z)`` then dual ``(w, x, y, z)``; ``t = 2 d r*``;
* composition is parent-first: ``tf_c_a = tf_c_b * tf_b_a`` maps points written in
  ``a`` to ``b`` and then to ``c``;
* ``σ`` and ``−σ`` are the same transform. Values a user wrote keep their sign; values
  the library generates from angles or matrices are canonical (w > 0).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from . import _inputs as checks
from . import _quaternion as q
from ._errors import TransformError
from ._inputs import unit_quaternion

__all__ = ["Transform", "unit_quaternion"]

_IDENTITY_Q = [1.0, 0.0, 0.0, 0.0]
_ZERO_T = [0.0, 0.0, 0.0]
_EULER_TOL = 1e-9  # how far a rotation may be from what a 1- or 2-letter sequence can describe


def _expect_transforms(values: Sequence[Any], what: str) -> None:
    for value in values:
        if not isinstance(value, Transform):
            raise TransformError(f"{what}: expected a Transform, got {type(value).__name__}")


class Transform:
    """A rigid transform, or a stack of them, stored as unit dual quaternions.

    Invariant, enforced by every public constructor: ``‖real‖ = 1`` and
    ``real · dual = 0``. A single transform holds shape ``(8,)``; a stack holds
    ``(N, 8)`` and supports ``len``, indexing and iteration. Products, inverses and
    ``apply`` broadcast a single transform against a stack.

    ``Transform(dq)`` is ``Transform.from_dual_quaternion(dq)``.

    Examples
    --------
    >>> from frametree import Transform
    >>> tf_scene_container = Transform.from_axis_angle([0, 1, 0], 30, degrees=True)
    >>> tf_container_prop = Transform.from_translation([0, 0, 100])
    >>> tf_scene_prop = tf_scene_container * tf_container_prop
    >>> tf_scene_prop.translation.round(3)
    array([50.   ,  0.   , 86.603])
    """

    __slots__ = ("_dq",)
    _dq: np.ndarray

    def __init__(self, dual_quaternion: Any) -> None:
        self._dq = Transform.from_dual_quaternion(dual_quaternion)._dq

    @classmethod
    def _wrap(cls, dq: np.ndarray) -> Transform:
        """Wrap an array already known to satisfy the invariant (no checks)."""
        out = object.__new__(cls)
        out._dq = dq
        return out

    # ------------------------------------------------------------------ constructors
    @classmethod
    def identity(cls, n: int | None = None) -> Transform:
        """The identity, or a stack of ``n`` identities (``n`` ≥ 0)."""
        if n is not None:
            try:
                count = operator.index(n)
            except TypeError:
                count = -1
            if isinstance(n, bool) or count < 0:
                raise TransformError(f"identity: expected a count n >= 0 (or None for one), got {n!r}")
            n = count
        dq = np.zeros(8 if n is None else (n, 8))
        dq[..., 0] = 1.0
        return cls._wrap(dq)

    @classmethod
    def from_dual_quaternion(cls, dq: Any) -> Transform:
        """From 8 numbers (or ``(N, 8)``): real ``(w, x, y, z)``, then dual ``(w, x, y, z)``.

        The value is normalised with ``r = a/‖a‖``, ``d = b/‖a‖ − r (r·b)/‖a‖``, which
        keeps the translation and restores ``r · d = 0``. Its sign is kept.
        """
        arr = checks.array(dq, "dual quaternion (real w,x,y,z, dual w,x,y,z)", (8,))
        scale = np.max(np.abs(arr[..., :4]), axis=-1, keepdims=True)
        if np.any(checks.norms(arr[..., :4]) < checks.ZERO_NORM):
            raise TransformError(f"dual quaternion: expected a non-zero real part (norm at least "
                                 f"{checks.ZERO_NORM:g}), got {np.asarray(dq).tolist()}")
        r, d = arr[..., :4], arr[..., 4:]
        with np.errstate(over="ignore", invalid="ignore"):
            unit = (np.abs(np.linalg.norm(r, axis=-1) - 1.0) <= checks.UNIT_TOL) & (
                np.abs(np.sum(r * d, axis=-1)) <= checks.UNIT_TOL * (1.0 + np.max(np.abs(d), axis=-1)))
        if np.all(unit):  # already a unit dual quaternion: keep its numbers exactly
            return cls._checked(arr.copy(), f"dual quaternion {checks.show(arr)}")
        return cls._checked(q.dq_normalize(arr / scale), f"dual quaternion {checks.show(arr)}")

    @classmethod
    def _checked(cls, dq: np.ndarray, given: Any) -> Transform:
        """Wrap ``dq`` if finite; ``given`` is what the caller was handed, for the message."""
        if not np.all(np.isfinite(dq)):
            raise TransformError(f"expected a transform whose numbers fit in a double, got {given} "
                                 "(it overflows)")
        return cls._wrap(dq)

    @classmethod
    def from_components(cls, translation: Any = None, rotation: Any = None) -> Transform:
        """Rotate by ``rotation`` (a quaternion ``(w, x, y, z)``), then translate by ``translation``.

        Either may be omitted (zero translation, identity rotation); shapes ``(3,)`` and
        ``(4,)`` give one transform, ``(N, 3)`` and ``(N, 4)`` a stack.
        """
        return cls._from_quaternion(rotation, "wxyz", translation)

    @classmethod
    def _from_quaternion(cls, rotation: Any, order: str, translation: Any) -> Transform:
        r = _IDENTITY_Q if rotation is None else checks.plain_rotation(rotation, order)
        t = _ZERO_T if translation is None else checks.plain_translation(translation)
        if r is not None and t is not None:  # one plain value: floats, no numpy per step
            # unit r and |t| <= checks.MAX_LENGTH: every number of the result is finite
            return cls._wrap(np.array(q.dq_from_rt_scalar(r, t)))
        r_arr = np.array(_IDENTITY_Q) if rotation is None else unit_quaternion(rotation, order=order)
        return cls._from_rt(r_arr, translation, "rotation")

    @classmethod
    def _from_rt(cls, r: np.ndarray, translation: Any, what: str) -> Transform:
        """``r`` (unit, checked) then ``translation``; ``what`` names the rotation's source."""
        t = np.zeros(3) if translation is None else checks.bounded(translation, "translation", (3,))
        if r.ndim == 2 and t.ndim == 2 and len(r) != len(t):
            raise TransformError(
                f"expected as many translations as rotations, got {len(t)} and {len(r)}"
            )
        return cls._checked(q.dq_from_rt(r, t), f"{what} {checks.show(r)} and translation {checks.show(t)}")

    @classmethod
    def from_translation(cls, translation: Any) -> Transform:
        """A pure translation (or a stack of them)."""
        return cls._from_quaternion(None, "wxyz", translation)

    @classmethod
    def from_quaternion(cls, quaternion: Any, *, order: str = "wxyz", translation: Any = None) -> Transform:
        """From a rotation quaternion in ``order`` ``"wxyz"`` (default) or ``"xyzw"``.

        ``"xyzw"`` is the order of ROS messages, glTF, Eigen's storage and scipy's default.
        """
        return cls._from_quaternion(quaternion, order, translation)

    @classmethod
    def from_axis_angle(cls, axis: Any, angle: Any, *, degrees: bool = False,
                        translation: Any = None) -> Transform:
        """A turn of ``angle`` about ``axis`` (any non-zero length), then ``translation``."""
        ax = checks.array(axis, "axis", (3,))
        scale = np.max(np.abs(ax), axis=-1, keepdims=True)
        if np.any(checks.norms(ax) < checks.ZERO_NORM):
            raise TransformError(f"axis: expected a non-zero vector (norm at least {checks.ZERO_NORM:g}), "
                                 f"got {ax.tolist()}")
        ax = ax / scale
        ax = ax / np.linalg.norm(ax, axis=-1, keepdims=True)
        ang = checks.scalars(angle, "angle")
        if degrees:
            ang = np.deg2rad(ang)
        if ax.ndim == 2 and ang.ndim == 1 and len(ax) != len(ang):
            raise TransformError(f"expected as many angles as axes, got {len(ang)} and {len(ax)}")
        if ang.ndim == 1 and ax.ndim == 1:
            ax = np.broadcast_to(ax, (len(ang), 3))
        elif ang.ndim == 0 and ax.ndim == 2:
            ang = np.full(len(ax), float(ang))
        return cls._from_rt(q.canonical_sign(q.quat_from_axis_angle(ax, ang)), translation, "axis-angle rotation")

    @classmethod
    def from_rotvec(cls, rotvec: Any, *, degrees: bool = False, translation: Any = None) -> Transform:
        """From a rotation vector (axis times angle)."""
        rv = checks.bounded(rotvec, "rotation vector", (3,))
        if degrees:
            rv = np.deg2rad(rv)
        return cls._from_rt(q.canonical_sign(q.quat_from_rotvec(rv)), translation, "rotation vector")

    @classmethod
    def from_euler(cls, seq: str, angles: Any, *, degrees: bool = False, translation: Any = None) -> Transform:
        """From Euler angles with scipy's letters.

        Lowercase ``seq`` (``"xyz"``) turns about fixed (extrinsic) axes in the order
        written; uppercase (``"XYZ"``) about the moving (intrinsic) axes.
        """
        checks.check_sequence(seq, (1, 2, 3))
        ang = checks.array([angles] if np.ndim(angles) == 0 else angles, "euler angles", (len(seq),))
        if degrees:
            ang = np.deg2rad(ang)
        return cls._from_rt(q.canonical_sign(q.quat_from_euler(seq, ang)), translation, "euler rotation")

    @classmethod
    def from_rpy(cls, rpy: Any, *, degrees: bool = False, translation: Any = None) -> Transform:
        """Roll, pitch, yaw about fixed x, y, z: ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (URDF, ROS)."""
        return cls.from_euler("xyz", rpy, degrees=degrees, translation=translation)

    @classmethod
    def from_rotation_matrix(cls, matrix: Any, *, translation: Any = None) -> Transform:
        """From a 3×3 rotation matrix; refuses reflections, scale and shear."""
        return cls._from_rt(q.quat_from_matrix(checks.rotation_matrix(matrix)), translation, "rotation matrix")

    @classmethod
    def from_matrix(cls, matrix: Any) -> Transform:
        """From a 4×4 homogeneous matrix ``[[R, t], [0, 0, 0, 1]]`` (or ``(N, 4, 4)``)."""
        m = checks.array(matrix, "4x4 matrix", (4, 4))
        bottom = m[..., 3, :]
        if not np.allclose(bottom, [0.0, 0.0, 0.0, 1.0], atol=checks.ORTHONORMAL_TOL):
            raise TransformError(
                f"4x4 matrix: expected a bottom row of [0, 0, 0, 1], got {np.round(bottom, 9).tolist()}"
            )
        r = q.quat_from_matrix(checks.rotation_matrix(m[..., :3, :3], "4x4 matrix's rotation block"))
        return cls._from_rt(r, m[..., :3, 3], "4x4 matrix's rotation")

    @classmethod
    def exp(cls, twist: Any) -> Transform:
        """The transform of a twist ``(ω, v)`` (6 numbers): the inverse of ``log``.

        Like translations and rotation vectors, each component must lie within ±1e150.
        """
        arr = checks.bounded(twist, "twist (wx, wy, wz, vx, vy, vz)", (6,))
        return cls._checked(q.se3_exp(arr), f"twist {checks.show(arr)}")

    @classmethod
    def concatenate(cls, transforms: Sequence[Transform]) -> Transform:
        """One stack of all ``transforms`` (singles and stacks alike), in order."""
        if not transforms:
            raise TransformError("concatenate: expected at least one transform, got none")
        _expect_transforms(transforms, "concatenate")
        return cls._wrap(np.concatenate([np.atleast_2d(t._dq) for t in transforms]))

    @classmethod
    def blend(cls, transforms: Transform, weights: Any = None) -> Transform:
        """Dual-quaternion linear blending (Kavan et al. 2008) of a stack.

        ``Σ wᵢ σᵢ / ‖Σ wᵢ σᵢ‖``, each ``σᵢ`` first given the sign of the first.
        """
        _expect_transforms([transforms], "blend")
        if transforms.single or len(transforms) == 0:
            raise TransformError("blend: expected a non-empty stack of transforms")
        dq = transforms._dq
        w = np.full(len(dq), 1.0 / len(dq)) if weights is None else checks.scalars(weights, "weights")
        if w.shape != (len(dq),):
            raise TransformError(f"weights: expected {len(dq)} weights, got shape {w.shape}")
        signs = np.where(dq[:, :4] @ dq[0, :4] < 0, -1.0, 1.0)
        total = (w * signs) @ dq
        if np.linalg.norm(total[:4]) < checks.ZERO_NORM:
            raise TransformError("blend: the weighted sum has a zero real part (weights cancel)")
        return cls._wrap(q.dq_normalize(total))

    # ------------------------------------------------------------------ exporters
    @property
    def dual_quaternion(self) -> np.ndarray:
        """The 8 numbers (or ``(N, 8)``): real ``(w, x, y, z)``, then dual ``(w, x, y, z)``."""
        return self._dq.copy()

    @property
    def real(self) -> np.ndarray:
        """The real part: the rotation quaternion ``(w, x, y, z)``, as stored (sign kept).

        ``rotation`` is the same property under the name the rest of the API uses.
        """
        return self._dq[..., :4].copy()

    @property
    def dual(self) -> np.ndarray:
        """The dual part ``d = ½ t r``."""
        return self._dq[..., 4:].copy()

    rotation = real

    @property
    def translation(self) -> np.ndarray:
        """The translation ``t = 2 d r*``: where the origin goes."""
        if self._dq.ndim == 1:
            return np.array(q.dq_translation_scalar(self._dq.tolist()))
        return q.dq_translation(self._dq)

    def as_quaternion(self, *, order: str = "wxyz", canonical: bool = False) -> np.ndarray:
        """The rotation quaternion in ``order`` ``"wxyz"`` or ``"xyzw"``; ``canonical`` gives w ≥ 0."""
        r = self._dq[..., :4]
        if canonical:
            r = q.canonical_sign(r)
        if order == "wxyz":
            return r.copy()
        if order == "xyzw":
            return r[..., [1, 2, 3, 0]]
        raise TransformError(f"quaternion order: expected 'wxyz' or 'xyzw', got {order!r}")

    def as_rotation_matrix(self) -> np.ndarray:
        """The 3×3 rotation matrix (or ``(N, 3, 3)``)."""
        return q.quat_to_matrix(self._dq[..., :4])

    def as_matrix(self) -> np.ndarray:
        """The 4×4 homogeneous matrix ``[[R, t], [0, 0, 0, 1]]`` (or ``(N, 4, 4)``)."""
        if self._dq.ndim == 1:
            dq = self._dq.tolist()
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = q.quat_to_matrix_scalar(dq)
            tx, ty, tz = q.dq_translation_scalar(dq)
            return np.array((r00, r01, r02, tx, r10, r11, r12, ty, r20, r21, r22, tz, 0.0, 0.0, 0.0, 1.0)).reshape(4, 4)
        m = np.zeros(self._dq.shape[:-1] + (4, 4))
        m[..., :3, :3] = self.as_rotation_matrix()
        m[..., :3, 3] = self.translation
        m[..., 3, 3] = 1.0
        return m

    def as_rotvec(self, *, degrees: bool = False) -> np.ndarray:
        """Rotation vector (axis times angle, angle in [0, π])."""
        rv = q.quat_to_rotvec(self._dq[..., :4])
        return np.rad2deg(rv) if degrees else rv

    def as_axis_angle(self, *, degrees: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(axis, angle)`` with angle in [0, π]; the axis is ``(1, 0, 0)`` for no turn."""
        rv = q.quat_to_rotvec(self._dq[..., :4])
        angle = np.linalg.norm(rv, axis=-1)
        safe = np.where(angle > 0, angle, 1.0)[..., None]
        axis = np.where(angle[..., None] > 0, rv / safe, np.array([1.0, 0.0, 0.0]))
        return axis, (np.rad2deg(angle) if degrees else angle)

    def as_euler(self, seq: str, *, degrees: bool = False) -> np.ndarray:
        """Euler angles in scipy's letter convention (see ``from_euler``), 1 to 3 letters.

        Three letters describe any rotation. One or two describe only turns about those
        axes: for any other rotation this raises ``TransformError`` (with ``from_euler``'s
        letters, ``from_euler(seq, t.as_euler(seq))`` is ``t``'s rotation).
        """
        checks.check_sequence(seq, (1, 2, 3))
        r = self._dq[..., :4]
        angles = q.quat_to_euler(seq, r)
        if len(seq) < 3:
            rebuilt = q.quat_from_euler(seq, angles)
            off = np.minimum(np.max(np.abs(rebuilt - r), axis=-1), np.max(np.abs(rebuilt + r), axis=-1))
            if np.any(off > _EULER_TOL):
                bad = int(np.argmax(off)) if off.ndim else None
                where = f" (item {bad})" if bad is not None else ""
                got = r[bad] if bad is not None else r
                raise TransformError(f"as_euler({seq!r}){where}: expected a rotation about "
                                     f"{' then '.join(seq)} only, got quaternion {np.round(got, 9).tolist()}")
        return np.rad2deg(angles) if degrees else angles

    def as_rpy(self, *, degrees: bool = False) -> np.ndarray:
        """Roll, pitch, yaw about fixed x, y, z (see ``from_rpy``)."""
        return self.as_euler("xyz", degrees=degrees)

    def log(self) -> np.ndarray:
        """The twist ``(ω, v)``: ``Transform.exp(t.log())`` is ``t``, and ``exp(s·log)`` its s-th power."""
        return q.se3_log(self._dq)

    # ------------------------------------------------------------------ the group
    def __mul__(self, other: Transform) -> Transform:
        """``tf_c_b * tf_b_a = tf_c_a``: apply ``other`` first, then ``self``."""
        if not isinstance(other, Transform):
            return NotImplemented
        a, b = self._dq, other._dq
        if a.ndim == 2 and b.ndim == 2 and len(a) != len(b):
            raise TransformError(f"expected stacks of equal length (or a single transform), got {len(a)} and {len(b)}")
        return Transform._wrap(q.dqmul(a, b))

    def inv(self) -> Transform:
        """The inverse: ``t.inv() * t`` is the identity."""
        return Transform._wrap(q.dqconj(self._dq))

    def apply(self, points: Any) -> np.ndarray:
        """Map points ``(3,)`` or ``(N, 3)``: ``p' = R p + t``.

        A single transform maps every point; a stack of ``N`` maps one point through
        each, or ``N`` points pairwise.
        """
        if self._dq.ndim == 1:
            plain = checks.plain(points, 3)
            x, y, z = plain if plain is not None else (math.nan,) * 3
            if x - x + y - y + z - z == 0.0:  # one finite point (inf - inf is NaN): floats, no numpy per step
                dq = self._dq.tolist()
                r00, r01, r02, r10, r11, r12, r20, r21, r22 = q.quat_to_matrix_scalar(dq)
                tx, ty, tz = q.dq_translation_scalar(dq)
                return np.array([r00 * x + r01 * y + r02 * z + tx, r10 * x + r11 * y + r12 * z + ty,
                                 r20 * x + r21 * y + r22 * z + tz])
        p = checks.array(points, "points", (3,))
        rot = self.as_rotation_matrix()
        if self._dq.ndim == 1:
            return p @ rot.T + self.translation
        if p.ndim == 2 and len(p) != len(self._dq):
            raise TransformError(f"expected {len(self._dq)} points (one per transform) or one, got {len(p)}")
        return np.einsum("nij,nj->ni", rot, np.broadcast_to(p, (len(self._dq), 3))) + self.translation

    def interpolate(self, other: Transform, s: Any) -> Transform:
        """ScLERP: the screw motion from ``self`` (s = 0) to ``other`` (s = 1).

        ``σ(s) = σ₀ (σ₀* σ₁)^s`` along the shorter way round. ``s`` may be an array,
        which gives a stack.
        """
        tf_0_1 = self.inv() * other
        twist = tf_0_1.log()
        s_arr = checks.scalars(s, "interpolation parameter s")
        if twist.ndim == 2 and s_arr.ndim == 1 and len(s_arr) != len(twist):
            raise TransformError(f"expected one s per transform (or one s), got {len(s_arr)} and {len(twist)}")
        return self * Transform._wrap(q.se3_exp(s_arr[..., None] * twist))

    def approx_equal(self, other: Transform, *, atol: float = 1e-9) -> bool | np.ndarray:
        """Whether translations agree within ``atol`` and rotations within ``atol`` up to sign.

        ``σ`` and ``−σ`` are equal. For stacks, one answer per pair.
        """
        _expect_transforms([other], "approx_equal")
        if self._dq.ndim == 2 and other._dq.ndim == 2 and len(self._dq) != len(other._dq):
            raise TransformError(f"expected stacks of equal length (or a single transform), "
                                 f"got {len(self._dq)} and {len(other._dq)}")
        ra, rb = self._dq[..., :4], other._dq[..., :4]
        same = np.minimum(np.max(np.abs(ra - rb), axis=-1), np.max(np.abs(ra + rb), axis=-1)) <= atol
        close = np.max(np.abs(self.translation - other.translation), axis=-1) <= atol
        out = same & close
        return bool(out) if out.ndim == 0 else out

    def __eq__(self, other: object) -> bool:
        """Exactly the same 8 numbers (so ``σ != −σ``; use ``approx_equal`` for that)."""
        if not isinstance(other, Transform):
            return NotImplemented
        return self._dq.shape == other._dq.shape and bool(np.array_equal(self._dq, other._dq))

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------------ stacks
    @property
    def single(self) -> bool:
        """True for one transform, False for a stack."""
        return self._dq.ndim == 1

    def __len__(self) -> int:
        if self._dq.ndim == 1:
            raise TypeError("a single Transform has no len(); only stacks do")
        return len(self._dq)

    def __getitem__(self, index: Any) -> Transform:
        if self._dq.ndim == 1:
            raise TypeError("a single Transform cannot be indexed; only stacks can")
        return Transform._wrap(self._dq[index])

    def __iter__(self) -> Iterator[Transform]:
        if self._dq.ndim == 1:
            raise TypeError("a single Transform is not iterable; only stacks are")
        return (Transform._wrap(row) for row in self._dq)

    def __repr__(self) -> str:
        if self._dq.ndim == 1:
            t = np.round(self.translation, 6).tolist()
            r = np.round(self._dq[:4], 6).tolist()
            return f"Transform(translation={t}, rotation_wxyz={r})"
        return f"Transform(<stack of {len(self._dq)}>)"
