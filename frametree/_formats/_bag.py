"""``/tf`` and ``/tf_static`` from ROS 1 and ROS 2 bags, read with ``rosbags`` (no ROS needed).

``rosbags`` is the ``formats`` install extra; without it these functions raise
``MissingExtraError`` naming ``pip install 'frametree[formats]'``. A ROS 1 bag is a
``.bag`` file; a ROS 2 bag is its folder (with ``metadata.yaml``) or one ``.db3`` or
``.mcap`` storage file. Bags without message definitions are read with ROS 2 Humble's
(``tf2_msgs/msg/TFMessage`` is the same in every distribution).
"""

from __future__ import annotations

import os
import sqlite3
import struct
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import FormatError, MissingExtraError, Problem, TransformError
from .._graph import FrameTree
from .._names import name_problem
from .._transform import Transform
from ._edges import from_xyzw
from ._json import Checker
from ._kinds import with_prefix
from ._ros import NS, QUATERNION_TOL, Checked, TfColumns, TfSample, check_sample, samples_of, tree_from_columns, tree_from_tf

__all__ = ["checked_message", "load_rosbag", "read_rosbag", "ros2_typestore"]

_TF_TYPE = "tf2_msgs/msg/TFMessage"
_TF_TOPICS = ("/tf", "/tf_static")
_BATCH = 4096  # samples whose transforms are made in one call


def _rosbags(what: str = "reading ROS bags",
             extra: str = "formats") -> tuple[Any, Any, tuple[type[BaseException], ...]]:
    """``AnyReader``, the default typestore and the errors a broken bag raises (``what`` needs
    ``rosbags`` and ``extra`` installs it, for the error when it is missing)."""
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.rosbag1 import ReaderError as ReaderError1
        from rosbags.rosbag2 import ReaderError as ReaderError2
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingExtraError("rosbags", what, extra=extra) from None
    errors = (AnyReaderError, ReaderError1, ReaderError2, sqlite3.Error, struct.error, UnicodeDecodeError)
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE), errors


def ros2_typestore(what: str, extra: str) -> Any:
    """ROS 2 Humble's typestore (``deserialize_cdr``), for messages read without a bag reader."""
    return _rosbags(what, extra)[1]


def read_rosbag(path: str | os.PathLike[str], *, topics: Sequence[str] = _TF_TOPICS) -> Iterator[TfSample]:
    """Every transform on ``topics`` in the bag at ``path``, in the bag's (log-time) order.

    Each is a ``TfSample(stamp_ns, parent, child, transform, static)``: the header stamp in
    nanoseconds, ``static`` when its topic ends in ``tf_static``.

    Raises
    ------
    MissingExtraError
        ``rosbags`` is not installed.
    FormatError
        Not a bag, none of ``topics`` in it, a topic of another message type, or a
        transform that is not one (a zero quaternion, an empty frame id).
    """
    return _read(*_opened(path), topics)


def _opened(path: str | os.PathLike[str]) -> tuple[Any, Any, tuple[type[BaseException], ...], str]:
    reader_class, typestore, errors = _rosbags()
    file = os.fspath(path)
    if not os.path.exists(file):
        raise FormatError(f"{file}: no such file or folder")
    return reader_class, typestore, errors, file


def _messages(reader: Any, file: str, topics: Sequence[str]) -> Iterator[tuple[Any, str, bool]]:
    """Each TFMessage on ``topics``: the message, where it is (topic and log time), whether static."""
    connections = [conn for conn in reader.connections if conn.topic in topics]
    if not connections:
        found = sorted({conn.topic for conn in reader.connections})
        raise FormatError(Problem(f"expected a topic {' or '.join(topics)}, got "
                                  + (", ".join(found) if found else "no topics"), file=file))
    for conn in connections:
        if conn.msgtype != _TF_TYPE:
            raise FormatError(Problem(f"topic {conn.topic}: expected {_TF_TYPE}, got {conn.msgtype}", file=file))
    for conn, log_ns, raw in reader.messages(connections=connections):
        yield reader.deserialize(raw, conn.msgtype), f"{conn.topic} at {log_ns} ns", conn.topic.endswith("tf_static")


def _read(reader_class: Any, typestore: Any, errors: tuple[type[BaseException], ...], file: str,
          topics: Sequence[str]) -> Iterator[TfSample]:
    try:
        with reader_class([Path(file)], default_typestore=typestore) as reader:
            batch: list[Checked] = []
            for msg, where, _ in _messages(reader, file, topics):
                batch += checked_message(msg, where, file)
                if len(batch) >= _BATCH:
                    yield from samples_of(batch, file)
                    batch = []
            yield from samples_of(batch, file)
    except errors as exc:
        raise FormatError(Problem(f"expected a readable ROS bag, got {type(exc).__name__}: {exc}", file=file)) from None


class _HandOver(Exception):
    """The quick reading met a transform it does not take as the careful one would: read carefully."""


def _columns(reader_class: Any, typestore: Any, errors: tuple[type[BaseException], ...], file: str,
             topics: Sequence[str]) -> TfColumns:
    """The bag's transforms as columns, read quickly: each field taken as it comes, the checks
    of ``checked_message`` made on whole batches. Raises ``_HandOver`` for anything they refuse (the
    careful reading then says what, where)."""
    ids: dict[str, int] = {}  # each frame id as written, in the order first seen
    stamps: list[int] = []
    raw_parent: list[int] = []
    raw_child: list[int] = []
    values: list[float] = []
    statics: list[bool] = []
    chunks: list[tuple[np.ndarray, ...]] = []

    def close_batch() -> None:
        numbers = np.array(values, dtype=float).reshape(-1, 7)
        if not np.isfinite(numbers).all() or np.any(np.abs(np.einsum("ij,ij->i", numbers[:, 3:], numbers[:, 3:])
                                                             - 1.0) > QUATERNION_TOL):
            raise _HandOver
        try:
            dq = from_xyzw(numbers[:, :3], numbers[:, 3:]).dual_quaternion.reshape(-1, 8)
        except TransformError:
            raise _HandOver from None
        chunks.append((np.array(stamps, dtype=np.int64), np.array(raw_parent, dtype=np.int64),
                       np.array(raw_child, dtype=np.int64), dq, np.array(statics, dtype=bool)))
        for column in (stamps, raw_parent, raw_child, values, statics):
            column.clear()

    try:
        with reader_class([Path(file)], default_typestore=typestore) as reader:
            for msg, _, static in _messages(reader, file, topics):
                for ts in msg.transforms:
                    header, tf = ts.header, ts.transform
                    t, r = tf.translation, tf.rotation
                    stamps.append(header.stamp.sec * NS + header.stamp.nanosec)
                    raw_parent.append(ids.setdefault(header.frame_id, len(ids)))
                    raw_child.append(ids.setdefault(ts.child_frame_id, len(ids)))
                    values.extend((t.x, t.y, t.z, r.x, r.y, r.z, r.w))
                statics.extend([static] * len(msg.transforms))
                if len(stamps) >= _BATCH:
                    close_batch()
            close_batch()
    except errors as exc:
        raise FormatError(Problem(f"expected a readable ROS bag, got {type(exc).__name__}: {exc}", file=file)) from None
    names: dict[str, int] = {}
    of_raw = np.zeros(len(ids), dtype=np.int64)
    for raw, k in ids.items():
        name = raw[1:] if isinstance(raw, str) and raw.startswith("/") else raw
        if not isinstance(name, str) or name_problem(name):
            raise _HandOver
        of_raw[k] = names.setdefault(name, len(names))
    stamp, parent, child, dq, static_ = (np.concatenate(column) for column in zip(*chunks))
    parent, child = of_raw[parent], of_raw[child]
    if np.any(parent == child):
        raise _HandOver
    return TfColumns(list(names), stamp, parent, child, Transform.from_dual_quaternion(dq), static_)


def checked_message(msg: Any, where: str, file: str) -> list[Checked]:
    """The checked transforms of a deserialised ``TFMessage`` received as ``where`` (``TOPIC at N ns``:
    static when the topic ends in ``tf_static``); every problem raised at once."""
    c = Checker(file)
    out = []
    static = where.split()[0].endswith("tf_static")
    for k, ts in enumerate(msg.transforms):
        t, r = ts.transform.translation, ts.transform.rotation
        stamp_ns = ts.header.stamp.sec * 1_000_000_000 + ts.header.stamp.nanosec
        sample = check_sample(c, f"{where}: transforms[{k}]", stamp_ns,
                             ts.header.frame_id, ts.child_frame_id, [t.x, t.y, t.z], [r.x, r.y, r.z, r.w], static)
        if sample is not None:
            out.append(sample)
    c.raise_if_any()
    return out


def load_rosbag(path: str | os.PathLike[str], *, topics: Sequence[str] = _TF_TOPICS,
                latest_only: bool = False, prefix: str = "") -> FrameTree:
    """A tree of the transforms on ``topics`` in a bag (see ``read_rosbag`` and ``tree_from_tf``).

    A frame on ``/tf`` at several stamps moves, holding every sample; ``/tf_static``
    frames are static. ``latest_only=True`` keeps only the last transform of each edge.
    ``prefix`` goes before every frame name.
    """
    opened = _opened(path)

    def load() -> FrameTree:
        try:
            columns = _columns(*opened, topics)
        except _HandOver:  # something to refuse: the careful reading finds it and says where
            return tree_from_tf(_read(*opened, topics), source=opened[3], latest_only=latest_only)
        return tree_from_columns(columns, source=opened[3], latest_only=latest_only)

    return with_prefix(load, prefix)
