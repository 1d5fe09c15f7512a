"""Stamped samples of moving frames, as a service receives them: ``parse_samples``.

A sample is a keyframe that names its frame: ``{"frame": NAME, "stamp": T, ...}`` with
any one of a frame's pose forms (``translation`` and/or ``rotation`` in any of its
forms, ``dual_quaternion`` or ``matrix``). The whole list is validated by the scene
file's own models in one call and converted in bulk.

Many samples of one frame may also come as one stack, the library's own
``(N, 8)`` form: ``{"frame": NAME, "stamps": [T, ...], "dual_quaternions": [[w, x, y,
z, w, x, y, z], ...]}`` (real part, then dual part, as ``Transform.dual_quaternion``).
It skips the per-sample pose-form checks, so it costs about a microsecond a sample
where the per-sample form costs ten or more: use it to stream.

Samples are orientations, interpolated the shorter way, and a stream holds what it is
sent: two samples of one frame in one list that, written with angles, turn a half turn or
more from one to the next are refused (the samples between them are the sender's to send).
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import Field, TypeAdapter, ValidationError, model_validator

from .._errors import Problem, SceneError, TransformError
from .._transform import Transform
from ._convert import convert_frames
from ._models import Number, _collect, _Pose, _pose_problems, _Strict
from ._problems import problems_from_validation
from ._turns import written_turn_problems

__all__ = ["parse_samples"]


class SampleModel(_Pose):
    """One sample of a moving frame: its name, a time and its pose in its parent then."""

    frame: str = Field(description="The moving frame this sample is of.")
    stamp: Number = Field(description="The sample's time, in seconds (any epoch).")

    @model_validator(mode="wrap")
    @classmethod
    def _one_pose(cls, data: Any, handler: Any) -> Any:
        return _collect(data, handler, _pose_problems(data) if isinstance(data, dict) else [])


class SampleStackModel(_Strict):
    """Many samples of one frame: stamps and unit dual quaternions ``(N, 8)``."""

    frame: str = Field(description="The moving frame these samples are of.")
    stamps: list[Number] = Field(description="The samples' times, in seconds.")
    dual_quaternions: list[Annotated[list[Number], Field(min_length=8, max_length=8)]] = Field(
        description="One unit dual quaternion [real w, x, y, z, dual w, x, y, z] per stamp.")


_SAMPLES = TypeAdapter(list[SampleModel])
_STACKS = TypeAdapter(list[SampleStackModel])


def parse_samples(items: Any, *, angle_unit: str = "deg") -> tuple[list[str], np.ndarray, Transform]:
    """Validate a list of samples (parsed JSON): ``(frames, stamps (N,), transforms (stack of N))``.

    Each item is one sample or one stack of samples of a frame (see the module's
    docstring); the result lists every sample, in order. Raises ``SceneError`` naming
    every bad item by its place (``location`` such as ``(3, "rotation", "wxyz")``);
    nothing is returned unless all of them are good.
    """
    if angle_unit not in ("deg", "rad"):
        raise SceneError(Problem(f"expected 'deg' or 'rad', got {angle_unit!r}", location=("units", "angle")))
    if not isinstance(items, list):
        raise SceneError(Problem(f"expected a list of samples, got {type(items).__name__}"))
    stacked = [i for i, item in enumerate(items) if isinstance(item, dict) and "stamps" in item]
    if not stacked:
        return _singles(items, list(range(len(items))), angle_unit)
    single = sorted(set(range(len(items))) - set(stacked))
    pieces: dict[int, tuple[list[str], np.ndarray, Transform]] = {}
    problems: list[Problem] = []
    for rows, parse in ((single, _singles), (stacked, _stacks)):
        if not rows:
            continue
        try:
            if parse is _singles:
                frames, stamps, transforms = _singles([items[i] for i in rows], rows, angle_unit)
                for k, i in enumerate(rows):
                    pieces[i] = ([frames[k]], stamps[k:k + 1], transforms[k:k + 1])
            else:
                pieces.update(_stacks([items[i] for i in rows], rows))
        except SceneError as exc:
            problems += exc.problems
    if problems:
        raise SceneError(sorted(problems, key=lambda p: p.location[:1]))
    ordered = [pieces[i] for i in range(len(items))]
    return ([f for frames, _, _ in ordered for f in frames], np.concatenate([s for _, s, _ in ordered]),
            Transform.concatenate([t for _, _, t in ordered]))


def _relocated(exc: ValidationError, rows: list[int]) -> SceneError:
    """The validation problems of a sub-list, placed at the items' own indices."""
    problems = problems_from_validation(exc, frame_relative=True, paths_in_message=False)
    return SceneError([Problem(p.message, location=(rows[p.location[0]], *p.location[1:]) if p.location else ())
                       for p in problems])


def _singles(items: list[Any], rows: list[int], angle_unit: str) -> tuple[list[str], np.ndarray, Transform]:
    try:
        models = _SAMPLES.validate_python(items)
    except ValidationError as exc:
        raise _relocated(exc, rows) from None
    transforms, problems = convert_frames(models, angle_unit)
    if problems or transforms is None:
        raise SceneError([Problem(message, location=(rows[i], *rel)) for i, rel, message in problems])
    stamps = np.fromiter((m.stamp for m in models), float, len(models))
    frames = [m.frame for m in models]
    turns = written_turn_problems(models, frames, stamps, transforms, angle_unit == "deg")
    if turns:
        raise SceneError([Problem(message, location=(rows[i], *(("rotation",) if models[i].rotation else ())))
                          for i, message in sorted(turns)])
    return frames, stamps, transforms


def _stacks(items: list[Any], rows: list[int]) -> dict[int, tuple[list[str], np.ndarray, Transform]]:
    try:
        models = _STACKS.validate_python(items)
    except ValidationError as exc:
        raise _relocated(exc, rows) from None
    out = {}
    problems = []
    for i, m in zip(rows, models):
        if len(m.stamps) != len(m.dual_quaternions):
            problems.append(Problem(f"expected one dual quaternion per stamp, got {len(m.stamps)} stamps and "
                                    f"{len(m.dual_quaternions)} dual quaternions", location=(i, "dual_quaternions")))
            continue
        try:
            transforms = Transform.from_dual_quaternion(np.asarray(m.dual_quaternions, dtype=float).reshape(-1, 8))
        except TransformError as exc:
            problems.append(Problem(str(exc), location=(i, "dual_quaternions")))
            continue
        out[i] = ([m.frame] * len(m.stamps), np.asarray(m.stamps, dtype=float), transforms)
    if problems:
        raise SceneError(problems)
    return out
