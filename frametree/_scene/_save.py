"""Saving scenes: ``save_scene``, ``dumps_scene`` and ``SceneFile``.

Saving keeps what people wrote. A file loaded and saved with no change is written back
byte for byte. After edits, only the frames that changed are rewritten, in the
canonical form (``_render``). Every other frame keeps its text, comments, key order and
authored form (``{axis: [0, 1, 0], angle: 30}`` stays so), and so does everything
outside ``frames:``. New frames go at the end of ``frames:``; a removed frame goes with
the comment lines directly above it. Layouts that cannot be spliced (``_layout``: a
flow-style ``frames: {...}`` with entries, say) are written whole in the canonical
form instead.

What changed is read from ``tree.changed_since(version)``. Each frame it names is then
compared with what the file holds (parent, dual quaternion, metadata), so a value set
back to what it was is not rewritten. Writes are atomic (``_atomic``).

Writers take the file's lock (``_lock``: ``flock`` on its folder, no file beside it)
and, holding it, compare the hash of the file's bytes with the hash of the bytes last read or written
just before the rename: a file someone else changed is never written over
(``SceneChangedError``). ``SceneFile.edit`` and ``save_scene`` hold the lock from the
read to the rename. A save that would make the file larger than the load limit
(``max_bytes``) is refused, as is text that is not UTF-8, so what is written loads back.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._errors import IncludedFrameError, Problem, SceneChangedError, SceneError
from .._graph import FrameTree, Joint
from .._transform import Transform
from ._atomic import atomic_write, remove_stale_temps
from ._fast import parse_subset
from ._include import Part, SavePlan, refusal, save_plan, saved
from ._layout import FramesLayout, NoLayout, Unhandled
from ._lock import file_digest, file_lock, last_saved, note_saved, text_digest
from ._load import Loaded, load_text
from ._render import Keyframes, format_name, keyframes_of, render_scene, render_tree_frame
from ._yaml import DEFAULT_MAX_ALIAS_NODES, DEFAULT_MAX_BYTES, compose_fast, read_text

__all__ = ["SceneFile", "dumps_scene", "save_scene"]

_BOM = "\ufeff"


def dumps_scene(tree: FrameTree, *, angle_unit: str = "deg") -> str:
    """``tree`` as a clean scene file in the canonical form, with ``frametree: 1`` and explicit units.

    Rotations are written as quaternions, so ``angle_unit`` only sets what the file
    declares for angles a person adds later.
    """
    return render_scene(tree, angle_unit=angle_unit)


def save_scene(tree: FrameTree, path: str | os.PathLike[str], *, angle_unit: str | None = None) -> None:
    """Save ``tree`` to ``path``, keeping whatever the file there says about unchanged frames.

    If ``path`` holds a valid scene, the frames whose parent, pose or metadata differ
    from the tree's are rewritten in the canonical form, frames the tree lacks are
    removed, new ones appended, and the rest of the text is kept byte for byte. If
    there is no file yet, the tree is written in the canonical form. A file that is
    there but does not validate is left alone: its ``SceneError`` is raised, so a
    half-finished hand edit is never overwritten. The write is atomic, under the file's
    lock from the read to the rename.
    """
    with file_lock(path):
        if not os.path.lexists(path):
            data = _encoded(render_scene(tree, angle_unit=angle_unit or "deg"), os.fspath(path), DEFAULT_MAX_BYTES)
            atomic_write(path, data)
            note_saved(path, text_digest(data))
            return
        scene_file = SceneFile.open(path)
        scene_file.tree = tree
        scene_file.save()


def _encoded(text: str, path: str, max_bytes: int) -> bytes:
    """``text`` as the bytes to write, or ``SceneError`` if it could not be loaded back."""
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise SceneError(Problem(f"cannot save: expected text that is valid UTF-8, got "
                                 f"{text[exc.start:exc.end]!r} (a lone surrogate); nothing was written",
                                 file=path)) from None
    if len(data) > max_bytes:
        raise SceneError(Problem(f"cannot save: the file would be {len(data)} bytes, over the load limit "
                                 f"(expected at most {max_bytes} bytes, max_bytes=), so it could not be "
                                 "read back; nothing was written", file=path))
    return data


def _readable(pieces: list[tuple[str | None, str]], path: str) -> None:
    """``SceneError`` unless the freshly rendered ``(frame, text)`` pieces read back as YAML.

    They are parsed together (one parser for the lot); only when that fails is each
    parsed alone, to name the frame. A string YAML cannot hold (a lone surrogate) fails.
    """
    if not pieces or _loads("".join(text for _, text in pieces)):
        return
    frame = next((name for name, text in pieces if not _loads(text)), None)
    raise SceneError(Problem("cannot save: expected text that YAML reads back, got some it would refuse "
                             "(a lone surrogate in a string?); nothing was written", file=path, frame=frame))


def _loads(text: str) -> bool:
    """Whether ``text`` still reads as YAML (a check for saves that touch anchors)."""
    try:
        compose_fast(text)
    except Exception:  # noqa: BLE001 - any parser complaint means no
        return False
    return True


def _same_keyframes(a: Keyframes | None, b: Keyframes | None) -> bool:
    if a is None or b is None:
        return a is b
    numbers = (lambda k: k[2].dual_quaternion if isinstance(k[2], Transform) else k[2])  # poses or positions
    return a[0] == b[0] and np.array_equal(a[1], b[1]) and np.array_equal(numbers(a), numbers(b))


def _same_covariance(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    return a is b if a is None or b is None else np.array_equal(a, b)


def _same_sample_covariances(a: dict[float, np.ndarray], b: dict[float, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[t], b[t]) for t in a)


@dataclass
class _State:
    """What the file says about each frame: parent, dual quaternion (8,) (a joint's origin), metadata,
    keyframes, joint, covariance, its samples' covariances."""

    row: dict[str, int]
    parents: list[str | None]
    dq: np.ndarray
    meta: list[Any]
    moving: list[Keyframes | None] = field(default_factory=list)
    joints: list[Joint | None] = field(default_factory=list)
    shapes: dict[str, Any] = field(default_factory=dict)  # (geometries, inertial) of the frames that have some
    covariances: list[np.ndarray | None] = field(default_factory=list)
    sample_covariances: list[dict[float, np.ndarray]] = field(default_factory=list)

    @classmethod
    def of_loaded(cls, loaded: Loaded) -> _State:
        moving: list[Keyframes | None] = [None] * len(loaded.names)
        for i, interpolation, stamps, samples in loaded.motions:
            moving[i] = (interpolation, stamps, samples)
        row = {n: i for i, n in enumerate(loaded.names)}
        for frame in loaded.tree.joints().values():  # a moving joint's keyframes (positions) went into the tree
            if frame in row and loaded.tree.is_dynamic(frame):  # (not an included frame)
                moving[row[frame]] = keyframes_of(loaded.tree, frame)
        return cls(row, list(loaded.parents),
                   np.atleast_2d(loaded.transforms.dual_quaternion).reshape(-1, 8), list(loaded.metadata),
                   moving, [loaded.tree.joint(n) for n in loaded.names], _all_shapes(loaded.tree, row),
                   covariances=[loaded.tree.covariance(n) for n in loaded.names],
                   sample_covariances=[loaded.tree.sample_covariances(n) for n in loaded.names])

    @classmethod
    def of_tree(cls, tree: FrameTree) -> _State:
        names = list(tree)
        dq = np.array([tree.joint_origin(n).dual_quaternion for n in names]).reshape(-1, 8)
        return cls({n: i for i, n in enumerate(names)}, [tree.parent(n) for n in names], dq,
                   [tree.metadata(n) or None for n in names], [keyframes_of(tree, n) for n in names],
                   [tree.joint(n) for n in names], _all_shapes(tree, tree),
                   covariances=[tree.covariance(n) for n in names],
                   sample_covariances=[tree.sample_covariances(n) for n in names])

    def same(self, tree: FrameTree, name: str) -> bool:
        i = self.row.get(name)
        if i is None:
            return False
        keyframes = keyframes_of(tree, name)
        return (tree.parent(name) == self.parents[i]
                and _same_keyframes(keyframes, self.moving[i])
                and (keyframes is not None or np.array_equal(tree.joint_origin(name).dual_quaternion, self.dq[i]))
                and tree.joint(name) == self.joints[i]
                and _same_covariance(tree.covariance(name), self.covariances[i])
                and _same_sample_covariances(tree.sample_covariances(name), self.sample_covariances[i])
                and _shapes(tree, name) == self.shapes.get(name, _NO_SHAPES)
                and tree.metadata(name) == (self.meta[i] or {}))

    def update(self, tree: FrameTree, names: list[str], removed: set[str]) -> None:
        for name in removed:
            self.row.pop(name, None)
            self.shapes.pop(name, None)
        fresh = [n for n in names if n not in self.row]
        if fresh:
            start = len(self.parents)
            self.parents.extend([None] * len(fresh))
            self.meta.extend([None] * len(fresh))
            self.moving.extend([None] * len(fresh))
            self.joints.extend([None] * len(fresh))
            self.covariances.extend([None] * len(fresh))
            self.sample_covariances.extend({} for _ in fresh)
            self.dq = np.concatenate([self.dq, np.zeros((len(fresh), 8))])
            for k, name in enumerate(fresh):
                self.row[name] = start + k
        for name in names:
            i = self.row[name]
            self.parents[i] = tree.parent(name)
            self.dq[i] = tree.joint_origin(name).dual_quaternion
            self.joints[i] = tree.joint(name)
            self.covariances[i] = tree.covariance(name)
            self.sample_covariances[i] = tree.sample_covariances(name)
            self.shapes[name] = _shapes(tree, name)
            self.meta[i] = tree.metadata(name) or None
            self.moving[i] = keyframes_of(tree, name)


_NO_SHAPES: Any = ((), None)


def _shapes(tree: FrameTree, name: str) -> Any:
    """``name``'s geometries and inertial, as compared to tell whether the frame changed."""
    return tree.geometry(name), tree.inertial(name)


def _all_shapes(tree: FrameTree, names: Any) -> dict[str, Any]:
    """``_shapes`` of each of ``names`` that has some (a walk over those alone: most trees have none)."""
    return {n: _shapes(tree, n) for n in tree.frames_with_geometry() if n in names}


def _layout_of(text: str, node: Any = None, *, in_subset: bool | None = None) -> FramesLayout | None:
    """The layout of ``text`` (``None`` if it cannot be spliced).

    From ``node`` (ruamel's composed root) if given; else from the key lines when the
    text is in the fast reader's subset (``in_subset``; ``None``: find out), which costs
    a tenth of composing it; else from the nodes of a compose.
    """
    try:
        if node is None:
            if in_subset is None:
                in_subset = parse_subset(text) is not None
            if in_subset:
                try:
                    return FramesLayout.from_subset(text)
                except Unhandled:
                    pass
            _, node = compose_fast(text)
        return FramesLayout.build(text, node)
    except NoLayout:
        return None


class SceneFile:
    """A scene file kept open in memory for repeated, incremental, atomic saves.

    ``sf = SceneFile.open(path)`` loads the file; edit ``sf.tree`` with the
    ``FrameTree`` API; ``sf.save()`` writes only the frames that changed (see the module
    doc). Saving one edited frame of a 10 000-frame file re-parses nothing and costs
    about one copy of the text plus the write.

    Attributes
    ----------
    path : str
        The file.
    tree : FrameTree
        The frames. Assigning another tree is allowed: the next save then compares
        every frame with the file.
    angle_unit : str
        The file's ``units.angle`` (``"deg"`` or ``"rad"``), for callers that parse
        frame bodies (``parse_frame(body, angle_unit=sf.angle_unit)``).
    text : str
        The file's text as last loaded or saved.
    digest : str or None
        The hash of exactly the bytes ``text`` was read from or written as (``None``
        for a new file); a save goes ahead only if the file still holds them.
    reload_error : SceneError or None
        Why the last ``reload()`` refused the file on disk, if it did.
    parts : list of Part
        What each ``include:`` brought (its frames, their files, the joint overrides); see
        ``included`` and ``included_files``.
    included_digests : dict
        The hash of each included file as read; a ``reload()`` also follows their changes.
    """

    def __init__(self, path: str | os.PathLike[str], tree: FrameTree, *, angle_unit: str = "deg",
                 text: str | None = None, loaded: Loaded | None = None, node: Any = None,
                 max_bytes: int = DEFAULT_MAX_BYTES, max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> None:
        self.path = os.fspath(path)
        self._tree = tree
        self.angle_unit = angle_unit
        self.max_bytes = max_bytes
        self.max_alias_nodes = max_alias_nodes
        self.reload_error: SceneError | None = None
        self.parts: list[Part] = list(loaded.parts) if loaded is not None else []  # what its includes brought
        self.included_digests = {f: file_digest(f) for f in self.included_files() if not os.path.isdir(f)}
        self._full = loaded is None  # compare every frame at the next save
        self._version = tree.version
        self._length = tree.length_unit
        if text is None:  # a new file: nothing on disk that we know of
            self.text = ""
            self._layout: FramesLayout | None = None
            self._state = _State({}, [], np.zeros((0, 8)), [])
            self.digest: str | None = None
        else:
            self.text = text
            self._layout = _layout_of(text.removeprefix(_BOM), node,
                                      in_subset=True if loaded is not None and loaded.in_subset else None)
            self._state = _State.of_loaded(loaded) if loaded is not None else _State.of_tree(tree)
            # read_text decodes the bytes it read once, strictly, so this is their hash
            self.digest = text_digest(text.encode("utf-8", "surrogatepass"))

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES,
             max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> SceneFile:
        """Load the scene file at ``path`` (``SceneError`` with every problem if it is bad)."""
        source = os.fspath(path)
        text = read_text(source, max_bytes)
        loaded = load_text(text, source, max_alias_nodes=max_alias_nodes, keep_node=True)
        return cls(source, loaded.tree, angle_unit=loaded.angle_unit, text=text, loaded=loaded,
                   node=loaded.node, max_bytes=max_bytes, max_alias_nodes=max_alias_nodes)

    @staticmethod
    def lock(path: str | os.PathLike[str]) -> AbstractContextManager[None]:
        """``with SceneFile.lock(path):`` holds the writers' lock of ``path``.

        The lock is ``fcntl.flock`` on the file's folder (no lock file); every frametree
        writer takes it for its check and rename, and a thread holding it may take it
        again (so ``open``, edit and ``save`` inside run with no other frametree writer
        in between). ``TimeoutError`` after 30 s of waiting.
        """
        return file_lock(path)

    @staticmethod
    def file_digest(path: str | os.PathLike[str]) -> str | None:
        """The hash of the bytes in the file at ``path`` now (``None`` if there is none), as ``digest``."""
        return file_digest(path)

    @staticmethod
    def last_saved_digest(path: str | os.PathLike[str]) -> str | None:
        """The ``digest`` of what a frametree writer last saved to ``path`` (``user.frametree.saved``).

        A file whose bytes have this hash is a whole save, not one some other program
        is still writing.
        """
        return last_saved(path)

    def remove_stale_temps(self) -> list[str]:
        """Delete what killed writers left beside the file (``.NAME.XXXXXXXX.tmp``), under its lock.

        Only files named exactly as frametree's atomic write names its temporary files
        are touched; every frametree writer makes them while holding the lock, so none
        of a live writer can match. Returns the paths removed.
        """
        with file_lock(self.path):
            return remove_stale_temps(self.path)

    @classmethod
    @contextmanager
    def edit(cls, path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES,
             max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> Iterator[SceneFile]:
        """Open ``path``, let the ``with`` body edit it, and save it, under the file's lock.

        ``with SceneFile.edit(path) as sf: sf.tree.add_frame(...)`` reads, edits and
        saves with no other frametree writer in between; an exception in the body saves
        nothing. A program that ignores the lock (an editor) can still save in between:
        then ``SceneChangedError`` is raised and nothing is written.
        """
        with cls.lock(path):
            scene_file = cls.open(path, max_bytes=max_bytes, max_alias_nodes=max_alias_nodes)
            yield scene_file
            scene_file.save()

    @classmethod
    def new(cls, path: str | os.PathLike[str], tree: FrameTree | None = None, *,
            angle_unit: str = "deg") -> SceneFile:
        """A scene file for ``tree`` (an empty tree by default); nothing is written before ``save()``."""
        return cls(path, tree if tree is not None else FrameTree(), angle_unit=angle_unit)

    @property
    def tree(self) -> FrameTree:
        """The frames (see the class doc)."""
        return self._tree

    @tree.setter
    def tree(self, tree: FrameTree) -> None:
        self._tree = tree
        self._full = True

    # ------------------------------------------------------------------ saving
    def _candidates(self) -> set[str]:
        """The frames that may differ from the file: changed since the last save, or all."""
        if not self._full:
            try:
                changed, removed = self._tree.changed_since(self._version)
                return changed | removed
            except ValueError:  # another SceneFile on this tree pruned the record: compare all
                pass
        return set(self._tree) | set(self._state.row)

    def _plan(self) -> tuple[str, FramesLayout | None, list[str], set[str], bool, SavePlan | None]:
        """The text to write, its layout, frames to record and to forget, whether all changed, and
        the plan for the includes."""
        tree, state, layout = self._tree, self._state, self._layout
        newline = layout.newline if layout is not None else ("\r\n" if "\r\n" in self.text else "\n")
        candidates = self._candidates()
        parts = save_plan(self.parts, tree, candidates, self.angle_unit) if self.parts else None
        if parts is not None:  # the included frames are their files'; the overrides are this file's
            candidates = (candidates - parts.owned) | parts.overridden
        edited = {n for n in candidates if n in tree and n in state.row
                  and (not state.same(tree, n) or (parts is not None and n in parts.overridden))}
        removals = {n for n in candidates if n not in tree and n in state.row}
        fresh = [n for n in tree if n in candidates and n not in state.row] if candidates else []
        length = format_name(tree.length_unit) if tree.length_unit != self._length else None
        if not (edited or removals or fresh or length):
            return self.text, layout, [], set(), False, parts
        if layout is None:
            return self._whole(newline, parts), None, [], set(), True, parts
        render = {"indent": layout.indent, "step": layout.step, "newline": newline, "angle_unit": self.angle_unit}

        def canonical(name: str) -> str:
            return render_tree_frame(tree, name, include=parts.bodies.get(name) if parts else None, **render)

        rewritten = {n: canonical(n) for n in edited}
        appended = [(n, canonical(n)) for n in fresh]
        _readable([*rewritten.items(), *appended], self.path)
        bom = _BOM if self.text.startswith(_BOM) else ""
        body = self.text[len(bom):]
        try:
            text, new_layout = layout.apply(body, rewrites=rewritten, removals=removals, appended=appended,
                                            length=length, angle_unit=self.angle_unit)
            if "*" in body and not _loads(text):
                # An edited or removed frame held an anchor that others use: write every
                # frame that uses an alias with its values spelled out.
                users = {n for n in layout.names if n in tree and n not in removals
                         and "*" in body[slice(*layout.replace_range(n))]}
                edited |= users
                text, new_layout = layout.apply(body, rewrites={n: canonical(n) for n in edited},
                                                removals=removals, appended=appended, length=length,
                                                angle_unit=self.angle_unit)
                if not _loads(text):
                    raise SceneError(Problem("cannot save without breaking the file's YAML aliases; "
                                             "expected anchors that no edited frame defines", file=self.path))
        except NoLayout:
            return self._whole(newline, parts), None, [], set(), True, parts
        return bom + text, new_layout, [*edited, *fresh], removals, False, parts

    def _whole(self, newline: str, parts: SavePlan | None) -> str:
        text = render_scene(self._tree, angle_unit=self.angle_unit, newline=newline,
                            includes=parts.bodies if parts else None, skip=parts.owned if parts else ())
        _readable([(None, text)], self.path)
        return text

    def dumps(self) -> str:
        """The text ``save()`` would write now (nothing is written or recorded)."""
        return self._plan()[0]

    def save(self, *, overwrite: bool = False) -> None:
        """Write the changes since the last load or save to ``path``, atomically.

        Nothing is written when nothing changed and the file on disk is still the one
        last read or written. If someone else changed the file since then (its bytes
        differ from ``digest``, checked under the file's lock just before the rename),
        or created it since ``new()``, nothing is written and ``SceneChangedError`` says
        so, so their edit is never lost by accident: ``reload()``, edit again, save.
        ``overwrite=True`` writes this state over it on purpose. ``SceneError`` if the
        text would be larger than ``max_bytes`` (it could not be loaded back).
        """
        text, layout, touched, removed, whole, plan = self._plan()
        data = _encoded(text, self.path, self.max_bytes)
        expected = self.digest

        def unchanged(old: str) -> None:
            on_disk = file_digest(old)
            if not overwrite and on_disk is not None and on_disk != expected:
                raise SceneChangedError(self.path)

        with file_lock(self.path):
            if text != self.text or file_digest(self.path) != expected:
                atomic_write(self.path, data, check=unchanged)
                note_saved(self.path, text_digest(data))
        self.digest = text_digest(data)
        if plan is not None:
            self.parts = saved(self.parts, self._tree, self.angle_unit, plan, text if text != self.text else None)
        self.text = text
        if whole:
            self._layout = _layout_of(text)
            self._state = _State.of_tree(self._tree)
        else:
            self._layout = layout
            self._state.update(self._tree, touched, removed)
        self._version = self._tree.version
        self._tree.forget_removed(self._version)  # the file has them: no need to remember them
        self._length = self._tree.length_unit
        self._full = False

    def same_frames(self, other: SceneFile) -> set[str]:
        """The frames written exactly alike in this file's ``text`` and in ``other``'s.

        They hold the same parent, pose and metadata in both, so whoever compares two
        versions of a file (a reload) need only look at the rest. Found by comparing
        each frame's text; empty when the texts cannot say (a layout that cannot be
        spliced, YAML aliases or directives, another angle unit).
        """
        a, b = self._layout, other._layout
        if a is None or b is None or self.angle_unit != other.angle_unit or \
                any("*" in t or t.startswith("%") or "\n%" in t for t in (self.text, other.text)):
            return set()
        ta, tb = self.text.removeprefix(_BOM), other.text.removeprefix(_BOM)
        a_key, a_end, b_key, b_end = a.key.tolist(), a.end.tolist(), b.key.tolist(), b.end.tolist()
        same = set()
        for name, i in a.row.items():
            j = b.row.get(name)
            if j is not None and ta[a_key[i]:a_end[i]] == tb[b_key[j]:b_end[j]]:
                same.add(name)
        return same

    # ------------------------------------------------------------------ reloading
    def reload(self) -> bool:
        """Reload from disk if the file changed there and is valid.

        Returns ``True`` when ``tree`` (a new object), ``text`` and the rest were
        replaced. Returns ``False`` when the file is unchanged, and also when it changed
        but does not load; ``reload_error`` then holds the ``SceneError`` and the old
        state is kept.
        """
        try:
            text = read_text(self.path, self.max_bytes)
            if text == self.text and not self.includes_changed():
                self.digest = text_digest(text.encode("utf-8", "surrogatepass"))
                return False
            loaded = load_text(text, self.path, max_alias_nodes=self.max_alias_nodes, keep_node=True)
        except SceneError as exc:
            self.reload_error = exc
            return False
        self.reload_error = None
        fresh = SceneFile(self.path, loaded.tree, angle_unit=loaded.angle_unit, text=text, loaded=loaded,
                          node=loaded.node, max_bytes=self.max_bytes, max_alias_nodes=self.max_alias_nodes)
        self.__dict__.update(fresh.__dict__)
        return True

    def included(self, name: str) -> IncludedFrameError | None:
        """Why frame ``name`` may not be edited here (an include brought it: its file says where
        it is), or ``None`` for the file's own frames.

        Only a static joint's position and a static frame's pose (``overridable``) may change
        on an included frame: ``save`` writes them into the including frame's ``include:
        {..., joints: {...}, poses: {...}}``; ``save`` raises this error for any other change.
        """
        return refusal(self.parts, name)

    def overridable(self, name: str) -> bool:
        """Whether this file may override included frame ``name``'s pose (``include: poses:``):
        a static frame an include brought that is not one of its file's roots."""
        return any(name in part.origins for part in self.parts)

    def included_files(self) -> list[str]:
        """Every file this scene includes, at any depth (the files a watcher must watch too)."""
        return list(dict.fromkeys(f for part in self.parts for f in (part.file, *part.owners.values())))

    def includes_changed(self) -> bool:
        """Whether a file this scene includes changed on disk since it was read (``included_digests``)."""
        return any(file_digest(f) != digest for f, digest in self.included_digests.items())

    def __repr__(self) -> str:
        return f"SceneFile({self.path!r}, {len(self._tree)} frames)"
