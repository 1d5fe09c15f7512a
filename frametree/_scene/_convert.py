"""Validated frame models to transforms, in bulk.

Frames are grouped by how their pose is written (``FrameModel.pose_form``, plus the
Euler sequence), and each group becomes one stacked ``Transform`` built by one numpy
call to the matching constructor; the stacks are then put back in file order. So a
scene of 100 000 frames costs a handful of numpy calls, not 100 000 constructions.

The ``Transform`` constructors do all the checking (zero, NaN or infinite quaternions,
matrices with scale or reflection). When a group fails, its frames are retried one by
one to say which frames are wrong: that path runs only for bad files.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .._errors import TransformError
from .._graph import FrameTree, Joint, Mimic
from .._graph.covtable import blended, covariance_problem
from .._interpolate import bracket
from .._transform import Transform
from ._turns import Written, long_turns

if TYPE_CHECKING:  # (the fast path builds keyframes with this module, without pydantic)
    from ._models import FrameModel, JointModel, _Pose

__all__ = ["ConversionProblem", "Motion", "apply_joints", "convert_covariances", "convert_frames",
           "convert_keyframe_covariances", "convert_keyframes", "covariance_matrix", "joint_of"]

#: (index of the frame in the input, loc inside the frame, message)
ConversionProblem = tuple[int, tuple[Any, ...], str]

_ZERO3 = (0.0, 0.0, 0.0)

# form -> (the constructor arguments one frame gives, how to build from them (stacked or single), loc)
_Form = tuple[Callable[["FrameModel"], tuple[Any, ...]], Callable[..., Transform], tuple[Any, ...]]
T = Transform

_FORMS: dict[str, _Form] = {
    "identity": (lambda m: (), lambda t, deg: T.from_translation(t), ()),
    "translation": (lambda m: (), lambda t, deg: T.from_translation(t), ("translation",)),
    "dual_quaternion": (lambda m: (m.dual_quaternion.real + m.dual_quaternion.dual,),
                        lambda t, deg, dq: T.from_dual_quaternion(dq), ("dual_quaternion",)),
    "matrix": (lambda m: (m.matrix,), lambda t, deg, mat: T.from_matrix(mat), ("matrix",)),
    "rotation:wxyz": (lambda m: (m.rotation.wxyz,),
                      lambda t, deg, q: T.from_quaternion(q, translation=t), ("rotation", "wxyz")),
    "rotation:xyzw": (lambda m: (m.rotation.xyzw,),
                      lambda t, deg, q: T.from_quaternion(q, order="xyzw", translation=t), ("rotation", "xyzw")),
    "rotation:components": (lambda m: ((m.rotation.w, m.rotation.x, m.rotation.y, m.rotation.z),),
                            lambda t, deg, q: T.from_quaternion(q, translation=t), ("rotation",)),
    "rotation:axis_angle": (lambda m: (m.rotation.axis, m.rotation.angle),
                            lambda t, deg, axis, angle: T.from_axis_angle(axis, angle, degrees=deg, translation=t),
                            ("rotation", "axis")),
    "rotation:rpy": (lambda m: (m.rotation.rpy,),
                     lambda t, deg, rpy: T.from_rpy(rpy, degrees=deg, translation=t), ("rotation", "rpy")),
    "rotation:euler": (lambda m: (m.rotation.sequence, m.rotation.euler),
                       lambda t, deg, seq, angles: T.from_euler(seq if isinstance(seq, str) else seq[0], angles,
                                                                degrees=deg, translation=t),
                       ("rotation", "euler")),
    "rotation:matrix": (lambda m: (m.rotation.matrix,),
                        lambda t, deg, mat: T.from_rotation_matrix(mat, translation=t), ("rotation", "matrix")),
}


def _group_key(m: FrameModel) -> str:
    form = m.pose_form
    if form == "rotation:euler":
        return form + ":" + m.rotation.sequence
    return form


def _short(exc: TransformError) -> str:
    """A Transform message without its leading "what:" (the loc says what)."""
    text = str(exc)
    cut = text.find(": expected")
    return text[cut + 2:] if cut >= 0 else text


def convert_frames(models: Sequence[_Pose], angle_unit: str = "deg"
                   ) -> tuple[Transform | None, list[ConversionProblem]]:
    """One stacked ``Transform`` for ``models`` (in order), or ``None`` and the problems.

    ``angle_unit`` (``"deg"`` or ``"rad"``) applies to axis-angle, rpy and Euler angles.
    """
    degrees = angle_unit == "deg"
    groups: dict[str, list[int]] = {}
    for i, m in enumerate(models):
        groups.setdefault(_group_key(m), []).append(i)
    stacks: list[Transform] = []
    order: list[int] = []
    problems: list[ConversionProblem] = []
    for key, idx in groups.items():
        read, build, loc = _FORMS[key.rsplit(":", 1)[0] if key.startswith("rotation:euler:") else key]
        members = [models[i] for i in idx]
        per_frame = [read(m) for m in members]
        t = np.array([m.translation if m.translation is not None else _ZERO3 for m in members], dtype=float)
        try:
            stacks.append(build(t, degrees, *(list(col) for col in zip(*per_frame))))
            order.extend(idx)
        except TransformError:
            for i, args, ti in zip(idx, per_frame, t):
                try:
                    build(ti, degrees, *args)
                except TransformError as exc:
                    problems.append((i, loc, _short(exc)))
    if problems:
        return None, sorted(problems)
    if not models:
        return Transform.identity(0), []
    stack = Transform.concatenate(stacks) if len(stacks) > 1 else stacks[0]
    if len(stacks) > 1:
        inverse = np.empty(len(order), dtype=np.int64)
        inverse[np.asarray(order)] = np.arange(len(order))
        stack = stack[inverse]
    return stack, []


#: A moving frame as the file gives it: (index of the frame, interpolation, stamps, samples)
Motion = tuple[int, str, np.ndarray, Transform]


def convert_keyframes(models: Sequence[FrameModel], angle_unit: str = "deg"
                      ) -> tuple[list[Motion], list[ConversionProblem]]:
    """The keyframes of every frame of ``models`` that has them, converted in one bulk call
    (but a joint frame's, which are positions, for ``apply_joints``); keyframes a half turn or
    more apart about one axis get intermediate samples, and those that cannot are refused
    (``_turns``).

    Problems carry the frame's index and a loc inside it (``("keyframes", 2, "rotation")``).
    """
    owners = [(i, k) for i, m in enumerate(models) if m.keyframes and m.joint is None
              for k in range(len(m.keyframes))]
    stack, problems = convert_frames([models[i].keyframes[k] for i, k in owners], angle_unit)
    if stack is None:
        return [], [(owners[j][0], ("keyframes", owners[j][1], *loc), msg) for j, loc, msg in problems]
    moving: list[tuple[int, str, np.ndarray, Transform]] = []
    start = 0
    for i, m in enumerate(models):
        if m.keyframes is not None and m.joint is None:  # a joint's keyframes are positions: apply_joints
            end = start + len(m.keyframes)
            moving.append((i, m.interpolation or "linear", np.array([f.t for f in m.keyframes]), stack[start:end]))
            start = end
    turned, refused = long_turns([(Written.of(models[i].keyframes), stamps, samples, method)
                                  for i, method, stamps, samples in moving], angle_unit == "deg")
    if refused:
        return [], [(moving[f][0], ("keyframes", k, *(("rotation",) if models[moving[f][0]].keyframes[k].rotation
                                                      is not None else ())), msg) for f, k, msg in refused]
    return [(i, method, *got) for (i, method, _, _), got in zip(moving, turned)], []


def covariance_matrix(written: Any) -> Any:
    """A validated ``covariance:`` (``FrameModel``) as the 6x6 it stands for: its rows as written, or
    the diagonal matrix of ``{diagonal: variances}`` or ``{sigma: standard deviations}`` (squared)."""
    if isinstance(written, dict):
        ((key, six),) = written.items()
        return np.diag(np.square(np.array(six, dtype=float)) if key == "sigma" else np.array(six, dtype=float))
    return written


def convert_covariances(models: Sequence[FrameModel]) -> tuple[list[tuple[int, np.ndarray]], list[ConversionProblem]]:
    """``(index, 6x6)`` of every frame of ``models`` with a ``covariance:``, or the problems (a matrix that is
    not symmetric or not positive semi-definite), each at ``("covariance",)``."""
    found, problems = [], []
    for i, m in enumerate(models):
        if m.covariance is not None:
            cov, problem = covariance_problem(covariance_matrix(m.covariance))
            if cov is None:
                problems.append((i, ("covariance",), str(problem)))
            else:
                found.append((i, cov))
    return found, problems


def convert_keyframe_covariances(models: Sequence[FrameModel], motions: Sequence[Motion]
                                 ) -> tuple[dict[int, np.ndarray], list[ConversionProblem]]:
    """The covariances of each moving frame's samples whose keyframes carry some, by frame index:
    ``(N, 6, 6)`` for the motion's ``N`` stamps, all NaN for a sample without its own; or the
    problems, each at its keyframe (``("keyframes", 2, "covariance")``).

    A sample ``_turns`` added between two keyframes gets the blend of theirs at its time
    (``blended``, the rule a query between them follows), so the tree answers as the file says.
    """
    found: dict[int, np.ndarray] = {}
    problems: list[ConversionProblem] = []
    for i, method, stamps, _ in motions:
        keyframes = models[i].keyframes
        if not any(f.covariance is not None for f in keyframes):
            continue
        kept: dict[float, np.ndarray] = {}
        for k, f in enumerate(keyframes):
            if f.covariance is not None:
                cov, problem = covariance_problem(covariance_matrix(f.covariance))
                if cov is None:
                    problems.append((i, ("keyframes", k, "covariance"), str(problem)))
                else:
                    kept[float(f.t)] = cov
        edge = covariance_problem(covariance_matrix(models[i].covariance))[0] if models[i].covariance is not None \
            else None
        written = np.array([f.t for f in keyframes], dtype=float)
        has = np.array([t in kept for t in written.tolist()])
        lo, hi, _ = bracket(written, stamps)
        at_keyframe = np.isin(stamps, written)
        # a keyframe's own, and an added sample's where a keyframe around it has one
        own = np.where(at_keyframe, has[np.searchsorted(written, stamps).clip(0, len(written) - 1)], has[lo] | has[hi])
        out = np.full((len(stamps), 6, 6), np.nan)
        out[own] = blended(written, kept, edge, stamps[own], method == "step")
        found[i] = out
    return ({}, problems) if problems else (found, [])


def radians_per_unit(kind: str, angle_unit: str) -> float:
    """What a position of a ``kind`` joint in the file is worth in the tree's units (radians, lengths)."""
    return math.pi / 180 if angle_unit == "deg" and kind in ("revolute", "continuous") else 1.0


def joint_of(model: JointModel, angle_unit: str = "deg") -> Joint:
    """The ``Joint`` a file's ``joint:`` describes, its angles turned to radians."""
    scale = radians_per_unit(model.type, angle_unit)
    mimic = model.mimic
    return Joint(model.type, axis=tuple(model.axis or (1.0, 0.0, 0.0)), position=model.position * scale,
                 limits=None if model.limits is None else (model.limits[0] * scale, model.limits[1] * scale),
                 name=model.name, mimic=None if mimic is None else Mimic(mimic.joint, mimic.multiplier,
                                                                        mimic.offset * scale))


def apply_joints(tree: FrameTree, names: Sequence[str], models: Sequence[FrameModel], angle_unit: str) -> None:
    """Give the frames of ``models`` that have a ``joint:`` their joints (their edges become the origins).

    Joints that mimic others come last, once every joint they may follow is in. A joint
    frame with ``keyframes`` becomes a moving joint, its keyframes its stamped positions
    (and the joints that mimic it move with it).
    """
    joints = [(names[i], joint_of(m.joint, angle_unit)) for i, m in enumerate(models) if m.joint is not None]
    for name, joint in sorted(joints, key=lambda nj: nj[1].mimic is not None):
        tree.set_joint(name, joint)
    for i, m in enumerate(models):
        if m.joint is not None and m.keyframes is not None:
            tree.make_dynamic(names[i], interpolation=m.interpolation or "linear")
            if m.keyframes:
                scale = radians_per_unit(m.joint.type, angle_unit)
                tree.set_joint_positions({tree.joint(names[i]).name: np.array([f.position for f in m.keyframes])
                                          * scale}, stamp=np.array([f.t for f in m.keyframes], dtype=float))
