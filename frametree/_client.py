"""``Client``: talk to a ``frametree serve`` service as if it were a local tree.

The client answers with the library's own types (``Transform``, numpy arrays) and
raises the library's own exceptions, so code reads the same against a file or a
server::

    client = frametree.Client("http://127.0.0.1:8000")
    tf = client.pose("prop", relative_to="scene")        # a frametree.Transform
    client.set_frame("tool", parent="flange", transform=tf)
    for event in client.events():                         # follow the tree live
        print(event.kind, event.frame, event.transform)

Errors are mapped in one place (``frametree._http.raise_for``): 404 ``UnknownFrameError``,
409 ``CycleError``, ``FrameHasChildrenError`` or ``NoPathError``, 422 ``SceneError`` (a
frame body) or ``TransformError`` (points), anything else ``FrameTreeError``. Each
carries ``status`` and ``error`` (the service's code) and says what the service said.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Self, TypeVar

import httpx
import numpy as np

import frametree as ft

from . import _requests as _r
from ._http import Event, EventStream, raise_for

if TYPE_CHECKING:
    from ._mirror import Mirror

T = TypeVar("T")

__all__ = ["Client", "FrameInfo", "Event", "EventStream"]


_transform = _r.transform


@dataclass(frozen=True)
class FrameInfo:
    """One frame as the service holds it.

    ``transform`` is the edge ``tf_parent_frame`` (identity for a root); ``created``
    is set on the reply to ``set_frame`` (``None`` elsewhere).
    """

    name: str
    parent: str | None
    transform: ft.Transform
    children: list[str]
    metadata: dict[str, Any]
    created: bool | None = None

    @classmethod
    def _from_json(cls, data: Mapping[str, Any]) -> FrameInfo:
        return cls(data["name"], data["parent"], _transform(data["transform"]), list(data["children"]),
                   dict(data.get("metadata") or {}), data.get("created"))


# --------------------------------------------------------------------------- the client
class Client:
    """A frametree service at ``url`` (``AsyncClient`` is the same for asyncio).

    Parameters
    ----------
    url : str
        Where the service listens, e.g. ``"http://127.0.0.1:8000"``.
    token : str, optional
        Bearer token, sent with every request.
    timeout : float
        Seconds to wait for a reply (writes wait for their fsync).
    verify : bool, path or ssl.SSLContext
        For ``https://``: how the service's certificate is checked. ``True`` (default): against
        the system's trusted CAs; a path: against that CA bundle (PEM), e.g. the CA that signed
        ``serve --tls-cert``; an ``ssl.SSLContext``: as it says; ``False``: not at all (tests only).
    cert : path or (path, path), optional
        A client certificate (and its key) for a service that asks for one
        (``serve --tls-client-ca``: mutual TLS).

    Examples
    --------
    >>> with frametree.Client("http://127.0.0.1:8000") as c:  # doctest: +SKIP
    ...     c.pose("prop", relative_to="scene").translation
    array([50.  ,  0.  , 86.60254038])
    """

    def __init__(self, url: str, token: str | None = None, *, timeout: float = 30.0,
                 verify: _r.Verify = True, cert: _r.ClientCert | None = None) -> None:
        self.url = url.rstrip("/")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._headers = headers
        self._timeout = timeout
        self._verify = _r.tls_context(self.url, verify, cert)
        self._http = httpx.Client(base_url=self.url, headers=headers, timeout=timeout, verify=self._verify)

    # ------------------------------------------------------------------ plumbing
    def close(self) -> None:
        """Close the connection pool."""
        self._http.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Client({self.url!r})"

    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        try:
            response = self._http.request(method, path, **kwargs)
        except httpx.HTTPError as exc:
            raise _r.unreachable(self.url, exc) from exc
        raise_for(response)
        return response

    def _run(self, call: _r.Call[T]) -> T:
        return call.read(self._request(call.method, call.path, **call.kwargs))

    # ------------------------------------------------------------------ reads
    def health(self) -> dict[str, Any]:
        """``GET /health``: status, frame count, commits."""
        return self._run(_r.health())

    def frames(self) -> dict[str, str | None]:
        """Every frame name mapped to its parent (``None`` for a root), in file order."""
        return self._run(_r.frames())

    def frame(self, name: str) -> FrameInfo:
        """One frame: parent, ``tf_parent_frame``, children, metadata."""
        return self._run(_r.frame(name, FrameInfo._from_json))

    def __contains__(self, name: object) -> bool:
        if not isinstance(name, str):
            return False
        try:
            self.frame(name)
        except ft.UnknownFrameError:
            return False
        return True

    def pose_report(self, frame: str, relative_to: str, at: float | None = None, *,
                    wait: float | None = None) -> dict[str, Any]:
        """``GET /pose``: the JSON of ``frametree where --format json`` (at time ``at``).

        With ``wait`` (seconds), the service answers as soon as the data is there, or
        raises ``TransformTimeoutError`` (saying what was missing) once ``wait`` passed.
        """
        return self._run(_r.pose_report(frame, relative_to, at, wait, self._timeout))

    def pose(self, frame: str, relative_to: str, at: Any = None, *, wait: float | None = None) -> ft.Transform:
        """``tf_ref_frame``: the pose of ``frame`` in ``relative_to``, as a ``Transform``.

        ``at`` is a time or an array of times (one round trip, a stacked answer);
        ``wait`` as in ``pose_report``.
        """
        return self._run(_r.pose(frame, relative_to, at, wait, self._timeout))

    def poses(self, frames: Sequence[str], relative_to: str, at: Any = None, *,
              wait: float | None = None) -> ft.Transform | list[ft.Transform]:
        """``POST /poses``: each of ``frames`` in ``relative_to``, in one round trip.

        The answer has the shape of ``FrameTree.poses``: at one time (or ``at=None``)
        one stacked ``Transform``, ``out[k]`` being ``frames[k]``; at an array of N times
        a list with one stack of N poses per frame, ``out[k][j]`` being ``frames[k]`` at
        time ``j``. ``wait`` as in ``pose_report`` (for every frame).
        """
        return self._run(_r.poses(frames, relative_to, at, wait, self._timeout))

    def snapshot(self) -> dict[str, Any]:
        """``GET /snapshot``: every frame with its edge or samples, and the ``seq`` it reflects."""
        return self._run(_r.snapshot())

    def transform_points(self, points: Any, from_frame: str, to_frame: str) -> np.ndarray:
        """Points written in ``from_frame`` ((3,) or (N, 3)), expressed in ``to_frame``."""
        return self._run(_r.transform_points(points, from_frame, to_frame))

    def scene_text(self) -> str:
        """``GET /scene``: the scene file as saved (YAML text)."""
        return self._run(_r.scene_text())

    def stats(self) -> dict[str, Any]:
        """``GET /stats``: per live or moving frame, its rate, delay, samples held and publisher."""
        return self._run(_r.stats())

    # ------------------------------------------------------------------ writes
    def set_frame(self, name: str, parent: str | None = None, transform: ft.Transform | None = None,
                  metadata: Mapping[str, Any] | None = None, **pose_form: Any) -> FrameInfo:
        """Create or replace ``name`` (a PUT: the frame becomes exactly what is given).

        Give the pose as a ``Transform`` (sent as its exact dual quaternion), or as
        the scene schema's keywords: ``translation=[x, y, z]``, ``rotation={...}``
        (any form, angles in the file's unit unless ``units={"angle": "rad"}``),
        ``dual_quaternion={...}`` or ``matrix=[[...]]``. Returns the frame as stored,
        with ``created`` telling whether it is new.
        """
        return self._run(_r.set_frame(name, parent, transform, metadata, pose_form, FrameInfo._from_json))

    def add_samples(self, samples: Any = (), *, declare: Any = (), source: str | None = None) -> dict[str, Any]:
        """``POST /samples``: declare live frames and add samples to them, all or nothing.

        ``samples`` are dicts ``{"frame", "stamp", <pose form>}`` or stacks ``{"frame",
        "stamps", "dual_quaternions"}`` (see ``sample_list``; lists or arrays);
        ``declare`` dicts ``{"frame", "parent", "interpolation"}`` (or ``{"frame", "parent",
        "static": True}``: a static live frame, whose pose is its last sample sent, at every
        time). Samples live in the service's memory only, within its history window. Returns ``{"accepted", "seq"}``:
        ``accepted`` counts the samples taken, every one sent (0 for empty stacks of live
        frames, which change nothing); a sample the window would drop at once (older
        than the window before its frame's newest sample, held or sent with it) is
        refused with the whole batch, as is a stack, empty or not, of a frame that is
        not live. ``seq`` is the batch's event (the latest event if nothing changed).
        ``source`` names the publisher (``GET /stats``, ``frametree monitor`` show it).

        When every item is a stack, the batch is sent packed (raw float64,
        ``application/x-frametree-samples``): the same samples, checked the same way,
        several times cheaper for the service to take than JSON numbers.
        """
        return self._run(_r.add_samples(samples, declare, source))

    def clear_samples(self, frame: str | Iterable[str] | None = None) -> dict[str, Any]:
        """``DELETE /samples``: drop every sample of live ``frame`` (a name or several; ``None``:
        every live frame), which stays declared (tf2's answer to a clock that jumped back).
        Returns ``{"cleared": [names], "seq"}``, ``seq`` being the ``cleared`` event mirrors
        apply."""
        return self._run(_r.clear_samples(frame))

    @staticmethod
    def sample_list(frame: str, transforms: ft.Transform, stamps: Any) -> list[dict[str, Any]]:
        """Samples of ``frame`` for ``add_samples``: a stack of transforms at as many stamps
        (sent as one stack ``{"frame", "stamps", "dual_quaternions"}``, the fast form)."""
        dq = np.asarray(transforms.dual_quaternion, dtype=float).reshape(-1, 8)
        times = np.atleast_1d(np.asarray(stamps, dtype=float))
        if len(dq) != len(times):
            raise ft.TransformError(f"expected one stamp per transform, got {len(times)} stamps and {len(dq)} transforms")
        return [{"frame": frame, "stamps": times.tolist(), "dual_quaternions": dq.tolist()}]

    def mirror(self, *, timeout: float = 10.0) -> Mirror:
        """A local replica of the served tree kept up to date from the event stream (a
        ``frametree.Mirror``: tf2's TransformListener); ready when this returns."""
        from ._mirror import Mirror
        return Mirror(self.url, self._headers, timeout=timeout, verify=self._verify)

    def joints(self) -> dict[str, Any]:
        """``GET /joints``: ``{"units": ..., "joints": {name: {frame, type, axis, position, limits, mimic}}}``."""
        return self._run(_r.joints())

    def set_joints(self, positions: Mapping[str, float], *, clamp: bool = False) -> dict[str, Any]:
        """``PUT /joints``: move several joints at once, all or none, values in the file's angle unit
        (length unit for prismatic joints); returns the joints as stored and the frames that ``moved``."""
        return self._run(_r.set_joints(positions, clamp))

    def remove_frame(self, name: str, *, children: str = "refuse") -> None:
        """Remove ``name``; ``children`` is ``refuse``, ``delete`` or ``reparent`` (a live frame:
        ``delete`` removes the live frames below it, ``reparent`` is refused)."""
        self._run(_r.remove_frame(name, children))

    # ------------------------------------------------------------------ events
    def events(self, *, timeout: float | None = None, last_event_id: str | None = None,
               packed: bool = False) -> EventStream:
        """Follow the tree live: an iterator of ``Event``, one per committed change.

        The subscription is live when this returns (changes made after it are all
        seen). ``timeout`` bounds the wait for the next event (``None``: forever);
        when it passes, ``TimeoutError`` is raised and the stream is closed. Close it
        (or use ``with``) when done. A commit that changed many frames arrives as one
        ``bulk`` event, and a client that fell too far behind (10 000 events) gets one
        ``resync`` event in place of those it missed; after either
        (``event.needs_resync``), read the tree again with ``frames()``.
        With ``last_event_id`` (an ``Event.id``), the stream resumes after that event:
        none lost, none repeated, or one ``resync`` first if the service no longer
        keeps them all (or restarted). With ``packed``, ``samples`` events carry their
        samples packed (``GET /events?samples=packed``); ``event.samples()`` reads either.
        """
        return EventStream(self.url, self._headers, timeout, last_event_id, packed, verify=self._verify)
