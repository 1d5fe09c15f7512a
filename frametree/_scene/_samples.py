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

With ``covariances=True`` a sample may carry the 6×6 covariance of its pose (``covariance``,
in any of a scene file's forms: six rows, ``{diagonal: [...]}``, ``{sigma: [...]}``), and a
stack one for all its samples (``covariance``) or one per sample (``covariances``, a list).

Samples are orientations, interpolated the shorter way, and a stream holds what it is
sent: two samples of one frame in one list that, written with angles, turn a half turn or
more from one to the next are refused (the samples between them are the sender's to send).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, overload

import numpy as np
from pydantic import Field, TypeAdapter, ValidationError, model_validator

from .._errors import Problem, SceneError, TransformError
from .._graph.covtable import covariance_problem
from .._transform import Transform, first_refused
from ._convert import convert_frames, covariance_matrix
from ._models import _COVARIANCE_SCHEMA, Number, _collect, _covariance_problems, _Pose, _pose_problems, _Strict
from ._problems import problems_from_validation
from ._turns import written_turn_problems

__all__ = ["parse_samples"]


class SampleModel(_Pose):
    """One sample of a moving frame: its name, a time and its pose in its parent then."""

    frame: str = Field(description="The moving frame this sample is of.")
    stamp: Number = Field(description="The sample's time, in seconds (any epoch).")
    covariance: Any = Field(None, json_schema_extra=_COVARIANCE_SCHEMA,
                            description="The 6x6 covariance of the sample's pose, as a scene file's.")

    @model_validator(mode="wrap")
    @classmethod
    def _one_pose(cls, data: Any, handler: Any) -> Any:
        problems = _pose_problems(data) if isinstance(data, dict) else []
        if isinstance(data, dict) and "covariance" in data:
            problems += _covariance_problems(data["covariance"])
        return _collect(data, handler, problems)


class SampleStackModel(_Strict):
    """Many samples of one frame: stamps and unit dual quaternions ``(N, 8)``."""

    frame: str = Field(description="The moving frame these samples are of.")
    stamps: list[Number] = Field(description="The samples' times, in seconds.")
    dual_quaternions: list[Annotated[list[Number], Field(min_length=8, max_length=8)]] = Field(
        description="One unit dual quaternion [real w, x, y, z, dual w, x, y, z] per stamp.")
    covariance: Any = Field(None, json_schema_extra=_COVARIANCE_SCHEMA,
                            description="One 6x6 covariance for every sample of the stack.")
    covariances: list[Any] | None = Field(None, description="One 6x6 covariance per stamp.")

    @model_validator(mode="wrap")
    @classmethod
    def _covariances(cls, data: Any, handler: Any) -> Any:
        problems = []
        if isinstance(data, dict) and "covariance" in data:
            problems += _covariance_problems(data["covariance"])
            if "covariances" in data:
                problems.append({"loc": ("covariances",), "type": "covariance",
                                 "msg": "expected covariance (one for all) or covariances (one per sample), not both"})
        if isinstance(data, dict) and isinstance(data.get("covariances"), list):
            problems += [{**p, "loc": ("covariances", k, *p["loc"][1:])}
                         for k, c in enumerate(data["covariances"]) for p in _covariance_problems(c)]
        return _collect(data, handler, problems)


_SAMPLES = TypeAdapter(list[SampleModel])
_STACKS = TypeAdapter(list[SampleStackModel])


@overload
def parse_samples(items: Any, *, angle_unit: str = "deg",
                  covariances: Literal[False] = False) -> tuple[list[str], np.ndarray, Transform]: ...


@overload
def parse_samples(items: Any, *, angle_unit: str = "deg", covariances: Literal[True]
                  ) -> tuple[list[str], np.ndarray, Transform, np.ndarray | None]: ...


def parse_samples(items: Any, *, angle_unit: str = "deg", covariances: bool = False) -> Any:
    """Validate a list of samples (parsed JSON): ``(frames, stamps (N,), transforms (stack of N))``.

    Each item is one sample or one stack of samples of a frame (see the module's
    docstring); the result lists every sample, in order. Raises ``SceneError`` naming
    every bad item by its place (``location`` such as ``(3, "rotation", "wxyz")``);
    nothing is returned unless all of them are good.

    With ``covariances=True`` a fourth value: the samples' covariances ``(N, 6, 6)``, a row
    of NaN for a sample without one (``None`` when no sample has one). Without it, an item
    that carries a covariance is refused (``SceneError``), not read without it.
    """
    if angle_unit not in ("deg", "rad"):
        raise SceneError(Problem(f"expected 'deg' or 'rad', got {angle_unit!r}", location=("units", "angle")))
    if not isinstance(items, list):
        raise SceneError(Problem(f"expected a list of samples, got {type(items).__name__}"))
    if not covariances:
        refused = [Problem("expected no covariance here (this reader takes poses only)", location=(i, key))
                   for i, item in enumerate(items) if isinstance(item, dict)
                   for key in ("covariance", "covariances") if key in item]
        if refused:
            raise SceneError(refused)
    stacked = [i for i, item in enumerate(items) if isinstance(item, dict) and "stamps" in item]
    if not stacked:
        return _result(*_singles(items, list(range(len(items))), angle_unit), covariances)
    single = sorted(set(range(len(items))) - set(stacked))
    pieces: dict[int, _Piece] = {}
    problems: list[Problem] = []
    for rows, parse in ((single, _singles), (stacked, _stacks)):
        if not rows:
            continue
        try:
            if parse is _singles:
                frames, stamps, transforms, covs = _singles([items[i] for i in rows], rows, angle_unit)
                for k, i in enumerate(rows):
                    pieces[i] = ([frames[k]], stamps[k:k + 1], transforms[k:k + 1],
                                 None if covs is None else covs[k:k + 1])
            else:
                pieces.update(_stacks([items[i] for i in rows], rows))
        except SceneError as exc:
            problems += exc.problems
    if problems:
        raise SceneError(sorted(problems, key=lambda p: p.location[:1]))
    ordered = [pieces[i] for i in range(len(items))]
    covs = None if all(p[3] is None for p in ordered) else np.concatenate(
        [np.full((len(p[1]), 6, 6), np.nan) if p[3] is None else p[3] for p in ordered])
    return _result([f for p in ordered for f in p[0]], np.concatenate([p[1] for p in ordered]),
                   Transform.concatenate([p[2] for p in ordered]), covs, covariances)


def _result(frames: list[str], stamps: np.ndarray, transforms: Transform, covs: np.ndarray | None,
            covariances: bool) -> Any:
    return (frames, stamps, transforms, covs) if covariances else (frames, stamps, transforms)


#: One item's samples: frames, stamps, transforms, covariances ``(n, 6, 6)`` (``None``: none).
_Piece = tuple[list[str], np.ndarray, Transform, "np.ndarray | None"]


def _checked_covariances(written: list[tuple[int, tuple[Any, ...], Any]]) -> tuple[dict[int, Any], list[Problem]]:
    """The 6×6 of each written ``(item, location, covariance:)``, by item, and the problems (a matrix that
    is not symmetric or not positive semi-definite) at their places."""
    found: dict[int, Any] = {}
    problems = []
    for i, loc, value in written:
        cov, problem = covariance_problem(covariance_matrix(value))
        if cov is None:
            problems.append(Problem(str(problem), location=(i, *loc)))
        else:
            found.setdefault(i, []).append(cov)
    return found, problems


def _relocated(exc: ValidationError, rows: list[int]) -> SceneError:
    """The validation problems of a sub-list, placed at the items' own indices."""
    problems = problems_from_validation(exc, frame_relative=True, paths_in_message=False)
    return SceneError([Problem(p.message, location=(rows[p.location[0]], *p.location[1:]) if p.location else ())
                       for p in problems])


def _singles(items: list[Any], rows: list[int], angle_unit: str
             ) -> tuple[list[str], np.ndarray, Transform, np.ndarray | None]:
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
    given = [(k, ("covariance",), m.covariance) for k, m in enumerate(models) if m.covariance is not None]
    if not given:
        return frames, stamps, transforms, None
    found, cov_problems = _checked_covariances(given)
    if cov_problems:
        raise SceneError([Problem(p.message, location=(rows[p.location[0]], *p.location[1:])) for p in cov_problems])
    covs = np.full((len(models), 6, 6), np.nan)
    for k, (cov,) in found.items():
        covs[k] = cov
    return frames, stamps, transforms, covs


def _stacks(items: list[Any], rows: list[int]) -> dict[int, _Piece]:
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
        if m.covariances is not None and len(m.covariances) != len(m.stamps):
            problems.append(Problem(f"expected one covariance per stamp, got {len(m.stamps)} stamps and "
                                    f"{len(m.covariances)} covariances", location=(i, "covariances")))
            continue
        dq = np.asarray(m.dual_quaternions, dtype=float).reshape(-1, 8)
        try:
            transforms = Transform.from_dual_quaternion(dq)
        except TransformError as exc:  # name the row, as the packed form does
            row, message = first_refused(dq) or (None, str(exc))
            problems.append(Problem(message, location=(i, "dual_quaternions", *([] if row is None else [row]))))
            continue
        written = [(i, ("covariances", k), c) for k, c in enumerate(m.covariances or ())]
        covs, cov_problems = _checked_covariances(written + ([(i, ("covariance",), m.covariance)]
                                                             if m.covariance is not None else []))
        problems += cov_problems
        given = None
        if i in covs:  # one for all, or one per stamp
            given = np.broadcast_to(covs[i][0], (len(m.stamps), 6, 6)) if m.covariance is not None else \
                np.array(covs[i]).reshape(-1, 6, 6)
        out[i] = ([m.frame] * len(m.stamps), np.asarray(m.stamps, dtype=float), transforms, given)
    if problems:
        raise SceneError(problems)
    return out
