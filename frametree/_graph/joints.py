"""Joints: edges that move with a joint position, ``tf_parent_child = tf_origin * motion(position)``.

``JointFrames`` is the mixin half of ``FrameTree`` with the public methods over the tree's
``JointTable`` (``joint``); every change goes through the tree's own edge storage, so cached
poses are invalidated exactly as for ``set_transform``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._errors import FrameTreeError, UnknownFrameError
from .._transform import Transform
from .common import _ROOT
from .history import seconds
from .jointhistory import JointHistory, check_joint_method
from .timed import times_of

from .joint import Joint
from .store import FrameStore

__all__ = ["JointFrames"]

class JointFrames(FrameStore):
    """Joints: the mixin half of ``FrameTree`` over the ``JointTable`` its storage holds in ``_joints``."""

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
            lead = self._dynamic.get(self._joints.by_name[mimic.joint])
            if lead is not None and len(lead):  # it will follow every sample of a moving leader
                self._check_follower(joint, lead.positions, mimic.multiplier * lead.positions + mimic.offset,
                                     lead.stamps)
            lead_position = others[mimic.joint].position
            self._check_follower(joint, lead_position, mimic.multiplier * lead_position + mimic.offset, None)
            joint = dataclasses.replace(joint, position=mimic.multiplier * lead_position + mimic.offset)
        return joint

    def _store_joint(self, i: int, joint: Joint, origin: np.ndarray) -> None:
        """Make ``i``'s edge ``joint``'s (checked and named) with ``origin``."""
        self._joints.drop(i)
        self._joints.joint[i] = joint
        self._joints.origin[i] = origin.copy()
        self._joints.by_name[joint.name] = i
        lead = None if joint.mimic is None else self._dynamic.get(self._joints.by_name[joint.mimic.joint])
        if lead is not None:  # it follows a moving joint: it moves with it, at every time
            history = JointHistory(joint.type, joint.axis, origin, lead.interpolation)
            if len(lead):
                history.insert(lead.stamps, joint.mimic.multiplier * lead.positions + joint.mimic.offset,
                               None, self._names[i] or "")
            self._dynamic[i] = history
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
            if i in self._dynamic and i in self._joints:
                raise FrameTreeError(f"frame {frame!r} has a moving joint: make it static first with "
                                     f"tree.make_static({frame!r})")
            self._joints.drop(i)
        else:
            joint = self._checked_joint(frame, joint, i, self._parent[i], i in self._dynamic)
            origin = self._joints.origin[i] if i in self._joints else self._local[i]
            self._store_joint(i, joint, origin)
            if i in self._dynamic:  # it follows a moving joint
                self._reanchor(i)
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

    def joint_positions(self, *, at: Any = None) -> dict[str, Any]:
        """Every non-fixed joint's position (radians or length units), by joint name.

        ``at`` (seconds, a number or an array of N): moving joints' positions interpolated
        there (an array of N each; static joints hold theirs at every time), checked as
        ``pose(..., at=)`` checks (``ExtrapolationError`` outside their samples). ``None``:
        the present positions (a moving joint's newest sample).
        """
        table = self._joints
        moving = {name: i for name, i in table.by_name.items() if table.joint[i].type != "fixed"}
        if at is None:
            return {name: table.joint[i].position for name, i in moving.items()}
        times, single = times_of(at)
        out: dict[str, Any] = {}
        for name, i in moving.items():
            history = self._dynamic.get(i)
            if history is None:
                value = np.full(len(times), table.joint[i].position)
            else:
                history.check(times, self.extrapolation, self._names[i], self._names[self._parent[i]])
                value = history.position_at(times)
            out[name] = float(value[0]) if single else value
        return out

    def joint_samples(self, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """A moving joint frame's stamps ``(N,)`` and joint positions ``(N,)``, in time order (copies)."""
        i = self._id(frame)
        history = self._dynamic.get(i)
        if history is None or i not in self._joints:
            raise FrameTreeError(f"frame {frame!r} is not a moving joint: it holds no joint positions over time")
        return history.stamps.copy(), history.positions.copy()

    def _with_followers(self, i: int) -> list[int]:
        """Joint slot ``i`` and the slots of every joint that follows it, to any depth."""
        table = self._joints
        out, names = [i], {table.joint[i].name}
        changed = True
        while changed:
            changed = False
            for k, joint in table.joint.items():
                if k not in out and joint.mimic is not None and joint.mimic.joint in names:
                    out.append(k)
                    names.add(joint.name)
                    changed = True
        return out

    def _joint_dynamic(self, name: str, i: int, interpolation: str, stamp: Any) -> None:
        """``make_dynamic`` for joint frame ``name`` (slot ``i``): it and its followers take position histories."""
        joint = self._joints.joint[i]
        if joint.type == "fixed":
            raise FrameTreeError(f"frame {name!r} has a fixed joint: it does not move; remove the joint first "
                                 f"with tree.set_joint({name!r}, None) to give the frame samples of poses")
        if joint.mimic is not None:
            raise FrameTreeError(f"joint {joint.name!r} mimics {joint.mimic.joint!r}: it moves when that one "
                                 "does; make that one dynamic instead")
        method = check_joint_method(interpolation, name)
        stamps = None if stamp is None else seconds(stamp, f"frame {name!r}: stamp")
        version = self._bump()
        for k in self._with_followers(i):
            follower = self._joints.joint[k]
            history = JointHistory(follower.type, follower.axis, self._joints.origin[k], method)
            if stamps is not None:
                history.insert(stamps, np.array([follower.position]), self.history, self._names[k])
            self._dynamic[k] = history
            self._stamp[k] = version
            self._reanchor(k)

    def _joint_remove_sample(self, i: int, t: float) -> None:
        """``remove_sample`` for moving joint slot ``i``: its position at ``t``, and its followers'."""
        joint = self._joints.joint[i]
        if joint.mimic is not None:
            raise FrameTreeError(f"joint {joint.name!r} mimics {joint.mimic.joint!r}: its positions are that "
                                 "one's; drop the sample there")
        version = self._bump()
        for k in self._with_followers(i):
            history = self._dynamic[k]
            history.remove(t)
            self._joints.joint[k] = dataclasses.replace(self._joints.joint[k], position=history.latest_position())
            self._local[k] = self._joints.edge(k)
            self._stamp[k] = version

    def _joint_static(self, name: str, i: int, transform: Any) -> None:
        """``make_static`` for joint frame ``name`` (slot ``i``): it and its followers keep their newest positions."""
        joint = self._joints.joint[i]
        if transform is not None:
            raise FrameTreeError(f"frame {name!r} has a joint: it keeps its newest position; set its origin "
                                 f"with tree.set_transform({name!r}, ...) after")
        if joint.mimic is not None and self._joints.by_name[joint.mimic.joint] in self._dynamic:
            raise FrameTreeError(f"joint {joint.name!r} mimics {joint.mimic.joint!r}: it moves when that one "
                                 "does; make that one static instead")
        version = self._bump()
        for k in self._with_followers(i):
            del self._dynamic[k]
            self._local[k] = self._joints.edge(k)
            self._stamp[k] = version
            self._reanchor(k)

    def _joint_slot(self, name: Any) -> int:
        try:
            return self._joints.by_name[name]
        except (KeyError, TypeError):
            close = difflib.get_close_matches(name, self._joints.by_name, n=1) if isinstance(name, str) else []
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UnknownFrameError(name, f"unknown joint {name!r}{hint}") from None

    def set_joint_positions(self, positions: Mapping[str, Any], *, clamp: bool = False, stamp: Any = None) -> None:
        """Move joints: ``{joint name: position}`` in radians or length units.

        All or nothing, in one version step: a position outside its joint's limits is
        refused (naming the joint and its limits) unless ``clamp=True`` brings it to the
        nearest limit; an unknown joint, a fixed one or one that mimics another is refused.
        Mimicking joints follow their leaders; one that would leave its own limits refuses
        the whole call (clamped or not), naming it, its limits and the leader's range that
        keeps it within them. Everything is checked before anything changes.

        A moving joint (made so with ``make_dynamic``) takes stamped samples instead:
        ``stamp`` seconds and a number per joint, or an array of N stamps and N positions
        per joint, each sample checked against the limits. Its edge at a time is then
        ``origin * motion(position(t))``, the position interpolated between samples (see
        ``make_dynamic``). A stamp for a static joint, or none for a moving one, is refused.
        """
        if not isinstance(positions, Mapping):
            raise FrameTreeError(f"joint positions: expected a mapping of joint names to numbers, "
                                 f"got {type(positions).__name__}")
        stamps = None if stamp is None else seconds(stamp, "joint positions: stamp")
        table = self._joints
        new: dict[int, np.ndarray] = {}
        for name, value in positions.items():
            i = self._joint_slot(name)
            new[i] = self._checked_positions(name, i, value, clamp, stamps)
        changed = True
        while changed:  # followers, to any depth (loops were refused when they were made)
            changed = False
            for i, joint in table.joint.items():
                if joint.mimic is None or i in new:
                    continue
                lead = new.get(table.by_name[joint.mimic.joint])
                if lead is not None:
                    new[i] = joint.mimic.multiplier * lead + joint.mimic.offset
                    self._check_follower(joint, lead, new[i], stamps)
                    changed = True
        if not new:
            return
        jumped: set[int] = set()  # moving joints whose stamps jump back (``jump_back``): cleared first
        if stamps is not None:  # refused before any history changes, not half way
            if self.jump_back is not None:
                for i in new:
                    if table.joint[i].mimic is None and self._dynamic[i].jumps_back(stamps, self.jump_back):
                        jumped.update(self._with_followers(i))
            for i in new:
                if i not in jumped:
                    self._dynamic[i].check_window(stamps, self.history, self._names[i])
        version = self._bump()
        for i in jumped:
            self._dynamic[i].clear()
        for i, value in new.items():
            if stamps is None:
                table.joint[i] = dataclasses.replace(table.joint[i], position=float(value))
            else:
                history = self._dynamic[i]
                history.insert(stamps, value, self.history, self._names[i])
                table.joint[i] = dataclasses.replace(table.joint[i], position=history.latest_position())
            self._local[i] = table.edge(i)
            self._stamp[i] = version

    @staticmethod
    def _check_follower(joint: Joint, lead: Any, value: Any, stamps: np.ndarray | None) -> None:
        """Refuse (naming ``joint`` and its limits) a follower's ``value`` outside its limits,
        ``lead`` its leader's position(s) that put it there; before anything changes."""
        if joint.limits is None:
            return
        lower, upper = joint.limits
        values = np.atleast_1d(value)
        outside = np.flatnonzero((values < lower) | (values > upper))
        if not len(outside):
            return
        k = int(outside[0])
        mimic = joint.mimic
        at = "" if stamps is None else f" at t={float(np.atleast_1d(stamps)[k])!r}"
        lead_k = float(np.atleast_1d(lead)[k])
        if mimic.multiplier == 0.0:
            keep = "nothing the leader does moves it: fix its offset"
        else:
            ends = sorted(((lower - mimic.offset) / mimic.multiplier, (upper - mimic.offset) / mimic.multiplier))
            keep = f"keep {mimic.joint!r} within [{ends[0]!r}, {ends[1]!r}] for it"
        raise FrameTreeError(
            f"joint {joint.name!r} (it mimics {mimic.joint!r}: {mimic.multiplier!r} * position + "
            f"{mimic.offset!r}): position: {joint.limit_problem(float(values[k]))}{at}, when {mimic.joint!r} is at "
            f"{lead_k!r}; {keep} (nothing changed)")

    def _checked_positions(self, name: str, i: int, value: Any, clamp: bool, stamps: np.ndarray | None) -> Any:
        """Joint ``name``'s (at slot ``i``) new position(s) ``value``, checked (and clamped)."""
        joint = self._joints.joint[i]
        if joint.type == "fixed":
            raise FrameTreeError(f"joint {name!r} is fixed: it has no position to set")
        if joint.mimic is not None:
            raise FrameTreeError(f"joint {name!r} mimics {joint.mimic.joint!r}: set that one instead")
        frame = self._names[i]
        if (stamps is None) == (i in self._dynamic):
            raise FrameTreeError(
                f"joint {name!r} is moving: give the positions' time with set_joint_positions(..., stamp=t), "
                f"or make it static on purpose with tree.make_static({frame!r})" if stamps is None else
                f"joint {name!r} is static: a stamped position needs a moving joint; make it one on purpose "
                f"with tree.make_dynamic({frame!r})")
        if stamps is None:  # one position: plain floats (a static set stays as fast as it was)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not math.isfinite(value):
                raise FrameTreeError(f"joint {name!r}: position: expected a finite number, got {value!r}")
            position = float(value)
            if clamp and joint.limits is not None:
                position = min(max(position, joint.limits[0]), joint.limits[1])
            problem = joint.limit_problem(position)
            if problem:
                raise FrameTreeError(f"joint {name!r}: position: {problem} (pass clamp=True to clamp)")
            return position
        arr = np.asarray(value) if isinstance(value, (int, float, np.number, list, tuple, np.ndarray)) \
            and not isinstance(value, bool) else np.asarray(None)
        if arr.dtype.kind not in "iuf" or arr.shape != stamps.shape or not np.all(np.isfinite(arr)):
            what = "a finite number" if not stamps.shape else f"{stamps.shape[0]} finite numbers (one per stamp)"
            raise FrameTreeError(f"joint {name!r}: position: expected {what}, got {value!r}")
        arr = arr.astype(float)
        if joint.limits is not None:
            if clamp:
                arr = np.clip(arr, *joint.limits)
            outside = np.flatnonzero((arr < joint.limits[0]) | (arr > joint.limits[1]))
            if len(outside):
                k = int(outside[0])
                raise FrameTreeError(f"joint {name!r}: position: {joint.limit_problem(float(arr.flat[k]))} "
                                     f"(at t={float(stamps.flat[k])!r}; pass clamp=True to clamp)")
        return arr

    def _set_joint_origin(self, i: int, dq: np.ndarray) -> None:
        self._joints.origin[i] = dq.copy()
        history = self._dynamic.get(i)
        if history is not None:
            history.origin = dq.copy()
        self._local[i] = self._joints.edge(i)

