"""Loading scene files carefully: ``load_text`` (behind ``load_scene``, ``loads_scene`` and
``SceneFile``) and ``parse_frame``.

``load_text`` first tries ``_fast`` (valid files of the common shapes, no YAML library);
for anything else, two paths share the models (``_models``) and the bulk conversion (``_convert``):

* the fast path parses with ruamel's C loader (checked against YAML 1.2: ``_strict``),
  validates the whole document with one pydantic call, converts rotations in bulk and
  builds the tree with ``FrameTree.from_frames``. Anything at all that goes wrong sends the text down
* the slow path, which re-parses keeping the position of every key and value
  (``_yaml.load_located``) and collects *every* problem: YAML syntax, duplicate keys,
  the version, each schema error, each bad rotation or matrix, unknown parents and
  cycles, each as ``FILE:LINE:COLUMN: frame 'b': what is wrong``.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import ValidationError

from .._errors import FrameTreeError, Problem, SceneError
from .._names import name_problem
from .._transform import Transform
from .._graph import FrameTree
from ._bulk import fast_frames
from ._convert import (
    Motion,
    apply_joints,
    convert_covariances,
    convert_frames,
    convert_keyframe_covariances,
    convert_keyframes,
)
from ._geometry import apply_geometry, warn_missing_meshes
from ._models import METADATA_CHECKED_LATER, SCENE_VERSION, FrameModel, SceneModel
from ._problems import close_match, loc_text, problems_from_validation, show
from ._strict import NON_SPECIFIC
from ._yaml import (
    DEFAULT_MAX_ALIAS_NODES,
    AliasLimitError,
    Located,
    alias_excess,
    check_grammar,
    compose_fast,
    construct,
    load_located,
    version_problem,
)

__all__ = ["Loaded", "below_others", "load_text", "parse_frame"]

_EMPTY_FRAME = FrameModel()


@dataclass
class Loaded:
    """A loaded scene: the tree, plus what saving needs to know about the file."""

    tree: FrameTree
    angle_unit: str
    names: list[str]
    parents: list[str | None]
    transforms: Transform
    metadata: list[dict[str, Any] | None]
    node: Any = None  # the composed root node (kept when asked, for the text layout)
    motions: list[Motion] = field(default_factory=list)  # the moving frames' keyframes
    in_subset: bool = False  # read by ``_fast``: the text is in its subset (for the text layout)
    includes: list[tuple[str, Any]] = field(default_factory=list)  # (frame, IncludeModel) as written
    parts: list[Any] = field(default_factory=list)  # what each include brought (``_include.Part``)
    below: list[int] = field(default_factory=list)  # frames below another file's (rows, parents first)
    models: list[FrameModel] = field(default_factory=list)  # every frame's model, when ``below`` has any
    covariances: dict[int, np.ndarray] = field(default_factory=dict)  # edges' covariances, by row
    sample_covariances: dict[int, np.ndarray] = field(default_factory=dict)  # moving frames' samples', by row


class _Slow(Exception):
    """The fast path met something it does not handle: take the slow path."""


def load_text(text: str, source: str, *, max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES,
              keep_node: bool = False, try_fast: bool = True, chain: tuple[Any, ...] = ()) -> Loaded:
    """Load ``text``: fast path first, the slow path for any problem (raises ``SceneError``);
    then the files its frames include (``_include``; ``chain``: the includes that led here).
    """
    loaded = _load_own(text, source, max_alias_nodes, keep_node, try_fast)
    if loaded.tree.frames_with_geometry():
        warn_missing_meshes(loaded.tree, source)
    if not loaded.includes:
        return loaded
    from ._include import attach_below, expand

    text = text.removeprefix("\ufeff")
    return attach_below(expand(loaded, text, source, chain, max_alias_nodes=max_alias_nodes), text, source)


def _load_own(text: str, source: str, max_alias_nodes: int, keep_node: bool, try_fast: bool) -> Loaded:
    """The file's own frames: fast path first, the slow path for any problem.

    The cyclic garbage collector is paused while the fast path builds its millions of
    small objects (none of them cyclic); that alone makes big scenes load about a
    third faster.
    """
    text = text.removeprefix("\ufeff")  # a UTF-8 byte order mark is not part of the YAML
    fast = fast_frames(text) if try_fast else None
    if fast is not None:  # the common shapes, read without ruamel or pydantic (``_fast``)
        return Loaded(*fast[:6], motions=fast.motions, in_subset=fast.in_subset)
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        try:
            return _fast(text, max_alias_nodes, keep_node)
        except (KeyboardInterrupt, MemoryError):
            raise
        except Exception as exc:  # noqa: BLE001 - any trouble: find and report it properly
            fast_error = exc
        gc.collect(0)  # what the failed attempt left behind
        return _slow(text, source, max_alias_nodes, fast_error)
    finally:
        if was_enabled:
            gc.enable()


def below_others(names: list[str], parents: list[str | None]) -> list[int]:
    """The rows of the frames whose chain of parents leaves the file (a parent it does not
    define: another file's, one it includes), parents before children."""
    row = {n: i for i, n in enumerate(names)}
    children: dict[str, list[int]] = {}
    for i, parent in enumerate(parents):
        if parent is not None:
            children.setdefault(parent, []).append(i)
    out: list[int] = []
    todo = [i for i, parent in enumerate(parents) if parent is not None and parent not in row][::-1]
    while todo:
        i = todo.pop()
        out.append(i)
        todo.extend(children.get(names[i], [])[::-1])
    return out


def _build(scene: SceneModel, names: list[str], models: list[FrameModel]) -> Loaded:
    """The tree (which keeps its own plain copy of each frame's metadata, aliases unshared).

    In a file with includes, the frames below a frame the file does not define wait, in
    ``Loaded.below``, for the includes to bring it (``_include.attach_below``).
    """
    transforms, problems = convert_frames(models, scene.units.angle)
    motions, moving_problems = convert_keyframes(models, scene.units.angle)
    covariances, covariance_problems = convert_covariances(models)
    sample_covariances, sample_problems = convert_keyframe_covariances(models, motions)
    if problems or moving_problems or covariance_problems or sample_problems or transforms is None:
        raise _Slow("conversion")
    parents = [m.parent for m in models]
    metadata = [m.metadata for m in models]
    includes = [(names[i], m.include) for i, m in enumerate(models) if m.include is not None]
    below = below_others(names, parents) if includes else []
    if below:
        held = np.ones(len(names), dtype=bool)
        held[below] = False
        rows = np.flatnonzero(held)
        tree = FrameTree.from_frames([names[i] for i in rows], [parents[i] for i in rows], transforms[rows],
                                     metadata=[metadata[i] for i in rows], length_unit=scene.units.length)
    else:
        tree = FrameTree.from_frames(names, parents, transforms, metadata=metadata, length_unit=scene.units.length)
    waiting = set(below)
    edges = dict(covariances)
    for i, cov in edges.items():  # (every frame is static yet: its edge is the pose the file gives)
        if i not in waiting:
            tree.set_transform(names[i], transforms[i], covariance=cov)
    for i, interpolation, stamps, samples in motions:
        if i not in waiting:
            tree.make_dynamic(names[i], interpolation=interpolation)
            tree.set_transform(names[i], samples, stamp=stamps, covariance=sample_covariances.get(i))
    if not below:  # (else every joint and shape once the frames below the includes are in)
        apply_joints(tree, names, models, scene.units.angle)
        if apply_geometry(tree, names, models, scene.units.angle):
            raise _Slow("conversion")
    return Loaded(tree, scene.units.angle, names, parents, transforms, metadata, motions=motions,
                  includes=includes, below=below, models=list(models) if below else [], covariances=edges,
                  sample_covariances=sample_covariances)


def _fast(text: str, max_alias_nodes: int, keep_node: bool) -> Loaded:
    if version_problem(text, "") is not None:
        raise _Slow("a %YAML directive")
    if "!" in text and NON_SPECIFIC.search(text):
        raise _Slow("a non-specific tag '!', which ruamel's constructor does not read as YAML 1.2 does")
    yaml, node = compose_fast(text)
    data = construct(yaml, node)
    if "&" in text:
        alias_excess(data, max_alias_nodes)
    check_grammar(text)  # YAML 1.2's word on what the C parser took (the aliases are bounded now)
    if not isinstance(data, dict) or type(data.get("frametree")) is not int:
        raise _Slow("not a scene")
    scene = SceneModel.model_validate(data, context=METADATA_CHECKED_LATER)  # from_frames checks it
    frames = scene.frames or {}
    names = list(frames)
    models = [m if m is not None else _EMPTY_FRAME for m in frames.values()]
    loaded = _build(scene, names, models)
    if keep_node:
        loaded.node = node
    return loaded


# ---------------------------------------------------------------- the slow path
def _version_problem(data: Any, located: Located, source: str) -> Problem | None:
    if not isinstance(data, dict):
        line, column = located.locate(()) or (None, None)
        got = "an empty file" if data is None else show(data)
        return Problem(f"expected a mapping with frametree: {SCENE_VERSION}, units and frames, got {got}",
                       file=source, line=line or 1, column=column or 1)
    if "frametree" not in data:
        line, column = located.locate(()) or (1, 1)
        return Problem(f"missing key 'frametree': expected 'frametree: {SCENE_VERSION}' (the scene format "
                       "version) at the top of a scene file", file=source, line=line, column=column)
    version = data["frametree"]
    if type(version) is not int or version != SCENE_VERSION:
        line, column = located.locate(("frametree",)) or (None, None)
        return Problem(f"unsupported scene format version frametree: {show(version)} (this frametree reads "
                       f"version {SCENE_VERSION})", file=source, line=line, column=column)
    return None


def _graph_problems(frames: dict[Any, Any], located: Located, source: str, includes: bool = False) -> list[Problem]:
    """Unknown parents and parent cycles, every one of them (a file with ``includes``: only
    the cycles; a parent it does not define may be an included frame, checked once they are in)."""
    parents: dict[str, str] = {}
    for name, body in frames.items():
        if isinstance(name, str) and isinstance(body, dict) and isinstance(body.get("parent"), str):
            parents[name] = body["parent"]
    problems = []

    def at(name: str, message: str) -> Problem:
        line, column = located.locate(("frames", name, "parent")) or (None, None)
        return Problem(message, file=source, line=line, column=column, frame=name,
                       location=("frames", name, "parent"))

    names = [n for n in frames if isinstance(n, str)]
    unknown = [] if includes else [(n, p) for n, p in parents.items() if p not in frames]
    for n, p in unknown:
        close = close_match(p, names) if len(unknown) <= 50 else ""
        problems.append(at(n, f"parent: unknown frame {p!r}{close}; expected the name of a frame in this file"))
    state: dict[str, int] = {}  # 1 = on the current walk, 2 = done
    for start in parents:
        walk = []
        n: str | None = start
        while n is not None and n in parents and state.get(n) is None:
            state[n] = 1
            walk.append(n)
            n = parents[n]
        if n is not None and state.get(n) == 1:
            cycle = walk[walk.index(n):]
            shown = " -> ".join(cycle + [cycle[0]])
            for member in cycle:
                what = "is its own parent" if len(cycle) == 1 else f"is in a parent cycle: {shown}"
                problems.append(at(member, f"parent: {what} (expected a chain of parents that ends at a root)"))
        for w in walk:
            state[w] = 2
    return problems


def _sorted(problems: list[Problem]) -> list[Problem]:
    return sorted(problems, key=lambda p: (p.line is None, p.line or 0, p.column or 0))


def _slow(text: str, source: str, max_alias_nodes: int, fast_error: Exception) -> Loaded:
    located = load_located(text, source, max_alias_nodes)
    problems = list(located.problems)
    if located.data is None and problems:
        raise SceneError(_sorted(problems), file=source)
    data = located.data
    version = _version_problem(data, located, source)
    if version is not None:
        raise SceneError(_sorted(problems + [version]), file=source)
    # Validate the top level (frame names included, bodies left out), then each frame
    # once: the same models as the fast path, one frame at a time so every frame that
    # validates can go on to the conversion checks.
    frames = data.get("frames") if isinstance(data.get("frames"), dict) else {}
    header = {**data, "frames": dict.fromkeys(frames)} if frames else data
    header_problems: list[Problem] = []
    try:
        SceneModel.model_validate(header)
    except ValidationError as exc:
        header_problems = problems_from_validation(exc, file=source, locate=located.locate)
    problems += header_problems
    units = data.get("units")
    angle_unit = units.get("angle", "deg") if isinstance(units, dict) else "deg"
    angle_unit = angle_unit if angle_unit in ("deg", "rad") else "deg"
    bad = {p.location[1] for p in header_problems if len(p.location) >= 2 and p.location[0] == "frames"}
    good: list[tuple[str, FrameModel]] = []
    for name, body in frames.items():
        if not isinstance(name, str) or name in bad or name_problem(name):  # (reported where read)
            continue
        try:
            good.append((name, FrameModel.model_validate(body if body is not None else {})))
        except ValidationError as exc:
            problems += problems_from_validation(
                [{**e, "loc": ("frames", name, *e["loc"])} for e in exc.errors()],
                file=source, locate=located.locate)
    _, conversion = convert_frames([m for _, m in good], angle_unit)
    motions, moving_problems = convert_keyframes([m for _, m in good], angle_unit)
    conversion += moving_problems + convert_covariances([m for _, m in good])[1]
    conversion += convert_keyframe_covariances([m for _, m in good], motions)[1]
    conversion += apply_geometry(None, [n for n, _ in good], [m for _, m in good], angle_unit)
    for i, rel, message in conversion:
        name = good[i][0]
        loc = ("frames", name, *rel)
        line, column = located.locate(loc, "key") or (None, None)
        problems.append(Problem(f"{loc_text(rel)}: {message}" if rel else message, file=source, line=line,
                                column=column, frame=name, location=loc))
    problems += _graph_problems(frames, located, source, includes=any(m.include is not None for _, m in good))
    if problems:
        raise SceneError(_sorted(problems), file=source)
    # Nothing wrong found: build from what the slow path read.
    scene = SceneModel.model_validate(header)
    try:
        return _build(scene, [n for n, _ in good], [m for _, m in good])
    except FrameTreeError as exc:
        raise SceneError(Problem(str(exc), file=source), file=source) from exc
    except (_Slow, AliasLimitError) as exc:
        raise SceneError(Problem(f"cannot load: {fast_error or exc}", file=source), file=source) from exc


# ---------------------------------------------------------------- one frame body
def parse_frame(body: Any, *, angle_unit: str = "deg") -> tuple[str | None, Transform, dict[str, Any]]:
    """Validate one frame body (a scene file's frame, e.g. a service's PUT body).

    ``body`` is a mapping (parsed JSON or YAML) or YAML text of one. Same schema and
    conversions as a file, in ``angle_unit``. Returns ``(parent, tf_parent_frame,
    metadata)``. Raises ``SceneError`` whose problems carry JSON-path ``location``s such
    as ``("rotation", "wxyz", 2)``.
    """
    if angle_unit not in ("deg", "rad"):
        raise SceneError(Problem(f"expected 'deg' or 'rad', got {show(angle_unit)}", location=("units", "angle")))
    if isinstance(body, str):  # a frame body written as YAML text (the CLI's flags)
        located = load_located(body, "<frame>", DEFAULT_MAX_ALIAS_NODES)
        if located.problems:
            raise SceneError([Problem(p.message, line=p.line, column=p.column, location=p.location)
                              for p in located.problems])
        body = located.data
    try:
        model = FrameModel.model_validate(body if body is not None else {})
    except ValidationError as exc:
        raise SceneError(problems_from_validation(exc, frame_relative=True, paths_in_message=False)) from None
    if model.keyframes is not None:
        raise SceneError(Problem("expected one pose here, got keyframes (a moving frame's keyframes are "
                                 "read from scene files)", location=("keyframes",)))
    if model.joint is not None:
        raise SceneError(Problem("expected one pose here, got a joint (a frame's joint is read from scene "
                                 "files and moved with set_joint_positions)", location=("joint",)))
    if model.include is not None:
        raise SceneError(Problem("expected one pose here, got an include (a frame's include: is read from "
                                 "scene files)", location=("include",)))
    for key in ("geometry", "inertial"):
        if getattr(model, key) is not None:
            raise SceneError(Problem(f"expected one pose here, got {key} (a frame's {key}: is read from scene "
                                     f"files and set with tree.set_{key})", location=(key,)))
    if model.covariance is not None:
        raise SceneError(Problem("expected one pose here, got a covariance (a frame's covariance is read from "
                                 "scene files and given with set_transform(..., covariance=))",
                                 location=("covariance",)))
    transforms, problems = convert_frames([model], angle_unit)
    if problems or transforms is None:
        raise SceneError([Problem(message, location=rel) for _, rel, message in problems])
    return model.parent, transforms[0], dict(model.metadata or {})
