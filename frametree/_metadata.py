"""The rule for frame metadata, the same where it is set (code, files, CLI, service) and saved.

Metadata is plain data that a scene file can hold and read back as the same value: a
mapping whose values are mappings, lists, strings, integers, finite floats, booleans,
``None``, dates and times (YAML's timestamps) or bytes (YAML's ``!!binary``), and whose
keys are any of those scalars. It
nests at most ``MAX_METADATA_DEPTH`` mappings and lists deep (the metadata mapping is
the first), may not contain itself, and its strings are valid Unicode text (no lone
surrogate such as ``"\\ud800"``, which no UTF-8 file can hold).

``clean_metadata`` checks a value and returns a fresh copy of it built from plain
``dict`` and ``list``, so later changes to the caller's objects cannot reach the tree.
The walk stops at the depth limit (so no ``RecursionError``, however deep the value),
and a value used in several places may add at most ``MAX_SHARED_VALUES`` values when
spelled out in each.
"""

from __future__ import annotations

import datetime
import math
import sys
from collections.abc import Mapping
from typing import Any

__all__ = ["MAX_METADATA_DEPTH", "MetadataError", "clean_metadata"]

#: How many mappings and lists metadata may nest, counting the metadata mapping itself.
MAX_METADATA_DEPTH = 100

_SCALARS = (str, int, float, bool, type(None), datetime.date, datetime.datetime, bytes)


class MetadataError(ValueError):
    """Metadata that breaks the rule; ``path`` is where, inside the metadata (keys and indices)."""

    def __init__(self, path: tuple[Any, ...], message: str) -> None:
        self.path = path
        self.message = message
        super().__init__(f"{_path_text(path)}: {message}" if path else message)


def _path_text(path: tuple[Any, ...]) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) and not isinstance(part, bool) else f".{part}"
    out = out.lstrip(".")
    return out if len(out) <= 100 else f"{out[:50]}...{out[-40:]}"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _scalar_problem(value: Any) -> str | None:
    if isinstance(value, str):
        if not value.isascii():
            try:
                value.encode("utf-8")
            except UnicodeEncodeError as exc:
                return f"expected text, got a string holding a lone surrogate U+{ord(value[exc.start]):04X}"
        return None
    if isinstance(value, float):
        return None if math.isfinite(value) else f"expected a finite number, got {value!r}"
    if isinstance(value, int) and not isinstance(value, bool):
        limit = sys.get_int_max_str_digits()
        if limit and value.bit_length() > 3 * limit:  # can have more digits than Python writes
            try:
                str(value)
            except ValueError:
                return f"expected an integer of at most {limit} digits, got one of more"
    return None


def _check_scalar(value: Any, path: tuple[Any, ...], what: str) -> Any:
    if type(value) not in _SCALARS and not isinstance(value, (str, float, int)):
        raise MetadataError(path, f"expected {what}, got {type(value).__name__} {_short(value)}")
    problem = _scalar_problem(value)
    if problem:
        raise MetadataError(path, problem)
    if type(value) not in _SCALARS:  # a subclass (numpy's float64, say): the plain value
        return str(value) if isinstance(value, str) else float(value) if isinstance(value, float) else int(value)
    return value


_PLAIN = "a mapping, list, string, number, boolean, null, date or bytes"
_KEY = "a string, number, boolean, null, date or bytes as a key"
#: How many values a value used in several places may add when spelled out in each.
MAX_SHARED_VALUES = 10_000


class _Walk:
    """One check: the containers on the current path, those met already, and the values
    spelled out again because they were met before (shared)."""

    def __init__(self) -> None:
        self.active: set[int] = set()
        self.seen: set[int] = set()
        self.repeated = 0

    def value(self, value: Any, depth: int, shared: bool) -> Any:
        """A checked plain copy of ``value``, which sits ``depth`` levels down."""
        kind = type(value)
        if shared:
            self.repeated += 1
            if self.repeated > MAX_SHARED_VALUES:
                raise MetadataError((), f"a value used in several places adds more than {MAX_SHARED_VALUES} "
                                    "values when written out: expected fewer")
        if kind is str and value.isascii() or kind is int or kind is bool or value is None \
                or kind is float and math.isfinite(value):
            return value  # the common scalars, at once
        if not isinstance(value, (Mapping, list)):
            return _check_scalar(value, (), _PLAIN)
        ident = id(value)
        if ident in self.active:
            raise MetadataError((), "refers to itself (a mapping or list inside itself): expected a tree of values")
        if depth > MAX_METADATA_DEPTH:
            raise MetadataError((), _too_deep())
        shared = shared or ident in self.seen
        self.seen.add(ident)
        self.active.add(ident)
        key: Any = None
        try:
            if isinstance(value, Mapping):
                out: Any = {}
                for key, item in value.items():
                    if not (type(key) is str and key.isascii()):
                        key = _check_scalar(key, (), _KEY)
                    out[key] = self.value(item, depth + 1, shared)
            else:
                out = []
                for key, item in enumerate(value):
                    out.append(self.value(item, depth + 1, shared))
        except MetadataError as exc:
            exc.path = (key, *exc.path)
            raise
        self.active.discard(ident)
        return out


def clean_metadata(metadata: Any) -> dict[Any, Any]:
    """``metadata`` checked against the rule (module doc), as a fresh plain copy.

    Raises
    ------
    MetadataError
        With the path of the first value that breaks the rule.
    """
    if not isinstance(metadata, Mapping):
        raise MetadataError((), f"expected a mapping, got {type(metadata).__name__} {_short(metadata)}")
    try:
        return _Walk().value(metadata, 1, False)
    except MetadataError as exc:
        raise MetadataError(exc.path, exc.message) from None


def _too_deep() -> str:
    return f"nested too deeply: expected at most {MAX_METADATA_DEPTH} levels of mappings and lists, got more"
