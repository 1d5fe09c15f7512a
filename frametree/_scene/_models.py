"""The scene file schema, version 1, as pydantic models, and its JSON Schema.

These models are the one definition of what a scene file may hold. Loading (fast and
slow paths alike), ``parse_frame`` and the published JSON Schema all use them.

A file::

    frametree: 1                      # required
    units: {angle: deg, length: m}    # optional
    frames:
      scene: {}                       # a root
      container:
        parent: scene
        rotation: {axis: [0, 1, 0], angle: 30}
      prop:
        parent: container
        translation: [0, 0, 100]
        metadata: {mesh: prop.obj}    # free-form

A frame may bring another file's frames below it (``include: {file: arm.urdf, prefix: left/}``,
read by ``_include``).

A moving frame carries ``keyframes`` instead of a pose (each keyframe a time ``t`` in
seconds and a pose in any of the forms above, in increasing ``t``) and may say how to
go between them with ``interpolation`` (``linear``, the default; ``sclerp``; ``step``)::

      turntable:
        parent: scene
        interpolation: sclerp
        keyframes:
          - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}
          - {t: 2, rotation: {axis: [0, 0, 1], angle: 90}, translation: [0, 0, 1]}

Unknown keys are refused everywhere except inside ``metadata``, which follows the rule
that every entry point shares (``frametree._metadata``: plain data, finite numbers, at
most 100 levels deep). A frame holds at most
one pose form: ``rotation`` (with or without ``translation``), ``dual_quaternion`` or
``matrix``; the last two carry their own translation. A ``rotation`` holds exactly one
of the forms in ``ROTATION_FORMS``.

Exclusivity and completeness of forms are checked by wrap validators that report every
problem of a value at once (as one ``frametree_problems`` error carrying a list), so a
frame with two pose forms *and* a typo gets both reported.
"""

from __future__ import annotations

import math
from itertools import product
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from .._graph.joint import JOINT_TYPES
from .._metadata import MetadataError, clean_metadata
from ._text import SCENE_VERSION

__all__ = [
    "COVARIANCE_FORMS",
    "EULER_SEQUENCES",
    "METADATA_CHECKED_LATER",
    "MULTI_ERROR",
    "POSE_KEYS",
    "ROTATION_FORMS",
    "SCENE_VERSION",
    "DualQuaternionModel",
    "FrameModel",
    "INTERPOLATIONS",
    "IncludeModel",
    "JointModel",
    "KeyframeModel",
    "PoseModel",
    "RotationModel",
    "SceneModel",
    "UnitsModel",
    "scene_json_schema",
]

MULTI_ERROR = "frametree_problems"
#: Validation context: metadata is checked by ``FrameTree`` right after (see ``FrameModel``).
METADATA_CHECKED_LATER: dict[str, Any] = {"metadata": "checked later"}

#: Rotation forms: name -> the keys it uses (all of them required).
ROTATION_FORMS: dict[str, tuple[str, ...]] = {
    "wxyz": ("wxyz",),
    "xyzw": ("xyzw",),
    "components": ("w", "x", "y", "z"),
    "axis_angle": ("axis", "angle"),
    "rpy": ("rpy",),
    "euler": ("euler", "sequence"),
    "matrix": ("matrix",),
}
_KEY_FORM = {key: form for form, keys in ROTATION_FORMS.items() for key in keys}

#: The frame keys that give a pose; at most one may appear (translation rides with rotation).
POSE_KEYS = ("rotation", "dual_quaternion", "matrix")

#: How a moving frame goes from one keyframe to the next.
INTERPOLATIONS = ("linear", "sclerp", "step")

#: scipy's Euler sequences: lowercase extrinsic (fixed axes), uppercase intrinsic.
EULER_SEQUENCES: tuple[str, ...] = tuple(
    s for case in (str.lower, str.upper)
    for s in (case("".join(p)) for p in product("xyz", repeat=3))
    if s[0] != s[1] and s[1] != s[2]
)

# ---------------------------------------------------------------- field types
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Vec3 = Annotated[list[Number], Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[Number], Field(min_length=4, max_length=4)]
Matrix3 = Annotated[list[Vec3], Field(min_length=3, max_length=3)]
Matrix4 = Annotated[list[Vec4], Field(min_length=4, max_length=4)]
Name = Annotated[str, Field(strict=True, min_length=1)]


def _problem(loc: tuple[Any, ...], kind: str, message: str) -> dict[str, Any]:
    return {"loc": loc, "type": kind, "msg": message}


def _collect(data: Any, handler: Any, problems: list[dict[str, Any]]) -> Any:
    """Run ``handler`` and raise one error holding ``problems`` plus the handler's own."""
    if not problems:
        return handler(data)
    try:
        handler(data)
    except ValidationError as exc:
        problems = problems + [
            {"loc": e["loc"], "type": e["type"], "msg": e["msg"], "input": e.get("input"),
             "ctx": e.get("ctx")} for e in exc.errors()
        ]
    raise PydanticCustomError(MULTI_ERROR, "{count} problems", {"count": len(problems), "problems": problems})


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class UnitsModel(_Strict):
    """``units:``: the angle unit of the file and a label for its lengths."""

    angle: Literal["deg", "rad"] = Field(
        "deg", description="Unit of every angle in the file (axis-angle, rpy, euler).")
    length: Name = Field(
        "m", description="A label for the unit of translations; kept on the tree, not converted.")


def _rotation_forms_schema(schema: dict[str, Any]) -> None:
    schema["oneOf"] = [
        {"title": form, "required": list(keys), "properties": {k: {} for k in keys},
         "additionalProperties": False}
        for form, keys in ROTATION_FORMS.items()
    ]


class RotationModel(_Strict):
    """``rotation:``: exactly one of the forms in ``ROTATION_FORMS``.

    Angles (``angle``, ``rpy``, ``euler``) are in the file's ``units.angle``.
    Quaternions need not be unit length; they are normalised, and their sign is kept.
    """

    model_config = ConfigDict(json_schema_extra=_rotation_forms_schema)

    wxyz: Vec4 = Field(None, description="Quaternion, scalar first: [w, x, y, z].")  # type: ignore[assignment]
    xyzw: Vec4 = Field(None, description="Quaternion, scalar last (ROS, glTF, scipy): [x, y, z, w].")  # type: ignore[assignment]
    w: Number = Field(None, description="Quaternion scalar part (with x, y, z).")  # type: ignore[assignment]
    x: Number = Field(None, description="Quaternion i part (with w, y, z).")  # type: ignore[assignment]
    y: Number = Field(None, description="Quaternion j part (with w, x, z).")  # type: ignore[assignment]
    z: Number = Field(None, description="Quaternion k part (with w, x, y).")  # type: ignore[assignment]
    axis: Vec3 = Field(None, description="Rotation axis (any non-zero length), with angle.")  # type: ignore[assignment]
    angle: Number = Field(None, description="Rotation angle about axis, in units.angle.")  # type: ignore[assignment]
    rpy: Vec3 = Field(None, description="Roll, pitch, yaw about fixed x, y, z: R = Rz(y) Ry(p) Rx(r).")  # type: ignore[assignment]
    euler: Vec3 = Field(None, description="Three Euler angles, with sequence.")  # type: ignore[assignment]
    sequence: Literal[EULER_SEQUENCES] = Field(  # type: ignore[valid-type]
        None, description="scipy letters: lowercase extrinsic (fixed axes), uppercase intrinsic.")
    matrix: Matrix3 = Field(None, description="3x3 rotation matrix, rows.")  # type: ignore[assignment]

    @model_validator(mode="wrap")
    @classmethod
    def _one_form(cls, data: Any, handler: Any) -> Any:
        problems: list[dict[str, Any]] = []
        if isinstance(data, dict):
            forms = list(dict.fromkeys(_KEY_FORM[k] for k in data if k in _KEY_FORM))
            if not forms:
                problems.append(_problem((), "rotation_form", _forms_expected(data)))
            elif len(forms) > 1:
                shown = " and ".join(
                    "{" + ", ".join(k for k in ROTATION_FORMS[f] if k in data) + "}" for f in forms)
                problems.append(_problem((), "rotation_forms", f"two rotation forms, {shown} (expected exactly one)"))
            else:
                for key in ROTATION_FORMS[forms[0]]:
                    if key not in data:
                        together = ", ".join(ROTATION_FORMS[forms[0]])
                        problems.append(_problem((), "missing",
                                                 f"missing key {key!r} (the {forms[0]} form needs {together})"))
        return _collect(data, handler, problems)

    @property
    def form(self) -> str:
        """The name of the form this rotation is written in."""
        for form, keys in ROTATION_FORMS.items():
            if getattr(self, keys[0]) is not None:
                return form
        raise AssertionError("validated rotation without a form")


def _forms_expected(data: dict[str, Any]) -> str:
    forms = "; ".join("{" + ", ".join(keys) + "}" for keys in ROTATION_FORMS.values())
    got = "{}" if not data else "keys " + ", ".join(repr(k) for k in data)
    return f"expected one rotation form ({forms}), got {got}"


class DualQuaternionModel(_Strict):
    """``dual_quaternion:``: real part (the rotation) and dual part ``d = ½ t r``, each w, x, y, z."""

    real: Vec4 = Field(description="Real part [w, x, y, z] (the rotation quaternion).")
    dual: Vec4 = Field(description="Dual part [w, x, y, z], d = 1/2 t r.")


def _frame_forms_schema(schema: dict[str, Any]) -> None:
    pairs = [("rotation", "dual_quaternion"), ("rotation", "matrix"), ("dual_quaternion", "matrix"),
             ("translation", "dual_quaternion"), ("translation", "matrix")]
    schema["allOf"] = [{"not": {"required": list(p)}} for p in pairs]


def _pose_problems(data: dict[str, Any]) -> list[dict[str, Any]]:
    """A frame's or a keyframe's pose forms: at most one, translation only beside rotation."""
    problems: list[dict[str, Any]] = []
    forms = [k for k in POSE_KEYS if k in data]
    if len(forms) > 1:
        problems.append(_problem((), "pose_forms", "two pose forms, " + " and ".join(map(repr, forms))
                                 + " (expected at most one of rotation, dual_quaternion, matrix)"))
    if "translation" in data and any(k in data for k in POSE_KEYS[1:]):
        other = next(k for k in POSE_KEYS[1:] if k in data)
        problems.append(_problem(("translation",), "pose_forms",
                                 f"cannot go with {other!r}, which carries its own translation "
                                 "(expected translation only beside rotation)"))
    return problems


class _Pose(_Strict):
    """The pose keys a frame and a keyframe share."""

    model_config = ConfigDict(json_schema_extra=_frame_forms_schema)

    translation: Vec3 = Field(None, description="[x, y, z] in units.length; goes with rotation.")  # type: ignore[assignment]
    rotation: RotationModel = Field(None, description="The rotation, in exactly one form.")  # type: ignore[assignment]
    dual_quaternion: DualQuaternionModel = Field(  # type: ignore[assignment]
        None, description="The whole pose as a unit dual quaternion (excludes translation and rotation).")
    matrix: Matrix4 = Field(  # type: ignore[assignment]
        None, description="The whole pose as a 4x4 homogeneous matrix, rows (excludes translation and rotation).")

    @property
    def pose_form(self) -> str:
        """``"rotation:<form>"``, ``"translation"``, ``"dual_quaternion"``, ``"matrix"`` or ``"identity"``."""
        if self.rotation is not None:
            return "rotation:" + self.rotation.form
        if self.dual_quaternion is not None:
            return "dual_quaternion"
        if self.matrix is not None:
            return "matrix"
        return "translation" if self.translation is not None else "identity"


#: ``covariance:``'s compact forms: key -> what its six numbers are (the diagonal of a 6x6 matrix).
COVARIANCE_FORMS = {"diagonal": "variances", "sigma": "standard deviations"}
_SIX = {"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6}
_COVARIANCE_SCHEMA: dict[str, Any] = {"oneOf": [
    {"type": "array", "items": _SIX, "minItems": 6, "maxItems": 6},
    *({"type": "object", "properties": {key: {**_SIX, "description": f"The six {what} (w_x, w_y, w_z, v_x, v_y, "
                                                                    "v_z) of a diagonal covariance."}},
       "required": [key], "additionalProperties": False} for key, what in COVARIANCE_FORMS.items()),
]}
_COVARIANCE_EXPECTED = ("6 rows of 6 numbers (a 6x6 matrix), {diagonal: [6 variances]} or "
                        "{sigma: [6 standard deviations]}")


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _covariance_problems(value: Any) -> list[dict[str, Any]]:
    """``covariance:``'s shape and numbers, each problem at its place (``("covariance", 2, 3)``) and
    with its ``input`` (``_problems`` adds "got ..."); whether the matrix is symmetric and positive
    semi-definite is checked when it is converted (``_convert``)."""
    def bad(loc: tuple[Any, ...], expected: str, got: Any) -> list[dict[str, Any]]:
        return [{**_problem(("covariance", *loc), "covariance", expected), "input": got}]

    def number(loc: tuple[Any, ...], x: Any, least: str | None) -> list[dict[str, Any]]:
        if not _finite(x):
            return bad(loc, "expected a finite number", x)
        return bad(loc, f"expected {least} (at least 0)", x) if least is not None and x < 0 else []

    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in COVARIANCE_FORMS:
            return [_problem(("covariance",), "covariance", f"expected {_COVARIANCE_EXPECTED}, got keys "
                             + ", ".join(repr(k) for k in value))]
        ((key, six),) = value.items()
        if not isinstance(six, list) or len(six) != 6:
            return bad((key,), f"expected 6 {COVARIANCE_FORMS[key]}", six)
        least = "a variance" if key == "diagonal" else "a standard deviation"
        return [p for k, x in enumerate(six) for p in number((key, k), x, least)]
    if not isinstance(value, list) or len(value) != 6:
        return bad((), f"expected {_COVARIANCE_EXPECTED}", value)
    problems = []
    for r, row in enumerate(value):
        if not isinstance(row, list) or len(row) != 6:
            problems += bad((r,), "expected a row of 6 numbers", row)
        else:
            problems += [p for c, x in enumerate(row) for p in number((r, c), x, None)]
    return problems


class KeyframeModel(_Pose):
    """One keyframe of a moving frame: a time and the frame's pose in its parent then (a joint
    frame's: the joint's position then)."""

    t: Number = Field(description="The keyframe's time, in seconds (any epoch).")
    position: Number = Field(  # type: ignore[assignment]
        None, description="A joint frame's keyframe: the joint's position, in the file's angle unit "
        "(length unit for prismatic), instead of a pose.")
    covariance: Any = Field(
        None, json_schema_extra=_COVARIANCE_SCHEMA,
        description="The 6x6 covariance of this keyframe's pose, as a frame's covariance (not for a joint's "
        "positions); between keyframes the two around are blended as their poses are.")

    @model_validator(mode="wrap")
    @classmethod
    def _one_pose(cls, data: Any, handler: Any) -> Any:
        problems = _pose_problems(data) if isinstance(data, dict) else []
        if isinstance(data, dict) and "covariance" in data:
            problems += _covariance_problems(data["covariance"])
        return _collect(data, handler, problems)


def _keyframe_problems(keyframes: Any) -> list[dict[str, Any]]:
    """Keyframes out of order or at a time already used, each at its ``t``."""
    if not isinstance(keyframes, list):
        return []
    problems = []
    before = None
    for k, frame in enumerate(keyframes):
        t = frame.get("t") if isinstance(frame, dict) else None
        if isinstance(t, bool) or not isinstance(t, (int, float)):
            continue
        if before is not None and t <= before:
            what = "repeats the time of the keyframe before" if t == before else \
                f"comes before the keyframe before it (t: {before!r})"
            problems.append(_problem(("keyframes", k, "t"), "keyframe_order",
                                     f"{t!r} {what}; expected keyframes in increasing t"))
        before = t if before is None else max(before, t)
    return problems


def _joint_keyframe_problems(data: dict[str, Any]) -> list[dict[str, Any]]:
    """A joint frame's keyframes: positions only, within the limits; the joint moves on its own."""
    joint, keyframes = data.get("joint"), data["keyframes"]
    if not isinstance(joint, dict):
        return []
    problems = []
    if joint.get("type") == "fixed":
        problems.append(_problem(("keyframes",), "joint", "a fixed joint does not move "
                                 "(expected keyframes only beside a moving joint)"))
    if "mimic" in joint:
        problems.append(_problem(("keyframes",), "joint", "the joint mimics another and moves "
                                 "with it (expected no keyframes beside mimic)"))
    if "position" in joint:
        problems.append(_problem(("joint", "position"), "joint", "a moving joint takes its "
                                 "position from its keyframes (expected keyframes or a position, not both)"))
    if data.get("interpolation") == "sclerp":
        problems.append(_problem(("interpolation",), "joint", "a joint interpolates its position: "
                                 "expected 'linear' or 'step', got 'sclerp'"))
    limits = joint.get("limits")
    bounded = isinstance(limits, list) and len(limits) == 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in limits)
    for k, frame in enumerate(keyframes if isinstance(keyframes, list) else []):
        if not isinstance(frame, dict):
            continue
        pose = [key for key in ("translation", *POSE_KEYS) if key in frame]
        if "covariance" in frame:
            problems.append(_problem(("keyframes", k, "covariance"), "joint", "a joint frame's keyframes hold "
                                     "its position, which has no covariance here (expected the covariance "
                                     "beside joint:, the origin's)"))
        if pose:
            problems.append(_problem(("keyframes", k, pose[0]), "joint", "a joint frame's keyframes "
                                     "hold the joint's position, not a pose (expected {t: ..., position: ...}; "
                                     "the frame's own pose is the joint's origin)"))
        position = frame.get("position")
        if "position" not in frame:
            problems.append(_problem(("keyframes", k), "joint", "missing key 'position' (a joint "
                                     "frame's keyframe holds the joint's position)"))
        elif bounded and isinstance(position, (int, float)) and not limits[0] <= position <= limits[1]:
            problems.append(_problem(("keyframes", k, "position"), "joint", f"expected a position "
                                     f"within the limits {limits}, got {position!r}"))
    return problems


def _moving_frame_schema(schema: dict[str, Any]) -> None:
    _frame_forms_schema(schema)
    pose = ("translation", *POSE_KEYS)
    schema["allOf"] += [{
        "if": {"required": ["joint"]},
        "then": {"properties": {  # keyframes of the joint's position; the pose keys are its origin
            "interpolation": {"enum": ["linear", "step"]},
            "keyframes": {"items": {"required": ["position"],
                                    "not": {"anyOf": [{"required": [k]} for k in pose]}}}}},
        "else": {"allOf": [{"not": {"required": ["keyframes", k]}} for k in pose],
                 "properties": {"keyframes": {"items": {"not": {"required": ["position"]}}}}},
    }]
    schema["dependentRequired"] = {"interpolation": ["keyframes"]}


class MimicModel(_Strict):
    """``mimic:``: the joint's position is ``multiplier * position(joint) + offset``."""

    joint: Name = Field(description="The name of the joint this one follows.")
    multiplier: Number = Field(1.0, description="Scale of the leader's position.")
    offset: Number = Field(0.0, description="Added, in the file's angle unit (length unit for prismatic).")


def _joint_schema(schema: dict[str, Any]) -> None:
    def of_type(*kinds: str) -> dict[str, Any]:
        return {"properties": {"type": {"enum": list(kinds)}}, "required": ["type"]}

    schema["allOf"] = [{"if": of_type("revolute", "continuous", "prismatic"), "then": {"required": ["axis"]}},
                       {"if": of_type("fixed", "continuous"), "then": {"not": {"required": ["limits"]}}}]


class JointModel(_Strict):
    """``joint:``: the frame's edge is its pose (the joint's origin) times the joint's motion."""

    model_config = ConfigDict(json_schema_extra=_joint_schema)

    type: Literal[JOINT_TYPES] = Field(  # type: ignore[valid-type]
        description="fixed, revolute (a turn, within limits), continuous (a turn without limits) or "
        "prismatic (a slide, within limits).")
    axis: Vec3 = Field(None, description="Axis of the turn or slide in the origin frame (any non-zero "  # type: ignore[assignment]
                       "length); required but for fixed joints.")
    position: Number = Field(0.0, description="In the file's angle unit (length unit for prismatic).")
    limits: Annotated[list[Number], Field(min_length=2, max_length=2)] = Field(  # type: ignore[assignment]
        None, description="[lower, upper], in the position's unit; revolute and prismatic only.")
    name: Name = Field(None, description="The joint's name (default: the frame's), as in URDF.")  # type: ignore[assignment]
    mimic: MimicModel = Field(None, description="Follow another joint instead of being set.")  # type: ignore[assignment]

    @model_validator(mode="wrap")
    @classmethod
    def _consistent(cls, data: Any, handler: Any) -> Any:
        problems: list[dict[str, Any]] = []
        if isinstance(data, dict) and data.get("type") in JOINT_TYPES:
            kind = data["type"]
            axis, limits, position = data.get("axis"), data.get("limits"), data.get("position", 0.0)
            numbers = (lambda v, n: isinstance(v, list) and len(v) == n
                       and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v))
            if kind != "fixed" and axis is None:
                problems.append(_problem((), "joint", f"missing key 'axis' (a {kind} joint needs its axis)"))
            elif numbers(axis, 3) and kind != "fixed" and sum(x * x for x in axis) < 1e-24:
                problems.append(_problem(("axis",), "joint", f"expected a non-zero vector, got {axis}"))
            if limits is not None and kind not in ("revolute", "prismatic"):
                problems.append(_problem(("limits",), "joint", f"a {kind} joint has no limits "
                                         "(expected limits only on revolute and prismatic joints)"))
            elif numbers(limits, 2):
                if limits[0] > limits[1]:
                    problems.append(_problem(("limits",), "joint", f"expected [lower, upper] with lower <= "
                                             f"upper, got {limits}"))
                elif isinstance(position, (int, float)) and not limits[0] <= position <= limits[1]:
                    problems.append(_problem(("position",), "joint", f"expected a position within the "
                                             f"limits {limits}, got {position!r}"))
            if kind == "fixed" and position not in (0, 0.0):
                problems.append(_problem(("position",), "joint", f"a fixed joint does not move, got {position!r}"))
            if kind == "fixed" and "mimic" in data:
                problems.append(_problem(("mimic",), "joint", "a fixed joint does not move, so it mimics nothing"))
        return _collect(data, handler, problems)


class PoseModel(_Pose):
    """A pose alone, in any of a frame's forms (an included frame's pose override)."""


class IncludeModel(_Strict):
    """``include:``: another file's frames below this one (see ``frametree._scene._include``)."""

    file: Name = Field(description="The file to include, relative to this one: a scene file (.yaml, .yml) or "
                       "anything frametree import reads (.urdf, .gltf, .glb, .json, a bag).")
    prefix: str = Field("", description="Put before every frame and joint name the file brings "
                        "(left/ gives left/base_link); it follows the frame-name rule.")
    joints: dict[Name, Number] | None = Field(
        None, description="Joint positions that override the included file's, by the joint's name in that "
        "file, in this file's angle unit (length unit for prismatic).")
    poses: dict[Name, PoseModel] | None = Field(
        None, description="Poses that override the included file's, by the frame's name in that file: each "
        "in its parent (a joint frame's: its joint's origin), in this file's units. Not for the file's roots "
        "(move the including frame) or its moving frames.")


# The geometry models build on _Pose (and FrameModel holds them): imported once _Pose is defined.
from ._geometry_models import GeometryModel, InertialModel, validated_geometry  # noqa: E402


class FrameModel(_Pose):
    """One frame: its parent and its pose in the parent (``tf_parent_frame``), or its keyframes."""

    model_config = ConfigDict(json_schema_extra=_moving_frame_schema)

    parent: Name | None = Field(None, description="Parent frame; absent (or null) for a root.")
    interpolation: Literal[INTERPOLATIONS] = Field(  # type: ignore[valid-type]
        None, description="With keyframes: linear (lerp and SLERP, tf2's; the default), sclerp (screw "
        "motion, stays on the arc) or step (hold each keyframe until the next).")
    keyframes: list[KeyframeModel] = Field(  # type: ignore[assignment]
        None, description="A moving frame's poses in its parent over time, in increasing t "
        "(instead of translation, rotation, dual_quaternion or matrix); [] for none yet.")
    joint: JointModel = Field(  # type: ignore[assignment]
        None, description="A joint: the pose keys are then its origin, and the edge is origin * motion.")
    metadata: dict[Any, Any] | None = Field(None, description="Free-form data, kept as written.")
    include: IncludeModel = Field(  # type: ignore[assignment]
        None, description="Another file whose roots hang below this frame, its names prefixed.")
    geometry: GeometryModel | list[GeometryModel] = Field(  # type: ignore[assignment]
        None, description="What the frame looks like: one shape (box, cylinder, sphere, mesh) or a list.")
    inertial: InertialModel = Field(  # type: ignore[assignment]
        None, description="The frame's mass, inertia and centre of mass.")
    covariance: Any = Field(
        None, json_schema_extra=_COVARIANCE_SCHEMA,
        description="The 6x6 covariance of the frame's edge (a joint frame's: its origin's): xi = (w, v), "
        "rotation (rad) then translation (length unit), a left perturbation T = exp(xi) T_mean in the parent's "
        "axes; 6 rows of 6 numbers, or {diagonal: [6 variances]} or {sigma: [6 standard deviations]}.")

    @field_validator("geometry", mode="wrap")
    @classmethod
    def _geometry(cls, value: Any, handler: Any) -> Any:
        return validated_geometry(value)

    @field_validator("metadata", mode="before")
    @classmethod
    def _plain_metadata(cls, value: Any, info: ValidationInfo) -> Any:
        """Metadata by the rule every entry point shares (``frametree._metadata``).

        A caller that hands the frames to ``FrameTree`` next, which applies the same rule,
        passes ``context=METADATA_CHECKED_LATER`` to walk each value once, not twice.
        """
        if value is None or not isinstance(value, dict) or info.context is METADATA_CHECKED_LATER:
            return value  # null is no metadata; other non-mappings get pydantic's own error
        try:
            clean_metadata(value)
        except MetadataError as exc:
            raise PydanticCustomError("metadata", "{problem}", {"problem": exc.message, "path": exc.path}) from None
        return value

    @model_validator(mode="wrap")
    @classmethod
    def _one_pose(cls, data: Any, handler: Any) -> Any:
        problems: list[dict[str, Any]] = []
        if isinstance(data, dict):
            problems = _pose_problems(data)
            if data.get("parent") is None and any(k in data for k in ("translation", *POSE_KEYS, "keyframes",
                                                                           "joint")):
                problems.append(_problem((), "root_pose", "a root (no parent) has no pose; give it a "
                                         "parent or drop its translation/rotation/keyframes/joint"))
            if "covariance" in data:
                problems += (_covariance_problems(data["covariance"]) if data.get("parent") is not None else
                             [_problem(("covariance",), "root_pose", "a root (no parent) has no edge to be "
                                       "unsure of; give it a parent or drop its covariance")])
            if "keyframes" in data and "joint" in data:  # the pose keys are the joint's origin
                problems += _joint_keyframe_problems(data)
            elif "keyframes" in data:
                problems += [_problem(("keyframes", k, "position"), "joint", "a position needs a "
                                      "joint (expected a pose here, or a joint: beside the keyframes)")
                             for k, f in enumerate(data["keyframes"] if isinstance(data["keyframes"], list) else [])
                             if isinstance(f, dict) and "position" in f]
            if "keyframes" in data:
                beside = [k for k in ("translation", *POSE_KEYS) if k in data]
                if beside and "joint" not in data:
                    problems.append(_problem(("keyframes",), "pose_forms",
                                             f"cannot go with {beside[0]!r}: a moving frame takes its poses "
                                             "from its keyframes (expected keyframes or a pose, not both)"))
                problems += _keyframe_problems(data["keyframes"])
            elif "interpolation" in data:
                problems.append(_problem(("interpolation",), "interpolation_alone",
                                         "goes with keyframes (expected keyframes beside it, or no "
                                         "interpolation)"))
        return _collect(data, handler, problems)


class SceneModel(_Strict):
    """A frametree scene file, version 1."""

    model_config = ConfigDict(
        title="frametree scene",
        json_schema_extra={"description": "A frametree scene file: named frames, each posed in its parent."},
    )

    frametree: Literal[1] = Field(description="Scene format version; this frametree reads version 1.")
    units: UnitsModel = Field(default_factory=UnitsModel, description="Units of the numbers in the file.")
    frames: dict[Name, FrameModel | None] | None = Field(
        description="Frames by name; an empty body ({} or nothing) is a root at identity.")


def scene_json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of scene files, for editors and yaml-language-server.

    Point an editor at it with a first line ``# yaml-language-server: $schema=<file>``
    after ``frametree schema > <file>``.
    """
    schema = SceneModel.model_json_schema()
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}
