"""``Bus``: frames over Eclipse Zenoh, for more than one machine (the ``zenoh`` extra).

Any process publishes the samples of its own frames on the bus; every follower
(``Bus.mirror()``, a ``frametree serve --zenoh``) sees them all. Zenoh is peer to peer:
nothing else to run. zenoh is imported when a ``Bus`` is opened, so ``import frametree``
stays light and a missing extra errors only then (``MissingExtraError``).

**Key expressions** (``<scene>`` is the bus scene name, ``default`` unless given; a
frame name is percent-encoded as ``urllib.parse.quote(name, safe="")``, so ``arm_1``
stays ``arm_1`` and ``a/b`` becomes ``a%2Fb``):

* ``frametree/<scene>/samples/<frame>``: samples of the live frame ``<frame>`` (a zenoh
  delete removes it, or makes it a root if frames still hang below it);
* ``frametree/<scene>/clear/<frame>``: the live frame ``<frame>`` drops every sample it
  holds and stays (tf2's answer to a clock that jumped back; the payload is ``{}``);
* ``frametree/<scene>/static/<frame>``: the static frame ``<frame>`` (a put sets it, a
  zenoh delete removes it, or makes it a root if frames still hang below it);
* ``frametree/<scene>/keyframes/<frame>``: the keyframed frame ``<frame>`` (a scene file's
  ``keyframes``): a put holds *all* its keyframes and replaces the ones held before
  (keyframes are not trimmed to a follower's history window); a zenoh delete removes it
  as a static frame's does.

Publishers of static and keyframed frames answer a zenoh ``get`` on
``frametree/<scene>/static/*`` and ``frametree/<scene>/keyframes/*`` with them, so a
follower that starts late has them. A delete applies to a frame only while it is of
that kind (a frame that turned from static to keyframed ignores the delete of its old
static key).

**Payloads** are JSON objects (UTF-8), poses in the forms of a scene file's frame:

* samples: ``{"parent": "base", "interpolation": "linear", "units": {"angle": "deg"},
  "samples": [...]}``, where ``samples`` holds samples as ``POST /samples`` takes them,
  without ``frame`` (the key names it): ``{"stamp": 1.5, "translation": [0, 0, 1],
  "rotation": {"axis": [0, 0, 1], "angle": 90}}``, or a stack ``{"stamps": [...],
  "dual_quaternions": [[8 numbers], ...]}`` (what ``Bus.publish`` sends).
  ``interpolation`` (``linear``, ``sclerp``, ``step``) and ``units`` may be left out;
* keyframes: as samples (the ``stamp`` of a sample is the keyframe's ``t``);
* static: a scene file's frame, ``{"parent": "base", "translation": [...],
  "rotation": {...}}`` (any pose form; ``units`` as above).

A **joint frame** (``Bus.publish_joint``, a served scene's joints) carries its ``joint``
as ``GET /snapshot`` does (``type``, ``axis``, ``limits``, ``position``, ``name``,
``mimic``, ``origin``; radians or length units), so a follower builds the joint itself:

* a static joint on its static key: ``{"parent": "base", "dual_quaternion": {...},
  "joint": {...}}``, the ``dual_quaternion`` being the whole edge (origin times motion);
* a moving joint on its keyframes key: ``{"parent": "base", "interpolation": "linear",
  "joint": {...}, "stamps": [...], "positions": [...]}``, its stamped positions (a
  follower interpolates the position, so a joint keyframed 0 to 270 degrees swings the
  long way, as it went); one that mimics another has no ``stamps`` and ``positions``: it
  moves with its leader (a follower holds it until its leader is known).

A follower ignores a message it cannot use (not JSON, a bad pose, a frame already
known with another parent, a cycle): it logs why on the ``frametree.bus`` logger and
counts it in ``rejected``; it never stops following.
"""

from __future__ import annotations

import json
import logging
import os
import re
import threading
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any, Self
from urllib.parse import quote, unquote

import numpy as np

import frametree as ft

from ._wire import joint_of, positions_of

if TYPE_CHECKING:
    from ._busmirror import BusMirror

__all__ = ["Bus", "decode_joint", "decode_samples", "decode_static", "joint_payload",
           "samples_payload", "static_payload", "require_zenoh"]

log = logging.getLogger("frametree.bus")

PREFIX = "frametree"
INTERPOLATIONS = ("linear", "sclerp", "step")
#: The kinds of message, the third part of a key expression.
KINDS = ("samples", "static", "keyframes", "clear")
#: The kinds a publisher holds and answers late followers' queries with.
HELD = ("static", "keyframes")


def require_zenoh() -> Any:
    """The ``zenoh`` module, or ``MissingExtraError`` naming the install."""
    try:
        import zenoh
    except ImportError:
        raise ft.MissingExtraError("eclipse-zenoh", "the zenoh bus", "zenoh") from None
    return zenoh


# --------------------------------------------------------------------------- keys and payloads
def key(scene: str, kind: str, frame: str) -> str:
    """The key expression of ``frame``'s ``kind`` (``samples``, ``static`` or ``keyframes``) in ``scene``."""
    return f"{PREFIX}/{quote(scene, safe='')}/{kind}/{quote(frame, safe='')}"


def frame_of(key_expr: str) -> tuple[str, str]:
    """``(kind, frame)`` of a key expression ``frametree/<scene>/<kind>/<frame>``."""
    parts = str(key_expr).split("/")
    if len(parts) != 4 or parts[0] != PREFIX or parts[2] not in KINDS:
        raise ft.FrameTreeError(f"expected a key {PREFIX}/<scene>/{'|'.join(KINDS)}/<frame>, got {str(key_expr)!r}")
    name = unquote(parts[3])
    problem = ft.frame_name_problem(name)
    if problem:
        raise ft.FrameTreeError(f"{key_expr}: {problem}")
    return parts[2], name


def _body(payload: bytes | str, where: str) -> dict[str, Any]:
    try:
        body = json.loads(payload)
    except (ValueError, RecursionError) as exc:
        raise ft.FrameTreeError(f"{where}: expected a JSON object, got text that is not JSON ({exc})") from None
    if not isinstance(body, dict):
        raise ft.FrameTreeError(f"{where}: expected a JSON object, got {type(body).__name__}")
    return body


def _angle_unit(body: Mapping[str, Any], where: str) -> str:
    units = body.get("units") or {}
    angle = units.get("angle", "deg") if isinstance(units, dict) else None
    if angle not in ("deg", "rad"):
        raise ft.FrameTreeError(f"{where}: units: expected {{\"angle\": \"deg\" or \"rad\"}}, got {json.dumps(units)}")
    return angle


def _parent(body: Mapping[str, Any], where: str, *, required: bool) -> str | None:
    parent = body.get("parent")
    if parent is None and not required:
        return None
    problem = ft.frame_name_problem(parent)
    if problem:
        raise ft.FrameTreeError(f"{where}: parent: {problem}")
    return parent


def _located(exc: ft.SceneError, where: str) -> ft.FrameTreeError:
    return ft.FrameTreeError(f"{where}: " + "; ".join(str(p) for p in exc.problems))


def decode_samples(frame: str, payload: bytes | str, kind: str = "samples"
                   ) -> tuple[str, str, np.ndarray, ft.Transform]:
    """A samples (or ``kind="keyframes"``) payload of ``frame``: ``(parent, interpolation,
    stamps (N,), transforms)``; ``FrameTreeError`` saying what is wrong."""
    where = f"{kind} of {frame!r}"
    body = _body(payload, where)
    extra = set(body) - {"parent", "interpolation", "units", "samples"}
    if extra:
        raise ft.FrameTreeError(f"{where}: unknown key(s) {sorted(extra)} (expected parent, interpolation, "
                                "units, samples)")
    parent = _parent(body, where, required=True)
    interpolation = body.get("interpolation", "linear")
    if interpolation not in INTERPOLATIONS:
        raise ft.FrameTreeError(f"{where}: interpolation: expected linear, sclerp or step, "
                                f"got {json.dumps(interpolation)[:40]}")
    items = body.get("samples")
    if not isinstance(items, list) or not all(isinstance(item, dict) and "frame" not in item for item in items):
        raise ft.FrameTreeError(f"{where}: samples: expected a list of samples without 'frame' (the key names "
                                f"it), got {json.dumps(items)[:80]}")
    try:
        _, stamps, transforms = ft.parse_samples([{**item, "frame": frame} for item in items],
                                                 angle_unit=_angle_unit(body, where))
    except ft.SceneError as exc:
        raise _located(exc, f"{where}: samples") from None
    return parent, interpolation, stamps, transforms


def decode_static(frame: str, payload: bytes | str) -> tuple[str | None, ft.Transform]:
    """A static payload of ``frame``: ``(parent, tf_parent_frame)`` (a joint frame's ``joint``:
    see ``decode_joint``)."""
    where = f"static frame {frame!r}"
    body = _body(payload, where)
    _parent(body, where, required=False)
    try:
        parent, transform, _ = ft.parse_frame({k: v for k, v in body.items() if k not in ("units", "joint")},
                                              angle_unit=_angle_unit(body, where))
    except ft.SceneError as exc:
        raise _located(exc, where) from None
    return parent, transform


#: A joint frame's message: parent, interpolation (``None``: static), joint, origin, stamps and
#: positions (empty for a static joint, or one that mimics another), and the ``joint`` as sent.
JointMessage = tuple[str, "str | None", ft.Joint, ft.Transform, np.ndarray, np.ndarray, dict[str, Any]]


def decode_joint(frame: str, payload: bytes | str, kind: str) -> JointMessage | None:
    """The joint of a ``static`` or ``keyframes`` payload of ``frame`` (``None`` if it has none),
    checked: the ``Joint``, its origin, and a moving joint's stamped positions."""
    where = f"static frame {frame!r}" if kind == "static" else f"{kind} of {frame!r}"
    body = _body(payload, where)
    data = body.get("joint")
    if data is None:
        return None
    parent = _parent(body, where, required=True)
    moving = kind == "keyframes"
    allowed = {"parent", "joint", *(("interpolation", "stamps", "positions") if moving else ("dual_quaternion",))}
    extra = set(body) - allowed
    if extra:
        raise ft.FrameTreeError(f"{where}: unknown key(s) {sorted(extra)} (expected {', '.join(sorted(allowed))})")
    try:
        joint, origin = joint_of(data), ft.Transform.from_dual_quaternion(data["origin"])
    except ft.FrameTreeError as exc:
        raise ft.FrameTreeError(f"{where}: joint: {exc}") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ft.FrameTreeError(f"{where}: joint: expected type, axis, limits, position, name, mimic and origin "
                                f"as GET /snapshot carries them, got {json.dumps(data)[:120]} ({exc!r})") from None
    interpolation = body.get("interpolation", "linear") if moving else None
    if moving and interpolation not in ("linear", "step"):
        raise ft.FrameTreeError(f"{where}: interpolation: expected linear or step for a joint, "
                                f"got {json.dumps(interpolation)[:40]}")
    stamps, positions = np.zeros(0), np.zeros(0)
    if moving and joint.mimic is None:
        stamps, positions = positions_of(body)
        if stamps.shape != positions.shape or stamps.ndim != 1:
            raise ft.FrameTreeError(f"{where}: expected as many positions as stamps, got {positions.shape} "
                                    f"and {stamps.shape}")
    return parent, interpolation, joint, origin, stamps, positions, data  # type: ignore[return-value]


def joint_payload(parent: str, joint: Mapping[str, Any], interpolation: str | None = None,
                  stamps: Any = None, positions: Any = None) -> bytes:
    """The payload ``Bus.publish_joint`` sends (``joint`` as ``GET /snapshot``'s; a static joint's
    edge, origin times motion, as its ``dual_quaternion``)."""
    if interpolation is None:
        built, origin = joint_of(joint), ft.Transform.from_dual_quaternion(joint["origin"])
        dq = (origin * built.motion()).dual_quaternion.tolist()
        body: dict[str, Any] = {"parent": parent, "dual_quaternion": {"real": dq[:4], "dual": dq[4:]},
                                "joint": dict(joint)}
    else:
        body = {"parent": parent, "interpolation": interpolation, "joint": dict(joint)}
        if stamps is not None:
            body.update(stamps=np.asarray(stamps, dtype=float).tolist(),
                        positions=np.asarray(positions, dtype=float).tolist())
    return json.dumps(body, separators=(",", ":")).encode()


def samples_payload(parent: str, interpolation: str, stamps: np.ndarray, transforms: ft.Transform) -> bytes:
    """The stacked samples payload ``Bus.publish`` sends."""
    dq = transforms.dual_quaternion.reshape(-1, 8)
    return json.dumps({"parent": parent, "interpolation": interpolation,
                       "samples": [{"stamps": stamps.tolist(), "dual_quaternions": dq.tolist()}]},
                      separators=(",", ":")).encode()


def static_payload(parent: str | None, transform: ft.Transform) -> bytes:
    """The static payload ``Bus.publish_static`` sends (the ``dual_quaternion`` form; a root, whose
    pose is the identity, is ``{"parent": null}``)."""
    if parent is None:
        return b'{"parent":null}'
    dq = transform.dual_quaternion.tolist()
    return json.dumps({"parent": parent, "dual_quaternion": {"real": dq[:4], "dual": dq[4:]}},
                      separators=(",", ":")).encode()


def _stamps(stamp: Any, count: int) -> np.ndarray:
    stamps = np.atleast_1d(np.asarray(stamp, dtype=float))
    if stamps.ndim != 1 or len(stamps) != count or not np.all(np.isfinite(stamps)):
        raise ft.FrameTreeError(f"stamp: expected {count} finite time(s) in seconds, one per transform, "
                                f"got {np.asarray(stamp).tolist()!r}"[:200])
    return stamps


# --------------------------------------------------------------------------- the bus
def _config(zenoh: Any, config: str | os.PathLike[str] | None, listen: Iterable[str], connect: Iterable[str],
            multicast: bool | None) -> Any:
    cfg = zenoh.Config.from_file(config) if config is not None else zenoh.Config()
    listen, connect = list(listen), list(connect)
    if config is None:
        cfg.insert_json5("mode", '"peer"')
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(listen))
    if connect:
        cfg.insert_json5("connect/endpoints", json.dumps(connect))
    if multicast is None:
        multicast = not (listen or connect or config is not None)
    if config is None or not multicast:
        cfg.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast)))
    return cfg


class Bus:
    """One zenoh session carrying frames of one bus scene; use ``with`` or ``close()``.

    Parameters
    ----------
    scene : str
        The bus scene name, in every key expression (``frametree/<scene>/...``).
    listen, connect : iterable of str
        Zenoh endpoints, e.g. ``tcp/127.0.0.1:7447``. Peers find each other through
        them; with any given, multicast scouting is off unless ``multicast=True``.
    config : path, optional
        A zenoh configuration file (JSON5), for anything else (routers, TLS, ...).
    multicast : bool, optional
        Multicast scouting on the local network (on by default only when no endpoint
        and no configuration is given: the zenoh default).

    Raises
    ------
    MissingExtraError
        The ``eclipse-zenoh`` package is not installed.
    FrameTreeError
        Zenoh could not open the session (a bad endpoint, a port in use).
    """

    def __init__(self, scene: str = "default", *, listen: Iterable[str] = (), connect: Iterable[str] = (),
                 config: str | os.PathLike[str] | None = None, multicast: bool | None = None) -> None:
        zenoh = require_zenoh()
        if not isinstance(scene, str) or not scene:
            raise ft.FrameTreeError(f"scene: expected a non-empty name, got {scene!r}")
        self.scene = scene
        self.zenoh = zenoh
        self._config = _config(zenoh, config, listen, connect, multicast)
        try:
            self.session = zenoh.open(self._config)
        except zenoh.ZError as exc:
            where = re.search(r" at \S+\.rs:\d+\.?$", str(exc))  # (the Rust source line: not the user's)
            raise ft.FrameTreeError(f"zenoh: could not open a session: {str(exc)[:where.start()] if where else exc}") from None
        self._lock = threading.Lock()
        self._frames: dict[str, tuple[str, str]] = {}  # live frames published: name -> (parent, interpolation)
        self._held: dict[str, dict[str, bytes]] = {kind: {} for kind in HELD}  # kind -> name -> payload
        self._publishers: dict[str, Any] = {}
        self._queryables: dict[str, Any] = {}

    #: The payloads, for programs bridging the bus (``frametree serve --zenoh``).
    decode_samples = staticmethod(decode_samples)
    samples_payload = staticmethod(samples_payload)

    def key(self, kind: str, frame: str) -> str:
        """The key expression of ``frame``'s ``kind`` (``samples``, ``static`` or ``keyframes``) on this bus."""
        return key(self.scene, kind, frame)

    def keys(self, kind: str) -> str:
        """The key expression of every frame's ``kind`` on this bus: ``frametree/<scene>/<kind>/*``."""
        return f"{PREFIX}/{quote(self.scene, safe='')}/{kind}/*"

    # ------------------------------------------------------------------ publishing
    def publish(self, frame: str, transform: ft.Transform, stamp: Any, *, parent: str | None = None,
                interpolation: str | None = None) -> None:
        """Publish samples of the live frame ``frame``: one transform (``tf_parent_frame``) and one
        stamp, or a stack of N and N stamps.

        ``parent`` (and ``interpolation``, ``linear`` by default) is needed the first time;
        later it is remembered (and giving another is an error: a frame has one parent).
        """
        problem = ft.frame_name_problem(frame)
        if problem:
            raise ft.FrameTreeError(problem)
        if not isinstance(transform, ft.Transform):
            raise ft.FrameTreeError(f"transform: expected a frametree.Transform, got {type(transform).__name__}")
        known = self._frames.get(frame)
        if known is None:
            if parent is None:
                raise ft.FrameTreeError(f"frame {frame!r}: expected a parent the first time it is published, "
                                        "got none")
            problem = ft.frame_name_problem(parent)
            if problem:
                raise ft.FrameTreeError(f"parent: {problem}")
            interpolation = interpolation or "linear"
            if interpolation not in INTERPOLATIONS:
                raise ft.FrameTreeError(f"interpolation: expected linear, sclerp or step, got {interpolation!r}")
            known = (parent, interpolation)
        elif (parent or known[0], interpolation or known[1]) != known:
            raise ft.FrameTreeError(f"frame {frame!r} is published with parent {known[0]!r} and {known[1]} "
                                    f"interpolation, got {parent!r} and {interpolation}")
        transforms = ft.Transform.from_dual_quaternion(transform.dual_quaternion.reshape(-1, 8))
        payload = samples_payload(*known, _stamps(stamp, len(transforms)), transforms)
        with self._lock:
            self._frames[frame] = known
        self.put_samples(frame, payload)

    def put_samples(self, frame: str, payload: bytes) -> None:
        """Put a samples payload (unchecked: see ``samples_payload``) on ``frame``'s key.

        It blocks while zenoh's send queue is full (congestion control ``BLOCK``): with zenoh's
        default (``DROP``), a message bigger than the queue holds (a few MB: 60 000 samples)
        was dropped whole, silently, before it left this process."""
        with self._lock:
            publisher = self._publishers.get(frame)
            if publisher is None:
                publisher = self._publishers[frame] = self.session.declare_publisher(
                    self.key("samples", frame), encoding=self.zenoh.Encoding.APPLICATION_JSON,
                    congestion_control=self.zenoh.CongestionControl.BLOCK)
        publisher.put(payload)

    def clear_samples(self, frame: str) -> None:
        """Tell followers to drop every sample of the live frame ``frame`` (it stays): before
        publishing again after this publisher's clock jumped back (a restart, a looping bag,
        a simulator reset)."""
        problem = ft.frame_name_problem(frame)
        if problem:
            raise ft.FrameTreeError(problem)
        self.session.put(self.key("clear", frame), b"{}", encoding=self.zenoh.Encoding.APPLICATION_JSON)

    def remove_live(self, frame: str) -> None:
        """Remove the live frame ``frame`` (a zenoh delete on its samples key): followers remove
        it, or keep it as a root if frames still hang below it; it may be published anew."""
        problem = ft.frame_name_problem(frame)
        if problem:
            raise ft.FrameTreeError(problem)
        with self._lock:
            self._frames.pop(frame, None)
            publisher = self._publishers.pop(frame, None)
        if publisher is not None:
            publisher.undeclare()
        self.session.delete(self.key("samples", frame))

    def publish_static(self, frame: str, transform: ft.Transform, *, parent: str | None) -> None:
        """Publish the static frame ``frame`` (``tf_parent_frame``; ``parent=None`` for a root).
        This bus answers late followers' queries with it until ``remove_static``."""
        problem = ft.frame_name_problem(frame) or (parent is not None and ft.frame_name_problem(parent))
        if problem:
            raise ft.FrameTreeError(problem)
        self._hold("static", frame, static_payload(parent, transform))

    def publish_keyframes(self, frame: str, transforms: ft.Transform, stamps: Any, *, parent: str,
                          interpolation: str = "linear") -> None:
        """Publish every keyframe of the keyframed frame ``frame``: a stack of N ``tf_parent_frame``
        at N increasing ``stamps``, replacing those published before. This bus answers late
        followers' queries with them until ``remove_keyframes``."""
        problem = ft.frame_name_problem(frame) or ft.frame_name_problem(parent)
        if problem:
            raise ft.FrameTreeError(problem)
        if interpolation not in INTERPOLATIONS:
            raise ft.FrameTreeError(f"interpolation: expected linear, sclerp or step, got {interpolation!r}")
        if not isinstance(transforms, ft.Transform):
            raise ft.FrameTreeError(f"transforms: expected a frametree.Transform, got {type(transforms).__name__}")
        transforms = ft.Transform.from_dual_quaternion(transforms.dual_quaternion.reshape(-1, 8))
        self._hold("keyframes", frame,
                   samples_payload(parent, interpolation, _stamps(stamps, len(transforms)), transforms))

    def publish_joint(self, frame: str, joint: Mapping[str, Any], *, parent: str, interpolation: str | None = None,
                      stamps: Any = None, positions: Any = None) -> None:
        """Publish the joint frame ``frame``: ``joint`` as ``GET /snapshot`` carries it (``type``,
        ``axis``, ``limits``, ``position``, ``name``, ``mimic``, ``origin``). Static (no
        ``interpolation``) on its static key; moving (``interpolation``, and N ``stamps`` and N
        ``positions`` unless it mimics another) on its keyframes key, replacing those published
        before. Followers build the joint, so it swings as it went; this bus answers late
        followers' queries with it until ``remove_static`` or ``remove_keyframes``."""
        problem = ft.frame_name_problem(frame) or ft.frame_name_problem(parent)
        if problem:
            raise ft.FrameTreeError(problem)
        kind = "static" if interpolation is None else "keyframes"
        payload = joint_payload(parent, joint, interpolation, stamps, positions)
        decode_joint(frame, payload, kind)  # what a follower could not use is refused here
        self._hold(kind, frame, payload)

    def remove_static(self, frame: str) -> None:
        """Remove the static frame ``frame`` (a zenoh delete): followers remove it, or keep it as a
        root if frames still hang below it."""
        self._drop("static", frame)

    def remove_keyframes(self, frame: str) -> None:
        """Remove the keyframed frame ``frame`` (a zenoh delete), as ``remove_static`` does."""
        self._drop("keyframes", frame)

    def _hold(self, kind: str, frame: str, payload: bytes) -> None:
        """Put ``payload`` on ``frame``'s ``kind`` key, and answer late followers' queries with it."""
        with self._lock:
            self._held[kind][frame] = payload
            if kind not in self._queryables:
                self._queryables[kind] = self.session.declare_queryable(
                    self.keys(kind), lambda query: self._answer(kind, query))
        self.session.put(self.key(kind, frame), payload, encoding=self.zenoh.Encoding.APPLICATION_JSON)

    def _drop(self, kind: str, frame: str) -> None:
        with self._lock:
            self._held[kind].pop(frame, None)
        self.session.delete(self.key(kind, frame))

    def _answer(self, kind: str, query: Any) -> None:
        with self._lock:
            held = list(self._held[kind].items())
        for name, payload in held:
            name_key = self.key(kind, name)
            if query.key_expr.intersects(name_key):
                query.reply(name_key, payload)

    # ------------------------------------------------------------------ following
    def mirror(self, *, history: float = 10.0, timeout: float = 2.0, jump_back: float | None = None) -> BusMirror:
        """A local ``FrameTree`` following every frame of this bus scene (``BusMirror``)."""
        from ._busmirror import BusMirror

        return BusMirror(self, history=history, timeout=timeout, jump_back=jump_back)

    def subscribe(self, callback: Any, *, remote_only: bool = False) -> Any:
        """Declare a subscriber on every frame of this bus scene: ``callback(kind, frame, payload)``
        with ``kind`` ``samples``, ``static``, ``keyframes`` or ``clear``, and ``payload`` ``None``
        for a delete."""
        zenoh = self.zenoh

        def on_sample(sample: Any) -> None:
            try:
                kind, frame = frame_of(sample.key_expr)
                deleted = sample.kind == zenoh.SampleKind.DELETE
                callback(kind, frame, None if deleted else sample.payload.to_bytes())
            except Exception as exc:  # a follower never stops for one message
                log.warning("ignored a bus message on %s: %s", sample.key_expr, exc)

        origin = zenoh.Locality.REMOTE if remote_only else zenoh.Locality.ANY
        return self.session.declare_subscriber(f"{PREFIX}/{quote(self.scene, safe='')}/*/*", on_sample,
                                               allowed_origin=origin)

    def query(self, kind: str, timeout: float) -> list[tuple[str, bytes]]:
        """What the bus answers for every frame's ``kind`` (``static``, ``keyframes``: their
        publishers' frames; ``samples``: a bridged service's live frames): ``[(frame, payload)]``."""
        found = []
        for reply in self.session.get(self.keys(kind), timeout=timeout):
            if reply.ok is not None:
                try:
                    found.append((frame_of(reply.ok.key_expr)[1], reply.ok.payload.to_bytes()))
                except ft.FrameTreeError as exc:
                    log.warning("ignored a bus reply: %s", exc)
        return found

    def endpoints(self) -> dict[str, Any]:
        """The session's transport as configured: ``listen`` and ``connect`` (lists of zenoh
        endpoints, e.g. ``tls/127.0.0.1:7447``) and ``multicast`` (whether multicast scouting
        is on)."""
        def listed(key: str) -> list[str]:
            value = json.loads(self._config.get_json(key) or "null") or []
            return [e for v in value.values() for e in v] if isinstance(value, dict) else list(value)

        multicast = json.loads(self._config.get_json("scouting/multicast/enabled") or "null")
        return {"listen": listed("listen/endpoints"), "connect": listed("connect/endpoints"),
                "multicast": multicast is not False}

    def close(self) -> None:
        """Close the zenoh session (its publishers and subscribers with it)."""
        if not self.session.is_closed():
            self.session.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Bus(scene={self.scene!r})"
