"""Where each frame sits in a scene file's text, so saves can splice instead of rewrite.

``FramesLayout`` is built once per file, from its key lines when the fast reader
(``_fast``) reads it (``from_subset``: no YAML parser at all), else from ruamel's
composed nodes (``build``; the tests check that both give the same layout), and
holds, for every frame of the block-style ``frames:`` mapping, three offsets into the
text:

* ``head``: the first of the comment lines directly above the frame's key (no blank
  line between, indented no deeper than the key). They belong to the frame: removing
  the frame removes them; rewriting the frame keeps them;
* ``key``: the start of the key's line;
* ``end``: the end of the frame's last line (its body, including deeper-indented
  comments inside it).

A save turns changes into edits ``(start, end, new text)``: rewrite ``[key, end)``,
delete ``[head, end)`` plus one run of blank lines, insert after the last frame. The
edits are applied in one pass and the offsets of every other frame are shifted with
numpy (``apply``), so saving one edited frame of a 10 000-frame file touches no parser
and costs about a copy of the text.

Layouts that cannot be spliced raise ``NoLayout``; the caller then writes the whole file
in the canonical form. They are: a root that is not a block mapping (flow style
``{frametree: 1, ...}``), a ``frames`` value in flow style with entries
(``frames: {a: {}, b: {}}``), frame keys not on lines of their own at one indentation,
duplicate frame names, and text with line breaks other than ``\\n`` and ``\\r\\n``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from ruamel.yaml.nodes import MappingNode, ScalarNode, SequenceNode

from ._fast import KeyRow, key_rows

__all__ = ["Edit", "FramesLayout", "NoLayout", "Unhandled"]

Edit = tuple[int, int, str]
# (length_span, units_insert_at, length_insert): see FramesLayout
_Units = tuple["tuple[int, int] | None", "int | None", "tuple[int, str, str] | None"]
_FLOW_LENGTH = re.compile(r"(?:^|,) *length *: +([\w./-]+) *(?:,|$)", re.ASCII)
_COMMENT = re.compile(r"[ \t]+#")  # a comment: a # after blanks (on a line without quotes)


class NoLayout(Exception):
    """The text's layout cannot be spliced; write it whole."""


class Unhandled(NoLayout):
    """``FramesLayout.from_subset`` leaves this text to ``FramesLayout.build`` (ruamel's nodes)."""


class _Lines:
    """A text cut into lines: where each starts, and the line break it uses."""

    def __init__(self, text: str) -> None:
        if "\r" in text.replace("\r\n", "") or any(c in text for c in "\x85\u2028\u2029"):
            raise NoLayout("line breaks other than \\n and \\r\\n")
        self.text = text
        self.newline = "\r\n" if "\r\n" in text else "\n"
        if text.isascii():  # offsets of bytes are offsets of characters
            breaks = np.flatnonzero(np.frombuffer(text.encode("ascii"), dtype=np.uint8) == 10) + 1
            self.starts = [0] + breaks.tolist()
        else:
            self.starts = [0] + [m.end() for m in re.finditer("\n", text)]
        self.count = len(self.starts)

    def line(self, i: int) -> str:
        """Line ``i`` without its line break."""
        end = self.starts[i + 1] if i + 1 < self.count else len(self.text)
        return self.text[self.starts[i]:end].rstrip("\r\n")

    def end(self, i: int) -> int:
        """The offset just past line ``i``'s line break."""
        return self.starts[i + 1] if i + 1 < self.count else len(self.text)


def _length_line(lines: _Lines, line: int, column: int) -> _Units:
    """A ``length`` key inserted at the start of ``line`` (``column`` deep) of a block ``units``."""
    if line >= lines.count:
        return None, None, None
    return None, None, (lines.starts[line], " " * column + "length: ", lines.newline)


def _is_comment(line: str, max_indent: int) -> bool:
    stripped = line.lstrip(" ")
    return stripped.startswith("#") and len(line) - len(stripped) <= max_indent


def _comments_above(text: str, at: int, floor: int, indent: int) -> int:
    """The start of the run of comment lines (indented at most ``indent``) directly above the line
    at offset ``at``, not before ``floor``: a frame's head, as ``FramesLayout.build`` finds it."""
    while at > floor:
        prev = text.rfind("\n", 0, at - 1) + 1
        if prev < floor or not _is_comment(text[prev:at].rstrip("\r\n"), indent):
            break
        at = prev
    return at


def _blank(line: str) -> bool:
    return not line.strip()


def _last_value_line(node: Any, floor: int) -> int:
    """The last line holding part of ``node``'s value: blank lines a ``|+`` scalar keeps are data.

    Collection nodes' end marks run on past trailing comments, so this follows the last
    child down to a scalar, whose end mark is exact.
    """
    while isinstance(node, (MappingNode, SequenceNode)) and node.value:
        node = node.value[-1][1] if isinstance(node, MappingNode) else node.value[-1]
    end = node.end_mark
    return max(floor, end.line - (1 if end.column == 0 else 0))


@dataclass
class FramesLayout:
    """Offsets of every frame of a scene file's ``frames:`` block (see the module doc)."""

    names: list[str]
    row: dict[str, int]
    head: np.ndarray
    key: np.ndarray
    end: np.ndarray
    append_at: int  # where new frames go (after the last frame)
    indent: int  # column of frame keys
    step: int  # how much deeper a frame's body is indented
    newline: str
    blank_between: bool  # frames separated by blank lines: new ones get one too
    empty_fix: Edit | None = None  # turns "frames: {}" into "frames:" before the first insert
    length_span: tuple[int, int] | None = None  # the units.length scalar
    units_insert_at: int | None = None  # where a units line goes when the file has none (the frames key)
    length_insert: tuple[int, str, str] | None = None  # where a length key goes in a units without one

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, text: str, root: Any) -> FramesLayout:
        """The layout of ``text``, whose composed root node is ``root``; ``NoLayout`` if none."""
        lines = _Lines(text)
        if not isinstance(root, MappingNode) or root.flow_style:
            raise NoLayout("the top level is not a block mapping")
        pairs = root.value
        keys = [k.value if isinstance(k, ScalarNode) else None for k, _ in pairs]
        if keys.count("frames") != 1:
            raise NoLayout("no single frames key")
        fi = keys.index("frames")
        frames_key, frames = pairs[fi]
        frames_line = frames_key.start_mark.line
        if fi + 1 < len(pairs):  # frames ends where the next top-level key starts ...
            limit_line = pairs[fi + 1][0].start_mark.line
        else:  # ... or where the document does (before a "..." line, say)
            limit_line = root.end_mark.line + (1 if root.end_mark.column else 0)
            limit_line = min(limit_line, lines.count)
        units = cls._units(pairs, keys, lines)
        if isinstance(frames, ScalarNode) and frames.tag == "tag:yaml.org,2002:null":
            return cls._empty(lines, frames_line, units)
        if not isinstance(frames, MappingNode):
            raise NoLayout("frames is not a mapping")
        if not frames.value:
            if frames.start_mark.line != frames_line:
                raise NoLayout("an empty frames mapping on a line of its own")
            return cls._empty(lines, frames_line, units, (frames.start_mark.index, frames.end_mark.index))
        if frames.flow_style:
            raise NoLayout("frames is a flow mapping")

        names: list[str] = []
        key_lines: list[int] = []
        value_ends: list[int] = []
        indent = frames.value[0][0].start_mark.column
        step = None
        for key_node, value_node in frames.value:
            mark = key_node.start_mark
            name = key_node.value
            if not isinstance(key_node, ScalarNode) or not isinstance(name, str) or mark.column != indent:
                raise NoLayout("a frame key that is not a scalar at the frames indentation")
            if key_lines and mark.line <= key_lines[-1]:
                raise NoLayout("two frames on one line")
            if lines.line(mark.line)[:indent].strip():
                raise NoLayout("a frame key that does not start its line")
            first = text[lines.starts[mark.line] + indent]
            if first not in "\"'" and not text.startswith(name, lines.starts[mark.line] + indent):
                raise NoLayout("frame key positions do not match the text")
            if step is None and isinstance(value_node, MappingNode) and not value_node.flow_style \
                    and value_node.value:
                step = value_node.value[0][0].start_mark.column - indent
            names.append(name)
            key_lines.append(mark.line)
            value_ends.append(_last_value_line(value_node, mark.line))
        return cls._entries(lines, units, frames_line, limit_line, names, key_lines, value_ends, indent, step)

    @classmethod
    def from_subset(cls, text: str) -> FramesLayout:
        """The layout of ``text``, which ``_fast.parse_subset`` reads, from its lines alone.

        In that subset every key starts its own line and every value sits on its key's
        line, so the key lines (``_fast.key_rows``) say where each frame is: no YAML
        parser runs. The result is the one ``build`` gives from ruamel's nodes (the tests
        compare them on the same texts). ``NoLayout`` if there is none; ``Unhandled``
        for the few shapes left to ``build``.
        """
        lines = _Lines(text)
        rows = key_rows(text)
        top = rows[0][1]
        tops = [i for i, r in enumerate(rows) if r[1] == top]
        keys = [rows[i][2] for i in tops]
        if keys.count("frames") != 1:
            raise NoLayout("no single frames key")
        fi = keys.index("frames")
        frames_at = tops[fi]
        stop = tops[fi + 1] if fi + 1 < len(tops) else len(rows)
        frames_line, _, _, column, rest = rows[frames_at]
        limit_line = rows[stop][0] if stop < len(rows) else lines.count - (not text or text[-1] == "\n")
        units = cls._subset_units(lines, rows, tops, keys)
        body = rows[frames_at + 1:stop]
        if not body:
            if rest in ("", "null"):
                return cls._empty(lines, frames_line, units)
            if rest[0] == "{" and not rest[1:-1].strip():
                start = lines.starts[frames_line] + column
                return cls._empty(lines, frames_line, units, (start, start + len(rest)))
            raise NoLayout("frames is a flow mapping" if rest[0] == "{" else "frames is not a mapping")
        indent = body[0][1]
        step = None
        names: list[str] = []
        key_lines: list[int] = []
        for j, (number, at, name, _, value) in enumerate(body):
            if at == indent:
                names.append(name)
                key_lines.append(number)
                if step is None and not value and j + 1 < len(body) and body[j + 1][1] > indent:
                    step = body[j + 1][1] - indent
        # every value is on its key's line: what follows a frame's last key line is blank or comments
        holds_key = [False] * lines.count
        for row in rows:
            holds_key[row[0]] = True
        return cls._entries(lines, units, frames_line, limit_line, names, key_lines, key_lines, indent, step,
                            holds_key)

    @classmethod
    def _empty(cls, lines: _Lines, frames_line: int, units: _Units, braces: tuple[int, int] | None = None
               ) -> FramesLayout:
        """No frames: ``frames:`` (null), or ``frames: {}`` whose ``braces`` span the ``{}``."""
        empty = np.zeros(0, dtype=np.int64)
        fix = None
        if braces is not None:
            start, end = braces
            while start > 0 and lines.text[start - 1] == " ":
                start -= 1
            fix = (start, end, "")
        return cls([], {}, empty, empty.copy(), empty.copy(), lines.end(frames_line), 2, 2, lines.newline,
                   blank_between=False, empty_fix=fix, length_span=units[0], units_insert_at=units[1],
                   length_insert=units[2])

    @classmethod
    def _entries(cls, lines: _Lines, units: _Units, frames_line: int, limit_line: int, names: list[str],
                 key_lines: list[int], value_ends: list[int], indent: int, step: int | None,
                 holds_key: list[bool] | None = None) -> FramesLayout:
        """The layout of frames keyed on ``key_lines`` (values up to ``value_ends``), before ``limit_line``;
        ``holds_key`` marks lines known to hold a key (so neither blank nor a comment)."""
        known = holds_key if holds_key is not None else [False] * lines.count
        if len(set(names)) != len(names):
            raise NoLayout("duplicate frame names")
        line, starts, text = lines.line, lines.starts, lines.text
        heads, ends = [], []
        for i, kl in enumerate(key_lines):
            h = kl
            floor = key_lines[i - 1] if i else frames_line
            while h - 1 > floor and not known[h - 1] and _is_comment(line(h - 1), indent):
                h -= 1
            heads.append(h)
        for i, kl in enumerate(key_lines):
            last = (heads[i + 1] if i + 1 < len(heads) else limit_line) - 1
            while last > max(kl, value_ends[i]) and not known[last] and (_blank(line(last))
                                                                        or _is_comment(line(last), indent)):
                last -= 1
            ends.append(lines.end(last))
        gaps = [text[ends[i]:starts[heads[i + 1]]] for i in range(len(names) - 1)]
        blank_between = bool(gaps) and sum(1 for g in gaps if g.strip() == "" and g) * 2 >= len(gaps)
        head = np.array([starts[h] for h in heads], dtype=np.int64)
        key = np.array([starts[k] for k in key_lines], dtype=np.int64)
        end = np.array(ends, dtype=np.int64)
        return cls(names, {n: i for i, n in enumerate(names)}, head, key, end, int(end[-1]), indent,
                   step if step and step > 0 else 2, lines.newline, blank_between=blank_between,
                   length_span=units[0], units_insert_at=units[1], length_insert=units[2])

    @staticmethod
    def _units(pairs: list[Any], keys: list[Any], lines: _Lines) -> _Units:
        """Where ``units.length`` is, or where it (or a whole ``units`` line) can go."""
        if "units" not in keys:
            fi = keys.index("frames")
            return None, pairs[fi][0].start_mark.index, None
        units = pairs[keys.index("units")][1]
        if not isinstance(units, MappingNode) or not units.value:
            return None, None, None
        for k, v in units.value:
            if isinstance(k, ScalarNode) and k.value == "length" and isinstance(v, ScalarNode):
                return (v.start_mark.index, v.end_mark.index), None, None
        if units.flow_style:  # {angle: rad} -> {angle: rad, length: mm}
            return None, None, (units.end_mark.index - 1, ", length: ", "")
        last_key, last_value = units.value[-1]
        if not isinstance(last_value, ScalarNode):
            return None, None, None
        line = last_value.end_mark.line + (0 if last_value.end_mark.column == 0 else 1)
        return _length_line(lines, line, last_key.start_mark.column)

    @staticmethod
    def _subset_units(lines: _Lines, rows: list[KeyRow], tops: list[int], keys: list[str]) -> _Units:
        """``_units`` from the key lines of a text in ``_fast``'s subset."""
        if "units" not in keys:
            number, indent = rows[tops[keys.index("frames")]][:2]
            return None, lines.starts[number] + indent, None
        k = keys.index("units")
        at = tops[k]
        number, _, _, column, rest = rows[at]
        if rest.startswith("{"):
            inner = rest[1:-1]
            if not inner.strip():
                return None, None, None
            found = _FLOW_LENGTH.search(inner)
            if found is not None:
                start = lines.starts[number] + column + 1 + found.start(1)
                return (start, start + len(found.group(1))), None, None
            if "length" in inner:
                raise Unhandled("units.length that is not a word")
            return None, None, (lines.starts[number] + column + len(rest) - 1, ", length: ", "")
        if rest:
            return None, None, None  # not a mapping
        children = rows[at + 1:tops[k + 1] if k + 1 < len(tops) else len(rows)]
        if not children or any(r[1] != children[0][1] for r in children):
            raise Unhandled("units that is null, or nested")
        for number, _, key, column, value in children:
            if key == "length":
                if not value or value[0] in "[{":
                    raise Unhandled("units.length that is not a word")
                start = lines.starts[number] + column
                return (start, start + len(value)), None, None
        number, indent, _, _, value = children[-1]
        if not value:
            raise Unhandled("a units value that is null")
        if value[0] in "[{":
            return None, None, None
        return _length_line(lines, number + 1, indent)

    # ------------------------------------------------------------------ edits
    def replace_range(self, name: str) -> tuple[int, int]:
        """The text a rewrite of ``name`` replaces (its comments above stay)."""
        i = self.row[name]
        return int(self.key[i]), int(self.end[i])

    def key_comment(self, text: str, name: str) -> str:
        """The comment on frame ``name``'s key line, with the blanks before it
        (``"   # the gripper"`` of ``  gripper:   # the gripper``), or ``""``: none, or a
        line with quotes, where a ``#`` may be text."""
        start = int(self.key[self.row[name]])
        stop = text.find("\n", start)
        line = text[start:stop if stop >= 0 else len(text)].rstrip("\r")
        found = None if '"' in line or "'" in line else _COMMENT.search(line)
        return "" if found is None else line[found.start():].rstrip()

    def _commented(self, text: str, name: str, rendered: str) -> str:
        """``rendered`` with the comment of the key line it replaces: it says what the frame is."""
        comment = self.key_comment(text, name)
        if not comment:
            return rendered
        first = rendered.find(self.newline)
        return rendered[:first] + comment + rendered[first:] if first >= 0 else rendered + comment

    def removal_range(self, name: str) -> tuple[int, int]:
        """The text removing ``name`` deletes: its comment lines above, and itself."""
        i = self.row[name]
        return int(self.head[i]), int(self.end[i])

    @staticmethod
    def _blank_run_after(text: str, at: int) -> int:
        """End of the run of blank lines starting at offset ``at`` (a line start)."""
        while at < len(text):
            nl = text.find("\n", at)
            stop = len(text) if nl < 0 else nl + 1
            if text[at:stop].strip():
                break
            at = stop
        return at

    @staticmethod
    def _blank_run_before(text: str, at: int, floor: int) -> int:
        """Start of the run of blank lines ending at offset ``at`` (a line start), not before ``floor``."""
        while at > floor:
            prev = text.rfind("\n", 0, at - 1) + 1
            if prev < floor or text[prev:at].strip():
                break
            at = prev
        return at

    def _removals(self, text: str, names: set[str]) -> list[tuple[int, int]]:
        """Merged deletion spans for removing ``names``, with blank lines tidied.

        Frames separated only by blank lines are removed as one run. A run keeps the
        blank lines around it, except that with blank lines on both sides one side
        goes, and a run that ends the frames (or the text) takes the blank lines before it.
        """
        spans = sorted(self.removal_range(n) for n in names)
        merged: list[list[int]] = []
        for s, e in spans:
            if merged and self._blank_run_after(text, merged[-1][1]) >= s:
                merged[-1][1] = e
            else:
                merged.append([s, e])
        out = []
        floor = 0
        for s, e in merged:
            kept_ends = self.end[self.end <= s]  # a kept frame's text (blank lines of a |+ value too)
            floor = max(floor, int(kept_ends.max()) if len(kept_ends) else 0)
            after = self._blank_run_after(text, e)
            before = self._blank_run_before(text, s, floor)
            if after > e and before < s:
                e = after
            elif (after >= len(text) or e == int(self.end[-1])) and before < s:
                s = before  # the run ends the frames: take the blank lines before it
            out.append((s, e))
            floor = e
        return out

    def apply(self, text: str, *, rewrites: dict[str, str], removals: set[str],
              appended: list[tuple[str, str]], length: str | None = None, angle_unit: str = "deg"
              ) -> tuple[str, FramesLayout]:
        """Rewrite, remove and append frames (and change ``units.length``) in one pass.

        ``rewrites`` maps frames to their new text, ``appended`` lists new frames (name,
        text) in order, ``length`` is the new length label as YAML text. Returns the new
        text and the layout that describes it. Raises ``NoLayout`` when the length label
        cannot be changed in place.
        """
        edits: list[Edit] = []
        removal_spans = self._removals(text, removals) if removals else []
        rewrites = {name: self._commented(text, name, rendered) for name, rendered in rewrites.items()}
        for name, rendered in rewrites.items():
            s, e = self.replace_range(name)
            edits.append((s, e, rendered))
        edits.extend((s, e, "") for s, e in removal_spans)
        length_at = None
        if length is not None:
            if self.length_span is not None:
                edits.append((*self.length_span, length))
                length_at = (self.length_span[0], 0)
            elif self.length_insert is not None:
                at, before, after = self.length_insert
                edits.append((at, at, before + length + after))
                length_at = (at, len(before))
            elif self.units_insert_at is not None:
                at = self.units_insert_at  # the frames key, which may be indented: so is the units line
                line = f"units: {{angle: {angle_unit}, length: {length}}}{self.newline}"
                line += text[text.rfind("\n", 0, at) + 1:at]
                edits.append((self.units_insert_at, self.units_insert_at, line))
                length_at = (self.units_insert_at, line.index("length: ") + len("length: "))
            else:
                raise NoLayout("units.length cannot be changed in place")
        insert_at = self.append_at
        for s, e in removal_spans:
            if s < insert_at < e:
                insert_at = s
        insert_text = ""
        placed: list[tuple[str, int, int]] = []  # (name, offset in insert_text, length)
        completes = False
        if appended:
            if self.empty_fix is not None:
                edits.append(self.empty_fix)
            survivors = len(self.names) - len(removals)
            before = insert_at  # what will precede the new frames once removals are done
            for s, e in reversed(removal_spans):
                if e == before:
                    before = s
            completes = before > 0 and text[before - 1] != "\n"
            if completes:
                insert_text = self.newline
            blank_before = text.endswith(self.newline * 2, 0, before)
            for name, rendered in appended:
                sep = self.newline if self.blank_between and (survivors or placed) and \
                    not (blank_before and not placed) else ""
                placed.append((name, len(insert_text) + len(sep), len(rendered)))
                insert_text += sep + rendered
            edits.append((insert_at, insert_at, insert_text))
        edits.sort(key=lambda x: (x[0], x[1]))
        clean: list[Edit] = []
        for s, e, r in edits:  # neighbouring removals may share blank lines: merge them
            if clean and s < clean[-1][1]:
                ps, pe, pr = clean[-1]
                if r or pr:
                    raise AssertionError("overlapping rewrites")
                clean[-1] = (ps, max(pe, e), "")
            else:
                clean.append((s, e, r))
        pieces, pos = [], 0
        for s, e, r in clean:
            pieces.append(text[pos:s])
            pieces.append(r)
            pos = e
        pieces.append(text[pos:])
        new_text = "".join(pieces)

        starts = np.array([s for s, _, _ in clean], dtype=np.int64)
        deltas = np.cumsum([len(r) - (e - s) for s, e, r in clean], dtype=np.int64)

        def shift(offsets: Any) -> Any:
            """New offsets of old ones that lie outside every edit (edits *at* them come after)."""
            arr = np.asarray(offsets, dtype=np.int64)
            if not len(clean):
                return arr.copy()
            k = np.searchsorted(starts, arr, side="left")
            return arr + np.where(k > 0, deltas[np.maximum(k - 1, 0)], 0)

        keep = np.array([n not in removals for n in self.names], dtype=bool) if removals else \
            np.ones(len(self.names), dtype=bool)
        head, key, end = shift(self.head), shift(self.key), shift(self.end)
        for name, rendered in rewrites.items():
            i = self.row[name]
            end[i] = key[i] + len(rendered)
        names = [n for n, k in zip(self.names, keep) if k] if removals else list(self.names)
        if removals:
            head, key, end = head[keep], key[keep], end[keep]
        if placed:
            base = int(shift(insert_at))
            if completes:  # the line break the text lacked before them now ends the frame there
                end[end == base] += len(self.newline)
            extra = np.array([base + off for _, off, _ in placed], dtype=np.int64)
            heads = extra.copy()  # comment lines the text left directly above the first are its head
            heads[0] = _comments_above(new_text, int(extra[0]), int(end[-1]) if len(end) else 0, self.indent)
            head = np.concatenate([head, heads])
            key = np.concatenate([key, extra])
            end = np.concatenate([end, extra + np.array([n for _, _, n in placed], dtype=np.int64)])
            names += [n for n, _, _ in placed]
            append_at = base + len(insert_text)
        elif names:
            append_at = int(end[-1])
        elif removal_spans:
            append_at = int(shift(min(s for s, e, r in clean if not r and e > s)))
        else:
            append_at = int(shift(self.append_at))
        length_span = self.length_span
        if length_at is not None:
            s0 = int(shift(length_at[0])) + length_at[1]
            length_span = (s0, s0 + len(length))  # type: ignore[arg-type]
        elif length_span is not None:
            a, b = shift(list(length_span))
            length_span = (int(a), int(b))
        units_insert_at = None if length_at is not None or self.units_insert_at is None else \
            int(shift(self.units_insert_at))
        length_insert = None if length_at is not None or self.length_insert is None else \
            (int(shift(self.length_insert[0])), *self.length_insert[1:])
        empty_fix = self.empty_fix
        if empty_fix is not None and not placed:
            a, b = shift([empty_fix[0], empty_fix[1]])
            empty_fix = (int(a), int(b), "")
        else:
            empty_fix = None
        row = self.row if not removals and not placed else {n: i for i, n in enumerate(names)}
        layout = replace(self, names=names, row=row, head=head, key=key,
                         end=end, append_at=append_at, length_span=length_span,
                         units_insert_at=units_insert_at, length_insert=length_insert, empty_fix=empty_fix)
        return new_text, layout
