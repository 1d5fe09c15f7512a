"""Joints: edges that move with a joint position, ``tf_parent_child = tf_origin * motion(position)``.

``Joint`` describes one joint (its type, axis, limits, position, its name and what it
mimics). ``JointTable`` is what a ``FrameTree`` holds: per joint frame (by slot) its joint
and its fixed origin, and the map from joint names to slots (URDF joint names differ from
link names). ``JointFrames`` is the mixin half of ``FrameTree`` with the public methods;
every change goes through the tree's own edge storage, so cached poses are invalidated
exactly as for ``set_transform``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _quaternion as q
from .._errors import FrameTreeError, UnknownFrameError
from .._transform import Transform
from .common import _ROOT

__all__ = ["JOINT_TYPES", "Joint", "JointFrames", "JointTable", "Mimic", "joint_motion"]

#: The joint types: ``fixed`` (no motion), ``revolute`` (a turn about ``axis``, within
#: ``limits``), ``continuous`` (a turn without limits), ``prismatic`` (a slide along ``axis``).
JOINT_TYPES = ("fixed", "revolute", "continuous", "prismatic")
_MOVING = ("revolute", "continuous", "prismatic")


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
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    limits: tuple[float, float] | None = None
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
        if self.mimic is not None and self.type not in _MOVING:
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
    """The dual quaternion of a joint's motion: a turn of ``position`` about, or a slide along, ``axis``."""
    u = np.asarray(axis, dtype=float)
    dq = np.zeros(8)
    if kind in ("revolute", "continuous"):
        u = u / np.linalg.norm(u)
        dq[0] = math.cos(position / 2)
        dq[1:4] = math.sin(position / 2) * u
    elif kind == "prismatic":
        dq[0] = 1.0
        dq[5:8] = 0.5 * position * u / np.linalg.norm(u)
    else:
        dq[0] = 1.0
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


class JointFrames:
    """Joints: the mixin half of ``FrameTree`` that holds a ``JointTable`` in ``_joints``."""

    _joints: JointTable

    def _checked_joint(self, frame: str, joint: Any, slot: int | None, parent: int, dynamic: bool) -> Joint:
        """``joint`` named, after every check for ``frame`` (at ``slot``, ``None`` if new), so a refusal changes nothing."""
        if not isinstance(joint, Joint):
            raise FrameTreeError(f"frame {frame!r}: joint: expected a Joint, got {type(joint).__name__}")
        if parent == _ROOT:
            raise FrameTreeError(f"frame {frame!r}: a root (no parent) has no joint; give it a parent")
        if dynamic:
            raise FrameTreeError(f"frame {frame!r} is dynamic: its edge is a history, not a joint; "
                                 f"make it static first with tree.make_static({frame!r})")
        name = frame if joint.name is None else joint.name
        owner = self._joints.by_name.get(name)
        if owner is not None and owner != slot:
            raise FrameTreeError(f"frame {frame!r}: joint name {name!r} is taken by frame {self._names[owner]!r}")
        joint = dataclasses.replace(joint, name=name)
        if joint.mimic is not None:  # it starts where its leader puts it
            others = {j.name: j for s, j in self._joints.joint.items() if s != slot}
            self._mimic_order({**others, name: joint})
            mimic = joint.mimic
            joint = dataclasses.replace(joint, position=mimic.multiplier * others[mimic.joint].position + mimic.offset)
        return joint

    def _store_joint(self, i: int, joint: Joint, origin: np.ndarray) -> None:
        """Make ``i``'s edge ``joint``'s (checked and named) with ``origin``."""
        self._joints.drop(i)
        self._joints.joint[i] = joint
        self._joints.origin[i] = origin.copy()
        self._joints.by_name[joint.name] = i
        self._local[i] = self._joints.edge(i)

    def _mimic_order(self, names: Mapping[str, Joint]) -> None:
        """Refuse a mimic of an unknown joint, or a loop of mimics (``names``: joint name to joint)."""
        for name, joint in names.items():
            seen = [name]
            while joint.mimic is not None:
                leader = joint.mimic.joint
                if leader not in names:
                    raise FrameTreeError(f"joint {seen[-1]!r}: mimic: unknown joint {leader!r}")
                if leader in seen:
                    raise FrameTreeError(f"joint {name!r}: mimic: a loop of mimics ({' -> '.join(seen + [leader])})")
                seen.append(leader)
                joint = names[leader]

    def set_joint(self, frame: str, joint: Joint | None) -> None:
        """Give ``frame``'s edge a joint (its present edge becomes the origin), or take it away.

        ``None`` removes the joint and keeps the edge where the joint put it.
        """
        i = self._id(frame)
        if joint is None:
            self._joints.drop(i)
        else:
            joint = self._checked_joint(frame, joint, i, self._parent[i], i in self._dynamic)
            origin = self._joints.origin[i] if i in self._joints else self._local[i]
            self._store_joint(i, joint, origin)
        self._stamp[i] = self._bump()

    def joint(self, frame: str) -> Joint | None:
        """``frame``'s joint (with its present position), or ``None``."""
        return self._joints.joint.get(self._id(frame))

    def joint_origin(self, frame: str) -> Transform:
        """``tf_parent_origin``: the fixed part of a joint frame's edge (the edge itself for others)."""
        i = self._id(frame)
        return Transform._wrap(self._joints.origin.get(i, self._local[i]).copy())

    def joints(self) -> dict[str, str]:
        """Joint names to their child frames, in the order the joints were made."""
        return {name: self._names[i] for name, i in self._joints.by_name.items()}

    def joint_positions(self) -> dict[str, float]:
        """Every moving joint's position (radians or length units), by joint name."""
        return {name: self._joints.joint[i].position for name, i in self._joints.by_name.items()
                if self._joints.joint[i].type != "fixed"}

    def _joint_slot(self, name: Any) -> int:
        try:
            return self._joints.by_name[name]
        except (KeyError, TypeError):
            close = difflib.get_close_matches(name, self._joints.by_name, n=1) if isinstance(name, str) else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UnknownFrameError(name, f"unknown joint {name!r}{hint}") from None

    def set_joint_positions(self, positions: Mapping[str, float], *, clamp: bool = False) -> None:
        """Move joints: ``{joint name: position}`` in radians or length units.

        All or nothing, in one version step: a position outside its joint's limits is
        refused (naming the joint and its limits) unless ``clamp=True`` brings it to the
        nearest limit; an unknown joint, a fixed one or one that mimics another is refused.
        Mimicking joints follow their leaders.
        """
        if not isinstance(positions, Mapping):
            raise FrameTreeError(f"joint positions: expected a mapping of joint names to numbers, "
                                 f"got {type(positions).__name__}")
        table = self._joints
        new: dict[int, Joint] = {}
        for name, value in positions.items():
            i = self._joint_slot(name)
            joint = table.joint[i]
            if joint.type == "fixed":
                raise FrameTreeError(f"joint {name!r} is fixed: it has no position to set")
            if joint.mimic is not None:
                raise FrameTreeError(f"joint {name!r} mimics {joint.mimic.joint!r}: set that one instead")
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(value):
                raise FrameTreeError(f"joint {name!r}: position: expected a finite number, got {value!r}")
            value = float(value)
            if clamp and joint.limits is not None:
                value = min(max(value, joint.limits[0]), joint.limits[1])
            problem = joint.limit_problem(value)
            if problem:
                raise FrameTreeError(f"joint {name!r}: position: {problem} (pass clamp=True to clamp)")
            new[i] = dataclasses.replace(joint, position=value)
        changed = True
        while changed:  # followers, to any depth (loops were refused when they were made)
            changed = False
            for i, joint in table.joint.items():
                if joint.mimic is None or i in new:
                    continue
                lead = new.get(table.by_name[joint.mimic.joint])
                if lead is not None:
                    new[i] = dataclasses.replace(joint, position=joint.mimic.multiplier * lead.position
                                                 + joint.mimic.offset)
                    changed = True
        if not new:
            return
        version = self._bump()
        for i, joint in new.items():
            table.joint[i] = joint
            self._local[i] = table.edge(i)
            self._stamp[i] = version

    def _set_joint_origin(self, i: int, dq: np.ndarray) -> None:
        self._joints.origin[i] = dq.copy()
        self._local[i] = self._joints.edge(i)

