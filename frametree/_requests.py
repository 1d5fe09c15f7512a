"""What ``Client`` and ``AsyncClient`` send and how they read the replies, in one place.

Each call of the API is a ``Call``: the request (method, path, keyword arguments for
httpx) and the function that turns the reply into the library's types. The two clients
only differ in how they send it (``httpx.Client`` or ``httpx.AsyncClient``), so the
request and response code exists once; ``SSE`` reads ``GET /events`` lines for both
event streams.
"""

from __future__ import annotations

import json
import os
import ssl
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar
from urllib.parse import quote

import httpx
import numpy as np

import frametree as ft

from . import _packed

__all__ = ["Call", "SSE", "unreachable", "frame_path", "tls_context", "Verify", "ClientCert"]

T = TypeVar("T")

#: How a client checks the service's certificate: ``True`` (the system's trusted CAs), a CA bundle
#: file (PEM), an ``ssl.SSLContext`` of your own, or ``False`` (no check: for tests only).
Verify = bool | str | os.PathLike[str] | ssl.SSLContext
#: A client certificate for a service that asks for one (mutual TLS): a PEM file holding the
#: certificate and its key, or a pair (certificate file, key file).
ClientCert = str | os.PathLike[str] | tuple[str | os.PathLike[str], str | os.PathLike[str]]


def tls_context(url: str, verify: Verify = True, cert: ClientCert | None = None) -> ssl.SSLContext | bool:
    """What httpx is given as ``verify`` for ``url``: an ``ssl.SSLContext`` built once per client.

    A CA bundle or client certificate that cannot be read is a ``FrameTreeError`` naming the
    file, here rather than at the first request. Plain ``http://`` with the defaults stays
    ``True`` (no context to build).

    Raises
    ------
    FrameTreeError
        A CA bundle, certificate or key that cannot be read, or ``verify=False`` with a ``cert``.
    """
    if isinstance(verify, ssl.SSLContext):
        context = verify
    elif verify is False:
        if cert is not None:
            raise ft.FrameTreeError("cert: expected verify=True or a CA bundle with a client certificate, got "
                                    "verify=False (a client certificate sent to an unchecked service)")
        return False
    elif verify is True and cert is None and not url.lower().startswith("https:"):
        return True
    else:
        cafile = None if isinstance(verify, bool) else os.fspath(verify)
        try:
            context = ssl.create_default_context(cafile=cafile)
        except (OSError, ssl.SSLError) as exc:
            raise ft.FrameTreeError(f"verify: expected a readable CA bundle (PEM), got {cafile!r}: "
                                    f"{getattr(exc, 'strerror', None) or exc}") from None
    if cert is not None:
        certfile, keyfile = (cert if isinstance(cert, tuple) else (cert, None))
        try:
            context.load_cert_chain(os.fspath(certfile), None if keyfile is None else os.fspath(keyfile))
        except (OSError, ssl.SSLError) as exc:
            raise ft.FrameTreeError(f"cert: expected a readable certificate and key (PEM), got {cert!r}: "
                                    f"{getattr(exc, 'strerror', None) or exc}") from None
    return context


def _json(response: httpx.Response) -> Any:
    return response.json()


@dataclass(frozen=True)
class Call(Generic[T]):
    """One request and how to read its (successful) reply as a ``T``."""

    method: str
    path: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    read: Callable[[httpx.Response], T] = _json


def unreachable(url: str, exc: httpx.HTTPError) -> ft.FrameTreeError:
    """The error for a service that did not answer (with a hint for the two TLS mistakes)."""
    hint = ""
    if "CERTIFICATE_VERIFY_FAILED" in str(exc):
        hint = " (expected a certificate signed by a CA this client trusts: verify=CA_BUNDLE, or --ca FILE)"
    elif url.lower().startswith("http:") and isinstance(exc, httpx.RemoteProtocolError):
        hint = " (an HTTPS service? try https://)"
    err = ft.FrameTreeError(f"frametree service at {url}: {type(exc).__name__}: {exc}{hint}")
    err.status = None  # type: ignore[attr-defined]
    err.error = "unreachable"  # type: ignore[attr-defined]
    return err


def frame_path(name: str) -> str:
    segment = quote(name, safe="")
    if segment in (".", ".."):  # a URL would drop these as dot segments; %2E is the same name
        segment = segment.replace(".", "%2E")
    return "/frames/" + segment


def _json_then(parse: Callable[[Any], T]) -> Callable[[httpx.Response], T]:
    return lambda response: parse(response.json())


def transform(report: Mapping[str, Any]) -> ft.Transform:
    dq = report["dual_quaternion"]
    return ft.Transform.from_dual_quaternion([*dq["real"], *dq["dual"]])


# --------------------------------------------------------------------------- reads
def health() -> Call[dict[str, Any]]:
    return Call("GET", "/health")


def frames() -> Call[dict[str, str | None]]:
    return Call("GET", "/frames", read=_json_then(lambda r: {f["name"]: f["parent"] for f in r["frames"]}))


def frame(name: str, info: Callable[[Any], T]) -> Call[T]:
    return Call("GET", frame_path(name), read=_json_then(info))


def _waiting(params: dict[str, Any], wait: float | None, timeout: float) -> dict[str, Any]:
    """The keyword arguments of a read that may wait ``wait`` seconds: the ``wait`` query
    parameter, and a reply timeout that outlasts it."""
    if wait is None:
        return {"params": params}
    return {"params": {**params, "wait": repr(float(wait))}, "timeout": timeout + float(wait)}


def pose_report(frame: str, relative_to: str, at: float | None, wait: float | None,
                timeout: float) -> Call[dict[str, Any]]:
    params: dict[str, Any] = {"frame": frame, "relative_to": relative_to}
    if at is not None:
        params["at"] = repr(float(at))
    return Call("GET", "/pose", _waiting(params, wait, timeout))


def pose(frame: str, relative_to: str, at: Any, wait: float | None, timeout: float) -> Call[ft.Transform]:
    """``pose``: one ``GET /pose``, or ``POST /poses`` for an array of times (a stacked answer)."""
    if at is not None and np.ndim(at) > 0:
        many = poses([frame], relative_to, at, wait, timeout)
        return Call(many.method, many.path, many.kwargs, read=lambda r: _first(many.read(r)))
    return Call("GET", "/pose", pose_report(frame, relative_to, at, wait, timeout).kwargs, read=_json_then(transform))


def _first(answer: ft.Transform | list[ft.Transform]) -> ft.Transform:
    return answer[0] if isinstance(answer, list) else answer


def poses(frames: Sequence[str], relative_to: str, at: Any, wait: float | None,
          timeout: float) -> Call[ft.Transform | list[ft.Transform]]:
    """``POST /poses``, answered in the shape of ``FrameTree.poses``: one stack at one time, a
    list of stacks (one per frame) at an array of times."""
    many = at is not None and np.ndim(at) > 0
    times = None if at is None else (np.asarray(at, dtype=float).tolist() if many else float(at))

    def read(reply: Any) -> ft.Transform | list[ft.Transform]:
        rows = [np.asarray(p["dual_quaternion"], dtype=float) for p in reply["poses"]]
        if many:
            return [ft.Transform.from_dual_quaternion(row) for row in rows]
        return ft.Transform.from_dual_quaternion(np.reshape(rows, (-1, 8)))

    body = {"frames": list(frames), "relative_to": relative_to, "at": times}
    return Call("POST", "/poses", {"json": body, **_waiting({}, wait, timeout)}, read=_json_then(read))


def snapshot() -> Call[dict[str, Any]]:
    return Call("GET", "/snapshot")


def transform_points(points: Any, from_frame: str, to_frame: str) -> Call[np.ndarray]:
    arr = np.asarray(points, dtype=float)
    if arr.shape != (3,) and (arr.ndim != 2 or arr.shape[1:] != (3,)):
        raise ft.TransformError(f"points: expected shape (3,) or (N, 3), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ft.TransformError("points: expected finite numbers, got NaN or infinity")

    def read(reply: Any) -> np.ndarray:
        out = np.asarray(reply["points"], dtype=float).reshape(-1, 3)
        return out[0] if arr.ndim == 1 else out

    body = {"points": np.atleast_2d(arr).tolist(), "from_frame": from_frame, "to_frame": to_frame}
    return Call("POST", "/transform", {"json": body}, read=_json_then(read))


def scene_text() -> Call[str]:
    return Call("GET", "/scene", read=lambda r: str(r.text))


def joints() -> Call[dict[str, Any]]:
    return Call("GET", "/joints")


def stats() -> Call[dict[str, Any]]:
    return Call("GET", "/stats")


# --------------------------------------------------------------------------- writes
def set_frame(name: str, parent: str | None, transform_: ft.Transform | None, metadata: Mapping[str, Any] | None,
              pose_form: dict[str, Any], info: Callable[[Any], T]) -> Call[T]:
    body: dict[str, Any] = dict(pose_form)
    if transform_ is not None:
        if pose_form.keys() & {"translation", "rotation", "dual_quaternion", "matrix"}:
            raise TypeError("set_frame: give the pose as transform= or as pose keywords, not both")
        dq = np.asarray(transform_.dual_quaternion, dtype=float)
        if parent is not None or not np.array_equal(dq, [1, 0, 0, 0, 0, 0, 0, 0]):
            body["dual_quaternion"] = {"real": dq[:4].tolist(), "dual": dq[4:].tolist()}
    if parent is not None:
        body["parent"] = parent
    if metadata is not None:
        body["metadata"] = dict(metadata)
    return Call("PUT", frame_path(name), {"json": body}, read=_json_then(info))


def add_samples(samples: Any, declare: Any, source: str | None) -> Call[dict[str, Any]]:
    items, declare = list(samples), list(declare)
    params = {} if source is None else {"source": source}
    if items and all(isinstance(s, Mapping) and set(s) == {"frame", "stamps", "dual_quaternions"} for s in items):
        body = _packed.pack(((s["frame"], s["stamps"], s["dual_quaternions"]) for s in items), declare)
        return Call("POST", "/samples", {"content": body, "headers": {"Content-Type": _packed.MEDIA_TYPE},
                                         "params": params})
    return Call("POST", "/samples", {"json": {"declare": declare, "samples": items}, "params": params})


def clear_samples(frame: str | Iterable[str] | None) -> Call[dict[str, Any]]:
    frames = None if frame is None else [frame] if isinstance(frame, str) else list(frame)
    return Call("DELETE", "/samples", {"params": {} if frames is None else {"frame": frames}})


def set_joints(positions: Mapping[str, float], clamp: bool) -> Call[dict[str, Any]]:
    return Call("PUT", "/joints", {"json": {"positions": dict(positions), "clamp": clamp}})


def remove_frame(name: str, children: str) -> Call[None]:
    params = {} if children == "refuse" else {"children": children}
    return Call("DELETE", frame_path(name), {"params": params}, read=lambda r: None)


# --------------------------------------------------------------------------- events
def events_request(headers: Mapping[str, str], last_event_id: str | None, packed: bool
                   ) -> tuple[dict[str, str], dict[str, str]]:
    """The headers and query parameters of ``GET /events``."""
    sent = dict(headers) if last_event_id is None else {**headers, "Last-Event-ID": last_event_id}
    return sent, ({"samples": "packed"} if packed else {})


class SSE(Generic[T]):
    """Server-sent events, a line at a time: ``feed`` returns the event (made by ``event``: the
    client's ``Event``) a blank line ends."""

    def __init__(self, event: Callable[[dict[str, Any], str | None], T]) -> None:
        self._event = event
        self._data: list[str] = []  # an event's data lines; the event field repeats data's kind
        self._id: str | None = None

    def feed(self, line: str) -> T | None:
        if line == "":
            if not self._data:
                return None
            data, event_id = self._data, self._id
            self._data, self._id = [], None
            return self._event(json.loads("\n".join(data)), event_id)
        if line.startswith(":"):
            return None
        key, _, value = line.partition(":")
        if key == "data":
            self._data.append(value[1:] if value.startswith(" ") else value)
        elif key == "id":
            self._id = value.strip()
        return None
