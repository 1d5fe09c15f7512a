"""YAML 1.2 where ruamel's C loader is older: what it takes that 1.2 refuses, and the reverse.

ruamel's C loader (libyaml) follows YAML 1.1 in places. It accepts text that YAML 1.2
refuses (``key: "value"# comment``, ``[a, b]#c``, ``- [-, -]``, flow and quoted lines
not indented under their key, ``block: ># comment``), and refuses text that 1.2 reads
(``{url: http://example.org/a.obj}``, ``{x: :x}``, ``[a?string]``, an anchor defined
twice, a reserved directive such as ``%FOO``). So the careful path (``_yaml``)

* composes with the C loader and, where it refuses, with ruamel's pure-Python loader
  (``pure_yaml``), which reads those texts of YAML 1.2 (eight times slower, but only for
  the texts the C loader refuses; an anchor defined again replaces the first, as 1.2
  says), and for a text whose anchors the C loader would cut short (``&an:chor``).
  Two readings the two share and 1.2 does not are refused at their place
  (``check_readings``): a ``:`` the pure-Python loader takes into a plain scalar before
  ``,``, ``]`` or ``}`` (``{key:, b: 1}``, ``[a:]``), and ``?x`` in a flow collection,
  which both take for the key ``x`` (1.2: the text ``?x``). The converter (``_yaml``)
  reads a scalar with the non-specific tag ``!`` as text, as 1.2 says (``! 12`` is
  ``'12'``; ruamel reads 12), and ``NON_SPECIFIC`` finds such a tag;
* checks the text against the grammar of YAML 1.2 (``check_grammar``) with py-yaml12,
  on the Rust parser saphyr, which passes the whole yaml-test-suite: a text that either
  ruamel loader accepts and 1.2 refuses is refused at its line and column. py-yaml12
  builds every alias out in full, so it only ever sees a text whose aliases are known to
  stay within the alias limit (checked on ruamel's nodes first), or that has none;
* refuses the characters that the two read differently (``check_characters``): U+0085,
  U+2028 and U+2029, line breaks to the C loader and text to YAML 1.2; and lone
  surrogates, which no UTF-8 file holds.
"""

from __future__ import annotations

import re
from typing import Any

import yaml12
from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer
from ruamel.yaml.events import AliasEvent
from ruamel.yaml.nodes import MappingNode, ScalarNode, SequenceNode
from ruamel.yaml.scanner import _THE_END_SPACE_TAB, Scanner
from ruamel.yaml.tokens import ValueToken

__all__ = ["NON_SPECIFIC", "YAML12Error", "c_reads_anchors", "check_characters", "check_grammar",
           "check_readings", "pure_yaml"]


class YAML12Error(Exception):
    """Text that YAML 1.2 does not read as ruamel does (a ``Problem`` once placed in a file)."""

    def __init__(self, message: str, line: int | None = None, column: int | None = None) -> None:
        super().__init__(message)
        self.line = line
        self.column = column


_BREAKS = {"\x85": "a next-line character", "\u2028": "a line separator", "\u2029": "a paragraph separator"}
_ODD = re.compile("[\x85\u2028\u2029\ud800-\udfff]")


def _place(text: str, index: int) -> tuple[int, int]:
    """Line and column (1-based) of ``text[index]``."""
    return text.count("\n", 0, index) + 1, index - text.rfind("\n", 0, index)


def check_characters(text: str) -> None:
    """Raise ``YAML12Error`` at the first character older readers and YAML 1.2 read differently,
    or that no file can hold."""
    if text.isascii():
        return
    found = _ODD.search(text)
    if found is None:
        return
    char = found.group()
    code = f"U+{ord(char):04X}"
    if char in _BREAKS:
        message = (f"{code} ({_BREAKS[char]}): YAML 1.2 reads it as text, older readers as a line break; "
                   f"expected a line feed to end a line, or the escape \"\\u{ord(char):04x}\" in a double-quoted "
                   "string")
    else:
        message = f"a lone surrogate {code}: expected text (no UTF-8 file holds one)"
    raise YAML12Error(message, *_place(text, found.start()))


# py-yaml12's message: 'YAML parse error: WHAT at byte I line L column C' (1-based; I counts characters)
_MESSAGE = re.compile(r"(?:YAML parse error: )?(.*?)(?: at byte \d+ line (\d+) column (\d+))?", re.DOTALL)


def check_grammar(text: str) -> None:
    """Raise ``YAML12Error`` (placed) if ``text`` is not YAML 1.2.

    Only for a text without aliases, or whose aliases stay within the limit: py-yaml12
    spells every alias out. Its errors without a place are about values, not grammar
    (``!!int 4x2``: every error case of the yaml-test-suite has a place); ruamel's
    constructor judges those, so they are left to it.
    """
    try:
        yaml12.parse_yaml(text, multi=True)
    except ValueError as exc:
        found = _MESSAGE.fullmatch(" ".join(str(exc).split()))
        assert found is not None  # the pattern matches any text
        what, line, column = found.groups()
        if line is not None:
            raise YAML12Error(what, int(line), int(column)) from None


class _Composer(Composer):  # type: ignore[misc]
    """ruamel's composer, with an anchor defined again replacing the first (YAML 1.2, 3.2.2.2)
    instead of a warning."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.parser.peek_event()
        if not isinstance(event, AliasEvent) and event.anchor is not None:
            self.anchors.pop(event.anchor, None)
        return super().compose_node(parent, index)


class _Scanner(Scanner):  # type: ignore[misc]
    """ruamel's scanner, reading ``:x`` after a flow mapping's ``key: `` as a plain scalar
    wherever it is (ruamel looks for the ``:`` before it among the tokens not yet taken,
    so it only finds it in the outermost flow mapping)."""

    _last: Any = None  # the token fetched last

    def fetch_more_tokens(self) -> None:
        super().fetch_more_tokens()
        if self.tokens:
            self._last = self.tokens[-1]

    def check_value(self) -> Any:
        if (self.flow_level and self.flow_context[-1] == "{" and isinstance(self._last, ValueToken)
                and self.reader.peek(1) not in _THE_END_SPACE_TAB):
            return False
        return super().check_value()


def pure_yaml(resolver: Any) -> YAML:
    """A YAML 1.2 safe loader on ruamel's pure-Python parser, with ``resolver`` (one per load)."""
    yaml = YAML(typ="safe", pure=True)
    yaml.Resolver = resolver
    yaml.Scanner = _Scanner
    yaml.Composer = _Composer
    return yaml


# An anchor with a character libyaml ends anchors at, which YAML 1.2 allows in them ('&an:chor').
_CUT_ANCHOR = re.compile(r"(?:^|(?<=[\s\[{,]))&[0-9A-Za-z_-]*[^0-9A-Za-z_\s\[\]{},-]", re.MULTILINE)
#: A non-specific tag ``!`` (not ``!!str``, ``!foo``), or text that looks like one (in quotes, say).
NON_SPECIFIC = re.compile(r"(?:^|(?<=[\s\[{,]))!(?=[\s\]},]|$)", re.MULTILINE)


def c_reads_anchors(text: str) -> bool:
    """Whether the C loader reads every anchor of ``text`` whole (``False`` may be wrong
    the safe way: an ``&`` in a quoted string, say)."""
    return "&" not in text or _CUT_ANCHOR.search(text) is None


def check_readings(text: str, root: Any, composed_by_pure: bool) -> None:
    """Raise ``YAML12Error`` at the first node of ``root`` that ruamel reads otherwise than YAML 1.2.

    That is a plain key written ``?x`` in a flow collection (``[?x]``, ``{?x: 1}``), where
    1.2 reads the text ``?x``; and, from the pure-Python loader, a plain scalar that ends
    in a ``:`` followed by ``,``, ``]`` or ``}``, where 1.2 ends the scalar before that
    ``:`` (a key). Costs a walk over the nodes, so only done when the text has a ``?`` or
    came through the pure-Python loader.
    """
    if not composed_by_pure and "?" not in text:
        return
    todo, seen = [root], set()
    while todo:
        node = todo.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, MappingNode):
            for key, value in node.value:
                start = key.start_mark.index
                if (node.flow_style and isinstance(key, ScalarNode) and not key.style and start
                        and text[start - 1] == "?" and (start < 2 or text[start - 2] in " \t\n[{,")):
                    raise YAML12Error(f"'?{key.value}' in a flow collection: YAML 1.2 reads the text "
                                      f"'?{key.value}', older readers the key '{key.value}'; expected "
                                      f"'? {key.value}' for the key, or the text in quotes",
                                      key.start_mark.line + 1, key.start_mark.column)
                todo += (key, value)
        elif isinstance(node, SequenceNode):
            todo.extend(node.value)
        elif (composed_by_pure and isinstance(node, ScalarNode) and not node.style and node.value.endswith(":")
              and text[node.end_mark.index:node.end_mark.index + 1] in (",", "]", "}")):
            end = node.end_mark
            raise YAML12Error(f"a ':' right before '{text[end.index]}' in a flow collection: expected a space "
                              f"after the ':' (or the text in quotes), got {node.value!r}", end.line + 1, end.column)
