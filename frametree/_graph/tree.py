"""The frame graph: ``FrameTree``.

Frames are named nodes of a ``Structure`` (each frame's children and metadata, plain
dicts), the graph of record for structure; ``graph`` gives it as a networkx ``DiGraph``
view, built on demand (networkx is imported then, not before). Each edge's transform,
``tf_parent_child``, lives in one row of a numpy array beside an integer index of
parent pointers and depths, which is what queries walk.

Queries cost O(depth), not O(frames): every frame caches its pose in its root's
frame, stamped with the tree version it was computed at. A cached pose is valid while
no frame on its path to the root changed after that stamp, so an edit costs O(1) and
invalidates exactly the edited subtree, lazily. ``pose(a, relative_to=b)`` is then
``inv(tf_root_b) * tf_root_a``. ``poses`` refreshes stale caches level by level with
vectorised numpy.

A dynamic frame's edge is an ``EdgeHistory`` of stamped samples instead of one
transform. Every frame belongs to an *anchor*: the nearest frame at or above it that is
a root or dynamic. Cached poses are kept in the anchor's frame, so a path whose two ends
share an anchor holds no dynamic edge and is answered from the caches as above; any
other path goes through ``timed``, which interpolates the dynamic edges between the
anchors at the requested times.
"""

from __future__ import annotations

import copy
from array import array
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np

from .. import _quaternion as q
from .._errors import (
    CycleError,
    DuplicateFrameError,
    FrameHasChildrenError,
    FrameTreeError,
    NoPathError,
)
from .._names import MAX_NAME_LENGTH, name_problem
from .._transform import Transform
from . import build, cache, check, many, timed
from .common import _DEAD, _IDENTITY, _ROOT, _clean_metadata, _is_identity, _single
from .joint import Joint
from .joints import JointFrames
from .moving import MovingFrames

from .covariance import Covariances, UncertainPose
from .covtable import per_sample, written_covariance
from .geometry import Geometries
from .velocity import Velocities
from .walk import sides

if TYPE_CHECKING:
    import networkx as nx

__all__ = ["FrameTree"]


def _plain_names(names: Sequence[Any]) -> bool:
    """Whether every one of ``names`` passes ``name_problem``, checked in bulk (C loops)."""
    try:
        joined = "".join(names)
    except TypeError:
        return False
    lengths = list(map(len, names))
    return not lengths or (joined.isprintable() and min(lengths) >= 1 and max(lengths) <= MAX_NAME_LENGTH)


def _check_name(name: Any) -> str:
    problem = name_problem(name)
    if problem:
        raise FrameTreeError(problem)
    return name


class FrameTree(MovingFrames, JointFrames, Velocities, Covariances, Geometries):
    """Named frames joined by rigid transforms.

    Each frame but a root has one parent; its edge stores ``tf_parent_child``, the
    child's pose in its parent. ``pose(a, relative_to=b)`` is ``tf_b_a``: where ``a``
    is, and how it is turned, in ``b``'s coordinates. Several roots may exist; frames
    under different roots have no pose relative to each other.

    Parameters
    ----------
    length_unit : str
        A label for the unit of every translation (``"m"`` by default). frametree does
        not convert lengths; scene files record the label.
    history : float, optional
        Seconds of samples each dynamic frame keeps, counted back from its newest sample
        (tf2's cache time); ``None`` (default) keeps them all.
    extrapolation : float
        Seconds beyond either end of a dynamic frame's data for which its end sample
        holds; further out a query raises ``ExtrapolationError``. 0 by default.
    jump_back : float, optional
        Seconds: a sample stamped more than this before its frame's newest sample (a
        publisher whose clock restarted, a looping bag, a simulator reset, or one stray
        future stamp before) clears that frame's samples first (``clear_samples``), as
        tf2 clears its buffer when time jumps back, instead of being refused as older
        than the history window. ``None`` (default): never.

    Examples
    --------
    >>> from frametree import FrameTree, Transform
    >>> tree = FrameTree()
    >>> tree.add_frame("scene")
    >>> tree.add_frame("container", "scene", Transform.from_axis_angle([0, 1, 0], 30, degrees=True))
    >>> tree.add_frame("prop", "container", Transform.from_translation([0, 0, 100]))
    >>> tree.pose("prop", relative_to="scene").translation.round(3)
    array([50.   ,  0.   , 86.603])
    """

    def __init__(self, *, length_unit: str = "m", history: float | None = None,
                 extrapolation: float = 0.0, jump_back: float | None = None) -> None:
        super().__init__(length_unit=length_unit, history=history, extrapolation=extrapolation, jump_back=jump_back)
        self._removed: dict[str, int] = {}  # name -> version it was removed at, until re-added; in that order
        self._forgotten = 0  # removals at or before this version are no longer recorded

    # ------------------------------------------------------------------ building
    def add_frame(self, name: str, parent: str | None = None, transform: Transform | None = None,
                  *, metadata: Mapping[str, Any] | None = None, stamp: Any = None,
                  interpolation: str | None = None, joint: Joint | None = None,
                  covariance: Any = None) -> None:
        """Add ``name`` under ``parent`` (a root when ``None``) with edge ``tf_parent_name``.

        With ``joint`` the edge is ``transform * motion(position)``: ``transform`` is the
        joint's fixed origin (see ``Joint`` and ``set_joint_positions``).

        With ``stamp`` (seconds) or ``interpolation`` the frame is dynamic: its edge is a
        history of stamped samples, ``transform`` at ``stamp`` the first (a stack of
        transforms with an array of stamps gives many; no ``transform`` and no ``stamp``,
        none yet). ``interpolation`` is ``"linear"`` (default), ``"sclerp"`` or ``"step"``.

        ``covariance`` (6×6, see ``UncertainPose`` for its convention) is the uncertainty of
        the edge; a joint frame's is its origin's. With ``stamp`` it is the samples' (one 6×6
        for all, or ``(N, 6, 6)``, one per sample; see ``pose`` for how they are interpolated).

        Raises
        ------
        DuplicateFrameError
            ``name`` exists already.
        UnknownFrameError
            ``parent`` does not exist.
        """
        _check_name(name)
        if name in self._index:
            raise DuplicateFrameError(name)
        metadata = _clean_metadata(metadata, name)
        pid = _ROOT if parent is None else self._id(parent)
        cov = written_covariance(pid == _ROOT, name, covariance, stamp)
        dynamic = stamp is not None or interpolation is not None
        if joint is not None:
            joint = self._checked_joint(name, joint, None, pid, dynamic)
        if dynamic:
            history = self._new_history(name, pid, interpolation)
            if stamp is not None:
                first = Transform.identity() if transform is None else transform
                stamps, dqs = self._samples(name, first, stamp)
                covs = per_sample(name, cov, stamps.size)
                history.insert(stamps, dqs, self.history, name)
            elif transform is not None:
                raise FrameTreeError(f"frame {name!r}: a dynamic frame's transform needs its time; "
                                     "give stamp=t")
            dq = _IDENTITY if history.latest() is None else history.latest().copy()
        else:
            dq = _single(transform, name)
        if pid == _ROOT and not _is_identity(dq):
            raise FrameTreeError(f"frame {name!r}: a root (no parent) has no pose; give it a parent")
        i = self._slot()
        version = self._bump()
        self._names[i] = name
        self._index[name] = i
        self._parent[i] = pid
        self._depth[i] = 0 if pid == _ROOT else self._depth[pid] + 1
        self._root[i] = i if pid == _ROOT else self._root[pid]
        self._stamp[i] = version
        self._local[i] = dq
        if dynamic:
            self._dynamic[i] = history
        if cov is not None and stamp is not None:
            self._covariances.put_samples(i, stamps, covs, history)
        elif cov is not None:
            self._covariances.edge[i] = cov
        if joint is not None:
            self._store_joint(i, joint, dq)
        self._set_anchor(i)
        self._removed.pop(name, None)
        self._graph.add_node(name, metadata)
        if parent is not None:
            self._graph.add_edge(parent, name)
        self._levels = None

    @classmethod
    def from_frames(cls, names: Sequence[str], parents: Sequence[str | None],
                    transforms: Transform | Sequence[Transform | None] | None = None, *,
                    metadata: Sequence[Mapping[str, Any] | None] | None = None,
                    length_unit: str = "m") -> FrameTree:
        """Build a tree from parallel lists in one go, in any order (parents may come later).

        ``transforms`` is a stack of ``len(names)`` transforms, a list of
        transforms (``None`` for identity), or ``None`` for all identities. Roots have
        parent ``None``. Costs O(N) and checks duplicates, unknown parents and cycles.
        """
        if not _plain_names(names):  # some name is wrong: say which
            for name in names:
                _check_name(name)
        return build.from_frames(cls, names, parents, transforms, metadata, length_unit)

    def set_transform(self, name: str, transform: Transform, *, stamp: Any = None, covariance: Any = None) -> None:
        """Replace the edge ``tf_parent_name``: where ``name`` sits in its parent.

        A joint frame's ``transform`` is its joint's origin (the edge is then
        ``transform * motion(position)``). A dynamic frame takes samples instead: ``transform`` at ``stamp`` seconds (or a
        stack at an array of stamps), in any order; a sample at a stamp already held
        replaces it. A stamp on a static frame, or none on a dynamic one, is refused.

        ``covariance`` (6×6, see ``UncertainPose``) is the new edge's uncertainty; without
        it an unstamped write leaves the edge exact. With ``stamp`` it is the samples' (one
        6×6 for all, or ``(N, 6, 6)``, one per sample, all NaN for a sample without one); a
        sample written without one has the edge's, if any (``sample_covariances`` reads them back).
        """
        i = self._id(name)
        cov = written_covariance(self._parent[i] == _ROOT, name, covariance, stamp)
        history = self._dynamic.get(i)
        if i in self._joints and history is not None:  # a moving joint: its origin does not move
            if stamp is not None:
                raise FrameTreeError(f"frame {name!r} is a moving joint: its transform is the joint's origin, "
                                     "which holds at every time; stamp its positions with "
                                     "tree.set_joint_positions({...}, stamp=t)")
            history = None
        if (stamp is None) != (history is None):
            raise FrameTreeError(
                f"frame {name!r} is static: a stamped sample needs a dynamic frame; make it one on purpose "
                f"with tree.make_dynamic({name!r})" if history is None else
                f"frame {name!r} is dynamic: give the sample's time with stamp=t, or make it static on "
                f"purpose with tree.make_static({name!r})")
        if history is not None:
            stamps, dqs = self._samples(name, transform, stamp)
            covs = per_sample(name, cov, stamps.size)
            self._clear_if_jumped(i, stamps)
            history.insert(stamps, dqs, self.history, name)
            self._covariances.put_samples(i, stamps, covs, history)
            self._local[i] = history.latest()
            self._stamp[i] = self._bump()
            return
        dq = _single(transform, name)
        if self._parent[i] == _ROOT and not _is_identity(dq):
            raise FrameTreeError(f"frame {name!r}: a root (no parent) has no pose; give it a parent")
        if i in self._joints:
            self._set_joint_origin(i, dq)
        else:
            self._local[i] = dq
        self._covariances.edge.pop(i, None)
        if cov is not None:
            self._covariances.edge[i] = cov
        self._stamp[i] = self._bump()

    def set_metadata(self, name: str, metadata: Mapping[str, Any] | None) -> None:
        """Replace ``name``'s free-form metadata."""
        i = self._id(name)
        metadata = _clean_metadata(metadata, name)
        self._graph.set_metadata(name, metadata)
        self._stamp[i] = self._bump()

    def reparent(self, name: str, new_parent: str | None, *, keep: str = "pose") -> None:
        """Move ``name`` (and its subtree) under ``new_parent``.

        ``keep="pose"`` (default) keeps the frame where it is: its new edge is its pose
        in ``new_parent`` (both must hang from the same root). ``keep="transform"``
        keeps the edge's numbers instead. With ``new_parent=None`` the frame becomes
        the root of a tree of its own, which drops its relation to the old tree.

        Raises
        ------
        CycleError
            ``new_parent`` is ``name`` or one of its descendants.
        NoPathError
            ``keep="pose"`` across roots.
        """
        if keep not in ("pose", "transform"):
            raise FrameTreeError(f"reparent: keep expected 'pose' or 'transform', got {keep!r}")
        i = self._id(name)
        old = self._parent[i]
        if i in self._dynamic and (new_parent is None or keep == "pose"):
            raise FrameTreeError(
                f"frame {name!r} is dynamic: a root cannot move, and its samples are poses in its parent; "
                "reparent it under a frame with keep='transform' to keep them as they are, or make it "
                f"static first with tree.make_static({name!r})")
        if new_parent is None:
            if old == _ROOT:
                return
            if i in self._joints:
                raise FrameTreeError(f"frame {name!r} has a joint: a root cannot; remove it first with "
                                     f"tree.set_joint({name!r}, None)")
            new_dq = _IDENTITY
        else:
            p = self._id(new_parent)
            j = p
            while j != _ROOT:
                if j == i:
                    raise CycleError(name, new_parent)
                j = self._parent[j]
            if keep == "pose":
                new_dq = self.pose(name, relative_to=new_parent)._dq
            elif old == _ROOT:
                new_dq = _IDENTITY
            else:
                new_dq = self._local[i].copy()
        if keep == "pose" or new_parent is None or old == _ROOT:  # a new edge: the old one's covariance is not its
            self._covariances.edge.pop(i, None)
        if old != _ROOT:
            self._graph.remove_edge(self._names[old], name)
        if new_parent is not None:
            self._graph.add_edge(new_parent, name)
        pid = _ROOT if new_parent is None else self._index[new_parent]
        self._parent[i] = pid
        self._local[i] = new_dq
        if i in self._joints:  # the whole edge is kept: the joint's origin makes up the difference
            self._joints.reorigin(i, new_dq)
            self._set_joint_origin(i, self._joints.origin[i])
        self._stamp[i] = self._bump()
        depth = 0 if pid == _ROOT else self._depth[pid] + 1
        root = i if pid == _ROOT else self._root[pid]
        stack = [(i, depth)]
        while stack:  # depths and roots of the moved subtree
            k, d = stack.pop()
            self._depth[k] = d
            self._root[k] = root
            self._set_anchor(k)
            stack.extend((self._index[c], d + 1) for c in self._graph.successors(self._names[k]))
        self._levels = None

    def remove_frame(self, name: str, *, children: str = "refuse") -> None:
        """Remove ``name``.

        Parameters
        ----------
        children : {"refuse", "delete", "reparent"}
            What to do with its children: refuse (``FrameHasChildrenError``), delete the
            whole subtree, or hand them to ``name``'s parent keeping their poses (they
            become roots if ``name`` was one).
        """
        if children not in ("refuse", "delete", "reparent"):
            raise FrameTreeError(
                f"remove_frame: children expected 'refuse', 'delete' or 'reparent', got {children!r}")
        i = self._id(name)
        kids = list(self._graph.successors(name))
        if kids and children == "refuse":
            raise FrameHasChildrenError(name, kids)
        parent_name = self._names[self._parent[i]] if self._parent[i] != _ROOT else None
        if children == "reparent":
            for kid in kids:
                self.reparent(kid, parent_name)
            doomed = [name]
        else:
            doomed = [name, *self._graph.descendants(name)]
        version = self._bump()
        for frame in doomed:
            k = self._index.pop(frame)
            self._names[k] = None
            self._parent[k] = _DEAD
            self._depth[k] = -1
            self._free.append(k)
            self._dynamic.pop(k, None)
            self._joints.drop(k)
            self._covariances.drop(k)
            self._removed.pop(frame, None)  # keep the record in version order
            self._removed[frame] = version
        self._graph.remove_subtree(name, parent_name, doomed[1:])
        self._levels = None

    def copy(self) -> FrameTree:
        """An independent copy (frames, transforms, metadata and version)."""
        other = object.__new__(FrameTree)
        other.__dict__.update(self.__dict__)
        other._graph = self._graph.copy()
        other._index = dict(self._index)
        other._names = list(self._names)
        for name in ("_parent", "_depth", "_root", "_anchor", "_stamp", "_wstamp"):
            setattr(other, name, array("q", getattr(self, name)))
        other._dynamic = {k: history.copy() for k, history in self._dynamic.items()}
        other._joints = self._joints.copy()
        other._covariances = self._covariances.copy()
        other._local = self._local.copy()
        other._world = self._world.copy()
        other._free = list(self._free)
        other._removed = dict(self._removed)
        other._paths = {}
        return other

    # ------------------------------------------------------------------ structure
    def __len__(self) -> int:
        return len(self._index)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __iter__(self) -> Iterator[str]:
        """Frame names in the order they were added."""
        return iter(list(self._index))

    def __repr__(self) -> str:
        return f"FrameTree(<{len(self)} frames, {len(self.roots())} root(s)>)"

    def parent(self, name: str) -> str | None:
        """``name``'s parent, ``None`` for a root."""
        p = self._parent[self._id(name)]
        return None if p == _ROOT else self._names[p]

    def children(self, name: str) -> list[str]:
        """``name``'s children, in the order they were attached."""
        self._id(name)
        return list(self._graph.successors(name))

    def roots(self) -> list[str]:
        """Frames without a parent."""
        return [n for n, i in self._index.items() if self._parent[i] == _ROOT]

    def transform(self, name: str) -> Transform:
        """The edge ``tf_parent_name`` (identity for a root; a dynamic frame's newest sample; a joint
        frame's origin times its motion, see ``joint_origin``)."""
        return Transform._wrap(self._local[self._id(name)].copy())

    def metadata(self, name: str) -> dict[str, Any]:
        """A copy of ``name``'s free-form metadata."""
        self._id(name)
        return copy.deepcopy(self._graph.metadata(name) or {})

    @property
    def graph(self) -> nx.DiGraph:
        """A read-only networkx view of the structure (edges parent → child), built on demand."""
        return self._graph.to_networkx(self._index)

    @property
    def version(self) -> int:
        """A counter that grows with every change to the tree."""
        return self._version

    def changed_since(self, version: int) -> tuple[set[str], set[str]]:
        """Frames added or changed, and frames removed, after ``version``.

        ``ValueError`` if removals after ``version`` were forgotten (``forget_removed``).
        """
        if version < self._forgotten:
            raise ValueError(f"expected a version of at least {self._forgotten} (removals before it were "
                             f"forgotten), got {version}")
        stamps = self._view(self._stamp)
        live = self._view(self._parent) != _DEAD
        changed = {self._names[i] for i in np.flatnonzero(live & (stamps > version))}
        removed = set()
        for name, when in reversed(self._removed.items()):  # newest first: stop at the first old one
            if when <= version:
                break
            removed.add(name)
        return changed, removed

    def forget_removed(self, through: int) -> None:
        """Stop recording the frames removed at or before version ``through`` (keeps the record small).

        ``changed_since`` then refuses versions before ``through``.
        """
        if through > self._forgotten:
            self._removed = {name: when for name, when in self._removed.items() if when > through}
            self._forgotten = through

    # ------------------------------------------------------------------ queries
    @overload
    def pose(self, frame: str, *, relative_to: str, at: Any = None, source_at: Any = None,
             fixed: str | None = None, covariance: Literal[False] = False) -> Transform: ...

    @overload
    def pose(self, frame: str, *, relative_to: str, at: Any = None, source_at: Any = None,
             fixed: str | None = None, covariance: Literal[True, "first", "fourth"]) -> UncertainPose: ...

    def pose(self, frame: str, *, relative_to: str, at: Any = None, source_at: Any = None,
             fixed: str | None = None, covariance: bool | str = False) -> Transform | UncertainPose:
        """``tf_ref_frame``: the pose of ``frame`` expressed in ``relative_to``.

        Its translation is where ``frame``'s origin is in ``relative_to``'s
        coordinates; ``pose(f, relative_to=f)`` is the identity.

        Parameters
        ----------
        at : float or array of float, optional
            The time, in seconds: every dynamic edge on the path is interpolated there
            (static edges hold at every time). An array of N times gives a stack of N
            poses. ``None`` means the latest time for which every dynamic edge on the
            path has data (tf2's latest common time); on a static path, the one pose.
        source_at, fixed : optional
            tf2's time travel: where ``frame`` was at ``source_at``, carried through
            frame ``fixed`` (taken as not moving) into ``relative_to`` at ``at``.
        covariance : {False, True, "first", "fourth"}
            With ``True`` (or ``"first"``) an ``UncertainPose``: the pose and its 6×6
            covariance (``(N, 6, 6)`` at N times), the edges' covariances (see
            ``add_frame``) compounded and inverted along the path, the edges taken as
            independent, to first order; ``"fourth"`` adds Barfoot & Furgale's fourth-order
            terms. Not with ``fixed``. Between two samples that carry covariances a moving
            edge's is their blend ``(1 − s) Σ₀ + s Σ₁`` (``s`` the fraction of the interval
            its pose is interpolated at; ``step``: the held sample's).

        Raises
        ------
        UnknownFrameError
            Either name is not in the tree.
        NoPathError
            They hang from different roots.
        ExtrapolationError
            A dynamic edge on the path has no data at the time asked for.
        """
        if covariance is not False:
            if fixed is not None or source_at is not None:
                raise FrameTreeError("covariance: not with tf2's time travel (fixed=, source_at=)")
            return self._uncertain_pose(frame, relative_to, at, covariance)
        try:  # the hot path: a few µs, so no helper calls when caches are fresh
            i, r = self._index[frame], self._index[relative_to]
        except (KeyError, TypeError):
            i, r = self._id(frame), self._id(relative_to)  # raises, naming the one missing
        if at is not None or source_at is not None or fixed is not None:
            return timed.pose(self, i, r, at, source_at, fixed)
        if i == r:
            return Transform.identity()
        if self._anchor[i] != self._anchor[r]:  # a dynamic edge on the path, or no path
            return timed.pose(self, i, r, None, None, None)
        fresh, version, world = self._wstamp, self._version, self._world
        tf_root_frame = world[i] if fresh[i] >= version else cache.world_of(self, i)
        tf_root_ref = world[r] if fresh[r] >= version else cache.world_of(self, r)
        return Transform._wrap(q.dqmul_conj_first(tf_root_ref, tf_root_frame))

    def can_transform(self, frame: str, *, relative_to: str, at: Any = None) -> check.TransformCheck:
        """Whether ``pose(frame, relative_to=..., at=...)`` can be answered now, and why not.

        Cheap (the checks of ``pose``, none of its arithmetic) and never raises for a
        missing frame, path or time: a ``TransformCheck``, true when ``pose`` would
        answer, else false with ``reason`` (the words of the error ``pose`` would raise),
        ``error`` (that error) and ``never`` (no update can help: the time is older than
        the ``history`` window keeps).
        """
        return check.can_transform(self, frame, relative_to, at)

    def path(self, frame: str, *, relative_to: str) -> list[str]:
        """The frames from ``relative_to`` to ``frame`` through their lowest common ancestor."""
        i, r = self._id(frame), self._id(relative_to)
        if self._root[i] != self._root[r]:
            raise NoPathError(frame, relative_to, (self._names[self._root[i]], self._names[self._root[r]]))
        c, below_i, below_r = sides(self, i, r)
        ids = [*below_r[::-1], c, *below_i]
        return [self._names[k] for k in ids]

    def poses(self, frames: Iterable[str] | None = None, *, relative_to: str,
              at: Any = None) -> Transform | list[Transform]:
        """``tf_ref_frame`` for many frames at once, as one stacked ``Transform``.

        ``frames=None`` means every frame, in the order of ``iter(tree)``. ``at`` is a
        time, as in ``pose``; ``None`` on paths with dynamic edges means the latest
        time all of them have data for. At an array of N times the answer is a list
        with one stack of N poses per frame (``out[k][j]`` is frame ``k`` at time
        ``j``, as ``pose(frames[k], relative_to=..., at=times)[j]``), computed
        together: each moving edge is interpolated once for all the frames.
        """
        return many.poses(self, frames, relative_to, at)

    def transform_points(self, points: Any, from_frame: str, to_frame: str, *, at: Any = None) -> np.ndarray:
        """Points written in ``from_frame`` ``(3,)`` or ``(N, 3)``, expressed in ``to_frame``.

        ``at`` as in ``pose``; with N times, one point maps to N, or N points pairwise.
        """
        return self.pose(from_frame, relative_to=to_frame, at=at).apply(points)
