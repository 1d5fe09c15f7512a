"""The rule for frame names, one for every way a frame is made (code, files, CLI, service).

A frame name is a non-empty string of at most ``MAX_NAME_LENGTH`` printable characters
(``str.isprintable``: no tab, newline or other control or format character, no lone
surrogate; spaces are fine). The length limit keeps every name
writable as a plain YAML key: YAML ends a simple key at 1024 characters, and a name whose
every character needs an escape (``"`` or ``\\``) is written in ``2 * 256 + 2`` of them.
"""

from __future__ import annotations

from typing import Any

__all__ = ["MAX_NAME_LENGTH", "name_problem"]

#: The longest frame name, in characters.
MAX_NAME_LENGTH = 256


def name_problem(name: Any) -> str | None:
    """What is wrong with ``name`` as a frame name ("expected X, got Y"), or ``None``."""
    if not isinstance(name, str) or not name:
        return f"frame name: expected a non-empty string, got {name!r}"
    if len(name) > MAX_NAME_LENGTH:
        return (f"frame name: expected at most {MAX_NAME_LENGTH} characters, got {len(name)} "
                f"({name[:40]!r}...)")
    if not name.isprintable():
        bad = next(c for c in name if not c.isprintable())
        return (f"frame name: expected printable characters, got {_short(name)} "
                f"(it holds {_char(bad)})")
    return None


def _short(name: str) -> str:
    return repr(name) if len(name) <= 80 else repr(name[:80]) + "..."


def _char(c: str) -> str:
    named = {"\t": "a tab", "\n": "a newline", "\r": "a carriage return"}
    return named.get(c, f"U+{ord(c):04X}")
