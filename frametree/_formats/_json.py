"""Strict JSON for foreign formats: located parse errors, no duplicate keys, no NaN.

Both glTF and the ROS message files are JSON. ``parse_json`` reads one document and
refuses what Python's ``json`` lets through silently (a key given twice, ``NaN``,
``Infinity``) and arrays and objects nested deeper than ``MAX_NESTING`` (where Python's
would raise ``RecursionError``, or hand on a value later code cannot walk); ``Checker``
collects every problem found while a reader walks the document, each naming its place
(``nodes[3] 'wheel': rotation: ...``), and raises them together.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._errors import FormatError, Problem

__all__ = ["MAX_NESTING", "Checker", "parse_json", "read_bytes", "type_name"]

#: How deep arrays and objects may nest in a foreign JSON file (the top level is 1): a glTF
#: node's ``extras`` sit three levels down, and a scene file's metadata may nest 100 deep.
MAX_NESTING = 100

_DROP = bytes(c for c in range(256) if c not in b'[]{}"')
_STEP = np.zeros(256, dtype=np.int64)
_STEP[list(b"[{")] = 1
_STEP[list(b"]}")] = -1


def type_name(value: Any) -> str:
    """The JSON name of ``value``'s type, for "expected X, got Y" messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    return "an object" if isinstance(value, dict) else type(value).__name__


def read_bytes(path: str | os.PathLike[str]) -> bytes:
    """The bytes of ``path``; a folder or a missing file is a ``FormatError`` naming it."""
    name = os.fspath(path)
    try:
        with open(name, "rb") as f:
            return f.read()
    except IsADirectoryError:
        raise FormatError(f"{name}: expected a file, got a folder") from None
    except FileNotFoundError:
        raise FormatError(f"{name}: no such file") from None
    except (OSError, ValueError) as exc:  # unreadable, a name too long, a NUL in the name
        raise FormatError(f"{name}: cannot read it ({exc})") from None


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"key {key!r} given twice in one object")
        out[key] = value
    return out


def _no_constant(name: str) -> float:
    raise ValueError(f"expected a finite number, got {name}")


def _check_nesting(raw: bytes, file: str) -> None:
    """Refuse ``raw`` (UTF-8 JSON) nested deeper than ``MAX_NESTING``, at the first place past it.

    Brackets inside strings do not count: escaped backslashes and quotes are blanked (the
    same length, so offsets hold), then a bracket is outside strings where the quotes
    before it are even in number. Every byte of a UTF-8 character beyond ASCII is >= 0x80,
    so none is taken for a bracket or a quote.
    """
    if raw.count(b"[") + raw.count(b"{") <= MAX_NESTING:  # every level opens one
        return
    if b"\\" in raw:
        raw = raw.replace(b"\\\\", b"__").replace(b'\\"', b"__")
    kept = np.frombuffer(raw.translate(None, _DROP), dtype=np.uint8)
    outside = np.cumsum(kept == ord('"')) % 2 == 0
    depth = np.cumsum(np.where(outside, _STEP[kept], 0))
    if depth.size == 0 or depth.max() <= MAX_NESTING:
        return
    offset = int(np.flatnonzero(np.isin(np.frombuffer(raw, dtype=np.uint8), list(b'[]{}"')))[
        int(np.argmax(depth > MAX_NESTING))])
    line = raw.count(b"\n", 0, offset) + 1
    column = len(raw[raw.rfind(b"\n", 0, offset) + 1:offset].decode("utf-8", "replace")) + 1
    raise FormatError(Problem(f"nested too deeply: expected at most {MAX_NESTING} levels of arrays and objects, "
                              "got more", file=file, line=line, column=column))


def parse_json(data: bytes | str, file: str) -> Any:
    """One JSON document from ``data``; any problem is a ``FormatError`` with line and column."""
    if isinstance(data, bytes):
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise FormatError(Problem(f"expected UTF-8 JSON text, got a byte {data[exc.start]:#04x} "
                                      f"at offset {exc.start} that is not UTF-8", file=file)) from None
    else:
        text, data = data, data.encode("utf-8", "surrogatepass")
    _check_nesting(data.removeprefix(b"\xef\xbb\xbf"), file)
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise FormatError(Problem(f"not valid JSON: {exc.msg}", file=file, line=exc.lineno,
                                  column=exc.colno)) from None
    except ValueError as exc:  # from the hooks above; json gives no position for them
        raise FormatError(Problem(f"not valid JSON: {exc}", file=file)) from None


class Checker:
    """Collects the problems of one file; ``raise_if_any`` raises them as one ``FormatError``."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.problems: list[Problem] = []

    def add(self, place: str, message: str, frame: str | None = None) -> None:
        self.problems.append(Problem(f"{place}: {message}" if place else message, file=self.file, frame=frame))

    def raise_if_any(self) -> None:
        if self.problems:
            raise FormatError(self.problems, file=self.file)

    def numbers(self, value: Any, count: int, place: str, what: str) -> list[float] | None:
        """``value`` as ``count`` finite numbers, or ``None`` after recording why not."""
        if (not isinstance(value, list) or len(value) != count
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            shown = json.dumps(value) if isinstance(value, list) and len(value) <= 20 else type_name(value)
            self.add(place, f"expected {count} numbers {what}, got {shown}")
            return None
        try:
            out = [float(v) for v in value]
        except OverflowError:  # an integer with hundreds of digits
            out = [math.inf]
        if not all(math.isfinite(v) for v in out):
            self.add(place, f"expected {count} finite numbers {what}, got {json.dumps(value)}")
            return None
        return out

    def index(self, value: Any, size: int, place: str, what: str) -> int | None:
        """``value`` as an index into ``size`` items, or ``None`` after recording why not."""
        if not isinstance(value, int) or isinstance(value, bool):
            self.add(place, f"expected an index into {what}, got {type_name(value)}")
            return None
        if not 0 <= value < size:
            self.add(place, f"expected an index into {what} (0 to {size - 1}), got {value}"
                     if size else f"expected an index into {what}, got {value}, but the file has none")
            return None
        return value

    def array(self, value: Any, place: str, what: str) -> Sequence[Any]:
        """``value`` if it is a JSON array, else ``[]`` after recording why not."""
        if isinstance(value, list):
            return value
        self.add(place, f"expected an array of {what}, got {type_name(value)}")
        return []
