"""Scenes from parts: a frame's ``include:``.

A frame may bring another file's frames below it::

    left_arm:
      parent: bench
      translation: [0, 0.4, 0]
      include: {file: arms/ur5.urdf, prefix: left/, joints: {shoulder_pan_joint: 30}}

The included file (a scene file, ``.yaml`` or ``.yml``; else anything ``frametree import``
reads, told by its name: ``frametree._formats._kinds``) is read as a tree; its roots hang
below the including frame at identity (the including frame keeps its own pose), and every
frame and joint name it brings gets the prefix. ``joints`` overrides the included joints'
positions, by their names in the included file, in the including file's angle unit. The
path is relative to the including file's folder. Included scene files may include others
in turn.

``expand`` does this for a loaded file (``_load.load_text`` calls it when the file has
includes). Every problem is a ``Problem`` at the ``include:`` that causes it,
``FILE:LINE:COL``: a file that is not there or does not read (its own problems follow,
in its own file and lines), a cycle of includes (each file and line of the cycle), a
prefix that breaks the frame-name rule, a name that collides (with where the other one
comes from), a joint override the file has no joint for or whose value its joint refuses.

``Part`` records what each include brought, for whoever must know what is whose: the
included frames belong to their file (the innermost file that defines them).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .._errors import FrameTreeError, IncludedFrameError, Problem, SceneError
from .._graph import FrameTree
from .._graph.graft import graft, prefix_problem
from ._convert import radians_per_unit
from ._models import IncludeModel
from ._render import keyframes_of
from ._text import DEFAULT_MAX_ALIAS_NODES, DEFAULT_MAX_BYTES, read_text

if TYPE_CHECKING:
    from ._load import Loaded

__all__ = ["SCENE_SUFFIXES", "Chain", "Part", "SavePlan", "expand", "refusal", "save_plan", "saved"]

#: The endings of included files read as scene files (anything else goes to the importers).
SCENE_SUFFIXES = (".yaml", ".yml")

#: The includes that led to a file: (including file's real path, its name as given, line, column).
Chain = tuple[tuple[str, str, "int | None", "int | None"], ...]


@dataclass(frozen=True)
class Part:
    """What one ``include:`` brought into a scene.

    Attributes
    ----------
    frame : str
        The including frame.
    file : str
        The included file, as the including file's folder and the written path make it.
    written : str
        The path as written.
    prefix : str
        What every name it brought starts with.
    source : str
        The including file.
    line, column : int or None
        Where the ``include:`` is in ``source``.
    owners : dict
        Each frame it brought (prefixed) and the file that defines it: ``file``, or a file
        that one includes in turn.
    joints : dict
        Each joint it brought (prefixed name) and its name in the included file, the name
        the override uses.
    overrides : dict
        The joint positions ``include: joints:`` sets, as written (the including file's units).
    positions : dict
        The positions of its static joints that may be set (prefixed names, radians or
        lengths) as loaded or last saved: a joint moved since gets its override written.
    prints : dict
        Each frame it brought and its ``fingerprint`` as loaded: what only its file may change.
    """

    frame: str
    file: str
    written: str
    prefix: str
    source: str
    line: int | None
    column: int | None
    owners: dict[str, str] = field(default_factory=dict)
    joints: dict[str, str] = field(default_factory=dict)
    overrides: dict[str, float] = field(default_factory=dict)
    positions: dict[str, float] = field(default_factory=dict)
    prints: dict[str, tuple[Any, ...]] = field(default_factory=dict)

    @property
    def where(self) -> str:
        """``FILE:LINE:COL`` of the ``include:``."""
        return _place(self.source, self.line, self.column)


def _place(file: str, line: int | None, column: int | None) -> str:
    return file + (f":{line}" if line is not None else "") + (f":{column}" if line is not None and column else "")


class _Sites:
    """Where keys are in the including file's text, found only when a problem needs it."""

    def __init__(self, text: str, source: str) -> None:
        self.text, self.source = text, source
        self._located: Any = None

    def at(self, *loc: str) -> tuple[int | None, int | None]:
        if self._located is None:
            from ._yaml import load_located

            self._located = load_located(self.text, self.source, DEFAULT_MAX_ALIAS_NODES)
        return self._located.locate(loc, "key") or self._located.locate(loc) or (None, None)

    def problem(self, frame: str, message: str, *keys: str) -> Problem:
        line, column = self.at("frames", frame, "include", *keys)
        return Problem(f"include: {message}", file=self.source, line=line, column=column, frame=frame,
                       location=("frames", frame, "include", *keys))


def _resolve(source: str, written: str) -> str:
    if os.path.isabs(written) or source.startswith("<"):
        return written
    return os.path.join(os.path.dirname(source), written)


def _read(path: str, chain: Chain, max_bytes: int, max_alias_nodes: int) -> tuple[FrameTree, list[Part]]:
    """The tree of the file at ``path`` and, for a scene file, its own includes."""
    if path.lower().endswith(SCENE_SUFFIXES):
        from ._load import load_text

        loaded = load_text(read_text(path, max_bytes), path, max_alias_nodes=max_alias_nodes, chain=chain)
        return loaded.tree, loaded.parts
    from .._formats._kinds import SUFFIXES, kind_of, read_foreign

    kind = kind_of(path)
    if kind is None:
        known = ", ".join(sorted({*SCENE_SUFFIXES, *SUFFIXES}))
        raise _Refused(f"file: cannot tell what {path!r} holds from its name: expected {known} or a bag folder")
    return read_foreign(path, kind), []


class _Refused(Exception):
    """An include refused for a reason that belongs at its ``file:`` key."""


def _cycle(chain: Chain, source: str, line: int | None, column: int | None, target: str) -> str | None:
    """The cycle ``target`` would close, each step ``FILE:LINE:COL includes FILE``, or ``None``."""
    steps = [*chain, (os.path.realpath(source), source, line, column)]
    real = os.path.realpath(target)
    starts = [k for k, step in enumerate(steps) if step[0] == real]
    if not starts:
        return None
    cycle = steps[starts[0]:]
    names = [step[1] for step in cycle[1:]] + [target]
    return "; ".join(f"{_place(name, ln, col)} includes {to}" for (_, name, ln, col), to in zip(cycle, names))


def _named_where(loaded: Loaded, parts: list[Part], name: str, sites: _Sites) -> str:
    """Where frame ``name`` of the scene being built comes from (for a collision's message)."""
    for part in parts:
        if name in part.owners:
            return f"from {part.owners[name]} (the include at {part.where})"
    line, column = sites.at("frames", name)
    return f"at {_place(sites.source, line, column)}"


def expand(loaded: Loaded, text: str, source: str, chain: Chain = (), *, max_bytes: int = DEFAULT_MAX_BYTES,
           max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> Loaded:
    """Bring every included file's frames into ``loaded.tree``, recording each in ``loaded.parts``.

    Raises ``SceneError`` with every problem found (see the module doc); the tree is
    then not to be used.
    """
    sites = _Sites(text, source)
    tree, problems, parts = loaded.tree, [], []
    for frame, include in loaded.includes:
        line, column = sites.at("frames", frame, "include")
        path = _resolve(source, include.file)
        prefix_wrong = prefix_problem(include.prefix)
        if prefix_wrong is not None:
            problems.append(sites.problem(frame, prefix_wrong + " (it goes before "
                                          "every name the file brings)", "prefix"))
            continue
        cycle = _cycle(chain, source, line, column, path)
        if cycle is not None:
            problems.append(sites.problem(frame, f"file: a cycle of includes: {cycle}; expected files that "
                                          "do not include themselves", "file"))
            continue
        if not os.path.exists(path):
            problems.append(sites.problem(frame, f"file: no such file {path!r} (expected a path relative "
                                          f"to the folder of {source})", "file"))
            continue
        try:
            part_tree, inner = _read(path, (*chain, (os.path.realpath(source), source, line, column)),
                                     max_bytes, max_alias_nodes)
        except _Refused as exc:
            problems.append(sites.problem(frame, str(exc), "file"))
            continue
        except SceneError as exc:
            problems.append(sites.problem(frame, f"file: {path} does not load ({len(exc.problems)} "
                                          "problem(s), below)", "file"))
            problems += exc.problems
            continue
        problems += _graft(tree, part_tree, inner, include, frame, path, parts, loaded, sites, line, column)
    if problems:
        raise SceneError(problems, file=source)
    loaded.parts = parts
    return loaded


def _graft(tree: FrameTree, part_tree: FrameTree, inner: list[Part], include: IncludeModel, frame: str,
           path: str, parts: list[Part], loaded: Loaded, sites: _Sites, line: int | None,
           column: int | None) -> list[Problem]:
    prefix = include.prefix
    if part_tree.length_unit != tree.length_unit:
        return [sites.problem(frame, f"file: {path} holds lengths in {part_tree.length_unit!r}: expected this "
                              f"file's unit, {tree.length_unit!r}", "file")]
    taken = [n for n in part_tree if prefix + n in tree]
    if taken:
        name = prefix + taken[0]
        more = f" (and {len(taken) - 1} more)" if len(taken) > 1 else ""
        return [sites.problem(frame, f"prefix: frame {name!r} from {path} is already in the scene, "
                              f"{_named_where(loaded, parts, name, sites)}{more}; expected a prefix that makes "
                              "its names new", "prefix")]
    held = tree.joints()
    clash = [j for j in part_tree.joints() if prefix + j in held]
    if clash:
        name = prefix + clash[0]
        return [sites.problem(frame, f"prefix: joint {name!r} from {path} is already in the scene (it moves "
                              f"frame {held[name]!r}); expected a prefix that makes its names new", "prefix")]
    try:
        graft(tree, part_tree, under=frame, prefix=prefix)
    except FrameTreeError as exc:  # a prefixed name too long
        return [sites.problem(frame, f"prefix: {exc}", "prefix")]
    owned = {prefix + n: path for n in part_tree}
    for part in inner:
        owned.update({prefix + n: owner for n, owner in part.owners.items()})
    joints = {prefix + j: j for j in part_tree.joints()}
    overrides = dict(include.joints or {})
    problems = []
    for name, value in overrides.items():
        if name not in part_tree.joints():
            known = ", ".join(sorted(part_tree.joints())) or "none"
            problems.append(sites.problem(frame, f"joints: {path} has no joint {name!r} (its joints: "
                                          f"{known})", "joints", name))
            continue
        scale = radians_per_unit(part_tree.joint(part_tree.joints()[name]).type, loaded.angle_unit)
        try:
            tree.set_joint_positions({prefix + name: value * scale})
        except FrameTreeError as exc:
            problems.append(sites.problem(frame, f"joints: {name}: {value:g} (in this file's units) is refused: "
                                          f"{exc}", "joints", name))
    if not problems:
        present = tree.joint_positions()
        positions = {j: float(present[j]) for j in joints if j in present and not tree.is_dynamic(tree.joints()[j])}
        parts.append(Part(frame, path, include.file, prefix, sites.source, line, column, owned, joints, overrides,
                          positions, {n: fingerprint(tree, n) for n in owned}))
    return problems


# ---------------------------------------------------------------- what is whose, for saving
def owners(parts: list[Part]) -> dict[str, Part]:
    """Every included frame and the include that brought it."""
    return {name: part for part in parts for name in part.owners}


def fingerprint(tree: FrameTree, name: str) -> tuple[Any, ...]:
    """What of an included frame only its own file may change: all but a static joint's position."""
    joint = tree.joint(name)
    moving = tree.is_dynamic(name)
    keyframes = keyframes_of(tree, name) if moving else None  # a moving frame's samples are its file's too
    samples = None
    if keyframes is not None:
        values = keyframes[2].dual_quaternion if joint is None else keyframes[2]
        samples = (keyframes[0], keyframes[1].tobytes(), values.tobytes())
    covariance = tree.covariance(name)
    samples = None if samples is None else (*samples, tuple((t, c.tobytes()) for t, c in
                                                              tree.sample_covariances(name).items()))
    return (tree.parent(name), tuple(tree.joint_origin(name).dual_quaternion.tolist()) if not moving or joint
            else None, tree.metadata(name), None if joint is None else dataclasses.replace(joint, position=0.0),
            moving, samples, None if covariance is None else covariance.tobytes())


def overrides_now(part: Part, tree: FrameTree, angle_unit: str) -> dict[str, float]:
    """The joint overrides the including file should hold for ``tree``'s present positions.

    Those written stay as written while their joint is where they put it; a joint moved
    since gets its new position (in the file's units), so does one that had none.
    """
    out = dict(part.overrides)
    held = tree.joints()
    positions = tree.joint_positions()
    for prefixed, written in part.joints.items():
        if prefixed not in held or prefixed not in positions or prefixed not in part.positions:
            continue  # fixed, mimicking, moving (their positions are the file's) or gone
        now = float(positions[prefixed])
        if now != part.positions[prefixed]:
            out[written] = now / radians_per_unit(tree.joint(held[prefixed]).type, angle_unit)
    return out


def include_body(part: Part, overrides: dict[str, float]) -> dict[str, Any]:
    """The ``include:`` mapping to write for ``part``."""
    body: dict[str, Any] = {"file": part.written}
    if part.prefix:
        body["prefix"] = part.prefix
    if overrides:
        body["joints"] = overrides
    return body


def saved(parts: list[Part], tree: FrameTree, angle_unit: str, text: str | None = None) -> list[Part]:
    """``parts`` as the file holds them after a save of ``tree``; ``text``: the file's new text, if
    it changed (where each ``include:`` now is)."""
    sites = _Sites(text.removeprefix("\ufeff"), parts[0].source) if text is not None and parts else None
    positions = tree.joint_positions()
    out = []
    for part in parts:
        if part.frame not in tree:
            continue
        line, column = sites.at("frames", part.frame, "include") if sites is not None else (part.line, part.column)
        out.append(dataclasses.replace(part, overrides=overrides_now(part, tree, angle_unit), line=line,
                                       column=column,
                                       positions={n: float(positions[n]) for n in part.positions if n in positions}))
    return out



def refusal(parts: list[Part], name: str) -> IncludedFrameError | None:
    """The error for an edit of frame ``name``, if an include brought it (else ``None``)."""
    for part in parts:
        if name in part.owners:
            return IncludedFrameError(name, part.owners[name], file=part.source, line=part.line, column=part.column,
                                      including=part.frame)
    return None


@dataclass
class SavePlan:
    """What a save of a file with includes must know: frames not to write, ``include:`` bodies,
    the including frames whose overrides changed."""

    owned: set[str]
    bodies: dict[str, dict[str, Any]]
    overridden: set[str]


def save_plan(parts: list[Part], tree: FrameTree, candidates: set[str], angle_unit: str) -> SavePlan:
    """The plan for saving ``tree`` (``candidates``: the frames that may have changed).

    Raises ``IncludedFrameError`` when an included frame changed other than by a static
    joint's position, or a new frame hangs below one: only its own file may say so.
    """
    owned = owners(parts)
    for name in candidates:
        part = owned.get(name)
        if part is not None and (name not in tree or fingerprint(tree, name) != part.prints[name]):
            raise refusal(parts, name)  # type: ignore[misc]
        if part is None and name in tree and tree.parent(name) in owned:
            raise refusal(parts, tree.parent(name))  # type: ignore[misc]
    bodies, overridden = {}, set()
    for part in parts:
        if part.frame not in tree:
            continue
        overrides = overrides_now(part, tree, angle_unit)
        bodies[part.frame] = include_body(part, overrides)
        if overrides != part.overrides:
            overridden.add(part.frame)
    return SavePlan(set(owned), bodies, overridden)
