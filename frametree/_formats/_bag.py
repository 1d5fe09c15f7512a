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

from .._errors import FormatError, MissingExtraError, Problem
from .._graph import FrameTree
from ._json import Checker
from ._ros import Checked, TfSample, check_sample, samples_of, tree_from_tf
from ._kinds import with_prefix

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
    reader_class, typestore, errors = _rosbags()
    file = os.fspath(path)
    if not os.path.exists(file):
        raise FormatError(f"{file}: no such file or folder")
    return _read(reader_class, typestore, errors, file, topics)


def _read(reader_class: Any, typestore: Any, errors: tuple[type[BaseException], ...], file: str,
          topics: Sequence[str]) -> Iterator[TfSample]:
    try:
        with reader_class([Path(file)], default_typestore=typestore) as reader:
            connections = [conn for conn in reader.connections if conn.topic in topics]
            if not connections:
                found = sorted({conn.topic for conn in reader.connections})
                raise FormatError(Problem(f"expected a topic {' or '.join(topics)}, got "
                                          + (", ".join(found) if found else "no topics"), file=file))
            for conn in connections:
                if conn.msgtype != _TF_TYPE:
                    raise FormatError(Problem(f"topic {conn.topic}: expected {_TF_TYPE}, got {conn.msgtype}",
                                              file=file))
            batch: list[Checked] = []
            for conn, log_ns, raw in reader.messages(connections=connections):
                batch += checked_message(reader.deserialize(raw, conn.msgtype), f"{conn.topic} at {log_ns} ns", file)
                if len(batch) >= _BATCH:
                    yield from samples_of(batch, file)
                    batch = []
            yield from samples_of(batch, file)
    except errors as exc:
        raise FormatError(Problem(f"expected a readable ROS bag, got {type(exc).__name__}: {exc}", file=file)) from None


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
    return with_prefix(lambda: tree_from_tf(read_rosbag(path, topics=topics), source=os.fspath(path),
                                            latest_only=latest_only), prefix)
