"""A zenoh session that reaches a ROS 2 domain running rmw_zenoh, and the liveliness tokens that
put frametree in the ROS graph (``ros2 node list``, ``ros2 topic info``).

ROS nodes are zenoh peers connected to their host's ``rmw_zenohd`` router (``tcp/localhost:7447``,
multicast scouting off). From another machine, a client of the robot's router
(``connect="tcp/<robot>:7447"``, the default mode); on the robot itself, a peer as its nodes are
(``mode="peer"``). Timestamping is on, as rmw_zenoh's configurations have it (the advanced
publishers' caches of ``/tf_static`` need it).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from typing import Any

from .._errors import FrameTreeError, MissingExtraError
from . import keys

__all__ = ["DEFAULT_ROUTER", "Graph", "open_session", "require"]

#: Where a ROS 2 host's rmw_zenohd router listens.
DEFAULT_ROUTER = "tcp/localhost:7447"
_MODES = ("client", "peer")


def require() -> tuple[Any, Any]:
    """``zenoh`` and ``zenoh.ext`` with the advanced publisher and subscriber (eclipse-zenoh 1.5 and
    later), rosbags' CDR loaded, or ``MissingExtraError`` naming ``pip install 'frametree[ros2]'``
    (now, rather than at the first message)."""
    from .codec import typestore

    try:
        import zenoh
        import zenoh.ext as ext
    except ImportError:
        raise MissingExtraError("eclipse-zenoh", "talking to ROS 2", "ros2") from None
    if not hasattr(ext, "declare_advanced_subscriber"):
        raise MissingExtraError("eclipse-zenoh>=1.5", "talking to ROS 2 (its advanced publisher and subscriber)",
                                "ros2")
    typestore()
    return zenoh, ext


def open_session(zenoh: Any, connect: str | Iterable[str] | None, mode: str,
                 config: str | os.PathLike[str] | None) -> Any:
    """An open zenoh session: ``mode`` (``client`` or ``peer``) connected to ``connect``
    (endpoints), or the configuration file ``config`` as it is (``connect`` and ``mode`` then
    override it only where given)."""
    if mode not in _MODES and not (config is not None and mode is None):
        raise FrameTreeError(f"mode: expected 'client' or 'peer', got {mode!r}")
    endpoints = [connect] if isinstance(connect, str) else list(connect or ())
    cfg = zenoh.Config.from_file(config) if config is not None else zenoh.Config()
    if mode is not None:
        cfg.insert_json5("mode", json.dumps(mode))
    if endpoints:
        cfg.insert_json5("connect/endpoints", json.dumps(endpoints))
    if config is None:
        cfg.insert_json5("scouting/multicast/enabled", "false")
        cfg.insert_json5("timestamping/enabled", "true")
        if mode == "peer":  # reachable by the other peers the router tells about (gossip), as ROS nodes are
            cfg.insert_json5("listen/endpoints", '["tcp/localhost:0"]')
    try:
        return zenoh.open(cfg)
    except zenoh.ZError as exc:
        raise FrameTreeError(f"zenoh: could not open a {mode or 'configured'} session to "
                             f"{', '.join(endpoints) or 'the configured endpoints'}: {exc}") from None


class Graph:
    """The liveliness tokens of one ROS node that frametree plays in a session: the node's own
    (``NN``) and one per publisher (``MP``) or subscription (``MS``), as rmw_zenoh declares them.
    ``node=None`` declares none (data flows without them; ROS tools then do not list us)."""

    def __init__(self, session: Any, domain: int, namespace: str, node: str | None,
                 type_hash: str = keys.TF_HASH) -> None:
        self._session, self.domain, self.namespace, self.node = session, domain, namespace, node
        self.type_hash = type_hash
        self._zid = str(session.info.zid())
        self._tokens: list[Any] = []
        self._next = 1
        if node is not None:
            self._declare(keys.token(domain, self._zid, 0, 0, "NN", namespace, node))

    def entity(self, kind: str, topic: str, qos: str) -> str:
        """Declare the token of a publisher or subscription on ``topic``; the token's key."""
        key = keys.token(self.domain, self._zid, 0, self._next, kind, self.namespace, self.node or "frametree",
                         topic=topic, qos=qos, type_hash=self.type_hash)
        self._next += 1
        if self.node is not None:
            self._declare(key)
        return key

    def _declare(self, key: str) -> None:
        self._tokens.append(self._session.liveliness().declare_token(key))

    def close(self) -> None:
        """Undeclare every token."""
        for token in self._tokens:
            token.undeclare()
        self._tokens.clear()
