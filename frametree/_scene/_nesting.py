"""Refusing deeply nested YAML before ruamel's C parser sees it.

The C composer recurses once per level of nesting, on the C stack: some 40 000 nested
``[`` (80 KB) overflow it and kill the process, past any ``try``. ``check_nesting``
refuses text nested deeper than ``MAX_NESTING`` levels of mappings and sequences with a
located ``NestingError``, and costs a few hundredths of a second on a 100 000-frame file.

It first bounds the depth from above, in bulk:

* flow depth: the running count of ``[``/``{`` minus ``]``/``}`` (never below zero),
  over the text reduced by one ``bytes.translate`` to brackets, quote, comment and tag
  characters, backslashes and the characters that end a plain scalar. Brackets inside
  quoted scalars, comments or tags could make that count too low, but only when such a
  thing starts inside a flow collection: a ``#`` or ``!``, or a quote that is not one of
  a pair with nothing kept between (a string without brackets), met where the count is
  above zero sends the text to the exact count;
* block depth: a block collection starts either at a line's indentation (two levels
  at most per column: a mapping and the sequence that is its value) or after an
  indicator ``-``, ``?`` or ``:`` on its line; so it is at most ``2 * (indent + 1)``
  plus twice the indicators of the line.

When the bound is within the limit (any ordinary file), that is all. Otherwise the
exact depth is counted on libyaml's event stream, which is iterative, and the first
event past the limit gives the line and column.
"""

from __future__ import annotations

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError
from ruamel.yaml.events import CollectionEndEvent, CollectionStartEvent

__all__ = ["MAX_NESTING", "NestingError", "check_nesting"]

#: How deep mappings and sequences may nest in a scene file (the document's top level is 1).
#: A frame's metadata sits three levels down and may nest 100 deep itself.
MAX_NESTING = 200


class NestingError(Exception):
    """Text nested deeper than ``MAX_NESTING`` levels (raised before the C parser sees it)."""

    def __init__(self, line: int | None, column: int | None) -> None:
        super().__init__(f"nested too deeply: expected at most {MAX_NESTING} levels of mappings and lists, "
                         "got more")
        self.line = line
        self.column = column


_KEEP = b"[]{}\"'#!\n-?:,\\"
_DROP = bytes(c for c in range(256) if c not in _KEEP)
_STEP = np.zeros(256, dtype=np.int32)
_STEP[list(b"[{")] = 1
_STEP[list(b"]}")] = -1
_QUOTE = np.zeros(256, dtype=bool)
_QUOTE[list(b"\"'#!")] = True
_INDICATOR = np.zeros(256, dtype=np.int32)
_INDICATOR[list(b"-?:")] = 1
# Line breaks as libyaml counts them, besides "\n".
_BREAKS = ("\r", "\x85", "\u2028", "\u2029")
_CParser = YAML(typ="safe", pure=False).Parser


def _unpaired(kept: np.ndarray, quote: int) -> np.ndarray:
    """Where ``quote`` is in ``kept`` and not one of a pair with nothing kept between them.

    Such a pair (``"x.obj"``, ``'it''s'``) can hide no bracket. Pairs are taken from the
    left of each run of quotes, as the scanner closes a string: a quote that ends a
    plain scalar (``a"``) is followed by a kept character (``,`` ``]`` ``:`` ...) before
    a string can start, and the backslash of an escaped ``\\"`` is kept.
    """
    mine = kept == quote
    before = np.concatenate(([False], mine[:-1]))
    after = np.concatenate((mine[1:], [False]))
    index = np.arange(len(kept))
    run_start = np.maximum.accumulate(np.where(mine & ~before, index, 0))
    return mine & ((index - run_start) % 2 == 0) & ~after


def _flow_bound(kept: np.ndarray) -> int | None:
    """An upper bound on the flow nesting, or ``None`` when quotes make it unsure."""
    total = np.cumsum(_STEP[kept])
    if total.min() < 0:  # a stray closing bracket (in a plain scalar, say): count from zero again
        total -= np.minimum.accumulate(np.minimum(total, 0))
    inside = total > 0
    if np.any(_QUOTE[kept] & inside):  # quotes in a flow collection: could they hide a bracket?
        plain = (kept != ord("-")) & (kept != ord("?"))  # these end no plain scalar: "m-1.obj" pairs
        kept, inside = kept[plain], inside[plain]
        others = (kept == ord("#")) | (kept == ord("!"))
        if np.any((others | _unpaired(kept, ord('"')) | _unpaired(kept, ord("'"))) & inside):
            return None
    return int(total.max())


def _indicators_per_line(kept: np.ndarray) -> int:
    """The most ``-``, ``?`` and ``:`` characters on one line."""
    counts = np.cumsum(_INDICATOR[kept])
    ends = np.flatnonzero(kept == 10)
    at_ends = np.concatenate(([0], counts[ends], counts[-1:]))
    return int(np.diff(at_ends).max())


def _indented(text: str, columns: int) -> bool:
    """Whether some line of ``text`` starts with ``columns`` spaces."""
    pad = " " * columns
    return text.startswith(pad) or "\n" + pad in text


def _exact(text: str) -> None:
    """Count the depth on the event stream; ``NestingError`` at the first event past the limit."""
    parser = _CParser(text)
    depth = 0
    try:
        while parser.check_event():
            event = parser.get_event()
            if isinstance(event, CollectionStartEvent):
                depth += 1
                if depth > MAX_NESTING:
                    mark = event.start_mark
                    raise NestingError(mark.line + 1, mark.column + 1)
            elif isinstance(event, CollectionEndEvent):
                depth -= 1
    except YAMLError:
        return  # a syntax error before any excess: the parse reports it
    finally:
        parser.dispose()


def check_nesting(text: str) -> None:
    """Raise ``NestingError`` (with line and column) if ``text`` nests deeper than ``MAX_NESTING``."""
    if len(text) <= MAX_NESTING:  # every level takes a character at least
        return
    scan = text
    for b in _BREAKS:
        if b in scan:
            scan = scan.replace(b, "\n")
    raw = scan.encode("utf-8", "surrogatepass")
    kept = np.frombuffer(raw.translate(None, _DROP), dtype=np.uint8)
    if len(kept) == 0:
        return
    flow = _flow_bound(kept)
    if flow is not None:
        # block depth <= 2 * (indent + 1) + 2 * indicators: so no line may be indented this far
        columns = (MAX_NESTING - flow) // 2 - 1 - _indicators_per_line(kept)
        if columns > 0 and not _indented(scan, columns):
            return
    _exact(text)
