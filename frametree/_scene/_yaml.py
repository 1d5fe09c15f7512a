"""Reading YAML: the file itself, the fast C parse, and the position-aware parse.

YAML 1.2 semantics throughout (ruamel.yaml's default): ``on``, ``no`` and ``yes`` are
strings, ``1e3`` is a float.

* ``read_text`` reads a file (refusing it past ``max_bytes``) and decodes UTF-8.
* ``compose_fast`` / ``construct`` are the happy path: ruamel's C parser
  (``YAML(typ="safe", pure=False)``) composes nodes, its safe constructor builds data;
  text nested too deeply for it is refused first (``_nesting``), and so are the
  characters YAML 1.2 reads otherwise (``_strict``). A text the C parser refuses is
  composed by ruamel's pure-Python parser if it is YAML 1.2 (``_strict``: the C parser
  is older). ``check_grammar`` then refuses, at its place, what YAML 1.2 refuses and
  the C parser takes.
* ``load_located`` is the error path: it composes the same nodes and converts them
  itself, recording the line and column of every key and value, reporting every
  duplicate key (not just the first) and refusing alias expansion past a limit
  ("billion laughs"): each aliased node is converted once and its expanded size is
  counted, so such a file fails after a few hundred steps without eating memory.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.constructor import ConstructorError
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.reader import ReaderError
from ruamel.yaml.nodes import MappingNode, ScalarNode, SequenceNode
from ruamel.yaml.resolver import VersionedResolver

from .._errors import Problem
from .._names import name_problem
from ._nesting import NestingError, check_nesting
from ._problems import bad_name, show
from ._strict import (NON_SPECIFIC, YAML12Error, c_reads_anchors, check_characters, check_grammar, check_readings,
                      pure_yaml)
from ._text import DEFAULT_MAX_ALIAS_NODES, DEFAULT_MAX_BYTES, read_text

_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"
_MERGE_TAG = "tag:yaml.org,2002:merge"

__all__ = [
    "DEFAULT_MAX_ALIAS_NODES",
    "DEFAULT_MAX_BYTES",
    "AliasLimitError",
    "Located",
    "YAML12Error",
    "alias_excess",
    "check_grammar",
    "compose_fast",
    "construct",
    "load_located",
    "new_yaml",
    "read_text",
    "version_problem",
    "yaml_error_problem",
]

class AliasLimitError(Exception):
    """Alias expansion went past the limit (raised internally, reported as a Problem)."""

    def __init__(self, message: str, line: int | None = None, column: int | None = None) -> None:
        super().__init__(message)
        self.line = line
        self.column = column


class _Resolver(VersionedResolver):
    """ruamel's resolver, with the YAML version looked up once per document.

    ``VersionedResolver.processing_version`` is recomputed (through a caught
    ``AttributeError``) twice for every scalar, which is a third of the time ruamel takes
    on a large scene. With the C parser the answer cannot change within a load, and every
    loader here is used for one load only.
    """

    @property
    def processing_version(self) -> Any:
        try:
            return self.__dict__["_frametree_version"]
        except KeyError:
            version = VersionedResolver.processing_version.fget(self)  # type: ignore[attr-defined]
            self.__dict__["_frametree_version"] = version
            return version


def new_yaml() -> YAML:
    """A fresh YAML 1.2 safe loader on ruamel's C parser (one per load: not thread-safe)."""
    yaml = YAML(typ="safe", pure=False)
    yaml.Resolver = _Resolver
    return yaml


def compose_fast(text: str) -> tuple[YAML, Any]:
    """Compose ``text`` into nodes with the C parser, or with the pure-Python one where
    the C parser refuses YAML 1.2 (raises ruamel's errors, or ``YAML12Error``).

    Text nested too deeply for the C parser's stack raises ``NestingError`` first, and
    characters YAML 1.2 reads otherwise (``_strict.check_characters``) ``YAML12Error``.
    Where the C parser and YAML 1.2 (``check_grammar``, asked only of a text with no
    aliases to spell out) both refuse, or both ruamel parsers, the C parser's error is raised.
    """
    check_nesting(text)
    check_characters(text)
    refused: YAMLError | None = None
    if c_reads_anchors(text):
        yaml = new_yaml()
        try:
            node = yaml.compose(text)
        except ReaderError:  # a character YAML forbids, in any version
            raise
        except YAMLError as exc:
            refused = exc
        else:
            check_readings(text, node, composed_by_pure=False)
            return yaml, node
        if "*" not in text:
            try:
                check_grammar(text)
            except YAML12Error:
                raise refused from None  # YAML 1.2 refuses it too: the C parser's word (it names tabs)
    yaml = pure_yaml(_Resolver)
    try:
        node = yaml.compose(text)
    except YAMLError:
        if refused is None:
            raise
        raise refused from None
    check_readings(text, node, composed_by_pure=True)
    return yaml, node


def construct(yaml: YAML, node: Any) -> Any:
    """Build Python data from composed nodes with ruamel's safe constructor."""
    if node is None:
        return None
    return yaml.constructor.construct_document(node)


def alias_excess(data: Any, limit: int) -> int:
    """How many values shared references add when ``data`` is expanded; raises
    ``AliasLimitError`` once that passes ``limit``. Each container is walked once."""
    sizes: dict[int, int] = {}
    active: set[int] = set()
    excess = 0

    def size(value: Any) -> int:
        nonlocal excess
        if isinstance(value, dict):
            items: Any = [x for kv in value.items() for x in kv]
        elif isinstance(value, list):
            items = value
        else:
            return 1
        key = id(value)
        if key in active:
            raise AliasLimitError("a recursive alias (an anchor used inside itself): expected a tree of values")
        if key in sizes:
            excess += sizes[key]
            if excess > limit:
                raise AliasLimitError(f"aliases expand past the limit: expected at most {limit} values "
                                      "added by aliases, got more (pass max_alias_nodes= to allow more)")
            return sizes[key]
        active.add(key)
        total = 1 + sum(size(v) for v in items)
        active.discard(key)
        sizes[key] = total
        return total

    size(data)
    return excess


def yaml_error_problem(exc: Exception, source: str, text: str | None = None) -> Problem:
    """A ``Problem`` for a parse error (ruamel's, or ``YAML12Error``), placed at its mark
    (``text`` names a tab there)."""
    if isinstance(exc, (MarkedYAMLError, YAML12Error)):
        if isinstance(exc, YAML12Error):
            what, line, column = str(exc), exc.line, exc.column
        else:
            mark = exc.problem_mark or exc.context_mark
            what = " ".join(" ".join(x for x in (exc.context, exc.problem) if x).split())
            line = mark.line + 1 if mark is not None else None
            column = mark.column + 1 if mark is not None else None
        if text is not None and line is not None and column is not None:
            lines = text.split("\n", line)
            if line <= len(lines) and lines[line - 1][column - 1:column] == "\t":
                what += " (a tab: YAML indents with spaces only; expected spaces, got a tab)"
        return Problem(f"YAML syntax: {what}", file=source, line=line, column=column)
    position, code = getattr(exc, "position", None), getattr(exc, "character", None)
    if text is not None and isinstance(position, int) and isinstance(code, int) and 0 <= position < len(text):
        # the reader's error (a control character, say) gives an offset, not a line
        line = text.count("\n", 0, position) + 1
        column = position - text.rfind("\n", 0, position)
        return Problem(f"YAML syntax: unacceptable character #x{code:04x}: {getattr(exc, 'reason', 'not allowed')}",
                       file=source, line=line, column=column)
    return Problem(f"YAML syntax: {' '.join(str(exc).split())}", file=source)


@dataclass
class Located:
    """Data converted from nodes, with where each key and value was written."""

    data: Any = None
    values: dict[tuple[Any, ...], tuple[int, int]] = field(default_factory=dict)
    keys: dict[tuple[Any, ...], tuple[int, int]] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)

    def locate(self, loc: tuple[Any, ...], kind: str = "value") -> tuple[int, int] | None:
        """Line and column (1-based) of the key or value at ``loc``, or its nearest parent."""
        loc = tuple(loc)
        if kind == "key" and loc in self.keys:
            return self.keys[loc]
        while loc:
            if loc in self.values:
                return self.values[loc]
            loc = loc[:-1]
        return self.values.get(())


def _pos(node: Any) -> tuple[int, int]:
    return node.start_mark.line + 1, node.start_mark.column + 1


_YAML_TAG = "tag:yaml.org,2002:"
_STANDARD_TAGS = [_YAML_TAG + t for t in ("str", "int", "float", "bool", "null", "timestamp", "binary", "map",
                                          "seq", "set", "omap", "pairs")]


def _tag_text(tag: str | None) -> str:
    """A tag as written: ``!!str`` for YAML's own, ``!<...>`` for other full ones."""
    if tag is None:
        return "(none)"
    if tag.startswith(_YAML_TAG):
        return "!!" + tag[len(_YAML_TAG):]
    return tag if tag.startswith("!") else f"!<{tag}>"


class _Converter:
    """Nodes to data, recording positions, duplicates and alias expansion."""

    def __init__(self, yaml: YAML, source: str, limit: int, out: Located, text: str) -> None:
        self.constructor = yaml.constructor
        self.text = text
        self.source = source
        self.limit = limit
        self.out = out
        self.done: dict[int, tuple[Any, int]] = {}
        self.active: set[int] = set()
        self.excess = 0

    def problem(self, node: Any, message: str, path: tuple[Any, ...]) -> None:
        line, column = _pos(node)
        frame = path[1] if len(path) >= 2 and path[0] == "frames" and isinstance(path[1], str) else None
        self.out.problems.append(Problem(message, file=self.source, line=line, column=column, frame=frame,
                                         location=path))

    def convert(self, node: Any, path: tuple[Any, ...]) -> tuple[Any, int]:
        key = id(node)
        if key in self.done:  # an alias: reuse, count what it expands to
            value, size = self.done[key]
            if not isinstance(node, ScalarNode):
                self.excess += size
                if self.excess > self.limit:
                    line, column = _pos(node)
                    raise AliasLimitError(
                        f"aliases expand past the limit: expected at most {self.limit} values added by "
                        f"aliases, got more (the anchor at line {line} is reused too often; "
                        "pass max_alias_nodes= to allow more)", line, column)
            return value, size
        if key in self.active:
            raise AliasLimitError("a recursive alias (an anchor used inside itself): expected a tree of values",
                                  *_pos(node))
        self.out.values[path] = _pos(node)
        self.active.add(key)
        try:
            if isinstance(node, MappingNode) and node.tag == _MAP_TAG:
                result = self.mapping(node, path)
            elif isinstance(node, SequenceNode) and node.tag == _SEQ_TAG:
                items = [self.convert(child, path + (i,)) for i, child in enumerate(node.value)]
                result = [v for v, _ in items], 1 + sum(s for _, s in items)
            elif isinstance(node, ScalarNode) and self._non_specific(node):
                result = node.value, 1  # '! 12' is the text '12' (YAML 1.2, 6.9.2): ruamel reads 12
            elif node.tag not in self.constructor.yaml_constructors or node.tag is None:
                self.problem(node, f"unknown tag {_tag_text(node.tag)}: expected no tag, or one of YAML's "
                             f"{', '.join(map(_tag_text, _STANDARD_TAGS))}", path)
                result = None, 1
            else:
                try:
                    result = self.constructor.construct_object(node, deep=True), 1
                except ValueError as exc:  # e.g. an integer past Python's 4300-digit limit
                    self.problem(node, f"cannot read this value ({str(exc).split(':')[0]})", path)
                    result = None, 1
                except (KeyError, TypeError, IndexError):  # e.g. '!!bool maybe', '!!int' with no digits
                    self.problem(node, f"cannot read this value: expected one that {_tag_text(node.tag)} takes, "
                                 f"got {show(node.value)}", path)
                    result = None, 1
                except ConstructorError as exc:  # e.g. !!binary that is not base64, !!set that is no mapping
                    self.problem(node, f"cannot read this value: {' '.join(str(exc.problem).split())}", path)
                    result = None, 1
        finally:
            self.active.discard(key)
        self.done[key] = result
        return result

    def _non_specific(self, node: Any) -> bool:
        """Whether scalar ``node`` is written with the non-specific tag ``!`` first."""
        start = node.start_mark.index
        return self.text[start:start + 1] == "!" and NON_SPECIFIC.match(self.text[start:start + 2]) is not None

    def mapping(self, node: Any, path: tuple[Any, ...]) -> tuple[dict[Any, Any], int]:
        out: dict[Any, Any] = {}
        first: dict[Any, Any] = {}
        merged: list[tuple[Any, Any]] = []
        size = 1
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                value, s = self.convert(value_node, path + ("<<",))
                size += s
                sources = value if isinstance(value, list) else [value]
                for src in sources:
                    if isinstance(src, dict):
                        merged.extend(src.items())
                    else:
                        self.problem(value_node, f"merge key '<<': expected a mapping (or a list of them), "
                                     f"got {show(src)}", path)
                continue
            if not isinstance(key_node, ScalarNode):
                self.problem(key_node, "expected a plain key (a name or number), got a "
                             + ("mapping" if isinstance(key_node, MappingNode) else "list"), path)
                continue
            key, _ = self.convert(key_node, path + ("<key>",))
            try:
                hash(key)
            except TypeError:
                self.problem(key_node, f"expected a hashable key, got {show(key)}", path)
                continue
            if path == ("frames",) and not (isinstance(key, str) and key):
                written = key_node.value if not key_node.style and key_node.value else None  # plain
                self.problem(key_node, bad_name(key, written), path)  # here, at its own line
                continue
            if path == ("frames",) and name_problem(key):  # kept: other frames may name it as parent
                self.problem(key_node, str(name_problem(key)), path)
            if key in first:
                line = first[key].start_mark.line + 1
                if path == ("frames",):
                    msg = f"duplicate frame name {key!r} (first defined at line {line})"
                    self.problem(key_node, msg, path + (key,))
                else:
                    self.problem(key_node, f"duplicate key {key!r} (first at line {line})", path + (key,))
                continue
            first[key] = key_node
            self.out.keys[path + (key,)] = _pos(key_node)
            value, s = self.convert(value_node, path + (key,))
            out[key] = value
            size += 1 + s
        for k, v in merged:
            if k not in out:
                out[k] = v
        self.out.values.pop(path + ("<key>",), None)
        return out, size


_DIRECTIVE = re.compile(r"^%YAML[ \t]+([^\s#]*)", re.MULTILINE)


def version_problem(text: str, source: str) -> Problem | None:
    """A ``%YAML`` directive for another version than 1.2, which frametree does not read."""
    if "%YAML" not in text:
        return None
    for match in _DIRECTIVE.finditer(text):
        if match.group(1) != "1.2":
            line = text.count("\n", 0, match.start()) + 1
            return Problem(f"%YAML {match.group(1)}: frametree reads YAML 1.2 (where on, yes and no are "
                           "strings); expected no %YAML directive or %YAML 1.2, got "
                           f"%YAML {match.group(1)}", file=source, line=line, column=1)
    return None


def load_located(text: str, source: str, max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> Located:
    """Parse ``text`` keeping positions; problems found on the way are in ``.problems``.

    ``.data`` is ``None`` when the text could not be read as YAML at all (syntax, a
    ``%YAML`` version other than 1.2, alias limit); it is then accompanied by a problem.
    """
    out = Located()
    version = version_problem(text, source)
    if version is not None:
        out.problems.append(version)
        return out
    try:
        yaml, node = compose_fast(text)
    except (YAMLError, YAML12Error) as exc:
        out.problems.append(yaml_error_problem(exc, source, text))
        return out
    except NestingError as exc:
        out.problems.append(Problem(str(exc), file=source, line=exc.line, column=exc.column))
        return out
    except Exception as exc:  # noqa: BLE001 - anything the parser throws is a syntax problem here
        out.problems.append(Problem(f"YAML syntax: {exc}", file=source))
        return out
    if node is None:
        out.data = None
        return out
    try:
        out.data, _ = _Converter(yaml, source, max_alias_nodes, out, text).convert(node, ())
        check_grammar(text)  # (once the aliases are known to stay within the limit)
    except YAML12Error as exc:
        out.data = None
        out.problems.append(yaml_error_problem(exc, source, text))
    except AliasLimitError as exc:
        out.data = None
        out.problems.append(Problem(str(exc), file=source, line=exc.line, column=exc.column))
    except RecursionError:
        out.data = None
        out.problems.append(Problem("nested too deeply: expected a scene of a few levels", file=source))
    except YAMLError as exc:
        out.data = None
        out.problems.append(yaml_error_problem(exc, source, text))
    return out
