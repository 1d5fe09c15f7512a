"""What callers hand the transform algebra, checked: numbers, shapes, quaternions, matrices.

``Transform``'s constructors call these at the boundary (the algebra in ``_quaternion``
validates nothing). Each refuses bad input with a ``TransformError`` saying what was
expected and what was given. ``unit_quaternion`` is the one rule for quaternions, shared
by code and scene files. The ``plain*`` functions are the single-value fast path: they
accept only what the checked path accepts and hand anything else back to it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._errors import TransformError

__all__ = ["unit_quaternion"]

ORTHONORMAL_TOL = 5e-4  # admits matrices rounded to 4 decimals; refuses real scale
ZERO_NORM = 1e-12
UNIT_TOL = 4 * np.finfo(float).eps  # a norm this close to 1 is 1 (rounding only)
MAX_LENGTH = 1e150  # far beyond any scene; keeps every product of translations finite


def numbers(value: Any, what: str) -> np.ndarray:
    """``value`` as a float array, refusing strings, booleans and other non-numbers."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        raise TransformError(f"{what}: expected numbers, got {value!r}") from None
    if raw.dtype.kind not in "iuf":
        raise TransformError(f"{what}: expected numbers, got {value!r}")
    return raw.astype(float, copy=False)


def unit_rows(arr: np.ndarray, what: str, value: Any) -> np.ndarray:
    """``arr`` (..., 4) divided by its norm; a row of norm below ``ZERO_NORM`` is refused.

    Rows already unit to rounding are kept bit for bit, so a quaternion written out at
    full precision reads back as the same numbers; huge rows are scaled by their largest
    entry first, so no norm overflows. A tiny row (``[1e-300, 0, 0, 0]``) is refused
    like a zero one: its direction is rounding noise, not a rotation anyone wrote.
    """
    with np.errstate(over="ignore", under="ignore"):
        norm = np.sqrt(np.sum(arr * arr, axis=-1, keepdims=True))
    huge = ~np.isfinite(norm)
    if np.any(huge):  # rescale only the rows that overflow, so a tiny row stays tiny and is refused
        with np.errstate(divide="ignore", invalid="ignore"):
            arr = np.where(huge, arr / np.max(np.abs(arr), axis=-1, keepdims=True), arr)
        norm = np.sqrt(np.sum(arr * arr, axis=-1, keepdims=True))
    if np.any(norm < ZERO_NORM):
        raise TransformError(f"{what}: expected a non-zero quaternion (norm at least {ZERO_NORM:g}), "
                             f"got {np.asarray(value).tolist()}")
    return np.where(np.abs(norm - 1.0) <= UNIT_TOL, arr, arr / norm)


def norms(arr: np.ndarray) -> np.ndarray:
    """Euclidean norms over the last axis, without overflow or underflow."""
    scale = np.max(np.abs(arr), axis=-1)
    safe = np.where(scale > 0, scale, 1.0)[..., None]
    return scale * np.sqrt(np.sum((arr / safe) ** 2, axis=-1))


def array(value: Any, what: str, tail: tuple[int, ...]) -> np.ndarray:
    """``value`` as a finite float array of shape ``tail`` or ``(N, *tail)``."""
    arr = numbers(value, what)
    if arr.shape[-len(tail):] != tail or arr.ndim not in (len(tail), len(tail) + 1):
        want = "x".join(map(str, tail))
        raise TransformError(f"{what}: expected shape ({want}) or (N, {want}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TransformError(f"{what}: expected finite numbers, got {arr.tolist()}")
    return arr


def scalars(value: Any, what: str) -> np.ndarray:
    """``value`` as a finite float scalar or 1-D array."""
    arr = numbers(value, what)
    if arr.ndim > 1 or not np.all(np.isfinite(arr)):
        raise TransformError(f"{what}: expected a finite number (or 1-D array), got {value!r}")
    return arr


def unit_quaternion(value: Any, what: str = "rotation", *, order: str = "wxyz") -> np.ndarray:
    """``value`` (4 numbers or ``(N, 4)``) as unit quaternions ``(w, x, y, z)``: the one rule.

    Every quaternion frametree reads, from code or from a scene file, passes here: it must
    hold finite numbers, and its norm must be at least ``1e-12`` (so zero and tiny ones
    such as ``[1e-300, 0, 0, 0]`` are refused, whatever their direction); it is then
    divided by its norm, unless that is already 1 to rounding (then its numbers are kept).

    Parameters
    ----------
    value : array_like
        ``(4,)`` or ``(N, 4)`` numbers in ``order``.
    what : str
        What the value is, for the error message (``"rotation"``, ``"frame 'a': rotation"``).
    order : {"wxyz", "xyzw"}
        Where the scalar part is.

    Raises
    ------
    TransformError
        Not numbers, the wrong shape, not finite, or of norm below ``1e-12``.
    """
    if order not in ("wxyz", "xyzw"):
        raise TransformError(f"quaternion order: expected 'wxyz' or 'xyzw', got {order!r}")
    arr = array(value, f"{what} quaternion ({order})", (4,))
    if order == "xyzw":
        arr = arr[..., [3, 0, 1, 2]]
    return unit_rows(arr, what, value)


def bounded(value: Any, what: str, tail: tuple[int, ...]) -> np.ndarray:
    """Like ``array``, with every component within ``±MAX_LENGTH``."""
    arr = array(value, what, tail)
    if np.any(np.abs(arr) > MAX_LENGTH):
        raise TransformError(f"{what}: expected components within ±{MAX_LENGTH:g}, got {arr.tolist()}")
    return arr


def rotation_matrix(value: Any, what: str = "rotation matrix") -> np.ndarray:
    m = array(value, what, (3, 3))
    gram = np.swapaxes(m, -1, -2) @ m
    err = np.max(np.abs(gram - np.eye(3)), axis=(-2, -1))
    det = np.linalg.det(m)
    if np.any(err > ORTHONORMAL_TOL) or np.any(det <= 0):
        bad = int(np.argmax((err > ORTHONORMAL_TOL) | (det <= 0))) if m.ndim == 3 else None
        mb, db = (m[bad], det[bad]) if bad is not None else (m, det)
        norms = np.linalg.norm(mb, axis=0)
        if db < 0:
            why = f"a reflection (determinant {float(db):.6g})"
        elif np.any(np.abs(norms - 1) > ORTHONORMAL_TOL / 4):
            why = f"columns of length {np.round(norms, 6).tolist()} (scale)"
        else:
            why = f"columns that are not orthogonal (determinant {float(db):.6g})"
        where = f" (item {bad})" if bad is not None else ""
        raise TransformError(f"{what}{where}: expected a rotation (orthonormal, determinant +1), got {why}")
    return m


def show(arr: np.ndarray) -> str:
    """``arr`` for a message: its numbers when few, else its shape."""
    return str(arr.tolist()) if arr.size <= 16 else f"<array of shape {arr.shape}>"


def plain(value: Any, n: int) -> list[float] | None:
    """``value`` as ``n`` Python floats when it plainly is: a list or tuple of ``float``/``int``,
    or a 1-D float array; ``None`` otherwise, and the checked numpy path decides.

    The fast path of single values: it accepts only what the checked path accepts, and
    everything it turns away (bools, numpy scalars, strings, nesting, huge ints) goes
    to the checked path, which words the error. Finiteness is the caller's to check.
    """
    kind = type(value)
    if kind is np.ndarray:
        return value.tolist() if value.shape == (n,) and value.dtype.kind == "f" else None
    if (kind is not list and kind is not tuple) or len(value) != n:
        return None
    floats = True
    for v in value:
        if type(v) is not float:
            if type(v) is not int or not -MAX_LENGTH <= v <= MAX_LENGTH:
                return None
            floats = False
    if floats:
        return value if kind is list else list(value)
    return [float(v) for v in value]


def plain_translation(value: Any) -> list[float] | None:
    """A translation for the fast path: 3 plain floats within ``±MAX_LENGTH`` (NaN fails)."""
    t = plain(value, 3)
    if t is None:
        return None
    x, y, z = t
    if -MAX_LENGTH <= x <= MAX_LENGTH and -MAX_LENGTH <= y <= MAX_LENGTH and -MAX_LENGTH <= z <= MAX_LENGTH:
        return t
    return None


def plain_rotation(value: Any, order: str) -> list[float] | None:
    """``unit_quaternion`` of one plain value, or ``None`` for the checked path (same rule)."""
    r = plain(value, 4)
    if r is None:
        return None
    if order == "xyzw":
        r = [r[3], r[0], r[1], r[2]]
    elif order != "wxyz":
        return None
    w, x, y, z = r
    n2 = w * w + x * x + y * y + z * z  # NaN, inf, overflow and tiny all fail the next test
    if not ZERO_NORM * ZERO_NORM <= n2 <= 1e300:
        return None
    norm = math.sqrt(n2)
    if abs(norm - 1.0) <= UNIT_TOL:
        return r
    return [w / norm, x / norm, y / norm, z / norm]


def check_sequence(seq: Any, lengths: tuple[int, ...]) -> None:
    if (not isinstance(seq, str) or len(seq) not in lengths or not (seq.islower() or seq.isupper())
            or any(c not in "xyz" for c in seq.lower())
            or any(a == b for a, b in zip(seq, seq[1:]))):
        count = " or ".join(map(str, lengths))
        raise TransformError(
            f"euler sequence: expected {count} axis letters from x, y, z, all lowercase "
            f"(extrinsic) or all uppercase (intrinsic), no letter twice in a row, got {seq!r}"
        )
