"""rerun recordings (``.rrd``): every frame as rerun's named transform frame, and back.

Writing (``save_rrd``), through ``rerun-sdk``'s chunks (no viewer, no recording thread):

* each frame has one entity, ``/frames/NAME`` (the name escaped as one path part), living
  in its own named frame (``CoordinateFrame(NAME)``, drawn as axes ``axis_length`` metres
  long); its edge is ``Transform3D(translation, quaternion, parent_frame=PARENT,
  child_frame=NAME)``: rerun's named-frame model (0.26 and later), the tree's hierarchy
  whatever the entity paths. Each root is joined to rerun's own root frame ``tf#/`` by an
  identity transform, so a 3-D view of the whole recording shows every frame.
* each frame's geometry is static data on child entities of its own,
  ``/frames/NAME/geometry/visual/K`` and ``.../collision/K``, in its named frame: boxes,
  ellipsoids, cylinders and 3-D assets (mesh files), posed by their origins
  (``_rerun_geometry``), and frametree's whole description of it as ``AnyValues``
  ``frametree.geometry`` on the frame's entity, which ``load_rrd`` reads back;
* static frames are static data; moving frames and joints are on the timeline ``time``
  (a ``timestamp`` timeline when every stamp is after 2001, Unix-epoch seconds as robots
  stamp them; else a ``duration`` one, seconds from 0).
* rerun does not interpolate transforms between rows (a query takes the latest row at
  or before its time), so a frame interpolated linearly or by screw motion is written
  at ``rate`` rows a second between its samples, each row frametree's interpolated
  pose there, the samples themselves included; a ``"step"`` frame only at its samples
  (which is what rerun's latest-at shows). ``rate=None`` writes only the samples.
* rerun stores transforms as float32 (about 1e-7 relative). So that ``load_rrd`` gets
  the tree back exactly, each entity also holds frametree's own record as ``AnyValues``:
  ``frametree.tf`` (translation and rotation (x, y, z, w) in float64) at the samples
  only (with, for a joint turning more than a quarter turn, samples in between, as for
  glTF), ``frametree.interpolation`` for a moving frame, and ``frametree.root`` on a
  root's entity (and ``frametree.frames``, how many frames, on ``/frames``: an empty
  tree is an empty recording, not a file with none).

Translations are metres, converted from the tree's length unit (rerun has no unit of
its own; metres are what its URDF and ROS loaders write).

Reading (``read_rrd``, ``load_rrd``) takes every entity's ``Transform3D`` rows, static
and on one timeline (of timestamps or durations): a row's ``child_frame`` and
``parent_frame``, or, where a recording uses the entity-path hierarchy, the implicit
frames rerun gives it (``tf#/a/b`` for entity ``/a/b``, its parent ``tf#/a``). Its
pose is the translation and the ``quaternion``, ``rotation_axis_angle`` or ``mat3x3``
rotation; a scale other than 1 or a ``ChildFromParent`` relation is refused, naming
the entity. Where ``frametree.tf`` is there, its float64 samples are read instead; where
``frametree.geometry`` is, the frame gets that geometry and inertial (rerun's own shapes
are not read).

``rerun-sdk`` is the ``rerun`` install extra; without it these functions raise
``MissingExtraError`` naming ``pip install 'frametree[rerun]'``.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from typing import Any, NamedTuple

import numpy as np

from .._errors import FormatError, FrameTreeError, MissingExtraError, Problem
from .._graph import FrameTree
from .._interpolate import METHODS
from .._transform import Transform
from ._edges import metres_per_unit, pose_samples, scale_lengths
from ._json import Checker
from ._kinds import with_prefix
from ._rerun_geometry import GEOMETRY, described, geometry_chunks
from ._ros import Checked, TfSample, check_sample, nanoseconds, samples_of, tree_from_tf

__all__ = ["load_rrd", "read_rrd", "save_rrd", "rerun_sdk", "entity_of", "epoch_of", "sample_chunks", "frame_chunks",
           "tree_epoch", "tree_chunks"]

_NS = 1_000_000_000
_TIMELINE = "time"
_ROOT_FRAME = "tf#/"  # rerun's implicit frame of the entity path /
_EPOCH_FROM = 1e9  # seconds: stamps all after this (2001) go on a timestamp timeline
_TF, _METHOD, _IS_ROOT = "frametree.tf", "frametree.interpolation", "frametree.root"
_FRAMES = "frametree.frames"  # on the entity /frames: how many frames the tree had (an empty tree is a recording)
_T3 = "Transform3D:"
_AUTOMATIC = ("log_time", "log_tick")  # the timelines rerun's logging adds to every row: chosen only if alone


def rerun_sdk(what: str) -> Any:
    """The ``rerun`` module (with ``rerun.chunk``), or ``MissingExtraError`` naming the ``rerun`` extra for ``what``."""
    try:
        import rerun
        import rerun.chunk
    except ImportError:
        raise MissingExtraError("rerun-sdk", what, extra="rerun") from None
    return rerun


# --------------------------------------------------------------------------- writing
def _times(tree: FrameTree, name: str, stamps: np.ndarray, rate: float | None) -> np.ndarray:
    """The times of ``name``'s viewer rows: its samples ``stamps`` and, unless it steps, ``rate`` a second between."""
    if rate is None or tree.interpolation(name) == "step" or len(stamps) < 2:
        return stamps
    steps = np.maximum(np.ceil(np.diff(stamps) * rate), 1).astype(np.int64)
    return np.concatenate([np.linspace(a, b, k, endpoint=False)
                           for a, b, k in zip(stamps[:-1].tolist(), stamps[1:].tolist(), steps.tolist())]
                          + [stamps[-1:]])


def _columns(tf: Transform, metres: float) -> tuple[np.ndarray, np.ndarray]:
    """Translations in metres ``(N, 3)`` and rotations ``(x, y, z, w)`` ``(N, 4)`` of the stack ``tf``."""
    return (np.atleast_2d(scale_lengths(tf.translation, metres)),
            np.atleast_2d(tf.as_quaternion(order="xyzw")))


def _index(rr: Any, stamps: np.ndarray, epoch: bool) -> Any:
    ns = np.array([nanoseconds(t) for t in stamps.tolist()], dtype=np.int64)
    if epoch:
        return rr.TimeColumn(_TIMELINE, timestamp=ns.astype("datetime64[ns]"))
    return rr.TimeColumn(_TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _static(rr: Any, name: str, parent: str, translation: Any, rotation: Any, axis_length: float,
            **extra: Any) -> Any:
    columns = [*rr.Transform3D.columns(translation=translation, quaternion=rotation, child_frame=[name],
                                       parent_frame=[parent]),
               *rr.CoordinateFrame.columns(frame=[name]), *rr.TransformAxes3D.columns(axis_length=[axis_length])]
    if extra:
        columns += rr.AnyValues.columns(**extra)
    return columns


def entity_of(rr: Any, name: str) -> str:
    """The entity of frame ``name``: ``/frames/NAME``, the name escaped as one path part."""
    return "/frames/" + str(rr.escape_entity_path_part(name))


def epoch_of(stamps: Iterable[float]) -> bool:
    """Whether times ``stamps`` go on a timestamp timeline (all after 2001), not a duration one."""
    return all(t >= _EPOCH_FROM for t in stamps)


def _record(rr: Any, entity: str, stamps: np.ndarray, tf: Transform, metres: float, epoch: bool) -> Any:
    """frametree's float64 record of the poses ``tf`` at ``stamps``."""
    t, q = _columns(tf, metres)
    return rr.chunk.Chunk.from_columns(entity, [_index(rr, stamps, epoch)], rr.AnyValues.columns(
        **{_TF: list(np.concatenate([t, q], axis=1))}))


def _transforms(rr: Any, entity: str, name: str, parent: str, stamps: np.ndarray, tf: Transform, metres: float,
                epoch: bool) -> Any:
    """The transform rows of frame ``name`` in ``parent``: the poses ``tf`` at ``stamps``."""
    t, q = _columns(tf, metres)
    return rr.chunk.Chunk.from_columns(entity, [_index(rr, stamps, epoch)], rr.Transform3D.columns(
        translation=t, quaternion=q, child_frame=[name] * len(stamps), parent_frame=[parent] * len(stamps)))


def sample_chunks(rr: Any, entity: str, name: str, parent: str, stamps: np.ndarray, tf: Transform, metres: float,
                  epoch: bool) -> list[Any]:
    """Frame ``name``'s samples ``tf`` at ``stamps`` on the timeline: frametree's record and the transform rows."""
    return [_record(rr, entity, stamps, tf, metres, epoch),
            _transforms(rr, entity, name, parent, stamps, tf, metres, epoch)]


def frame_chunks(rr: Any, tree: FrameTree, name: str, *, epoch: bool, rate: float | None, axis_length: float,
                 metres: float, mesh_base: str | os.PathLike[str] | None = None,
                 package_dirs: Sequence[str | os.PathLike[str]] = (), geometry: bool = True) -> tuple[list[Any], int]:
    """Frame ``name`` of ``tree`` as chunks, its geometry's among them unless ``geometry`` is false
    (``_rerun_geometry``, mesh files relative to ``mesh_base``, ``package://`` in ``package_dirs``), and
    how many transform rows they hold (see the module's docstring).

    A moving frame with no samples yet (a live frame just declared) has only its frame, axes and geometry.
    """
    chunks, rows = _edge_chunks(rr, tree, name, epoch, rate, axis_length, metres)
    if geometry:
        chunks += geometry_chunks(rr, entity_of(rr, name), tree, name, metres, mesh_base, package_dirs)
    return chunks, rows


def _edge_chunks(rr: Any, tree: FrameTree, name: str, epoch: bool, rate: float | None, axis_length: float,
                 metres: float) -> tuple[list[Any], int]:
    """Frame ``name``'s chunks but its geometry's, and how many transform rows they hold."""
    entity, parent = entity_of(rr, name), tree.parent(name)
    if parent is None:
        return [rr.chunk.Chunk.from_columns(entity, [], _static(
            rr, name, _ROOT_FRAME, [[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0, 1.0]], axis_length, **{_IS_ROOT: [True]}))], 0
    if not tree.is_dynamic(name):
        t, q = _columns(tree.transform(name), metres)
        return [rr.chunk.Chunk.from_columns(entity, [], _static(
            rr, name, parent, t, q, axis_length, **{_TF: [np.concatenate([t[0], q[0]])]}))], 1
    chunks = [rr.chunk.Chunk.from_columns(entity, [], [
        *rr.CoordinateFrame.columns(frame=[name]), *rr.TransformAxes3D.columns(axis_length=[axis_length]),
        *rr.AnyValues.columns(**{_METHOD: [tree.interpolation(name)]})])]
    if not tree.samples(name)[0].size:
        return chunks, 0
    stamps, samples = pose_samples(tree, name)
    times = _times(tree, name, stamps, rate)
    poses = samples if times is stamps else tree.pose(name, relative_to=parent, at=times)
    return chunks + [_record(rr, entity, stamps, samples, metres, epoch),
                     _transforms(rr, entity, name, parent, times, poses, metres, epoch)], len(times)


def tree_epoch(tree: FrameTree) -> bool | None:
    """Whether ``tree``'s moving frames go on a timestamp timeline (``epoch_of`` their first samples);
    ``None``: no moving frame holds a sample."""
    firsts = [tree.samples(name)[0][0] for name in tree if tree.is_dynamic(name) and tree.samples(name)[0].size]
    return epoch_of(firsts) if firsts else None


def tree_chunks(rr: Any, tree: FrameTree, *, epoch: bool, rate: float | None, axis_length: float,
                mesh_base: str | os.PathLike[str] | None = None,
                package_dirs: Sequence[str | os.PathLike[str]] = ()) -> tuple[list[Any], int]:
    """Every frame of ``tree`` as chunks (``frame_chunks``, geometry included), with how many frames it
    has on ``/frames``, and how many transform rows they hold."""
    metres = metres_per_unit(tree, "rerun")
    chunks, rows = [rr.chunk.Chunk.from_columns("/frames", [], rr.AnyValues.columns(**{_FRAMES: [len(tree)]}))], 0
    for name in tree:
        more, n = frame_chunks(rr, tree, name, epoch=epoch, rate=rate, axis_length=axis_length, metres=metres,
                               mesh_base=mesh_base, package_dirs=package_dirs)
        chunks += more
        rows += n
    return chunks, rows


def save_rrd(tree: FrameTree, path: str | os.PathLike[str], *, rate: float | None = 30.0,
             axis_length: float = 0.1, recording_id: str = "frametree",
             mesh_base: str | os.PathLike[str] | None = None,
             package_dirs: Sequence[str | os.PathLike[str]] = ()) -> int:
    """Write ``tree`` to ``path`` as a rerun recording; return how many transform rows it holds.

    As the module's docstring says: every frame a named transform frame, static frames
    static, moving frames and joints on the timeline ``time``, at their samples and
    ``rate`` rows a second between (``None``: the samples only), drawn as axes
    ``axis_length`` metres long; each frame's geometry as rerun's boxes, ellipsoids,
    cylinders and 3-D assets (``_rerun_geometry``), its mesh files read relative to
    ``mesh_base`` (the folder of the scene file; default: the working directory),
    ``package://`` ones in ``package_dirs``. A mesh file not found is a
    ``GeometryWarning``, left out. The file is written to a temporary file beside
    ``path`` and moved there when whole.

    Raises
    ------
    MissingExtraError
        ``rerun-sdk`` is not installed.
    FrameTreeError
        A length unit that does not convert to metres, a ``rate`` that is not a
        number > 0, or a moving frame with no samples.
    """
    if rate is not None and not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise FrameTreeError(f"rate: expected rows a second > 0 or None, got {rate!r}")
    rr = rerun_sdk("writing rerun recordings")
    metres_per_unit(tree, "rerun")
    for name in tree:
        if tree.is_dynamic(name) and not tree.samples(name)[0].size:
            raise FrameTreeError(f"frame {name!r}: a moving frame with no samples has no pose to write")
    chunks, rows = tree_chunks(rr, tree, epoch=tree_epoch(tree) is not False, rate=rate, axis_length=axis_length,
                               mesh_base=mesh_base, package_dirs=package_dirs)
    _write(rr, chunks, os.fspath(path), recording_id)
    return rows


def _write(rr: Any, chunks: list[Any], file: str, recording_id: str) -> None:
    """The chunks as an ``.rrd`` file at ``file``, whole or not at all."""
    folder = os.path.dirname(os.path.abspath(file))
    fd, temporary = tempfile.mkstemp(dir=folder, prefix=".frametree-", suffix=".rrd")
    os.close(fd)
    try:
        rr.chunk.ChunkStore.from_chunks(chunks).write_rrd(temporary, application_id="frametree",
                                                          recording_id=recording_id)
        os.replace(temporary, file)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)


# --------------------------------------------------------------------------- reading
def read_rrd(path: str | os.PathLike[str], *, timeline: str | None = None) -> Iterator[TfSample]:
    """Every transform in the rerun recording at ``path``, entity by entity, static ones first.

    Each is a ``TfSample`` at its row's time on ``timeline`` (default: the one timeline
    the transforms are on besides rerun's own ``log_time`` and ``log_tick``, ``time`` if
    there are several), ``static`` for static rows.

    Raises
    ------
    MissingExtraError
        ``rerun-sdk`` is not installed.
    FormatError
        Not a recording, no transforms in it, transforms on several timelines and none
        named ``time`` (or not on ``timeline``), a sequence timeline (not a time), or a
        transform frametree cannot hold (a scale, an inverted relation, a zero
        quaternion), named by its entity and time.
    """
    return iter(_recording(path, timeline).samples)


def _recording(path: str | os.PathLike[str], timeline: str | None) -> _Recording:
    """``_read`` of the recording at ``path``, its chunks read by rerun's own reader."""
    rr = rerun_sdk("reading rerun recordings")
    file = os.fspath(path)
    if not os.path.isfile(file):
        raise FormatError(f"{file}: no such file")
    try:
        batches = [chunk.to_record_batch() for chunk in rr.chunk.RrdReader(file).stream()]
    except (ValueError, OSError, RuntimeError) as exc:
        raise FormatError(Problem(f"expected a readable rerun recording, got {type(exc).__name__}: {exc}",
                                  file=file)) from None
    return _read(batches, file, timeline)


def _entity(batch: Any) -> str:
    return str(batch.schema.metadata.get(b"rerun:entity_path", b"/").decode())


def _timeline_of(batches: list[Any], file: str, timeline: str | None) -> str | None:
    """The timeline whose transform rows are read (``None``: there are only static ones)."""
    names = sorted({field.name for batch in batches for field in batch.schema
                    if (field.metadata or {}).get(b"rerun:kind") == b"index"
                    and any(n.startswith((_T3, _TF)) for n in batch.schema.names)})
    if timeline is not None:
        if names and timeline not in names:
            raise FormatError(Problem(f"timeline {timeline!r}: expected one of {', '.join(names)}", file=file))
        return timeline if names else None
    own = [name for name in names if name not in _AUTOMATIC] or names
    if len(own) > 1 and _TIMELINE not in own:
        raise FormatError(Problem(f"expected transforms on one timeline, got them on {', '.join(own)}: say "
                                  "which (--timeline NAME, timeline=NAME)", file=file))
    return (_TIMELINE if _TIMELINE in own else own[0]) if own else None


def _stamps(batch: Any, timeline: str, entity: str, file: str) -> list[int | None]:
    import pyarrow as pa

    column = batch.column(timeline)
    if not (pa.types.is_timestamp(column.type) or pa.types.is_duration(column.type)):
        raise FormatError(Problem(f"entity {entity}: timeline {timeline!r}: expected timestamps or durations "
                                  f"(a time), got {column.type} (a sequence has no seconds)", file=file))
    unit = {"s": _NS, "ms": 1_000_000, "us": 1000, "ns": 1}[column.type.unit]
    return [None if v is None else v * unit for v in column.cast(pa.int64()).to_pylist()]


def _value(batch: Any, name: str, whole: bool = False) -> list[Any]:
    """Column ``name`` of ``batch``: each row's first value (``whole``: all its values), ``None`` for none
    (every row, without the column)."""
    if name not in batch.schema.names:
        return [None] * batch.num_rows
    return [(row if whole else row[0]) if row else None for row in batch.column(name).to_pylist()]


def _rotation(quaternion: Any, axis_angle: Any, mat3x3: Any) -> list[float] | None:
    """A row's rotation as (x, y, z, w), from whichever rerun component holds it (identity for none)."""
    if quaternion is not None:
        return [float(v) for v in quaternion]
    if axis_angle is not None:  # rerun stores the angle in radians
        axis, radians = np.asarray(axis_angle["axis"], dtype=float), float(axis_angle["angle"])
        norm = float(np.linalg.norm(axis))
        if norm == 0:
            return None
        return [*(math.sin(radians / 2) * axis / norm).tolist(), math.cos(radians / 2)]
    if mat3x3 is not None:
        matrix = np.asarray(mat3x3, dtype=float).reshape(3, 3).T  # rerun's column-major
        return [float(v) for v in Transform.from_rotation_matrix(matrix).as_quaternion(order="xyzw")]
    return [0.0, 0.0, 0.0, 1.0]


def _rows(batch: Any, entity: str, stamps: list[int | None], static: bool, c: Checker) -> list[Checked]:
    """The transforms of one chunk's ``Transform3D`` rows."""
    parts = [_value(batch, _T3 + n) for n in ("translation", "quaternion", "rotation_axis_angle", "mat3x3",
                                             "child_frame", "parent_frame", "scale", "relation")]
    implicit = _implicit(entity)
    out = []
    for stamp, (t, q, axis_angle, m, child, parent, scale, relation) in zip(stamps, zip(*parts)):
        if stamp is None or all(v is None for v in (t, q, axis_angle, m, child, parent, scale, relation)):
            continue  # another archetype's row, or not on this timeline
        place = f"entity {entity} at {stamp} ns"
        if scale is not None and not np.allclose(scale, 1.0, rtol=0, atol=1e-6):
            c.add(place, f"expected a rigid transform (scale 1), got scale {list(scale)}")
        elif relation == 2:
            c.add(place, "expected a ParentFromChild transform, got ChildFromParent")
        else:
            sample = check_sample(c, place, stamp, parent or implicit[1], child or implicit[0],
                                  [0.0, 0.0, 0.0] if t is None else list(t), _rotation(q, axis_angle, m), static)
            if sample is not None:
                out.append(sample)
    return out


def _implicit(entity: str) -> tuple[str, str]:
    """Rerun's implicit frames of ``entity`` and of its parent entity: ``tf#/a/b`` and ``tf#/a``."""
    path = "/" + entity.strip("/")
    return "tf#" + path, "tf#" + (path.rsplit("/", 1)[0] or "/")


class _Entity:
    """What one entity holds: its transform rows, frametree's float64 record, its interpolation, a root mark."""

    def __init__(self) -> None:
        self.rows: list[Checked] = []
        self.exact: list[tuple[int, list[float], bool]] = []
        self.method: str | None = None
        self.root = False
        self.geometry: str | None = None  # frametree's description of its geometry

    def samples(self, entity: str, c: Checker) -> list[Checked]:
        """Its transforms, static ones first: frametree's record with the rows' frames where it is there."""
        if self.exact and self.rows:
            parent, child = self.rows[0].parent, self.rows[0].child
            found = [check_sample(c, f"entity {entity} at {stamp} ns: {_TF}", stamp, parent, child, v[:3], v[3:],
                                  static) for stamp, v, static in self.exact]
            return sorted((s for s in found if s is not None), key=lambda s: (not s.static, s.stamp_ns))
        return sorted(self.rows, key=lambda s: (not s.static, s.stamp_ns))


class _Recording(NamedTuple):
    """What a recording holds: its transforms, the interpolation frametree recorded for its moving
    frames, the roots frametree marked (a root with no children has no transform of its own), and
    the frames' geometry frametree recorded (by frame: its entity and description)."""

    samples: list[TfSample]
    methods: dict[str, str]
    roots: list[str]
    geometry: dict[str, tuple[str, str]]


def _read(batches: list[Any], file: str, timeline: str | None) -> _Recording:
    """The ``_Recording`` of a recording's chunks."""
    chosen = _timeline_of(batches, file, timeline)
    c = Checker(file)
    entities: dict[str, _Entity] = {}
    ours = False  # frametree wrote it
    for batch in batches:
        entity = _entity(batch)
        ours |= _FRAMES in batch.schema.names
        held = entities.setdefault(entity, _Entity())
        held.root |= any(bool(v) for v in _value(batch, _IS_ROOT))
        held.method = next((v for v in _value(batch, _METHOD) if v is not None), held.method)
        held.geometry = next((v for v in _value(batch, GEOMETRY) if v is not None), held.geometry)
        indexed = [f.name for f in batch.schema if (f.metadata or {}).get(b"rerun:kind") == b"index"]
        if indexed and chosen not in indexed:
            continue
        stamps: list[int | None] = [0] * batch.num_rows
        if chosen is not None and indexed:
            stamps = _stamps(batch, chosen, entity, file)
        held.rows += _rows(batch, entity, stamps, not indexed, c)
        held.exact += [(stamp, v, not indexed) for stamp, v in zip(stamps, _value(batch, _TF, whole=True))
                       if v is not None and stamp is not None]
    checked = [s for entity, held in entities.items() if not held.root for s in held.samples(entity, c)]
    c.raise_if_any()
    roots = [held.rows[0].child for held in entities.values() if held.root and held.rows]
    if not checked and not roots and not ours:
        raise FormatError(Problem("expected Transform3D rows, got none", file=file))
    methods = {held.rows[0].child: held.method for held in entities.values()
               if held.rows and held.method is not None and held.method in METHODS}
    geometry = {held.rows[0].child: (entity, held.geometry) for entity, held in entities.items()
                if held.rows and held.geometry is not None}
    return _Recording(samples_of(checked, file), methods, roots, geometry)


def load_rrd(path: str | os.PathLike[str], *, timeline: str | None = None, latest_only: bool = False,
             prefix: str = "") -> FrameTree:
    """A tree of the transforms in a rerun recording (see ``read_rrd`` and ``tree_from_tf``).

    A frame with rows at several times moves, holding every one (``"linear"``, or the
    interpolation frametree recorded); static rows make static frames. A frame frametree
    wrote gets its geometry and inertial back (lengths in metres, mesh files as written).
    ``latest_only=True`` keeps only the last transform of each edge. ``prefix`` goes before
    every frame name.
    """
    def tree() -> FrameTree:
        recording = _recording(path, timeline)
        found = tree_from_tf(recording.samples, source=os.fspath(path), latest_only=latest_only,
                             interpolation=recording.methods)
        for root in recording.roots:
            if root not in found:  # a frame alone: no edge names it
                found.add_frame(root)
        for frame, (entity, value) in recording.geometry.items():
            if frame in found:
                geometry, inertial = described(value, entity, os.fspath(path))
                found.set_geometry(frame, geometry)
                found.set_inertial(frame, inertial)
        return found

    return with_prefix(tree, prefix)
