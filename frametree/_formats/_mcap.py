"""MCAP files in Foxglove's schemas: ``foxglove.FrameTransforms`` written, and read back with ROS 2's ``/tf``.

Writing (``save_mcap``): JSON-encoded ``foxglove.FrameTransforms`` messages, their JSON
schema (Foxglove's published one, without the descriptions) embedded in the file, so
Foxglove's 3-D panel shows the tree as it would a ROS one:

* every static edge once, in one message on ``/tf_static`` at the start (the earliest
  sample of any moving frame, or ``stamp_ns``);
* every moving frame's and moving joint's samples on ``/tf``, one message per stamp
  holding every frame sampled then, each at its own stamp (log and publish time too).
  Joints turning more than a quarter turn between two samples get samples in between
  (as for glTF and tf-json), so Foxglove's interpolation follows the joint;
* every frame's geometry once, at the start, as ``foxglove.SceneUpdate`` on ``/scene``
  (visual shapes) and ``/scene/collision`` (``_mcap_scene``), each frame one entity
  locked to its frame, mesh files embedded.

Translations are metres (Foxglove's unit, as ROS's), converted from the tree's length
unit; numbers are JSON's shortest round-tripping decimals, so nothing is lost. Stamps
are the samples' seconds split into whole nanoseconds (``_ros.nanoseconds``). Frames
interpolated other than linearly (``"sclerp"``, ``"step"``) are named in a metadata
record ``frametree`` (``interpolation``: a JSON object of frame name to method), which
``load_mcap`` reads back; other readers interpolate linearly between the same samples.

Reading (``read_mcap``): every channel whose schema is ``foxglove.FrameTransforms`` or
``foxglove.FrameTransform`` (JSON, or protobuf as Foxglove's SDK writes it, decoded from
the file's own descriptors by ``mcap-protobuf-support``), or ROS 2's
``tf2_msgs/msg/TFMessage`` (CDR, decoded with ``rosbags``, the ROS bag import's reader),
in log-time order. A topic whose
name ends in ``tf_static`` holds static transforms, as in ROS. ``load_mcap`` makes them
a tree as ``tree_from_tf`` does: a frame sent at several stamps moves (``"linear"``,
Foxglove's interpolation and tf2's); a frame whose entity in a JSON ``foxglove.SceneUpdate``
holds frametree's description of its geometry (``_mcap_scene``) gets that geometry back.

``mcap`` is the ``mcap`` install extra (with ``rosbags`` for ROS 2 messages and
``mcap-protobuf-support`` for protobuf ones); without it
these functions raise ``MissingExtraError`` naming ``pip install 'frametree[mcap]'``.
"""

from __future__ import annotations

import io
import json
import os
import struct
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from typing import Any

from .._errors import FormatError, MissingExtraError, Problem
from .._geometry import Geometry, Inertial
from .._graph import FrameTree
from .._interpolate import METHODS
from .._foxglove import FRAME_TRANSFORM, FRAME_TRANSFORMS_SCHEMA, MANY as _MANY, ONE as _ONE, frame_transform
from .._scene._atomic import atomic_write
from ._json import Checker, parse_json, type_name
from ._kinds import with_prefix
from ._mcap_scene import SCENE_UPDATE, SCENE_UPDATE_SCHEMA, described, scene_entities, scene_update
from ._ros import Checked, TfSample, check_sample, nanoseconds, samples_of, tf_messages, tree_from_tf

__all__ = ["load_mcap", "read_mcap", "save_mcap"]

_NS = 1_000_000_000
_TOPIC, _STATIC_TOPIC = "/tf", "/tf_static"
_ROS_TF = "tf2_msgs/msg/TFMessage"
_METADATA = "frametree"  # the metadata record of how frames are interpolated
#: The (message, schema) encodings read of each transform schema.
_ENCODINGS = {_ONE: (("json", "jsonschema"), ("protobuf", "protobuf")),
              _MANY: (("json", "jsonschema"), ("protobuf", "protobuf")),
              _ROS_TF: (("cdr", "ros2msg"), ("cdr", "ros2idl"))}


def _mcap(what: str) -> Any:
    """The ``mcap`` package's reader and writer modules and the errors a broken file raises."""
    try:
        import mcap.exceptions
        import mcap.reader
        import mcap.writer
    except ImportError:
        raise MissingExtraError("mcap", what, extra="mcap") from None
    return mcap


# --------------------------------------------------------------------------- writing
def _foxglove(message: dict[str, Any]) -> dict[str, Any]:
    """A ROS ``TransformStamped`` (``_ros.tf_messages``'s) as a ``foxglove.FrameTransform``."""
    stamp, tf = message["header"]["stamp"], message["transform"]
    return frame_transform(stamp["sec"] * _NS + stamp["nanosec"], message["header"]["frame_id"],
                           message["child_frame_id"], [tf["translation"][k] for k in "xyz"],
                           [tf["rotation"][k] for k in "xyzw"])


def _start_ns(tree: FrameTree) -> int:
    """The earliest sample's stamp of any moving frame, in nanoseconds (0 without one, or before 0)."""
    firsts = [tree.samples(name)[0][:1].tolist() for name in tree if tree.is_dynamic(name)]
    return max(0, min((nanoseconds(t[0]) for t in firsts if t), default=0))


def save_mcap(tree: FrameTree, path: str | os.PathLike[str], *, stamp_ns: int | None = None,
              mesh_base: str | os.PathLike[str] | None = None,
              package_dirs: Sequence[str | os.PathLike[str]] = ()) -> int:
    """Write ``tree`` to ``path`` (atomically) as an MCAP file of ``foxglove.FrameTransforms``;
    return how many transforms it holds (a moving frame's edge is one per sample).

    Static edges go once on ``/tf_static``, stamped ``stamp_ns`` (default: the earliest
    sample of any moving frame, else 0); moving frames and joints on ``/tf`` at their
    samples' stamps, as the module's docstring says. The frames' geometry goes once, at
    that stamp too, as ``foxglove.SceneUpdate`` on ``/scene`` (visual shapes) and
    ``/scene/collision`` (``_mcap_scene``), mesh files embedded, read relative to
    ``mesh_base`` (the scene file's folder; default: the working directory), ``package://``
    ones in ``package_dirs``; a mesh file not found is a ``GeometryWarning``, left out.

    Raises
    ------
    MissingExtraError
        ``mcap`` is not installed.
    FrameTreeError
        What ``dumps_tf_json`` refuses: a length unit that does not convert to metres, a
        stamp before 0 or after 2**31 s.
    """
    mcap = _mcap("writing MCAP files")
    static: list[dict[str, Any]] = []
    moving: dict[int, list[dict[str, Any]]] = {}
    start = _start_ns(tree) if stamp_ns is None else stamp_ns
    messages = tf_messages(tree, start, 2)
    for message in messages:
        if tree.is_dynamic(message["child_frame_id"]):
            stamp = message["header"]["stamp"]
            moving.setdefault(stamp["sec"] * _NS + stamp["nanosec"], []).append(_foxglove(message))
        else:
            static.append(_foxglove(message))
    out = io.BytesIO()
    writer = mcap.writer.Writer(out)
    writer.start(profile="", library="frametree")
    schema = writer.register_schema(name=_MANY, encoding="jsonschema",
                                    data=json.dumps(FRAME_TRANSFORMS_SCHEMA).encode())
    topics = {topic: writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
              for topic in (_STATIC_TOPIC, _TOPIC)}
    records = ([(_STATIC_TOPIC, static[0]["timestamp"], static)] if static else []) + [
        (_TOPIC, group[0]["timestamp"], group) for _, group in sorted(moving.items())]
    for sequence, (topic, stamp, transforms) in enumerate(records):
        ns = stamp["sec"] * _NS + stamp["nsec"]
        writer.add_message(channel_id=topics[topic], log_time=ns, publish_time=ns, sequence=sequence,
                           data=json.dumps({"transforms": transforms}, allow_nan=False).encode())
    scenes = {topic: entities for topic, entities in scene_entities(
        tree, start, mesh_base=mesh_base, package_dirs=package_dirs).items() if entities}
    if scenes:
        scene_schema = writer.register_schema(name=SCENE_UPDATE, encoding="jsonschema",
                                              data=json.dumps(SCENE_UPDATE_SCHEMA).encode())
    for sequence, (topic, entities) in enumerate(scenes.items(), start=len(records)):
        channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=scene_schema)
        writer.add_message(channel_id=channel, log_time=start, publish_time=start, sequence=sequence,
                           data=json.dumps(scene_update(entities), allow_nan=False).encode())
    methods = {name: tree.interpolation(name) for name in tree if tree.is_dynamic(name)}
    other = {name: method for name, method in methods.items() if method != "linear"}
    if other:
        writer.add_metadata(_METADATA, {"interpolation": json.dumps(other)})
    writer.finish()
    atomic_write(path, out.getvalue())
    return len(messages)


# --------------------------------------------------------------------------- reading
def _foxglove_sample(value: Any, place: str, static: bool, c: Checker) -> Checked | None:
    """A ``foxglove.FrameTransform`` object's checked numbers, or ``None`` after recording what is wrong."""
    keys = FRAME_TRANSFORM["required"]
    if not isinstance(value, dict) or not all(key in value for key in keys):
        c.add(place, f"expected a {_ONE} object ({', '.join(keys)}), got "
              + (json.dumps(sorted(value)) + " keys" if isinstance(value, dict) else type_name(value)))
        return None
    stamp = value["timestamp"]
    sec, ns = (stamp.get("sec", 0), stamp.get("nsec", 0)) if isinstance(stamp, dict) else (None, None)
    if not (isinstance(sec, int) and isinstance(ns, int) and not isinstance(sec, bool) and not isinstance(ns, bool)
            and 0 <= ns < _NS and sec >= 0):
        c.add(f"{place}.timestamp", f"expected whole sec >= 0 and nsec from 0 to 999999999, got {json.dumps(stamp)}")
        return None
    t, r = ([part.get(k) for k in keys] if isinstance(part, dict) else part
            for part, keys in ((value["translation"], "xyz"), (value["rotation"], "xyzw")))
    return check_sample(c, place, sec * _NS + ns, value["parent_frame_id"], value["child_frame_id"], t, r, static)


def _decoded_foxglove(schema: str, doc: Any, where: str, static: bool, file: str) -> list[Checked]:
    """The checked transforms of a Foxglove message, as JSON has it (parsed, or made from protobuf)."""
    c = Checker(file)
    if schema == _MANY:
        items = c.array(doc.get("transforms") if isinstance(doc, dict) else doc, f"{where}: transforms",
                        f"{_ONE} objects")
        found = [_foxglove_sample(item, f"{where}: transforms[{k}]", static, c) for k, item in enumerate(items)]
    else:
        found = [_foxglove_sample(doc, where, static, c)]
    c.raise_if_any()
    return [s for s in found if s is not None]


def _as_json(message: Any) -> dict[str, Any]:
    """A protobuf ``foxglove.FrameTransform(s)`` as its JSON form (``timestamp`` seconds and nanos as sec, nsec)."""
    if hasattr(message, "transforms"):
        return {"transforms": [_as_json(one) for one in message.transforms]}
    t, r = message.translation, message.rotation
    return {"timestamp": {"sec": message.timestamp.seconds, "nsec": message.timestamp.nanos},
            "parent_frame_id": message.parent_frame_id, "child_frame_id": message.child_frame_id,
            "translation": {"x": t.x, "y": t.y, "z": t.z}, "rotation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w}}


def _from_json(name: str, file: str, data: bytes, where: str, static: bool) -> list[Checked]:
    return _decoded_foxglove(name, parse_json(data, f"{file}: {where}"), where, static, file)


def _from_protobuf(decode: Callable[[bytes], Any], name: str, file: str, data: bytes, where: str,
                   static: bool) -> list[Checked]:
    return _decoded_foxglove(name, _as_json(decode(data)), where, static, file)


def _from_cdr(store: Any, file: str, data: bytes, where: str, static: bool) -> list[Checked]:
    from ._bag import checked_message

    return checked_message(store.deserialize_cdr(data, _ROS_TF), where, file)  # (static: from the topic in where)


_Decoder = Callable[[bytes, str, bool], list[Checked]]


def _decoders(channels: dict[int, tuple[str, Any]], file: str) -> dict[int, _Decoder]:
    """For each transform channel, what makes a message's bytes checked transforms (``where``, ``static``)."""
    decoders: dict[int, _Decoder] = {}
    for channel_id, (name, schema) in channels.items():
        if name == _ROS_TF:
            from ._bag import ros2_typestore

            decoders[channel_id] = partial(_from_cdr, ros2_typestore("reading ROS 2 messages in MCAP files", "mcap"),
                                           file)
        elif schema.encoding == "protobuf":
            try:
                from mcap_protobuf.decoder import DecoderFactory
            except ImportError:
                raise MissingExtraError("mcap-protobuf-support", "reading protobuf messages in MCAP files",
                                        extra="mcap") from None
            decode = DecoderFactory().decoder_for("protobuf", schema)
            assert decode is not None  # (None only for a schema not protobuf, which _channels refuses)
            decoders[channel_id] = partial(_from_protobuf, decode, name, file)
        else:
            decoders[channel_id] = partial(_from_json, name, file)
    return decoders


def read_mcap(path: str | os.PathLike[str]) -> Iterator[TfSample]:
    """Every transform in the MCAP file at ``path``: on each channel of ``foxglove.FrameTransforms``,
    ``foxglove.FrameTransform`` (JSON or protobuf) or ROS 2's ``tf2_msgs/msg/TFMessage`` (CDR), in log-time
    order.

    Each is a ``TfSample`` at its own timestamp, ``static`` when its topic ends in ``tf_static``.

    Raises
    ------
    MissingExtraError
        ``mcap`` (or, for ROS 2 messages, ``rosbags``; for protobuf ones,
        ``mcap-protobuf-support``) is not installed.
    FormatError
        Not an MCAP file, no transform channel in it, a channel of such a schema in
        another encoding (flatbuffer), or a transform that is not one, named by topic and
        log time (a zero quaternion, an empty frame id).
    """
    mcap = _mcap("reading MCAP files")
    file = os.fspath(path)
    if not os.path.isfile(file):
        raise FormatError(f"{file}: no such file")
    return _read(mcap, file)


def _channels(reader: Any, file: str) -> dict[int, tuple[str, Any]]:
    """The schema name and schema record of each transform channel of ``reader``'s file, by channel id."""
    summary = reader.get_summary()
    if summary is None:
        raise FormatError(Problem("expected an MCAP file with a summary (channels and schemas), got none", file=file))
    wanted: dict[int, tuple[str, Any]] = {}
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        name = schema.name if schema is not None else ""
        expected = _ENCODINGS.get(name)
        if expected is None:
            continue
        if (channel.message_encoding, schema.encoding) not in expected:
            raise FormatError(Problem(f"topic {channel.topic}: expected {name} encoded as "
                                      f"{' or '.join(e for e, _ in expected)}, got {channel.message_encoding} "
                                      f"(schema {schema.encoding or 'none'})", file=file))
        wanted[channel.id] = (name, schema)
    if not wanted:
        found = sorted(f"{c.topic} ({summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else '-'})"
                       for c in summary.channels.values())
        raise FormatError(Problem(f"expected a channel of {_MANY}, {_ONE} or {_ROS_TF}, got "
                                  + (", ".join(found) if found else "no channels"), file=file))
    return wanted


def _protobuf_errors() -> tuple[type[BaseException], ...]:
    """What protobuf raises for bytes that are not the message (none without protobuf)."""
    try:
        from google.protobuf.message import DecodeError
    except ImportError:
        return ()
    return (DecodeError,)


def _read(mcap: Any, file: str) -> Iterator[TfSample]:
    errors = (mcap.exceptions.McapError, struct.error, ValueError, EOFError, *_protobuf_errors())
    with open(file, "rb") as stream:
        try:
            reader = mcap.reader.make_reader(stream)
            decoders = _decoders(_channels(reader, file), file)
            batch: list[Checked] = []
            for _, channel, message in reader.iter_messages(log_time_order=True):
                decode = decoders.get(channel.id)
                if decode is not None:
                    batch += decode(message.data, f"{channel.topic} at {message.log_time} ns",
                                    channel.topic.endswith("tf_static"))
            yield from samples_of(batch, file)
        except FormatError:
            raise
        except errors as exc:
            raise FormatError(Problem(f"expected a readable MCAP file, got {type(exc).__name__}: {exc}",
                                      file=file)) from None


def load_mcap(path: str | os.PathLike[str], *, latest_only: bool = False, prefix: str = "") -> FrameTree:
    """A tree of the transforms in an MCAP file (see ``read_mcap`` and ``tree_from_tf``).

    A frame on ``/tf`` at several stamps moves, holding every sample; frames on a
    ``tf_static`` topic are static. A frame frametree wrote gets its geometry and inertial
    back from the scene topics (lengths in metres, mesh files as written); other scene
    entities are left alone. ``latest_only=True`` keeps only the last transform of each
    edge. ``prefix`` goes before every frame name.
    """
    file = os.fspath(path)

    def tree() -> FrameTree:
        samples = list(read_mcap(file))  # first: a file that does not read is refused there
        found = tree_from_tf(samples, source=file, latest_only=latest_only, interpolation=_interpolation(file))
        for frame, (geometry, inertial) in _geometry(file).items():
            if frame in found:
                found.set_geometry(frame, geometry)
                found.set_inertial(frame, inertial)
        return found

    return with_prefix(tree, prefix)


def _geometry(file: str) -> dict[str, tuple[list[Geometry], Inertial | None]]:
    """frametree's geometry of each frame in the JSON ``foxglove.SceneUpdate`` messages of the MCAP file
    ``file`` (read once already), the last message's for a frame on several."""
    mcap = _mcap("reading MCAP files")
    out: dict[str, tuple[list[Geometry], Inertial | None]] = {}
    with open(file, "rb") as stream:
        for schema, channel, message in mcap.reader.make_reader(stream).iter_messages(log_time_order=True):
            if schema is not None and schema.name == SCENE_UPDATE and channel.message_encoding == "json":
                where = f"{channel.topic} at {message.log_time} ns"
                out.update(described(parse_json(message.data, f"{file}: {where}"), where, file))
    return out


def _interpolation(file: str) -> dict[str, str]:
    """The methods of the ``frametree`` metadata record of the MCAP file ``file`` (read once already)."""
    mcap = _mcap("reading MCAP files")
    with open(file, "rb") as stream:
        records = [m for m in mcap.reader.make_reader(stream).iter_metadata() if m.name == _METADATA]
    if not records or "interpolation" not in records[-1].metadata:
        return {}
    value = parse_json(records[-1].metadata["interpolation"], f"{file}: metadata {_METADATA}: interpolation")
    if not isinstance(value, dict) or not all(method in METHODS for method in value.values()):
        raise FormatError(Problem(f"metadata {_METADATA}: interpolation: expected an object of frame names to one "
                                  f"of {', '.join(METHODS)}, got {json.dumps(value)[:200]}", file=file))
    return value

