"""The fast path for valid scene files of the common shapes, with no YAML library.

Most scene files use a small part of YAML: block mappings of plain keys, and values
that are plain words, decimal numbers or flow collections (``[0, 1, 0]``,
``{axis: [0, 1, 0], angle: 30}``) written on one line, plus comments. For such text,
YAML 1.2 and JSON agree once the words are quoted, so this module

1. refuses (returns ``None``) any text that uses anything else: quotes, anchors and
   aliases (``&``, ``*``), tags, block scalars, block sequences, ``%`` directives,
   ``---``, tabs, ``true``/``false``, a ``:`` not followed by a space, a value
   that spans lines, a word with spaces, or numbers JSON would read differently
   (``010``, ``+1``, ``.5``, ``0x1F``, ``.inf``: their JSON reading fails); and, anywhere
   in the text, comments included, a character that is not printable YAML (controls
   such as ``\\x00``, ``\\x1b``, ``\\x7f``, ``\\x80``, surrogates, ``\\ufffe``) or that
   some reader takes for a line break where this path does not (``\\r``, ``\\x85``,
   ``\\u2028``, ``\\u2029``), or a byte order mark;
2. turns the whole text into one JSON document and reads it with one ``json.loads``
   call: the lines are cut by one regular expression, the block structure is taken
   from the indentation in bulk (numpy; line by line only where the indentation is
   not the same at every depth), and the one-line values are checked and their words
   quoted in bulk (duplicate keys refused);
3. gives the key lines (``key_lines``) and the reading of any run of them (``document``)
   to ``_bulk``, which reads the frames of the common shapes column by column (and
   which cuts moving frames' keyframe blocks out of a text before it gets here:
   ``_bulk_keyframes``).

Whatever it refuses, or anything that goes wrong after (a zero quaternion, a cycle, an
unknown parent, bad metadata), goes to the careful path (``_load``), which re-reads the
file with ruamel and reports every problem as ``FILE:LINE:COLUMN``. So this path never
reports an error of its own and never decides what a file means differently: the tests
check that it gives exactly what the careful path gives, or refuses.

Nothing here imports pydantic or ruamel, so ``frametree where`` on a plain file (or one
of keyframes in the common shapes) never loads them.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["MAX_DEPTH", "KeyLines", "KeyRow", "Refuse", "document", "indent_levels", "key_lines", "key_rows",
           "parse_subset", "plain_words"]

_CONSTANTS = ("true", "True", "TRUE", "false", "False", "FALSE", "Null", "NULL")
_CONSTANT_KEYS = frozenset(_CONSTANTS + ("null",))
_CONSTANT = re.compile(r"(?<![\w./-])(?:true|True|TRUE|false|False|FALSE|Null|NULL)(?![\w./-])", re.ASCII)
# A 'key: value' line (value and comment optional), or a blank or comment-only line.
# Groups: indentation, key, the spaces after the colon, the value (with any spaces after it).
_LINES = re.compile(r"^(?:( *)([A-Za-z_/][\w./-]*):(?:([ ]+)([^#\n]*))?(?:[ ]+#[^\n]*)?| *(?:#[^\n]*)?)$",
                    re.MULTILINE | re.ASCII)
MAX_DEPTH = 32  # levels of block mappings, and openings per flow value: far below _nesting's limit
# The characters a text in the subset may hold: tab, line feed, printable ASCII and the printable
# non-ASCII characters that no reader takes for a line break (not U+0085, U+2028, U+2029), less
# the byte order mark. Values are ASCII (``_quoted``), so the others can only be in comments.
_PRINTABLE_ASCII = bytes(range(0x20, 0x7F)) + b"\t\n"
_NOT_PRINTABLE = re.compile("[^\t\n -~\xa0-\u2027\u202a-\ud7ff\ue000-\ufefe\uff00-\ufffd\U00010000-\U0010ffff]")


class Refuse(Exception):
    """Not the subset (or not a shape the bulk conversion takes): another path reads this text."""


def _refuse_constant(name: str) -> Any:
    raise Refuse(name)  # JSON's NaN, Infinity, -Infinity are words in YAML


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise Refuse("duplicate key in a flow mapping")
    return out


def parse_subset(text: str) -> Any:
    """The data of ``text`` if it is in the subset (the same data ruamel's safe load gives),
    else ``None``."""
    try:
        return document(*key_lines(text))
    except (Refuse, ValueError, IndexError, RecursionError):
        return None


#: The key lines of a text: each one's indentation, key, and value (``""``: none), comments cut.
KeyLines = tuple[np.ndarray, tuple[str, ...], list[str]]


def key_lines(text: str) -> KeyLines:
    """The key lines of ``text``, refusing (``Refuse``) unless every line matches ``_LINES``
    (one ``findall``), no key is a word YAML reads as other than a string, and every
    character is one the subset may hold (``_PRINTABLE_ASCII``, ``_NOT_PRINTABLE``)."""
    if text.isascii():
        if text.encode("ascii").translate(None, _PRINTABLE_ASCII):
            raise Refuse("a control character, or a line break other than a line feed")
    elif _NOT_PRINTABLE.search(text):
        raise Refuse("a character that is not printable, a line break other than a line feed, or a BOM")
    rows = _LINES.findall(text)
    if len(rows) != text.count("\n") + 1:
        raise Refuse("not 'key: value' lines")
    keyed = [row for row in rows if row[1]]
    if not keyed:
        raise Refuse("empty")
    del rows
    spaces, keys, gaps, raw = zip(*keyed)
    del keyed, gaps  # (every name let go as soon as it is used: big files hold millions of strings)
    if not _CONSTANT_KEYS.isdisjoint(keys):
        raise Refuse("a key that is not a string")
    indents = np.fromiter(map(len, spaces), dtype=np.int64, count=len(spaces))
    del spaces
    # a value keeps spaces after it only before a comment after two spaces, or at a line's end
    values = [v.rstrip(" ") for v in raw] if "  #" in text or " \n" in text or text[-1:] == " " else list(raw)
    return indents, keys, values


def document(indents: np.ndarray, keys: Sequence[str], values: list[str]) -> Any:
    """The data of key lines (``key_lines``, or a run of them whose first line is the least
    indented), read as one flow document with one ``json.loads``.

    The indentation says where block mappings open and close (``_tails``). The one-line
    values are checked and their words quoted in bulk (``_quoted``), so no line can reach
    into another. Refuses (``Refuse`` or ``ValueError``) what is not in the subset.
    """
    lengths = np.fromiter(map(len, values), dtype=np.int64, count=len(values))
    values = _quoted("\n".join(values), lengths)
    tails = _tails(indents, lengths > 0)
    doc = '{"' + "".join([k + '": ' + v + tail for k, v, tail in zip(keys, values, tails)])
    del values, tails
    return json.loads(doc, object_pairs_hook=_pairs, parse_constant=_refuse_constant)


def indent_levels(indents: np.ndarray) -> np.ndarray:
    """The distinct indentations, sorted (``np.unique`` without it: that imports ``numpy.ma``,
    a sixth of a query's start-up)."""
    ordered = np.sort(indents)
    return ordered[np.concatenate([[True], ordered[1:] != ordered[:-1]])]


# What follows a key's value in the flow document: the braces that close, then the next key's quote.
_CLOSING = ["}" * k + ', "' for k in range(MAX_DEPTH + 1)]
_NULL_CLOSING = ["null" + c for c in _CLOSING]


def _tails(indents: np.ndarray, valued: np.ndarray) -> list[str]:
    """For each key line (``indents``; ``valued``: it has a value), what follows the key's
    value in the flow document: ``{"`` if the next line is deeper (a block mapping opens),
    else ``null`` for a key without a value, then the braces of the blocks that close."""
    n = len(indents)
    rank = np.searchsorted(indent_levels(indents), indents)
    step = np.diff(rank)
    deeper = np.flatnonzero(step > 0)
    if rank[0] == 0 and (step[deeper] == 1).all() and rank.max() < MAX_DEPTH:
        # every block at one depth is indented alike (the usual file): the depth is the rank
        if valued[deeper].any():
            raise Refuse("a deeper line under a key with a value")
        closing = np.append(np.maximum(-step, 0), 0)
        tails = [(_CLOSING if v else _NULL_CLOSING)[c] for v, c in zip(valued.tolist(), closing.tolist())]
        depth_at_end = int(rank[-1]) + 1
    else:  # follow the open blocks' indentation line by line where it changes
        tails = [_CLOSING[0] if v else _NULL_CLOSING[0] for v in valued.tolist()]
        stack = [int(indents[0])]  # indentation of each open block mapping, the top level first
        deeper = []
        for i in (np.flatnonzero(indents[1:] != indents[:-1]) + 1).tolist():
            indent = int(indents[i])
            if indent > stack[-1]:  # line i opens the block mapping of the key above it
                if valued[i - 1]:
                    raise Refuse("a deeper line under a key with a value")
                deeper.append(i - 1)
                stack.append(indent)
                if len(stack) > MAX_DEPTH:
                    raise Refuse("nested deeply")
            else:
                closed = 0
                while indent < stack[-1]:
                    stack.pop()
                    closed += 1
                    if not stack:
                        raise Refuse("indentation")
                if indent != stack[-1]:
                    raise Refuse("indentation")
                tails[i - 1] = (_CLOSING if valued[i - 1] else _NULL_CLOSING)[closed]
        depth_at_end = len(stack)
    for i in np.asarray(deeper).tolist():
        tails[i] = '{"'
    tails[n - 1] = tails[n - 1][:-3] + "}" * depth_at_end
    return tails


def _table(chars: str) -> np.ndarray:
    out = np.zeros(256, dtype=bool)
    out[[ord(c) for c in chars]] = True
    return out


_LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
_ALLOWED = _table(_LETTERS + "0123456789_./-+ :,[]{}\n")  # what values may hold ("\n" between them)
_WORD_START = _table(_LETTERS + "_/")
_IN_WORD = _table(_LETTERS + "0123456789_./-")
_OPEN, _CLOSE = _table("[{"), _table("]}")
_NOT_IN_WORD = _table("[]{} ,:")
_NULL = np.frombuffer(b"null", dtype=np.uint8)


def _quoted(joined: str, lengths: np.ndarray) -> list[str]:
    """The values joined by ``"\\n"`` in ``joined`` (of ``lengths``), their words quoted (JSON),
    refusing unless each is empty, one plain word or one flow collection in the subset.

    All over their joined text at once: only the characters of ``_ALLOWED``, a colon only
    before a space, no ``true``/``false``/``Null`` (YAML's spellings JSON does not share);
    the bracket depth never goes below zero nor past ``MAX_DEPTH``, is zero at the end of
    every value, and comes back to zero once per collection (at its end); a word holds no
    bracket, space, comma or colon. A word is a run of word characters that starts with a
    letter, ``_`` or ``/`` (so numbers stay numbers), except ``null``.
    """
    if not joined.isascii() or (any(c in joined for c in _CONSTANTS) and _CONSTANT.search(joined)):
        raise Refuse("outside the subset")
    b = np.frombuffer(joined.encode("ascii"), dtype=np.uint8)
    colons = np.flatnonzero(b == ord(":"))
    if not _ALLOWED[b].all() or (len(colons) and (colons[-1] + 1 == len(b) or (b[colons + 1] != ord(" ")).any())):
        raise Refuse("outside the subset")
    del colons
    opens, closes = _OPEN[b], _CLOSE[b]
    # steps of one: a depth past the limit passes MAX_DEPTH + 1 first, so int8 cannot wrap unseen
    depth = np.cumsum(opens.view(np.int8) - closes.view(np.int8), dtype=np.int8)
    ends = np.cumsum(lengths + 1) - 1  # just past each value
    starts = ends - lengths
    filled = lengths > 0
    starts, ends = starts[filled], ends[filled]
    collection = _OPEN[b[starts]]
    if len(starts) and (depth.min() < 0 or depth.max() > MAX_DEPTH or depth[ends - 1].any()
                   or (_CLOSE[b[ends - 1]] != collection).any()
                   or int(np.count_nonzero(closes & (depth == 0))) != int(collection.sum())
                   or np.add.reduceat(_NOT_IN_WORD[b], starts, dtype=np.int64)[~collection].any()):
        raise Refuse("not one value per line")
    del opens, closes, depth, collection
    inside = _IN_WORD[b]
    edge = np.flatnonzero(np.diff(np.concatenate([[False], inside, [False]]).view(np.int8)))
    first, after = edge[0::2], edge[1::2]  # each run of word characters: [first, after)
    word = _WORD_START[b[first]]
    maybe_null = np.flatnonzero(word & (after - first == 4))
    if len(maybe_null):
        k = first[maybe_null]
        word[maybe_null[(b[k[:, None] + np.arange(4)] == _NULL).all(axis=1)]] = False
    quotes = np.empty(2 * int(word.sum()), dtype=np.int64)
    quotes[0::2], quotes[1::2] = first[word], after[word]
    del first, after, word, edge, inside
    return str(memoryview(np.insert(b, quotes, ord('"'))), "ascii").split("\n")


def plain_words(values: list[str]) -> bool:
    """Whether each of ``values`` is one plain word that YAML reads as a string and
    ``_quoted`` would quote: word characters, the first a letter, ``_`` or ``/``, and not
    a word such as ``null`` or ``true``."""
    joined = "\n".join(values)
    if not values or not joined.isascii() or not _CONSTANT_KEYS.isdisjoint(values):
        return False
    lengths = np.fromiter(map(len, values), dtype=np.int64, count=len(values))
    if not lengths.all():
        return False
    b = np.frombuffer(joined.encode("ascii"), dtype=np.uint8)
    starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]])
    return int(np.count_nonzero(_IN_WORD[b])) == len(b) - len(values) + 1 and bool(_WORD_START[b[starts]].all())


#: A key line: (line number, indent, key, column where its value starts, the value's text or "").
KeyRow = tuple[int, int, str, int, str]


def key_rows(text: str) -> list[KeyRow]:
    """Every key line of ``text``, a text ``parse_subset`` reads (so every line matches ``_LINES``).

    What ``_layout`` needs to place the frames without a YAML parser.
    """
    return [(number, len(spaces), key, len(spaces) + len(key) + 1 + len(gap) if value.strip(" ") else -1,
             value.rstrip(" "))
            for number, (spaces, key, gap, value) in enumerate(_LINES.findall(text)) if key]
