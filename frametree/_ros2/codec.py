"""What rmw_zenoh puts on a topic's key: a ``tf2_msgs/msg/TFMessage`` in CDR (rosbags' serde, the
``ros2`` extra), and the 33-byte attachment every rmw_zenoh subscriber requires.

* Payload: CDR (XCDR1), little-endian, after the 4-byte encapsulation header ``00 01 00 00``.
* Attachment (rmw_zenoh ``attachment_helpers.cpp``, zenoh-ext's serializer; jazzy 0.2.4, rolling
  0.6.0 and later): ``struct.pack('<qqB16s', sequence_number, source_time_ns, 16, gid)``: the
  int64 sequence number (1 for a publisher's first message), the int64 source time in
  nanoseconds since the epoch, the GID's length (a LEB128 byte, 16) and the 16-byte GID.
  Older releases sent a keyed layout; it is refused, not guessed at.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import cache
from typing import Any, NamedTuple

from .._errors import FrameTreeError, MissingExtraError, TransformError
from .._formats._json import Checker
from .._formats._ros import TfSample, check_sample
from .._transform import Transform
from .keys import TF_TYPE

__all__ = ["Attachment", "CDR_HEADER", "decode_tf", "encode_tf", "pack_attachment", "typestore",
           "unpack_attachment"]

#: The encapsulation header of little-endian plain CDR (XCDR1), the payload's first 4 bytes.
CDR_HEADER = b"\x00\x01\x00\x00"
_ATTACHMENT = struct.Struct("<qqB16s")
_GID_SIZE = 16
_NS = 1_000_000_000
_INT64 = (-2**63, 2**63 - 1)


class Attachment(NamedTuple):
    """An rmw_zenoh attachment: the publisher's sequence number, the source time (ns since
    the epoch) and the publisher's 16-byte GID."""

    sequence_number: int
    source_time_ns: int
    gid: bytes


def pack_attachment(sequence_number: int, source_time_ns: int, gid: bytes) -> bytes:
    """The 33-byte attachment of one message."""
    for what, value in (("sequence_number", sequence_number), ("source_time_ns", source_time_ns)):
        if not isinstance(value, int) or isinstance(value, bool) or not _INT64[0] <= value <= _INT64[1]:
            raise FrameTreeError(f"{what}: expected a whole number that fits an int64, got {value!r}")
    if not isinstance(gid, bytes) or len(gid) != _GID_SIZE:
        raise FrameTreeError(f"gid: expected {_GID_SIZE} bytes, got {gid!r}"[:120])
    return _ATTACHMENT.pack(sequence_number, source_time_ns, _GID_SIZE, gid)


def unpack_attachment(data: bytes) -> Attachment:
    """The fields of an attachment; ``FrameTreeError`` for any other layout (a keyed attachment of
    rmw_zenoh before jazzy 0.2.4, a GID that is not 16 bytes)."""
    data = bytes(data)
    if len(data) != _ATTACHMENT.size or data[16] != _GID_SIZE:
        raise FrameTreeError(
            f"attachment: expected rmw_zenoh's {_ATTACHMENT.size} bytes (int64 sequence number, int64 source time, "
            f"0x10, 16-byte GID: jazzy 0.2.4 and later), got {len(data)} bytes starting {data[:17].hex(' ')}")
    seq, stamp, _, gid = _ATTACHMENT.unpack(data)
    return Attachment(seq, stamp, gid)


@cache
def typestore() -> Any:
    """rosbags' typestore of ROS 2 Jazzy (``MissingExtraError`` naming the ``ros2`` extra)."""
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise MissingExtraError("rosbags", "talking to ROS 2", "ros2") from None
    return get_typestore(Stores.ROS2_JAZZY)


def encode_tf(samples: Sequence[TfSample]) -> bytes:
    """One ``TFMessage`` of ``samples`` (translations in metres), as CDR with its header."""
    store = typestore()
    types = store.types
    time, header, stamped = (types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"],
                             types["geometry_msgs/msg/TransformStamped"])
    transform, vector, quaternion = (types["geometry_msgs/msg/Transform"], types["geometry_msgs/msg/Vector3"],
                                     types["geometry_msgs/msg/Quaternion"])
    out = []
    for sample in samples:
        sec, nanosec = divmod(int(sample.stamp_ns), _NS)
        if not -2**31 <= sec < 2**31:
            raise FrameTreeError(f"frame {sample.child!r}: a ROS 2 stamp holds int32 seconds, got a sample at "
                                 f"{sample.stamp_ns} ns")
        (x, y, z), (qx, qy, qz, qw) = (sample.transform.translation.tolist(),
                                       sample.transform.as_quaternion(order="xyzw").tolist())
        out.append(stamped(header=header(stamp=time(sec=sec, nanosec=nanosec), frame_id=sample.parent),
                           child_frame_id=sample.child,
                           transform=transform(translation=vector(x=x, y=y, z=z),
                                               rotation=quaternion(x=qx, y=qy, z=qz, w=qw))))
    return bytes(store.serialize_cdr(types[TF_TYPE](transforms=out), TF_TYPE))


def decode_tf(payload: bytes, where: str, *, static: bool = False) -> tuple[list[TfSample], list[str]]:
    """The transforms of one ``TFMessage`` in CDR, and what is wrong with those left out (a frame id
    that is not a frame name, a rotation that is not a unit quaternion: tf2's checks).

    Raises
    ------
    FrameTreeError
        The payload is not a ``TFMessage`` in little-endian CDR.
    """
    data = bytes(payload)
    if data[:2] != CDR_HEADER[:2]:
        raise FrameTreeError(f"{where}: expected CDR, little-endian (a payload starting 00 01), got "
                             f"{len(data)} bytes starting {data[:4].hex(' ') or 'nothing'}")
    try:
        msg = typestore().deserialize_cdr(data, TF_TYPE)
    except (MissingExtraError, FrameTreeError):
        raise
    except Exception as exc:  # rosbags raises what its struct and buffer code meets
        raise FrameTreeError(f"{where}: expected a {TF_TYPE} in CDR, got {len(data)} bytes that are not one "
                             f"({type(exc).__name__}: {exc})") from None
    c = Checker(where)
    samples = []
    for k, ts in enumerate(msg.transforms):
        t, r, stamp = ts.transform.translation, ts.transform.rotation, ts.header.stamp
        one = check_sample(c, f"transforms[{k}]", stamp.sec * _NS + stamp.nanosec, ts.header.frame_id,
                           ts.child_frame_id, [t.x, t.y, t.z], [r.x, r.y, r.z, r.w], static)
        if one is None:
            continue
        try:  # one at a time: a message holds a few, and a single transform is made at once
            transform = Transform.from_quaternion(one.rotation_xyzw, order="xyzw", translation=one.translation)
        except TransformError as exc:  # (a translation beyond what a transform holds)
            c.add(one.place, str(exc))
            continue
        samples.append(TfSample(one.stamp_ns, one.parent, one.child, transform, static))
    return samples, [str(p) for p in c.problems]

