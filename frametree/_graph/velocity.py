"""Velocities: the twist of one frame measured in another, from the interpolation itself.

Each edge's twist is the derivative of the edge's own interpolation, not a difference of
poses: within an interval ``[t₀, t₁)`` of samples ``σ₀, σ₁``

* ``"linear"``: ``v = (t₁ − t₀)/Δt`` and ``ω = R₀ θ/Δt`` with ``θ`` the rotation vector of
  ``r₀* r₁`` (SLERP turns at a constant rate), both constant;
* ``"sclerp"``: the screw's own twist: ``σ(s) = σ₀ exp(s ξ)`` with ``ξ = log(σ₀* σ₁)`` (a
  body twist), so ``ω = R(t) ω_ξ/Δt`` (constant) and ``v = R(t) v_ξ/Δt`` (turning with
  the body);
* ``"step"``: zero;
* a moving joint: its position's rate ``q̇ = (q₁ − q₀)/Δt`` (zero for ``"step"``) about or
  along its axis, turned into the parent's axes by the joint's origin.

At a sample's stamp the interval that starts there is used (at the last stamp, the last
interval); outside the samples, where the end sample holds (``extrapolation``), the twist
is zero. Static edges have zero twist.

Twists are composed down each side of the path from the common ancestor ``c``: an edge
``p → x`` with pose ``(R_e, p_e)`` and twist ``(ω_e, v_e)`` in ``p``'s axes gives

    ω_cx = ω_cp + R_cp ω_e,    v_cx = v_cp + ω_cp × (R_cp p_e) + R_cp v_e,

and the twist of ``a`` measured in ``r`` (Drake's ``CalcRelativeSpatialVelocity``) is, in
``r``'s axes, ``ω = R_crᵀ (ω_ca − ω_cr)`` and ``v = R_crᵀ (v_ca − v_cr − ω_cr × (p_ca − p_cr))``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from .. import _quaternion as q
from .._interpolate import bracket
from .history import EdgeHistory
from .jointhistory import JointHistory
from .timed import times_of
from .walk import edge_at, times_on
from .store import FrameStore


__all__ = ["Twist", "Velocities"]


class Twist(NamedTuple):
    """The velocity of a frame: its origin's linear velocity and its angular velocity.

    Both are vectors in the axes of the frame the twist is expressed in (``expressed_in``),
    measured in the frame the motion is seen from (``relative_to``): length units per
    second and radians per second. ``(3,)`` at one time, ``(N, 3)`` at N times.
    """

    linear: np.ndarray
    angular: np.ndarray


def _rotate(quats: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``r v r*`` for unit quaternions (N, 4) and vectors (N, 3)."""
    return np.einsum("nij,nj->ni", q.quat_to_matrix(quats), vectors)


def _rate(stamps: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``lo``, ``hi``, ``s`` of each time's interval and ``1/Δt`` there (0 outside the samples)."""
    lo, hi, s = bracket(stamps, times)
    inside = (times >= stamps[0]) & (times <= stamps[-1]) & (hi > lo)
    span = stamps.take(hi) - stamps.take(lo)
    return lo, hi, s, np.where(inside, 1.0 / np.where(span > 0, span, 1.0), 0.0)


def _edge_twist(history: EdgeHistory, times: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ω, v)`` ``(N, 3)`` of a sampled edge at ``times``, in its parent's axes; ``pose`` its (N, 8) there."""
    zero = np.zeros((len(times), 3))
    if history.interpolation == "step" or len(history) < 2:
        return zero, zero
    lo, hi, _, rate = _rate(history.stamps, times)
    samples = history.samples
    a = samples.take(lo, axis=0)
    if history.interpolation == "linear":
        b = samples.take(hi, axis=0)
        turn = q.quat_to_rotvec(q.qmul(q.qconj(a[:, :4]), b[:, :4]))
        omega = _rotate(a[:, :4], turn) * rate[:, None]
        return omega, (q.dq_translation(b) - q.dq_translation(a)) * rate[:, None]
    xi = q.se3_log(history._relative().take(lo, axis=0)) * rate[:, None]  # the body twist of the screw
    return _rotate(a[:, :4], xi[:, :3]), _rotate(pose[:, :4], xi[:, 3:])


def _joint_rate(history: JointHistory, times: np.ndarray) -> np.ndarray:
    """``q̇`` ``(N,)`` of a moving joint at ``times``."""
    if history.interpolation == "step" or len(history) < 2:
        return np.zeros(len(times))
    lo, hi, _, rate = _rate(history.stamps, times)
    p = history.positions
    return (p.take(hi) - p.take(lo)) * rate


def _joint_twist(history: JointHistory, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ω, v)`` ``(N, 3)`` of a moving joint's edge at ``times``, in its parent's axes."""
    u = np.asarray(history.axis, dtype=float)
    axis = q.quat_to_matrix(history.origin[:4]) @ (u / np.linalg.norm(u))
    along = _joint_rate(history, times)[:, None] * axis
    zero = np.zeros_like(along)
    return (zero, along) if history.kind == "prismatic" else (along, zero)


def _down(tree: FrameStore, chain: list[int], times: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(R, p, ω, v)`` of the chain's last frame in the frame above its first, at ``times``.

    ``chain`` lists frames top-down, each the child of the one before.
    """
    n = len(times)
    rot: np.ndarray = np.broadcast_to(np.eye(3), (n, 3, 3))
    pos, omega, vel = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    for x in chain:
        history = tree._dynamic.get(x)
        edge = edge_at(tree, x, times)
        arm = np.einsum("nij,nj->ni", rot, q.dq_translation(edge))
        vel = vel + np.cross(omega, arm)
        if history is not None:  # a moving edge adds its own twist, turned into the top's axes
            w_e, v_e = (_joint_twist(history, times) if isinstance(history, JointHistory)
                        else _edge_twist(history, times, edge))
            vel = vel + np.einsum("nij,nj->ni", rot, v_e)
            omega = omega + np.einsum("nij,nj->ni", rot, w_e)
        pos = pos + arm
        rot = rot @ q.quat_to_matrix(edge[:, :4])
    return rot, pos, omega, vel


class Velocities(FrameStore):
    """The mixin half of ``FrameTree`` that answers how fast frames move."""

    def velocity(self, frame: str, *, relative_to: str, at: Any = None,
                 expressed_in: str | None = None) -> Twist:
        """The twist of ``frame`` measured in ``relative_to``: how ``frame``'s origin moves and
        how ``frame`` turns, as seen from ``relative_to``.

        The derivative of ``pose(frame, relative_to=relative_to, at=t)`` with respect to
        time, taken from the interpolation itself (see the "Velocities" guide): constant
        within an interval for ``"linear"``, the screw's own twist for ``"sclerp"``, zero for
        ``"step"``; at a sample's stamp, the interval that starts there (at the last stamp,
        the last one); outside the samples, where the end sample holds, zero. Drake's
        ``CalcRelativeSpatialVelocity(measured_in=relative_to, expressed_in=...)``.

        Parameters
        ----------
        at : float or array of float, optional
            Seconds, as in ``pose``: ``None`` is the latest common time of the path's moving
            edges; an array of N times gives stacks of N vectors.
        expressed_in : str, optional
            The frame whose axes the two vectors are written in (turned by that frame's
            orientation relative to ``relative_to`` at the same time, nothing else);
            ``relative_to`` by default.

        Returns
        -------
        Twist
            ``linear`` (length units per second) and ``angular`` (radians per second),
            ``(3,)`` or ``(N, 3)``.

        Raises
        ------
        UnknownFrameError, NoPathError, ExtrapolationError
            As ``pose`` raises them.
        """
        tree: Any = self
        i, r = tree._id(frame), tree._id(relative_to)
        e = r if expressed_in is None else tree._id(expressed_in)
        side_i, side_r, times, single = times_on(tree, i, r, at)
        rot_i, pos_i, w_i, v_i = _down(tree, side_i, times)
        rot_r, pos_r, w_r, v_r = _down(tree, side_r, times)
        back = np.swapaxes(rot_r, 1, 2)
        angular = np.einsum("nij,nj->ni", back, w_i - w_r)
        linear = np.einsum("nij,nj->ni", back, v_i - v_r - np.cross(w_r, pos_i - pos_r))
        if e != r:
            turn = q.quat_to_matrix(np.atleast_2d(tree.pose(relative_to, relative_to=expressed_in, at=times)._dq)[:, :4])
            angular = np.einsum("nij,nj->ni", turn, angular)
            linear = np.einsum("nij,nj->ni", turn, linear)
        if single:
            return Twist(linear[0], angular[0])
        return Twist(linear, angular)

    def joint_velocities(self, *, at: Any = None) -> dict[str, Any]:
        """Every non-fixed joint's velocity (radians or length units per second), by joint name.

        As ``joint_positions``: ``at`` seconds (a number, or an array of N for N each), checked
        as ``pose`` checks; a moving joint's rate is that of its interpolated position (the
        interval that starts at a stamp; zero for ``"step"`` and outside its samples), a static
        joint's is zero. ``None``: each moving joint at its newest sample (its last interval).
        """
        tree: Any = self
        table = tree._joints
        single = at is None or times_of(at)[1]
        out: dict[str, Any] = {}
        for name, i in table.by_name.items():
            if table.joint[i].type == "fixed":
                continue
            history = tree._dynamic.get(i)
            if history is None or len(history) == 0:
                times = np.zeros(1) if at is None else times_of(at)[0]
                if history is not None:
                    history.check(times, tree.extrapolation, tree._names[i], tree._names[tree._parent[i]])
                value = np.zeros(len(times))
            else:
                times = history.stamps[-1:] if at is None else times_of(at)[0]
                history.check(times, tree.extrapolation, tree._names[i], tree._names[tree._parent[i]])
                value = _joint_rate(history, times)
            out[name] = float(value[0]) if single else value
        return out
