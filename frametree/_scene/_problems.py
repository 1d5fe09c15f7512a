"""Turn validation errors into ``Problem``s that say what was expected and what was given.

pydantic's errors (and the ``frametree_problems`` bundles raised by the models' wrap
validators) are flattened, given messages in frametree's "expected X, got Y" style and
placed: at a line and column when a ``Locator`` is known (a file), or at a JSON path
(a frame body given to ``parse_frame``).
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterable
from typing import Any

from pydantic import ValidationError

from .._errors import Problem
from ._models import (
    MULTI_ERROR,
    DualQuaternionModel,
    FrameModel,
    KeyframeModel,
    RotationModel,
    SceneModel,
    UnitsModel,
)

__all__ = ["bad_name", "close_match", "flatten_errors", "loc_text", "problems_from_validation", "show"]

Loc = tuple[Any, ...]
#: ``locate(loc, kind)`` -> ``(line, column)`` (1-based) or ``None``; kind is "key" or "value".
Locate = Callable[[Loc, str], "tuple[int, int] | None"]

_SHAPES = {
    "translation": "3 numbers [x, y, z]",
    "wxyz": "4 numbers [w, x, y, z]",
    "xyzw": "4 numbers [x, y, z, w]",
    "axis": "3 numbers [x, y, z]",
    "rpy": "3 angles [roll, pitch, yaw]",
    "euler": "3 angles",
    "real": "4 numbers [w, x, y, z]",
    "dual": "4 numbers [w, x, y, z]",
    "box": "3 lengths [x, y, z]",
    "color": "3 or 4 numbers [r, g, b] or [r, g, b, a]",
    "scale": "one number or 3 [sx, sy, sz]",
}


#: Errors about a whole mapping (or a key) are placed at its key, not at its first value.
_AT_KEY = {"extra_forbidden", "missing", "rotation_form", "rotation_forms", "pose_forms", "root_pose", "joint",
           "geometry"}


def show(value: Any, limit: int = 60) -> str:
    """A short YAML-flavoured rendering of ``value`` for messages."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{show(k, 20)}: {show(v, 30)}" for k, v in list(value.items())[:6]) + (
            ", ..." if len(value) > 6 else "") + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(show(v, 30) for v in value[:8]) + (", ..." if len(value) > 8 else "") + "]"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def close_match(name: str, names: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the name in ``names`` closest to ``name``, or ``""``
    (none close, or too many names to look through: each look costs O(names))."""
    pool = names if isinstance(names, (list, tuple)) else list(names)
    if len(pool) > 20_000:
        return ""
    close = difflib.get_close_matches(name, pool, n=1, cutoff=0.7)
    return f" (did you mean {close[0]!r}?)" if close else ""


def loc_text(loc: Iterable[Any]) -> str:
    """``("rotation", "wxyz", 2)`` -> ``"rotation.wxyz[2]"`` (shortened in the middle past 100 characters)."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out if len(out) <= 100 else f"{out[:50]}...{out[-40:]}"


def bad_name(got: Any, written: str | None = None) -> str:
    """The message for a frame name that is not a non-empty string.

    ``written`` is the key as it stands in the file (``0x1F``, ``~``), when known: the
    hint then quotes exactly that text, which is the name the author meant.
    """
    hint = ""
    if written:
        hint = " (quote it: " + ("'" + written.replace("'", "''") + "'") + ")"
    elif isinstance(got, (int, float, bool)):
        hint = f" (quote it: '{show(got)}')"
    return f"frame names must be non-empty strings, got {show(got)}{hint}"


def flatten_errors(errors: Iterable[dict[str, Any]], prefix: Loc = ()) -> list[dict[str, Any]]:
    """pydantic error dicts with every ``frametree_problems`` bundle unpacked, locs made absolute."""
    out: list[dict[str, Any]] = []
    for err in errors:
        loc = prefix + tuple(err["loc"])
        if err["type"] == MULTI_ERROR:
            out.extend(flatten_errors(err["ctx"]["problems"], loc))
        else:
            out.append({**err, "loc": loc})
    return out


def _allowed_keys(parent: Loc, frame_relative: bool) -> list[str] | None:
    """Keys allowed in the mapping at ``parent`` (frame-relative or file-absolute)."""
    if not frame_relative:
        if parent == ():
            return list(SceneModel.model_fields)
        if parent == ("units",):
            return list(UnitsModel.model_fields)
        if len(parent) < 2 or parent[0] != "frames":
            return None
        parent = parent[2:]
    if parent == ():  # the parent first, then the pose keys, the keyframes and metadata
        return ["parent", *(k for k in FrameModel.model_fields if k != "parent")]
    if len(parent) >= 2 and parent[0] == "keyframes" and isinstance(parent[1], int):
        parent = ("keyframe", *parent[2:])
    if parent and parent[0] in ("geometry", "inertial"):  # a geometry (of a list, or alone), an inertial
        from ._geometry_models import GeometryModel, InertialModel

        inner = parent[2:] if len(parent) >= 2 and isinstance(parent[1], int) else parent[1:]
        if not inner:
            return list((GeometryModel if parent[0] == "geometry" else InertialModel).model_fields)
    model = {("keyframe",): KeyframeModel, ("rotation",): RotationModel, ("keyframe", "rotation"): RotationModel,
             ("dual_quaternion",): DualQuaternionModel,
             ("keyframe", "dual_quaternion"): DualQuaternionModel}.get(tuple(parent))
    return list(model.model_fields) if model else None


def _expected_shape(rel: Loc) -> str:
    keys = [p for p in rel if isinstance(p, str)]
    last = keys[-1] if keys else ""
    if last == "matrix":
        in_rotation = "rotation" in keys
        n = 3 if in_rotation else 4
        if rel and isinstance(rel[-1], int):
            return f"a row of {n} numbers"
        return f"{n} rows of {n} numbers (a {n}x{n} matrix)"
    return _SHAPES.get(last, "a list")


def _message(err: dict[str, Any], rel: Loc, frame_relative: bool, with_path: bool = True) -> str:
    """A message for one flattened error; ``rel`` is its loc relative to the frame."""
    where, text = _describe(err, rel, frame_relative)
    return f"{where}: {text}" if with_path and where else text


def _describe(err: dict[str, Any], rel: Loc, frame_relative: bool) -> tuple[str, str]:
    """``(path inside the frame, what is wrong)`` for one flattened error."""
    kind = err["type"]
    got = err.get("input")
    ctx = err.get("ctx") or {}
    here = loc_text(rel)
    if kind == "extra_forbidden":
        key = err["loc"][-1]
        allowed = _allowed_keys(tuple(rel[:-1]), frame_relative)
        msg = f"unknown key {key!r}"
        if allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            if close:
                msg += f" (did you mean {close[0]!r}?)"
            msg += "; expected one of " + ", ".join(allowed)
        return loc_text(rel[:-1]), msg
    if kind == "missing":
        if err.get("msg", "").startswith("missing key"):
            return here, err["msg"]
        return loc_text(rel[:-1]), f"missing key {err['loc'][-1]!r}"
    if kind in ("float_type", "finite_number", "float_parsing", "int_type", "float_from_int"):
        return here, f"expected a finite number, got {show(got)}"
    if kind in ("list_type", "too_short", "too_long"):
        shape = _expected_shape(rel)
        if kind == "list_type":
            return here, f"expected {shape}, got {show(got)}"
        n = ctx.get("actual_length")
        return here, f"expected {shape}, got {n} item{'s' if n != 1 else ''}: {show(got)}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return here, f"expected a mapping, got {show(got)}"
    if kind in ("string_type", "string_too_short"):
        if rel and rel[-1] == "[key]":
            return "", bad_name(got)
        what = "a frame name" if rel and rel[-1] == "parent" else "a non-empty string"
        return here, f"expected {what}, got {show(got)}"
    if kind == "literal_error":
        if rel and rel[-1] == "sequence":
            return here, ("expected three axis letters, all lowercase (extrinsic, fixed axes) or all "
                          f"uppercase (intrinsic), no letter twice in a row, such as xyz or ZYX, got {show(got)}")
        return here, f"expected {ctx.get('expected', '?')}, got {show(got)}"
    if kind == "covariance":
        return here, err["msg"] + (f", got {show(got)}" if "input" in err else "")
    if kind in ("rotation_form", "rotation_forms", "pose_forms", "root_pose", "keyframe_order",
                "interpolation_alone", "joint", "geometry"):
        return here, err["msg"]
    if kind in ("greater_than_equal", "less_than_equal"):
        bound = f">= {ctx.get('ge')}" if kind == "greater_than_equal" else f"<= {ctx.get('le')}"
        return here, f"expected a number {bound}, got {show(got)}"
    if kind == "metadata":
        return here, ctx["problem"]
    return here, f"{err.get('msg', kind)}, got {show(got)}"


def problems_from_validation(
    exc: ValidationError | list[dict[str, Any]],
    *,
    file: str | None = None,
    locate: Locate | None = None,
    frame_relative: bool = False,
    paths_in_message: bool = True,
) -> list[Problem]:
    """``Problem``s for every error in ``exc``.

    With ``frame_relative`` the locs are relative to one frame's body (``parse_frame``);
    otherwise they are absolute in the file, and the frame is read from
    ``("frames", name, ...)``. ``locate`` places a loc in the file. ``paths_in_message``
    starts each message with the path inside the frame (``rotation.wxyz[2]: ...``),
    which a file needs and a JSON-path ``location`` does not.
    """
    errors = exc.errors() if isinstance(exc, ValidationError) else exc
    out = []
    for err in flatten_errors(errors):
        loc = tuple(err["loc"])
        if err["type"] == "metadata":  # the rule says where inside the metadata
            loc += tuple(err["ctx"]["path"])
            err = {**err, "loc": loc}
        name: Any = None
        rel, in_frame = loc, frame_relative
        if not frame_relative and len(loc) >= 2 and loc[0] == "frames":
            name, rel, in_frame = loc[1], loc[2:], True
            if rel == ("[key]",):
                name = None
        msg = _message(err, rel, in_frame, paths_in_message)
        line = column = None
        if locate is not None:
            kind = "key" if err["type"] in _AT_KEY or rel == ("[key]",) else "value"
            target = loc[:-1] if rel == ("[key]",) else loc
            if err["type"] == "missing" and not err.get("msg", "").startswith("missing key"):
                target = loc[:-1]
            pos = locate(target, kind)
            if pos is not None:
                line, column = pos
        out.append(Problem(msg, file=file, line=line, column=column,
                           frame=name if isinstance(name, str) else None, location=loc))
    return out
