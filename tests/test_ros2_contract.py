"""The rmw_zenoh contract as pure functions, against independent bytes: rmw_zenoh's design
document's example keys and tokens, the type hash recomputed by rosbags from the type
description, zenoh-ext's own serializer for the attachment, CDR assembled field by field with
``struct`` and CDR from rosbags' serde (and mcap's own CDR reader the other way)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import frametree as ft
from frametree._formats._ros import TfSample
from frametree._ros2 import codec, keys

pytest.importorskip("rosbags")
ext = pytest.importorskip("zenoh.ext")

# rmw_zenoh docs/design.md ("Topic and Service name mapping", "Graph Cache"), verbatim.
STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
DESIGN_KEYS = [
    (0, "/chatter", "0/chatter/std_msgs::msg::dds_::String_/" + STRING_HASH),
    (0, "/robot1/chatter", "0/robot1/chatter/std_msgs::msg::dds_::String_/" + STRING_HASH),
]
DESIGN_LISTENER_NODE = "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
DESIGN_LISTENER_SUB = ("@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/"
                       "std_msgs::msg::dds_::String_/" + STRING_HASH + "/::,10:,:,:,,")
DESIGN_TALKER_PUB = ("@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/"
                     "std_msgs::msg::dds_::String_/" + STRING_HASH + "/::,7:,:,:,,")
TF_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


# --------------------------------------------------------------------------- keys
@pytest.mark.parametrize(("domain", "topic", "expected"), DESIGN_KEYS)
def test_the_design_documents_data_keys(domain, topic, expected):
    assert keys.data_key(domain, topic, "std_msgs::msg::dds_::String_", STRING_HASH) == expected


def test_tf_data_keys_plain_and_namespaced():
    dds = "tf2_msgs::msg::dds_::TFMessage_"
    assert keys.data_key(0, keys.topic_name("tf")) == f"0/tf/{dds}/{TF_HASH}"
    assert keys.data_key(0, keys.topic_name("tf_static")) == f"0/tf_static/{dds}/{TF_HASH}"
    assert keys.data_key(7, keys.topic_name("tf", "/robot1")) == f"7/robot1/tf/{dds}/{TF_HASH}"
    assert keys.data_key(0, keys.topic_name("tf", "a/b/")) == f"0/a/b/tf/{dds}/{TF_HASH}"
    assert keys.topic_of(f"7/robot1/tf/{dds}/{TF_HASH}") == (7, "/robot1/tf")


@pytest.mark.parametrize("bad", ["", "ro bot", "1robot", "a//b", "/", "tf*"])
def test_a_namespace_that_is_not_a_ros_name_is_refused(bad):
    with pytest.raises(ft.FrameTreeError, match="namespace: expected a ROS name"):
        keys.topic_name("tf", bad or "//")


def test_domain_out_of_range_is_refused():
    with pytest.raises(ft.FrameTreeError, match="domain: expected a ROS_DOMAIN_ID"):
        keys.data_key(233, "/tf")


def test_the_tf_type_hash_recomputed_from_its_type_description():
    from rosbags.typesys import Stores, get_typestore
    for store in (Stores.ROS2_JAZZY, Stores.ROS2_KILTED, Stores.LATEST):
        assert get_typestore(store).hash_rihs01("tf2_msgs/msg/TFMessage") == keys.TF_HASH == TF_HASH
    # the same computation gives the design document's std_msgs/String hash
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01("std_msgs/msg/String") == STRING_HASH


def test_the_design_documents_tokens():
    assert keys.token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, 0, "NN", "", "listener") == DESIGN_LISTENER_NODE
    qos10 = keys.qos_text(depth=10, transient_local=False)
    assert keys.token(2, "aac3178e146ba6f1fc6e6a4085e77f21", 0, 10, "MS", "", "listener", topic="/chatter",
                      qos=qos10, type_name="std_msgs::msg::dds_::String_", type_hash=STRING_HASH) == DESIGN_LISTENER_SUB
    assert keys.token(2, "8b20917502ee955ac4476e0266340d5c", 0, 10, "MP", "", "talker", topic="/chatter",
                      qos=keys.qos_text(depth=7, transient_local=False), type_name="std_msgs::msg::dds_::String_",
                      type_hash=STRING_HASH) == DESIGN_TALKER_PUB


def test_tf2s_qos_in_token_form():
    # qos_to_keyexpr: reliability:durability:history,depth:deadline:lifespan:liveliness, defaults empty;
    # rmw_zenoh's default is reliable, volatile, keep last 42; TRANSIENT_LOCAL is 1 (rmw/types.h)
    assert keys.qos_text(depth=1, transient_local=True) == ":1:,1:,:,:,,"  # StaticBroadcasterQoS
    assert keys.qos_text(depth=100, transient_local=False) == "::,100:,:,:,,"  # DynamicBroadcasterQoS
    assert keys.qos_text(depth=42, transient_local=False) == "::,:,:,:,,"


def test_a_namespaced_publisher_token_mangles_each_name():
    token = keys.token(0, "ab12", 0, 3, "MP", "/robot1", "frametree", topic="/robot1/tf_static",
                       qos=keys.qos_text(depth=1, transient_local=True))
    parts = token.split("/")
    assert len(parts) == 13 and all(parts)  # rmw_zenoh's Entity::make refuses fewer or empty parts
    assert parts[6:10] == ["%", "%robot1", "frametree", "%robot1%tf_static"]
    assert parts[10:] == ["tf2_msgs::msg::dds_::TFMessage_", TF_HASH, ":1:,1:,:,:,,"]


# --------------------------------------------------------------------------- attachment
def test_the_attachment_is_zenoh_exts_serialization_of_its_three_fields():
    gid = bytes(range(100, 116))
    packed = codec.pack_attachment(7, 1_700_000_000_123_456_789, gid)
    assert len(packed) == 33
    assert packed == struct.pack("<qqB16s", 7, 1_700_000_000_123_456_789, 16, gid)
    # zenoh-ext's serializer, which rmw_zenoh's AttachmentData uses (int64, int64, uint8 array of 16)
    assert packed == ext.z_serialize((ext.Int64(7), ext.Int64(1_700_000_000_123_456_789), gid)).to_bytes()
    assert codec.unpack_attachment(packed) == (7, 1_700_000_000_123_456_789, gid)


@pytest.mark.parametrize("data", [b"", bytes(32), bytes(34), bytes(16) + b"\x0f" + bytes(16),
                                  b"\x0asource_gid" + bytes(66)])
def test_other_attachment_layouts_are_refused(data):
    with pytest.raises(ft.FrameTreeError, match="attachment: expected rmw_zenoh's 33 bytes"):
        codec.unpack_attachment(data)


def test_attachment_fields_are_checked():
    with pytest.raises(ft.FrameTreeError, match="gid: expected 16 bytes"):
        codec.pack_attachment(1, 0, b"short")
    with pytest.raises(ft.FrameTreeError, match="sequence_number: expected a whole number"):
        codec.pack_attachment(2**63, 0, bytes(16))


# --------------------------------------------------------------------------- payload
def _cdr_string(offset: int, text: str) -> tuple[bytes, int]:
    """A CDR string at ``offset`` (counted after the 4-byte header): padding to 4, uint32 length
    with its NUL, the bytes and the NUL."""
    pad = -offset % 4
    raw = b"\x00" * pad + struct.pack("<I", len(text) + 1) + text.encode() + b"\x00"
    return raw, offset + len(raw)


def _tf_message_by_hand(stamp: tuple[int, int], parent: str, child: str, xyz, xyzw) -> bytes:
    """One TransformStamped as a TFMessage, in CDR, field by field (the XCDR1 rules)."""
    body = struct.pack("<I", 1) + struct.pack("<iI", *stamp)  # sequence length, then header.stamp
    s, end = _cdr_string(len(body), parent)
    body += s
    s, end = _cdr_string(end, child)
    body += s
    body += b"\x00" * (-end % 8)  # doubles align to 8
    body += struct.pack("<3d", *xyz) + struct.pack("<4d", *xyzw)
    return codec.CDR_HEADER + body


def test_the_notes_92_byte_map_to_base_message():
    expected = _tf_message_by_hand((0, 0), "map", "base", (1, 2, 3), (0, 0, 0, 1))
    assert len(expected) == 92 and expected[:4] == b"\x00\x01\x00\x00"
    ours = codec.encode_tf([TfSample(0, "map", "base", ft.Transform.from_translation([1, 2, 3]))])
    assert ours == expected
    [sample], problems = codec.decode_tf(expected, "test")
    assert problems == [] and (sample.stamp_ns, sample.parent, sample.child) == (0, "map", "base")
    assert np.allclose(sample.transform.translation, [1, 2, 3])


def _rosbags_message(store, items):
    t = store.types
    return t["tf2_msgs/msg/TFMessage"](transforms=[
        t["geometry_msgs/msg/TransformStamped"](
            header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns), frame_id=p),
            child_frame_id=c,
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
                rotation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
        for (sec, ns), p, c, xyz, q in items])


ITEMS = [((12, 500_000_000), "odom", "base_link", (0.5, -1.25, 0.0), (0, 0, np.sin(0.3), np.cos(0.3))),
         ((12, 500_000_000), "base_link", "laser_frame_with_a_long_name", (0.1, 0.0, 0.2), (0.5, 0.5, 0.5, 0.5)),
         ((1_700_000_000, 999_999_999), "map", "odom", (100.0, 2e-9, -3.0), (0, 0, 0, 1))]


def test_rosbags_cdr_read_by_ours_and_ours_read_by_rosbags_and_mcap():
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    theirs = bytes(store.serialize_cdr(_rosbags_message(store, ITEMS), "tf2_msgs/msg/TFMessage"))
    samples, problems = codec.decode_tf(theirs, "test")
    assert problems == [] and len(samples) == 3
    for sample, ((sec, ns), parent, child, xyz, q) in zip(samples, ITEMS):
        assert (sample.stamp_ns, sample.parent, sample.child) == (sec * 10**9 + ns, parent, child)
        m = sample.transform.as_matrix()
        assert np.allclose(m[:3, 3], xyz, atol=1e-15)
        assert np.allclose(m[:3, :3] @ np.eye(3), _rotation_matrix(q), atol=1e-15)
    ours = codec.encode_tf(samples)
    assert len(ours) == len(theirs) and ours[:44] == theirs[:44]  # the layout; the numbers went through a Transform
    back = store.deserialize_cdr(ours, "tf2_msgs/msg/TFMessage")
    for ts, (_, parent, child, xyz, q) in zip(back.transforms, ITEMS):
        assert (ts.header.frame_id, ts.child_frame_id) == (parent, child)
        t, r = ts.transform.translation, ts.transform.rotation
        assert np.allclose([t.x, t.y, t.z], xyz, rtol=1e-15, atol=1e-15)
        assert np.allclose([r.x, r.y, r.z, r.w], q, atol=1e-15)
    # an independent CDR reader: mcap's, from the message definition text
    from mcap_ros2.decoder import DecoderFactory
    decoder = _mcap_decoder(DecoderFactory, store)
    msg = decoder(ours)
    assert [ts.child_frame_id for ts in msg.transforms] == [c for *_, c, _, _ in ITEMS]
    assert msg.transforms[2].header.stamp.nanosec == 999_999_999


def _mcap_decoder(factory, store):
    """mcap's decoder for TFMessage, given the concatenated ``.msg`` definitions (ros2msg)."""
    text = store.generate_msgdef("tf2_msgs/msg/TFMessage", ros_version=2)[0]

    class Schema:
        id, name, encoding, data = 1, "tf2_msgs/msg/TFMessage", "ros2msg", text.encode()
    return factory().decoder_for("cdr", Schema())


def _rotation_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_bad_payloads_are_refused_and_bad_transforms_left_out():
    with pytest.raises(ft.FrameTreeError, match="expected CDR, little-endian"):
        codec.decode_tf(b"\x00\x00\x00\x00" + bytes(8), "here")
    with pytest.raises(ft.FrameTreeError, match="here: expected a tf2_msgs/msg/TFMessage in CDR"):
        codec.decode_tf(codec.CDR_HEADER + b"\xff\xff\xff\x7f", "here")
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    items = [ITEMS[0], ((0, 0), "a", "b", (0, 0, 0), (0, 0, 0, 2)), ((0, 0), "c", "c", (0, 0, 0), (0, 0, 0, 1))]
    raw = bytes(store.serialize_cdr(_rosbags_message(store, items), "tf2_msgs/msg/TFMessage"))
    samples, problems = codec.decode_tf(raw, "msg")
    assert [s.child for s in samples] == ["base_link"]
    assert len(problems) == 2 and "unit quaternion" in problems[0] and "other than its parent" in problems[1]


# --------------------------------------------------------------------------- bytes from real nodes
# Captured from ROS 2 Jazzy's demo nodes and tf2_ros' static_transform_publisher on rmw_zenoh_cpp
# 0.2.13, domain 87, as another project (xblick, tests/test_ros.py) published them.
STATIC_NODE = "static_transform_publisher_QjRTOJWJVsBx8onc"
REAL_STATIC_TF = (f"@ros2_lv/87/35014fbe89d585c32f08f47d73e62323/0/11/MP/%/%/{STATIC_NODE}/"
                  "%tf_static/tf2_msgs::msg::dds_::TFMessage_/" + TF_HASH + "/:1:,1:,:,:,,")
REAL_TALKER_NODE = "@ros2_lv/87/78cf7f7f723020cd89f943acf3eb2710/0/0/NN/%/%/talker"
REAL_CHATTER_ATTACHMENT = bytes.fromhex("0300000000000000dca5f02d39ace8181031b1bb10e2fda68e3b7018e216540748")


def test_a_real_static_transform_publishers_token_rebuilt():
    assert keys.token(87, "35014fbe89d585c32f08f47d73e62323", 0, 11, "MP", "", STATIC_NODE, topic="/tf_static",
                      qos=keys.qos_text(depth=1, transient_local=True)) == REAL_STATIC_TF
    assert keys.token(87, "78cf7f7f723020cd89f943acf3eb2710", 0, 0, "NN", "", "talker") == REAL_TALKER_NODE


def test_a_real_talkers_attachment_read_and_written_back():
    seq, stamp, gid = codec.unpack_attachment(REAL_CHATTER_ATTACHMENT)
    assert seq == 3 and 1_700_000_000 * 10**9 < stamp < 2_000_000_000 * 10**9 and len(gid) == 16
    assert codec.pack_attachment(seq, stamp, gid) == REAL_CHATTER_ATTACHMENT


def test_a_translation_no_transform_holds_is_left_out_alone():
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    items = [ITEMS[0], ((0, 0), "a", "b", (1e300, 0, 0), (0, 0, 0, 1))]
    samples, problems = codec.decode_tf(bytes(store.serialize_cdr(_rosbags_message(store, items),
                                                                  "tf2_msgs/msg/TFMessage")), "msg")
    assert [s.child for s in samples] == ["base_link"] and len(problems) == 1 and "transforms[1]" in problems[0]
