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
positions, by their names in the included file, in the including file's angle unit;
``poses`` overrides the poses of its static frames (a joint frame's: its joint's origin),
by their names there, in any of a frame's pose forms. The
path is relative to the including file's folder. Included scene files may include others
in turn. A relative mesh ``file`` of an included frame (relative to its own file's folder)
is made relative to the including file's folder as it is brought in (``parts/robot.yaml``'s
``meshes/a.stl`` is ``parts/meshes/a.stl``), so every relative mesh path of a tree is
relative to the file it was loaded from; the included file's text is never written.

``expand`` does this for a loaded file (``_load.load_text`` calls it when the file has
includes). Every problem is a ``Problem`` at the ``include:`` that causes it,
``FILE:LINE:COL``: a file that is not there or does not read (its own problems follow,
in its own file and lines), a cycle of includes (each file and line of the cycle), a
prefix that breaks the frame-name rule, a name that collides (with where the other one
comes from), a joint override the file has no joint for or whose value its joint refuses,
a pose override of a frame it lacks, of one of its roots or moving frames, or a pose that
is not one.

``Part`` records what each include brought, for whoever must know what is whose: the
included frames belong to their file (the innermost file that defines them).
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .._errors import FrameTreeError, IncludedFrameError, Problem, SceneError
from .._geometry import rebased_file
from .._graph import FrameTree
from .._graph.graft import graft, prefix_problem
from ._convert import apply_joints, convert_frames, radians_per_unit
from ._geometry import apply_geometry
from ._models import IncludeModel
from ._problems import close_match, loc_text
from ._render import flow, keyframes_of, pose_flow
from ._text import DEFAULT_MAX_ALIAS_NODES, DEFAULT_MAX_BYTES, read_text

if TYPE_CHECKING:
    from ._load import Loaded

__all__ = ["SCENE_SUFFIXES", "Chain", "Part", "SavePlan", "attach_below", "expand", "refusal", "save_plan", "saved"]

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
    poses : dict
        The pose overrides ``include: poses:`` holds (flow text, by the frame's name in the
        included file), as written or last saved.
    origins : dict
        Each static frame it brought that is not one of the file's roots (prefixed names) and
        its pose (a joint frame's: its origin) as the file gives it (dual quaternion).
    held : dict
        The same frames' poses as loaded or last saved (overrides applied): a frame moved
        since gets its override written, one moved back to the file's pose loses it.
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
    poses: dict[str, str] = field(default_factory=dict)
    origins: dict[str, tuple[float, ...]] = field(default_factory=dict)
    held: dict[str, tuple[float, ...]] = field(default_factory=dict)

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

    def at(self, *loc: str, value: bool = False) -> tuple[int | None, int | None]:
        """Where the key at ``loc`` is (its ``value``, if told so)."""
        if self._located is None:
            from ._yaml import load_located

            self._located = load_located(self.text, self.source, DEFAULT_MAX_ALIAS_NODES)
        found = self._located.locate(loc) if value else self._located.locate(loc, "key")
        return found or self._located.locate(loc) or (None, None)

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
    _rebase(part_tree, os.path.dirname(include.file))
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
    origins = {prefix + n: _origin(part_tree, n) for n in part_tree
               if part_tree.parent(n) is not None and not part_tree.is_dynamic(n)}
    poses, wrong = _override_poses(tree, part_tree, include, prefix, loaded.angle_unit, path)
    problems += [sites.problem(frame, message, "poses", *keys) for keys, message in wrong]
    if not problems:
        present = tree.joint_positions()
        positions = {j: float(present[j]) for j in joints if j in present and not tree.is_dynamic(tree.joints()[j])}
        parts.append(Part(frame, path, include.file, prefix, sites.source, line, column, owned, joints, overrides,
                          positions, {n: fingerprint(tree, n) for n in owned}, poses, origins,
                          {n: _origin(tree, n) for n in origins}))
    return problems


def _rebase(part_tree: FrameTree, folder: str) -> None:
    """Make the relative mesh files of ``part_tree`` (read from a file in ``folder``, as the include
    writes it) relative to the including file's folder, in place."""
    if not folder:
        return
    for name in part_tree.frames_with_geometry():
        shapes = part_tree.geometry(name)
        moved = [g if g.file is None else dataclasses.replace(g, file=rebased_file(g.file, folder)) for g in shapes]
        if moved != list(shapes):
            part_tree.set_geometry(name, moved)


def _origin(tree: FrameTree, name: str) -> tuple[float, ...]:
    return tuple(tree.joint_origin(name).dual_quaternion.tolist())


def _override_poses(tree: FrameTree, part_tree: FrameTree, include: IncludeModel, prefix: str, angle_unit: str,
                    path: str) -> tuple[dict[str, str], list[tuple[tuple[str, ...], str]]]:
    """Set the poses ``include: poses:`` overrides; returns them as flow text, and the problems
    (keys below ``poses``, message)."""
    written = dict(include.poses or {})
    problems: list[tuple[tuple[str, ...], str]] = []
    for name, model in written.items():
        if name not in part_tree:
            close = close_match(name, part_tree)
            problems.append(((name,), f"poses: {path} has no frame {name!r}{close}; expected one of its frames"))
        elif part_tree.parent(name) is None:
            problems.append(((name,), f"poses: {name!r} is a root of {path}: it hangs at the including frame; "
                             "expected a frame below one (to move it all, move the including frame)"))
        elif part_tree.is_dynamic(name):
            problems.append(((name,), f"poses: {name!r} moves in {path}: its poses are its keyframes or its joint's "
                             "positions there; expected a static frame"))
    transforms, wrong = convert_frames(list(written.values()), angle_unit)
    keys = list(written)
    problems += [((keys[i], *rel), f"poses: {keys[i]}: {loc_text(rel)}: {message}" if rel else message)
                 for i, rel, message in wrong]
    if problems or transforms is None:
        return {}, problems
    for k, name in enumerate(keys):  # (a new pose, the included edge's covariance kept)
        tree.set_transform(prefix + name, transforms[k], covariance=tree.covariance(prefix + name))
    return {name: flow(model.model_dump(exclude_none=True)) for name, model in written.items()}, []


def attach_below(loaded: Loaded, text: str, source: str) -> Loaded:
    """Add the frames of the including file that hang below included frames (``Loaded.below``),
    now that the includes have brought them, then every joint of the file.

    Raises ``SceneError`` for each such frame whose parent no include brought either, or
    whose name an include brought too (naming the include).
    """
    if not loaded.below:
        return loaded
    tree, sites, names, problems = loaded.tree, _Sites(text, source), loaded.names, []
    motions = {i: (interpolation, stamps, samples) for i, interpolation, stamps, samples in loaded.motions}
    waiting = {names[k] for k in loaded.below}
    for i in loaded.below:
        name, parent = names[i], loaded.parents[i]
        assert parent is not None  # (a root is never below another file's frame)
        if name in tree:
            line, column = sites.at("frames", name)
            problems.append(Problem(f"frame {name!r} is also brought {_named_where(loaded, loaded.parts, name, sites)}; "
                                    "expected names that are new", file=source, line=line, column=column,
                                    frame=name, location=("frames", name)))
            continue
        if parent not in tree:
            if parent not in waiting:
                line, column = sites.at("frames", name, "parent", value=True)
                close = close_match(parent, tree)
                problems.append(Problem(f"parent: unknown frame {parent!r}{close}; expected the name of a frame in "
                                        "this file or in a file it includes", file=source, line=line, column=column,
                                        frame=name, location=("frames", name, "parent")))
            continue  # (below a frame refused above: that problem says it)
        meta = loaded.metadata[i] or None
        if i in motions:
            interpolation, stamps, samples = motions[i]
            tree.add_frame(name, parent, metadata=meta, interpolation=interpolation,
                           covariance=loaded.covariances.get(i))
            tree.set_transform(name, samples, stamp=stamps, covariance=loaded.sample_covariances.get(i))
        else:
            tree.add_frame(name, parent, loaded.transforms[i], metadata=meta, covariance=loaded.covariances.get(i))
    if problems:
        raise SceneError(problems, file=source)
    try:
        apply_joints(tree, names, loaded.models, loaded.angle_unit)
        wrong = apply_geometry(tree, names, loaded.models, loaded.angle_unit)
    except FrameTreeError as exc:
        raise SceneError(Problem(str(exc), file=source), file=source) from exc
    if wrong:  # (the careful reading located these before: a problem of its own file)
        raise SceneError(Problem(f"frame {names[wrong[0][0]]!r}: {wrong[0][2]}", file=source), file=source)
    return loaded


# ---------------------------------------------------------------- what is whose, for saving
def owners(parts: list[Part]) -> dict[str, Part]:
    """Every included frame and the include that brought it."""
    return {name: part for part in parts for name in part.owners}


def fingerprint(tree: FrameTree, name: str) -> tuple[Any, ...]:
    """What of an included frame only its own file may change: all but a static joint's position
    and a static frame's pose (its joint's origin), which ``include:`` overrides
    (its geometry is its file's too)."""
    joint = tree.joint(name)
    moving = tree.is_dynamic(name)
    keyframes = keyframes_of(tree, name) if moving else None  # a moving frame's samples are its file's too
    samples = None
    if keyframes is not None:
        values = keyframes[2].dual_quaternion if joint is None else keyframes[2]
        samples = (keyframes[0], keyframes[1].tobytes(), values.tobytes())
    covariance = tree.covariance(name)
    if samples is not None:
        samples = (*samples, tuple((t, c.tobytes()) for t, c in tree.sample_covariances(name).items()))
    return (tree.parent(name), _origin(tree, name) if moving and joint else None, tree.metadata(name),
            None if joint is None else dataclasses.replace(joint, position=0.0), moving, samples,
            None if covariance is None else covariance.tobytes(), tree.geometry(name), tree.inertial(name))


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


def poses_now(part: Part, tree: FrameTree, candidates: set[str]) -> dict[str, str]:
    """The pose overrides the including file should hold for ``tree``'s present poses
    (``candidates``: the frames that may have moved since the last save): those written stay
    as written while their frame is where they put it; a frame moved since gets its new pose
    (canonical form), one moved back to its file's pose loses its override."""
    out = dict(part.poses)
    for prefixed in candidates:
        given = part.origins.get(prefixed)
        if given is None or prefixed not in tree or tree.is_dynamic(prefixed):
            continue  # (not one that may be overridden, gone, or made to move: the fingerprint refuses that)
        now = _origin(tree, prefixed)
        if now == part.held[prefixed]:
            continue
        name = prefixed[len(part.prefix):]
        if now == given:
            out.pop(name, None)
        else:
            out[name] = pose_flow(tree.joint_origin(prefixed))
    return out


def include_body(part: Part, overrides: dict[str, float], poses: dict[str, str]) -> dict[str, Any]:
    """The ``include:`` mapping to write for ``part``."""
    body: dict[str, Any] = {"file": part.written}
    if part.prefix:
        body["prefix"] = part.prefix
    if overrides:
        body["joints"] = overrides
    if poses:
        body["poses"] = poses
    return body


def saved(parts: list[Part], tree: FrameTree, angle_unit: str, plan: SavePlan, text: str | None = None
          ) -> list[Part]:
    """``parts`` as the file holds them after a save of ``tree`` by ``plan``; ``text``: the file's new
    text, if it changed (where each ``include:`` now is)."""
    sites = _Sites(text.removeprefix("\ufeff"), parts[0].source) if text is not None and parts else None
    positions = tree.joint_positions()
    out = []
    for part in parts:
        if part.frame not in tree:
            continue
        line, column = sites.at("frames", part.frame, "include") if sites is not None else (part.line, part.column)
        out.append(dataclasses.replace(part, overrides=overrides_now(part, tree, angle_unit), line=line,
                                       column=column, poses=plan.poses[part.frame],
                                       held={n: _origin(tree, n) if n in plan.candidates else held
                                             for n, held in part.held.items() if n in tree},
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
    the including frames whose overrides changed, each include's pose overrides (by including
    frame), and the frames that may have changed."""

    owned: set[str]
    bodies: dict[str, dict[str, Any]]
    overridden: set[str]
    poses: dict[str, dict[str, str]]
    candidates: set[str]


def save_plan(parts: list[Part], tree: FrameTree, candidates: set[str], angle_unit: str) -> SavePlan:
    """The plan for saving ``tree`` (``candidates``: the frames that may have changed).

    Raises ``IncludedFrameError`` when an included frame changed other than by a static
    joint's position: only its own file may say so. A frame of the including file may
    hang below an included one (a gripper on an included arm's flange).
    """
    owned = owners(parts)
    for name in candidates:
        part = owned.get(name)
        if part is not None and (name not in tree or fingerprint(tree, name) != part.prints[name]):
            raise refusal(parts, name)  # type: ignore[misc]
    bodies, overridden, overrides_of = {}, set(), {}
    for part in parts:
        if part.frame not in tree:
            continue
        overrides, poses = overrides_now(part, tree, angle_unit), poses_now(part, tree, candidates)
        bodies[part.frame], overrides_of[part.frame] = include_body(part, overrides, poses), poses
        if overrides != part.overrides or poses != part.poses:
            overridden.add(part.frame)
    return SavePlan(set(owned), bodies, overridden, overrides_of, candidates)
