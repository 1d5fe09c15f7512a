"""The history of one moving joint: stamped joint positions, and the edges they make.

A ``JointHistory`` stands beside ``EdgeHistory`` in a tree's ``_dynamic``: the time
queries ask either for ``values(times)``, the edge at each time. A joint's edge is
``tf_origin * motion(position(t))`` with the *position* interpolated (linearly, or held
until the next sample), never the edge: a revolute joint sampled at 0 and 270 degrees
turns through 135 degrees half way, the way the joint went, where interpolating the
edges would take the short way through -45 degrees.

The positions are held in an ``EdgeHistory`` whose sample rows carry the position in
their first component, so insertion in or out of order, replacement at a stamp, the
history window and the extrapolation checks are the edge histories' own.
"""

from __future__ import annotations

import numpy as np

from .. import _quaternion as q
from .._errors import FrameTreeError
from .._interpolate import bracket
from .history import EdgeHistory

__all__ = ["JOINT_METHODS", "JointHistory", "check_joint_method", "joint_motion_rows"]

#: How a joint's position goes from one sample to the next.
JOINT_METHODS = ("linear", "step")


def joint_motion_rows(kind: str, axis: tuple[float, float, float], positions: np.ndarray) -> np.ndarray:
    """The dual quaternions of a joint's motion at each of ``positions`` ``(N,)``, as rows ``(8, N)``."""
    u = np.asarray(axis, dtype=float)
    out = np.zeros((8, len(positions)))
    if kind in ("revolute", "continuous"):
        u = u / np.linalg.norm(u)
        out[0] = np.cos(positions / 2)
        out[1:4] = np.sin(positions / 2) * u[:, None]
    elif kind == "prismatic":
        out[0] = 1.0
        out[5:8] = 0.5 * positions * (u / np.linalg.norm(u))[:, None]
    else:
        out[0] = 1.0
    return out


class JointHistory:
    """Stamped positions of one joint, with its type, axis and fixed origin.

    Parameters
    ----------
    kind : {"revolute", "continuous", "prismatic"}
    axis : 3 numbers
    origin : (8,) array
        ``tf_parent_origin``, the fixed part of the edge.
    interpolation : {"linear", "step"}
    """

    __slots__ = ("kind", "axis", "origin", "interpolation", "_held")

    batched = False  # the time queries take its edges one joint at a time, through ``values``

    def __init__(self, kind: str, axis: tuple[float, float, float], origin: np.ndarray, interpolation: str) -> None:
        self.kind, self.axis, self.origin = kind, axis, origin.copy()
        self.interpolation = interpolation
        self._held = EdgeHistory("step")

    def __len__(self) -> int:
        return len(self._held)

    def copy(self) -> JointHistory:
        other = JointHistory(self.kind, self.axis, self.origin, self.interpolation)
        other._held = self._held.copy()
        return other

    @property
    def stamps(self) -> np.ndarray:
        """The stamps, sorted (a view)."""
        return self._held.stamps

    @property
    def positions(self) -> np.ndarray:
        """The positions at ``stamps`` (a view)."""
        return self._held.samples[:, 0]

    @property
    def samples(self) -> np.ndarray:
        """The edges at ``stamps``, ``(N, 8)``."""
        return self._edges(self.positions).T

    def time_range(self) -> tuple[float, float] | None:
        return self._held.time_range()

    def latest(self) -> np.ndarray | None:
        """The edge at the newest sample, ``None`` when empty."""
        return None if len(self) == 0 else self._edges(self.positions[-1:])[:, 0]

    def latest_position(self) -> float:
        return float(self.positions[-1])

    def insert(self, stamps: np.ndarray, positions: np.ndarray, window: float | None, frame: str) -> None:
        """Add ``positions`` (checked) at ``stamps`` (a float or ``(N,)``); as ``EdgeHistory.insert``."""
        positions = np.atleast_1d(positions)
        rows = np.zeros((len(positions), 8))
        rows[:, 0] = positions
        self._held.insert(stamps, rows, window, frame)

    def check_window(self, stamps: np.ndarray, window: float | None, frame: str) -> None:
        self._held.check_window(np.atleast_1d(stamps), window, frame)

    def remove(self, t: float) -> bool:
        return self._held.remove(t)

    def clear(self) -> None:
        self._held.clear()

    def jumps_back(self, stamps: np.ndarray, threshold: float) -> bool:
        return self._held.jumps_back(np.atleast_1d(stamps), threshold)

    def check(self, times: np.ndarray, tolerance: float, frame: str, parent: str | None) -> None:
        """Raise ``ExtrapolationError`` (naming the edge) unless every one of ``times`` has data."""
        self._held.check(times, tolerance, frame, parent)

    def value_at(self, t: float, tolerance: float, frame: str, parent: str | None) -> list[float]:
        """The edge at one time ``t`` (checked here), as 8 floats."""
        self._held.bracket_at(t, tolerance, frame, parent)
        return self.values(np.array([t]))[:, 0].tolist()

    def position_at(self, times: np.ndarray) -> np.ndarray:
        """The position at each of ``times`` ``(N,)`` (call ``check`` first; the ends hold)."""
        p = self.positions
        lo, hi, s = bracket(self.stamps, times)
        later = p.take(hi)
        if self.interpolation == "step":
            return np.where(s >= 1.0, later, p.take(lo))
        earlier = p.take(lo)
        return np.where(s >= 1.0, later, earlier + s * (later - earlier))

    def values(self, times: np.ndarray) -> np.ndarray:
        """The edge at each of ``times`` ``(N,)`` (call ``check`` first), as rows ``(8, N)``."""
        return self._edges(self.position_at(times))

    def _edges(self, positions: np.ndarray) -> np.ndarray:
        motion = joint_motion_rows(self.kind, self.axis, positions)
        return q.dqmul_rows(np.broadcast_to(self.origin[:, None], motion.shape), motion)


def check_joint_method(method: object, frame: str) -> str:
    """``method`` if a joint's position can be interpolated so, else a ``FrameTreeError`` naming ``frame``."""
    if method not in JOINT_METHODS:
        raise FrameTreeError(f"frame {frame!r}: a joint interpolates its position: interpolation expected "
                             f"one of {', '.join(map(repr, JOINT_METHODS))}, got {method!r}")
    return method
