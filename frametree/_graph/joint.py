"""One joint and a tree's table of them: ``Joint``, ``Mimic``, ``JointTable``.

``Joint`` describes one joint (its type, axis, limits, position, its name and what it
mimics); ``joint_motion`` is the edge a position gives, ``tf_parent_child = tf_origin *
motion(position)``. ``JointTable`` is what a ``FrameTree`` holds: per joint frame (by slot)
its joint and its fixed origin, and the map from joint names to slots (URDF joint names
differ from link names).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import _quaternion as q
from .._errors import FrameTreeError
from .._transform import Transform

__all__ = ["JOINT_TYPES", "MOVING", "Joint", "JointTable", "Mimic", "joint_motion"]

#: The joint types: ``fixed`` (no motion), ``revolute`` (a turn about ``axis``, within
#: ``limits``), ``continuous`` (a turn without limits), ``prismatic`` (a slide along ``axis``).
JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic")
MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class Mimic:
    """A joint whose position is ``multiplier * position(joint) + offset`` (URDF's ``<mimic>``)."""

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Joint:
    """A joint between a frame and its parent.

    Parameters
    ----------
    type : {"fixed", "revolute", "continuous", "prismatic"}
    axis : 3 numbers
        The axis of motion in the joint's origin frame (any non-zero length; the motion uses
        it normalised). URDF's default, ``(1, 0, 0)``.
    limits : (lower, upper), optional
        Radians (revolute) or length units (prismatic); ``None`` for no limits. Refused on
        fixed and continuous joints.
    position : float
        Radians or length units, within ``limits``.
    name : str, optional
        The joint's name (URDF joints are named apart from their links); by default the
        child frame's name.
    mimic : Mimic, optional
        The position follows another joint's; it is not set on its own.

    Examples
    --------
    >>> from frametree import FrameTree, Joint, Transform
    >>> tree = FrameTree()
    >>> tree.add_frame("base")
    >>> tree.add_frame("arm", "base", Transform.from_translation([0, 0, 1]),
    ...                joint=Joint("revolute", axis=[0, 0, 1], limits=(-2.9, 2.9)))
    >>> tree.add_frame("hand", "arm", Transform.from_translation([1, 0, 0]))
    >>> tree.set_joint_positions({"arm": 1.5707963267948966})
    >>> tree.pose("hand", relative_to="base").translation.round(6) + 0.0
    array([0., 1., 1.])
    """

    type: str
    axis: Sequence[float] = (1.0, 0.0, 0.0)  # any 3 numbers; kept as a tuple of floats
    limits: Sequence[float] | None = None  # (lower, upper); kept as a tuple of floats
    position: float = 0.0
    name: str | None = None
    mimic: Mimic | None = None

    def __post_init__(self) -> None:
        label = f"joint {self.name!r}: " if self.name is not None else "joint: "
        if self.type not in JOINT_TYPES:
            raise FrameTreeError(f"{label}type: expected one of {', '.join(JOINT_TYPES)}, got {self.type!r}")
        try:
            axis = tuple(float(v) for v in self.axis)
        except (TypeError, ValueError):
            raise FrameTreeError(f"{label}axis: expected 3 numbers, got {self.axis!r}") from None
        if len(axis) != 3 or not all(math.isfinite(v) for v in axis):
            raise FrameTreeError(f"{label}axis: expected 3 finite numbers, got {list(self.axis)!r}")
        if self.type != "fixed" and math.hypot(*axis) < 1e-12:
            raise FrameTreeError(f"{label}axis: expected a non-zero vector, got {list(axis)}")
        object.__setattr__(self, "axis", axis)
        if self.limits is not None:
            if self.type not in ("revolute", "prismatic"):
                raise FrameTreeError(f"{label}limits: a {self.type} joint has none, got {list(self.limits)!r}")
            try:
                lower, upper = (float(v) for v in self.limits)
            except (TypeError, ValueError):
                raise FrameTreeError(f"{label}limits: expected [lower, upper], got {self.limits!r}") from None
            if not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
                raise FrameTreeError(f"{label}limits: expected finite lower <= upper, got [{lower!r}, {upper!r}]")
            object.__setattr__(self, "limits", (lower, upper))
        if isinstance(self.position, bool) or not isinstance(self.position, (int, float, np.floating, np.integer)) \
                or not math.isfinite(self.position):
            raise FrameTreeError(f"{label}position: expected a finite number, got {self.position!r}")
        object.__setattr__(self, "position", float(self.position))
        if self.type == "fixed" and self.position != 0.0:
            raise FrameTreeError(f"{label}position: a fixed joint does not move, got {self.position!r}")
        problem = self.limit_problem(self.position)
        if problem:
            raise FrameTreeError(f"{label}position: {problem}")
        if self.mimic is not None and self.type not in MOVING:
            raise FrameTreeError(f"{label}mimic: a fixed joint does not move, so it mimics nothing")

    def limit_problem(self, position: float) -> str | None:
        """"expected a position within the limits, got ..." for ``position``, or ``None``."""
        if self.limits is None or self.limits[0] <= position <= self.limits[1]:
            return None
        unit = "rad" if self.type == "revolute" else "length units"
        return f"expected a position within [{self.limits[0]!r}, {self.limits[1]!r}] {unit}, got {position!r}"

    def motion(self, position: float | None = None) -> Transform:
        """``motion(axis, position)``: the turn or slide at ``position`` (default: the joint's own)."""
        return Transform._wrap(joint_motion(self.type, self.axis, self.position if position is None else position))


def joint_motion(kind: str, axis: tuple[float, float, float], position: float) -> np.ndarray:
    """The dual quaternion of a joint's motion: a turn of ``position`` about, or a slide along, ``axis``.

    (One position in scalar math: a static joint's edge is recomputed at every set, and
    numpy's per-call costs would double that; ``joint_motion_rows`` does many positions.)
    """
    dq = np.zeros(8)
    dq[0] = 1.0
    if kind in ("revolute", "continuous"):
        half = 0.5 * position
        dq[0] = math.cos(half)
        dq[1:4] = np.multiply(axis, math.sin(half) / math.hypot(*axis))
    elif kind == "prismatic":
        dq[5:8] = np.multiply(axis, 0.5 * position / math.hypot(*axis))
    return dq


class JointTable:
    """Per joint frame (by slot) its ``Joint`` and fixed origin; joint names to slots."""

    def __init__(self) -> None:
        self.joint: dict[int, Joint] = {}
        self.origin: dict[int, np.ndarray] = {}
        self.by_name: dict[str, int] = {}

    def __contains__(self, slot: object) -> bool:
        return slot in self.joint

    def copy(self) -> JointTable:
        other = JointTable()
        other.joint = dict(self.joint)
        other.origin = {k: v.copy() for k, v in self.origin.items()}
        other.by_name = dict(self.by_name)
        return other

    def edge(self, slot: int) -> np.ndarray:
        """``tf_origin * motion(position)`` for the joint at ``slot``."""
        joint = self.joint[slot]
        return q.dqmul(self.origin[slot], joint_motion(joint.type, joint.axis, joint.position))

    def drop(self, slot: int) -> None:
        joint = self.joint.pop(slot, None)
        if joint is None:
            return
        self.origin.pop(slot)
        name = next(n for n, s in self.by_name.items() if s == slot)
        del self.by_name[name]
        for k, other in self.joint.items():  # followers of a removed joint go their own way
            if other.mimic is not None and other.mimic.joint == name:
                self.joint[k] = dataclasses.replace(other, mimic=None)

    def reorigin(self, slot: int, edge: np.ndarray) -> None:
        """Keep ``edge`` as the whole edge: the origin becomes ``edge * inv(motion)``."""
        joint = self.joint[slot]
        motion = joint_motion(joint.type, joint.axis, joint.position)
        self.origin[slot] = q.dqmul(edge, q.dqconj(motion))
