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
The walk is iterative (no ``RecursionError``, however deep the value), and a value
shared in several places is checked once.
"""

from __future__ import annotations

import copy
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


class _Level:
    """One mapping or list being copied: the original, its copy, where it is, what is left."""

    __slots__ = ("original", "copy", "path", "depth", "items", "size", "height")

    def __init__(self, original: Any, copy: Any, path: tuple[Any, ...], depth: int) -> None:
        self.original, self.copy, self.path, self.depth = original, copy, path, depth
        self.items = iter(original.items()) if isinstance(copy, dict) else enumerate(original)
        self.size = 1  # values in the subtree, itself included
        self.height = 1  # levels of mappings and lists, itself included


def clean_metadata(metadata: Any) -> dict[Any, Any]:
    """``metadata`` checked against the rule (module doc), as a fresh plain copy.

    Raises
    ------
    MetadataError
        With the path of the first value that breaks the rule.
    """
    if not isinstance(metadata, Mapping):
        raise MetadataError((), f"expected a mapping, got {type(metadata).__name__} {_short(metadata)}")
    done: dict[int, _Level] = {}  # containers checked already (met again: shared, not cyclic)
    active: set[int] = {id(metadata)}  # containers on the current path (met again: a cycle)
    shared = 0
    top = _Level(metadata, {}, (), 1)
    stack = [top]
    while stack:
        level = stack[-1]
        item = next(level.items, None)
        if item is None:
            stack.pop()
            active.discard(id(level.original))
            done[id(level.original)] = level
            if stack:
                stack[-1].size += level.size
                stack[-1].height = max(stack[-1].height, level.height + 1)
            continue
        key, value = item
        if isinstance(level.copy, dict):
            key = _check_scalar(key, level.path + (key,), _KEY)
        at = level.path + (key,)
        if isinstance(value, (Mapping, list)):
            ident = id(value)
            if ident in active:
                raise MetadataError(at, "refers to itself (a mapping or list inside itself): expected a tree "
                                    "of values")
            seen = done.get(ident)
            if seen is not None:  # shared: spell it out again, within bounds
                if level.depth + seen.height > MAX_METADATA_DEPTH:
                    raise MetadataError(at, _too_deep())
                shared += seen.size
                if shared > MAX_SHARED_VALUES:
                    raise MetadataError(at, f"a value used in several places adds more than "
                                        f"{MAX_SHARED_VALUES} values when written out: expected fewer")
                child = copy.deepcopy(seen.copy)
                level.size += seen.size
                level.height = max(level.height, seen.height + 1)
            elif level.depth + 1 > MAX_METADATA_DEPTH:
                raise MetadataError(at, _too_deep())
            else:
                child = {} if isinstance(value, Mapping) else []
                active.add(ident)
                stack.append(_Level(value, child, at, level.depth + 1))
        else:
            child = _check_scalar(value, at, _PLAIN)
            level.size += 1
        if isinstance(level.copy, dict):
            level.copy[key] = child
        else:
            level.copy.append(child)
    return top.copy


def _too_deep() -> str:
    return f"nested too deeply: expected at most {MAX_METADATA_DEPTH} levels of mappings and lists, got more"
