"""Stamped samples of moving frames, as a service receives them: ``parse_samples``.

A sample is a keyframe that names its frame: ``{"frame": NAME, "stamp": T, ...}`` with
any one of a frame's pose forms (``translation`` and/or ``rotation`` in any of its
forms, ``dual_quaternion`` or ``matrix``). The whole list is validated by the scene
file's own models in one call and converted in bulk, so a batch of thousands costs
a few microseconds a sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import Field, TypeAdapter, ValidationError, model_validator

from .._errors import Problem, SceneError
from .._transform import Transform
from ._convert import convert_frames
from ._models import Number, _collect, _Pose, _pose_problems
from ._problems import problems_from_validation

__all__ = ["parse_samples"]


class SampleModel(_Pose):
    """One sample of a moving frame: its name, a time and its pose in its parent then."""

    frame: str = Field(description="The moving frame this sample is of.")
    stamp: Number = Field(description="The sample's time, in seconds (any epoch).")

    @model_validator(mode="wrap")
    @classmethod
    def _one_pose(cls, data: Any, handler: Any) -> Any:
        return _collect(data, handler, _pose_problems(data) if isinstance(data, dict) else [])


_SAMPLES = TypeAdapter(list[SampleModel])


def parse_samples(items: Any, *, angle_unit: str = "deg") -> tuple[list[str], np.ndarray, Transform]:
    """Validate a list of samples (parsed JSON): ``(frames, stamps (N,), transforms (stack of N))``.

    Raises ``SceneError`` naming every bad sample by its place (``location`` such as
    ``(3, "rotation", "wxyz")``); nothing is returned unless all of them are good.
    """
    if angle_unit not in ("deg", "rad"):
        raise SceneError(Problem(f"expected 'deg' or 'rad', got {angle_unit!r}", location=("units", "angle")))
    if not isinstance(items, list):
        raise SceneError(Problem(f"expected a list of samples, got {type(items).__name__}"))
    try:
        models = _SAMPLES.validate_python(items)
    except ValidationError as exc:
        raise SceneError(problems_from_validation(exc, frame_relative=True, paths_in_message=False)) from None
    transforms, problems = convert_frames(models, angle_unit)
    if problems or transforms is None:
        raise SceneError([Problem(message, location=(i, *rel)) for i, rel, message in problems])
    stamps = np.fromiter((m.stamp for m in models), float, len(models))
    return [m.frame for m in models], stamps, transforms
