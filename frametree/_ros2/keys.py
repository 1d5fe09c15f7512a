"""rmw_zenoh's names for ROS 2 topics: data keys, the ``TFMessage`` type and hash, liveliness
tokens and publisher GIDs (pure functions; nothing here opens a session).

Checked against rmw_zenoh's source (rolling, 2025): ``liveliness_utils.cpp`` (``TopicInfo``'s key,
``Entity``'s token, ``mangle_name``, ``qos_to_keyexpr``), ``qos.cpp`` (the defaults a token leaves
out) and ``docs/design.md`` (whose example keys and tokens the tests rebuild).

* Data key: ``<domain>/<topic without its leading and trailing slash>/<type>/<hash>``, e.g.
  ``0/tf/tf2_msgs::msg::dds_::TFMessage_/RIHS01_e369...``; a namespace stays in the topic
  (``/robot1/tf`` is ``0/robot1/tf/...``).
* Type hash: REP 2016's ``RIHS01_`` hash of the type description (Jazzy and later; Humble's
  rmw_zenoh writes ``TypeHashNotSupported`` there, so it does not talk to these keys).
* Liveliness token: ``@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/
  <node>[/<topic>/<type>/<hash>/<qos>]``, each name with ``/`` written ``%`` (an empty namespace
  is ``%``).
"""

from __future__ import annotations

import hashlib
import re

from .._errors import FrameTreeError

__all__ = ["DISTROS", "HUMBLE_HASH", "TF_DDS_TYPE", "TF_HASH", "TF_TYPE", "TOPICS", "data_key", "gid", "mangle",
           "qos_text", "token", "topic_name", "topic_of", "type_hash"]

#: The message type of ``/tf`` and ``/tf_static``, as rosbags and ROS tools name it.
TF_TYPE = "tf2_msgs/msg/TFMessage"
#: Its name as DDS (and so rmw_zenoh's keys) writes it.
TF_DDS_TYPE = "tf2_msgs::msg::dds_::TFMessage_"
#: Its REP 2016 type hash (Jazzy, Kilted, Rolling: the message has not changed since Humble).
TF_HASH = "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
#: What Humble's rmw_zenoh writes where the hash goes (Humble has no type hashes).
HUMBLE_HASH = "TypeHashNotSupported"
#: The ROS 2 distributions frametree talks to, and the type hash each puts in its keys.
DISTROS = {"jazzy": TF_HASH, "kilted": TF_HASH, "rolling": TF_HASH, "humble": HUMBLE_HASH}
#: The topics a tf2 buffer reads, below any namespace.
TOPICS = ("tf", "tf_static")

# A ROS name's tokens: letters, digits and underscores, not starting with a digit (rcl's rule).
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_ADMIN_SPACE = "@ros2_lv"
_KINDS = ("NN", "MP", "MS")
# rmw/types.h: RELIABLE = 1, BEST_EFFORT = 2; TRANSIENT_LOCAL = 1, VOLATILE = 2; KEEP_LAST = 1.
# rmw_zenoh's default (qos.cpp) is reliable, volatile, keep last 42: a token writes only what differs.
_DEFAULT_DEPTH = 42


def _name(value: object, what: str, *, empty: bool) -> str:
    """``value`` as a fully qualified ROS name (``/a/b``; ``""`` too when ``empty``)."""
    if value == "" and empty:
        return ""
    if not isinstance(value, str):
        raise FrameTreeError(f"{what}: expected a ROS name such as '/robot1', got {type(value).__name__}")
    tokens = value.strip("/").split("/")
    if not value.strip("/") or not all(_TOKEN.fullmatch(t) for t in tokens) or "//" in value:
        raise FrameTreeError(f"{what}: expected a ROS name of letters, digits and underscores between single "
                             f"slashes (such as '/robot1'), got {value!r}")
    return "/" + "/".join(tokens)


def _domain(domain: object) -> int:
    if not isinstance(domain, int) or isinstance(domain, bool) or not 0 <= domain <= 232:
        raise FrameTreeError(f"domain: expected a ROS_DOMAIN_ID, a whole number from 0 to 232, got {domain!r}")
    return domain


def type_hash(distro: str) -> str:
    """The ``TFMessage`` type hash in the keys of ``distro``'s rmw_zenoh (``DISTROS``)."""
    if distro not in DISTROS:
        raise FrameTreeError(f"distro: expected one of {', '.join(DISTROS)}, got {distro!r}")
    return DISTROS[distro]


def topic_name(topic: str, namespace: str = "") -> str:
    """The fully qualified name of ``topic`` (``tf``, ``tf_static``, or any ROS name) in ``namespace``
    (``""`` or ``/robot1``): ``/robot1/tf``. A topic given with a leading slash is absolute: the
    namespace is not added."""
    if isinstance(topic, str) and topic.startswith("/"):
        return _name(topic, "topic", empty=False)
    return _name(namespace, "namespace", empty=True) + _name(topic, "topic", empty=False)


def data_key(domain: int, topic: str, type_name: str = TF_DDS_TYPE, type_hash: str = TF_HASH) -> str:
    """The key rmw_zenoh puts and subscribes a topic's messages on (``topic`` fully qualified)."""
    return f"{_domain(domain)}/{_name(topic, 'topic', empty=False).strip('/')}/{type_name}/{type_hash}"


def topic_of(key: str, type_name: str = TF_DDS_TYPE, type_hash: str = TF_HASH) -> tuple[int, str]:
    """``(domain, fully qualified topic)`` of a data key of ``type_name``; ``FrameTreeError`` if it is not one."""
    text = str(key)
    suffix = f"/{type_name}/{type_hash}"
    head, _, topic = text.removesuffix(suffix).partition("/")
    if not text.endswith(suffix) or not head.isdigit() or not topic:
        raise FrameTreeError(f"expected a key <domain>/<topic>{suffix}, got {text!r}")
    return _domain(int(head)), _name("/" + topic, f"key {text!r}: topic", empty=False)


def mangle(name: str) -> str:
    """A name as a token's chunk: every ``/`` written ``%`` (an empty name is ``%``, as ``/`` is)."""
    return (name or "/").replace("/", "%")


def qos_text(*, depth: int, transient_local: bool, reliable: bool = True) -> str:
    """A QoS profile in a token's compact form (``qos_to_keyexpr``): reliability, durability,
    history and depth, deadline, lifespan and liveliness, each empty when it is rmw_zenoh's
    default (deadline, lifespan and liveliness always are here)."""
    if not isinstance(depth, int) or isinstance(depth, bool) or depth < 1:
        raise FrameTreeError(f"depth: expected a whole number of at least 1, got {depth!r}")
    reliability = "" if reliable else "2"
    durability = "1" if transient_local else ""
    history = "" if depth == _DEFAULT_DEPTH else str(depth)
    return f"{reliability}:{durability}:,{history}:,:,:,,"


def token(domain: int, zid: str, node_id: int, entity_id: int, kind: str, namespace: str, node: str, *,
          topic: str | None = None, qos: str | None = None, type_name: str = TF_DDS_TYPE,
          type_hash: str = TF_HASH, enclave: str = "") -> str:
    """The liveliness token of a node (``kind="NN"``, ``entity_id`` its node id) or of a publisher
    (``MP``) or subscription (``MS``) on ``topic`` (fully qualified) with ``qos`` (``qos_text``)."""
    if kind not in _KINDS:
        raise FrameTreeError(f"kind: expected one of {', '.join(_KINDS)}, got {kind!r}")
    if not _TOKEN.fullmatch(str(node)):
        raise FrameTreeError(f"node: expected a ROS node name of letters, digits and underscores, got {node!r}")
    if not re.fullmatch(r"[0-9a-f]+", str(zid)):
        raise FrameTreeError(f"zid: expected a zenoh id in lowercase hexadecimal, got {zid!r}")
    parts = [_ADMIN_SPACE, str(_domain(domain)), zid, str(int(node_id)), str(int(entity_id)), kind,
             mangle(_name(enclave, "enclave", empty=True)), mangle(_name(namespace, "namespace", empty=True)), node]
    if kind != "NN":
        if topic is None or qos is None:
            raise FrameTreeError(f"a {kind} token names its topic and QoS: got topic={topic!r}, qos={qos!r}")
        parts += [mangle(_name(topic, "topic", empty=False)), mangle(type_name), mangle(type_hash), qos]
    return "/".join(parts)


def gid(entity_token: str) -> bytes:
    """16 stable bytes naming an entity, from its token. rmw_zenoh takes XXH3-128 of the token;
    this is BLAKE2b-128 of it (subscribers only compare GIDs: any stable 16 bytes do)."""
    return hashlib.blake2b(entity_token.encode(), digest_size=16).digest()
