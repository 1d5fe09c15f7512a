"""The HTTP endpoints, thin: read the request, call the store or the tree, reply JSON.

Readers run as ``async`` functions on the event loop and never await while they use
the committed tree, so each one sees a single consistent tree. Writers hand their
change to the store and reply only once it is on disk. Request bodies are read here,
bounded in size and time, and checked in full before the store sees them: frame bodies
by ``frametree.parse_frame``, the same code that checks scene files. Work that grows
with the body (parsing, validation, transforming points) runs in a worker thread, so
one big request does not stall the others.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse, Response, StreamingResponse
from starlette.concurrency import run_in_threadpool

import frametree as ft

from .auth import Guard, source_of
from .errors import ERROR_SCHEMA, HTTPProblem
from .events import Broker, sse_stream
from .store import LiveScene, frame_view
from .waiting import WAIT_HELP, answerable

__all__ = ["Context", "make_router", "MAX_NAME_LENGTH", "MAX_BODY_BYTES", "MAX_POINTS",
           "MAX_METADATA_VALUES", "BODY_SECONDS"]

#: Longest frame name a PUT accepts.
MAX_NAME_LENGTH = ft.MAX_NAME_LENGTH
#: Largest request body accepted (413 beyond).
MAX_BODY_BYTES = 4 * 1024 * 1024
#: Most points one ``POST /transform`` takes (413 beyond).
MAX_POINTS = 100_000
#: Most keys and values (counted at every level) in one frame's metadata (413 beyond).
MAX_METADATA_VALUES = 10_000
#: Seconds a request body may take to arrive (408 beyond).
BODY_SECONDS = 30.0


@dataclass
class Context:
    """What the endpoints share: set up by ``create_app``, the store filled in at startup."""

    guard: Guard
    broker: Broker
    max_body_bytes: int = MAX_BODY_BYTES
    store: LiveScene | None = None

    def live(self) -> LiveScene:
        if self.store is None:
            raise HTTPProblem(503, "scene_unavailable", "the service is not ready")
        return self.store


#: Numbers one piece of a ``BigJSON`` reply renders at a time (about a millisecond).
PIECE_NUMBERS = 2048


def _dumps(value: Any) -> str:
    try:
        return json.dumps(value, ensure_ascii=False, allow_nan=False, separators=(",", ":"), default=str)
    except ValueError:  # (rendered in the endpoint, so this becomes a 422)
        raise ft.TransformError("the result is not finite: a value overflowed (expected finite numbers)") from None


class JSON(JSONResponse):
    """JSON replies; values JSON cannot hold (dates in metadata) are written as strings."""

    def render(self, content: Any) -> bytes:
        return _dumps(content).encode("utf-8")


class BigJSON(JSON):
    """``JSON`` for a reply that grows with the request (rendered in a worker thread), written a
    piece at a time: no single call holds the GIL, and with it the event loop, for long (one
    ``json.dumps`` of a million samples holds it for a second). Numpy arrays in ``content``
    are written as lists, ``PIECE_NUMBERS`` numbers at a time. The same text as ``JSON``."""

    def render(self, content: Any) -> bytes:
        out: list[str] = []
        _pieces(content, out)
        return "".join(out).encode("utf-8")


def _pieces(value: Any, out: list[str]) -> None:
    """Append ``value``'s JSON text to ``out``, in pieces of at most ``PIECE_NUMBERS`` numbers."""
    if isinstance(value, dict) and value:
        sep = "{"
        for key, item in value.items():
            out.append(f"{sep}{_dumps(key)}:")
            _pieces(item, out)
            sep = ","
        out.append("}")
    elif isinstance(value, np.ndarray):
        if value.size <= PIECE_NUMBERS:
            out.append(_dumps(value.tolist()))
            return
        step = max(1, PIECE_NUMBERS // value[0].size)
        out.append("[" + ",".join(_dumps(value[i:i + step].tolist())[1:-1] for i in range(0, len(value), step)) + "]")
    elif isinstance(value, list) and value and isinstance(value[0], (dict, list, np.ndarray)):
        sep = "["
        for item in value:
            out.append(sep)
            _pieces(item, out)
            sep = ","
        out.append("]")
    elif isinstance(value, list) and len(value) > PIECE_NUMBERS:
        out.append("[" + ",".join(_dumps(value[i:i + PIECE_NUMBERS])[1:-1]
                                  for i in range(0, len(value), PIECE_NUMBERS)) + "]")
    else:
        out.append(_dumps(value))


def _errors(*statuses: int) -> dict[int | str, dict[str, Any]]:
    return {s: {"description": "error", "content": {"application/json": {"schema": ERROR_SCHEMA}}}
            for s in statuses}


def check_name(name: str, *, creating: bool = False) -> str:
    """Refuse empty names (always) and, for a new frame, overlong or unprintable ones."""
    if not name:
        raise HTTPProblem(422, "invalid_name", "frame name: expected a non-empty name, got ''")
    if creating:
        problem = ft.frame_name_problem(name)  # the library's one rule for names
        if problem:
            raise HTTPProblem(422, "invalid_name", problem)
        if name != name.strip():
            raise HTTPProblem(422, "invalid_name", "frame name: expected no leading or trailing spaces "
                              f"in a new frame's name, got {name[:80]!r}")
    return name


# --------------------------------------------------------------------------- bodies
class _NotFinite(ValueError):
    """A JSON number beyond the float range (``1e400``), which JSON parses as infinity."""


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NotFinite(f"expected finite numbers, got {text[:40]} (beyond the float range)")
    return value


def _reject_constant(value: str) -> Any:
    raise ValueError(f"{value} is not a JSON number")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def _nodes(value: Any) -> Iterator[tuple[tuple[str | int, ...], Any]]:
    """Every node of parsed JSON with its path, keys included (iterative: any depth)."""
    stack: list[tuple[tuple[str | int, ...], Any]] = [((), value)]
    while stack:
        path, node = stack.pop()
        yield path, node
        if isinstance(node, dict):
            for key, item in node.items():
                yield (*path, key), key
                stack.append(((*path, key), item))
        elif isinstance(node, list):
            stack.extend(((*path, i), item) for i, item in enumerate(node))


def _is_utf8(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def media_type(request: Request) -> str:
    """The request's ``Content-Type`` without its parameters, in lower case."""
    return request.headers.get("content-type", "").partition(";")[0].strip().lower()


async def read_body(request: Request, limit: int, also: str | None = None) -> bytes:
    """The raw body of a JSON request (or of media type ``also``): 415 unless JSON (or
    ``also``), 413 over ``limit`` bytes, 408 if slow."""
    ctype = request.headers.get("content-type", "")
    media = media_type(request)
    if media != "application/json" and not (media.startswith("application/") and media.endswith("+json")) \
            and media != also:
        raise HTTPProblem(415, "unsupported_media_type", f"Content-Type: expected application/json"
                          f"{f' or {also}' if also else ''}, got {repr(ctype[:80]) if ctype else 'none'}")
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise HTTPProblem(413, "too_large", f"request body: expected at most {limit} bytes, got {declared}")
    chunks = []
    size = 0
    try:
        async with asyncio.timeout(BODY_SECONDS):
            async for chunk in request.stream():
                size += len(chunk)
                if size > limit:
                    raise HTTPProblem(413, "too_large", f"request body: expected at most {limit} bytes, got more")
                chunks.append(chunk)
    except TimeoutError:
        raise HTTPProblem(408, "timeout", f"request body: expected all of it within {BODY_SECONDS:g} s, "
                          f"got {size} bytes") from None
    return b"".join(chunks)


def parse_json(raw: bytes, refuse: Callable[[str, tuple[str | int, ...]], Exception],
               what: str = "request body") -> Any:
    """``raw`` (``what``, for messages) as JSON (CPU-bound: call in a worker thread).

    Bad JSON is 400. Values JSON can spell but a scene file cannot hold are refused
    with ``refuse(message, location)``: numbers beyond the float range (JSON reads
    ``1e400`` as infinity) and strings with a lone surrogate (``"\\ud800"``).
    """
    if not raw.strip():
        raise HTTPProblem(400, "malformed_json", f"{what}: expected a JSON object, got an empty body")
    try:
        text = raw.decode("utf-8")  # strictly: JSON is UTF-8, and encoded surrogates are not
        body = json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float,
                          object_pairs_hook=_no_duplicates)
    except _NotFinite as exc:
        raise refuse(str(exc), ()) from None
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise HTTPProblem(400, "malformed_json", f"{what}: expected UTF-8 JSON, got bytes that are not "
                          f"({exc})") from None
    if "\\u" not in text:  # a lone surrogate can only come from a \uXXXX escape
        return body
    for path, node in _nodes(body):
        if isinstance(node, str) and not _is_utf8(node):
            where = tuple(p if isinstance(p, int) or _is_utf8(p) else ascii(p) for p in path)
            raise refuse(f"expected text (UTF-8), got a string with a lone surrogate: {node[:40]!r}", where)
    return body


def _frame_problem(message: str, location: tuple[str | int, ...]) -> Exception:
    return ft.SceneError(ft.Problem(message, location=location))


def _request_problem(message: str, location: tuple[str | int, ...]) -> Exception:
    where = ".".join(map(str, location))
    return HTTPProblem(422, "invalid_request", f"{where + ': ' if where else ''}{message}")


def _object(body: Any, what: str) -> dict[str, Any]:
    if not isinstance(body, dict):
        raise HTTPProblem(400, "malformed_json", f"{what}: expected a JSON object, got {type(body).__name__}")
    return body


def _angle_unit(units: Any, angle_unit: str, length_unit: str | None) -> str:
    """The angle unit of a PUT body: its own ``units.angle``, else the file's.

    ``parse_frame`` checks the angle unit itself; lengths are not converted, so a body
    may only name the scene's own length unit.
    """
    if units is None:
        return angle_unit
    if not isinstance(units, dict) or set(units) - {"angle", "length"}:
        raise ft.SceneError(ft.Problem(
            f"expected units {{angle: deg|rad, length: LABEL}}, got {json.dumps(units)[:80]}", location=("units",)))
    length = units.get("length")
    if length is not None and length != length_unit:
        raise ft.SceneError(ft.Problem(
            f"expected the scene's length unit {length_unit!r} (frametree does not convert "
            f"lengths), got {json.dumps(length)[:40]}", location=("units", "length")))
    return units.get("angle", angle_unit)


def _points(value: Any) -> tuple[list[list[float]], bool]:
    """``points`` as a list of [x, y, z] (and whether one bare point was given)."""
    def number(v: Any) -> bool:
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            return False
        try:
            return math.isfinite(v)
        except OverflowError:  # an integer too large for a float
            return False

    if isinstance(value, list) and len(value) == 3 and all(number(v) for v in value):
        return [value], True
    if not isinstance(value, list):
        raise ft.TransformError(f"points: expected a list of [x, y, z], got {type(value).__name__}")
    if len(value) > MAX_POINTS:
        raise HTTPProblem(413, "too_large", f"points: expected at most {MAX_POINTS} points a request, "
                          f"got {len(value)} (send them in parts)")
    for i, p in enumerate(value):
        if not (isinstance(p, list) and len(p) == 3 and all(number(v) for v in p)):
            raise ft.TransformError(f"points[{i}]: expected 3 finite numbers [x, y, z], got {json.dumps(p)[:80]}")
    return value, False


def _frame_request(raw: bytes, angle_unit: str, length_unit: str | None,
                   ) -> tuple[str | None, ft.Transform, dict[str, Any]]:
    """A PUT body checked in full (a worker thread): parent, pose, metadata."""
    body = dict(_object(parse_json(raw, _frame_problem), "frame body"))
    angle_unit = _angle_unit(body.pop("units", None), angle_unit, length_unit)
    values = sum(1 for _ in itertools.islice(_nodes(body.get("metadata")), MAX_METADATA_VALUES + 1))
    if values > MAX_METADATA_VALUES:
        raise HTTPProblem(413, "too_large", f"metadata: expected at most {MAX_METADATA_VALUES} keys and values, "
                          "got more (keep bulk data in a file the metadata names)")
    return ft.parse_frame(body, angle_unit=angle_unit)


def _transform_request(raw: bytes) -> tuple[list[list[float]], bool, str, str]:
    """A POST /transform body checked in full (a worker thread): points, single, from, to."""
    if raw.count(b"[") > MAX_POINTS + 64:  # each point opens one: refuse before parsing them all
        raise HTTPProblem(413, "too_large", f"points: expected at most {MAX_POINTS} points a request, "
                          "got more (send them in parts)")
    body = _object(parse_json(raw, _request_problem), "transform body")
    extra = set(body) - {"points", "from_frame", "to_frame"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"unknown key(s) {sorted(extra)} (expected points, "
                          "from_frame, to_frame)")
    points, single = _points(body.get("points"))
    return points, single, _string(body, "from_frame"), _string(body, "to_frame")


def _transform_reply(tf: ft.Transform, points: list[list[float]], single: bool, src: str, dst: str) -> JSON:
    """The reply to POST /transform, computed and rendered in a worker thread."""
    out = tf.apply(points).tolist() if points else []
    return JSON({"points": out[0] if single else out, "from_frame": src, "to_frame": dst})


def _string(body: dict[str, Any], key: str) -> str:
    value = body.get(key)
    if not isinstance(value, str) or not value:
        raise HTTPProblem(422, "invalid_request", f"{key}: expected a frame name, got {json.dumps(value)[:80]}")
    return value


# --------------------------------------------------------------------------- the router
def make_router(ctx: Context, frame_schema: dict[str, Any] | None = None) -> APIRouter:
    """All endpoints, bound to ``ctx``."""
    router = APIRouter()
    # Open reads carry no dependency at all (cheaper per request, and no lock in the docs).
    reads = [Depends(ctx.guard.read)] if ctx.guard.token_reads else []
    writes = [Depends(ctx.guard.write)]

    @router.get("/health", summary="200 when the scene is loaded and the service ready; "
                "under --token-reads, only that without the token")
    async def health(request: Request) -> JSON:
        store = ctx.live()
        if not ctx.guard.grants(request.headers.get("authorization")):
            return JSON({"status": "ok"})
        return JSON({"status": "ok", "frames": len(store.tree), "commits": store.commits,
                     "events": ctx.broker.seq, "file_ok": store.broken is None,
                     **({"file_problem": store.broken} if store.broken else {})})

    @router.get("/frames", dependencies=reads, responses=_errors(401),
                summary="every frame with its parent, in file order")
    async def list_frames() -> JSON:
        tree = ctx.live().tree
        parent = tree.parent
        return JSON({"frames": [{"name": n, "parent": parent(n)} for n in tree]})

    @router.get("/frames/{name:path}", dependencies=reads, responses=_errors(401, 404, 422),
                summary="one frame: its parent, its pose in its parent, its children, its metadata")
    async def get_frame(name: str) -> JSON:
        check_name(name)
        return JSON(frame_view(ctx.live().tree, name))

    put_extra = None
    if frame_schema is not None:
        put_extra = {"requestBody": {"required": True, "content": {"application/json": {"schema": frame_schema}}}}

    @router.put("/frames/{name:path}", dependencies=writes, status_code=201,
                responses={201: {"description": "created: the frame as stored, with created=true"},
                           200: {"description": "replaced: the frame as stored, with created=false"},
                           **_errors(400, 401, 403, 404, 409, 413, 422, 503)},
                openapi_extra=put_extra,
                summary="create (201) or replace (200) a frame; the body is a scene-file frame")
    async def put_frame(name: str, request: Request) -> JSON:
        check_name(name, creating=True)
        store = ctx.live()
        raw = await read_body(request, ctx.max_body_bytes)
        parent, transform, metadata = await run_in_threadpool(
            _frame_request, raw, store.angle_unit, store.tree.length_unit)
        reply = await store.put_frame(name, parent, transform, metadata, source=source_of(request))
        return JSON(reply, status_code=201 if reply["created"] else 200)

    @router.delete("/frames/{name:path}", dependencies=writes, status_code=204,
                   responses=_errors(401, 403, 404, 409, 503),
                   summary="remove a frame; 409 while it has children unless ?children=delete|reparent")
    async def delete_frame(name: str, request: Request,
                           children: Literal["refuse", "delete", "reparent"] = Query(
                               "refuse", description="what to do with its children")) -> Response:
        check_name(name)
        await ctx.live().delete_frame(name, children, source=source_of(request))
        return Response(status_code=204)

    @router.get("/pose", dependencies=reads, responses=_errors(401, 404, 409, 422),
                summary="the pose of frame in relative_to, as `frametree where --format json`")
    async def pose(frame: str = Query(..., description="the frame whose pose is asked"),
                   relative_to: str = Query(..., description="the frame it is expressed in"),
                   at: float | None = Query(None, description="the time, in seconds (default: the "
                                            "latest time every moving frame on the path has data for)"),
                   wait: float | None = Query(None, description=WAIT_HELP)) -> JSON:
        check_name(frame)
        check_name(relative_to)
        if at is not None and not math.isfinite(at):
            raise HTTPProblem(422, "invalid_request", f"at: expected a finite time in seconds, got {at!r}")
        tree = await answerable(ctx.broker, lambda: ctx.live().tree, [frame], relative_to, at, wait)
        return JSON(ft.pose_report(tree, frame, relative_to=relative_to, at=at))

    @router.get("/velocity", dependencies=reads, responses=_errors(401, 404, 409, 422),
                summary="the velocity of frame measured in relative_to (its origin's linear velocity, its angular "
                        "velocity), as `frametree where --velocity --format json`")
    async def velocity(frame: str = Query(..., description="the frame whose velocity is asked"),
                       relative_to: str = Query(..., description="the frame it is measured in"),
                       expressed_in: str | None = Query(None, description="the frame whose axes the vectors are "
                                                        "written in (default: relative_to)"),
                       at: float | None = Query(None, description="the time, in seconds (default: the latest "
                                                "time every moving frame on the path has data for)")) -> JSON:
        for name in (frame, relative_to, *([expressed_in] if expressed_in is not None else [])):
            check_name(name)
        if at is not None and not math.isfinite(at):
            raise HTTPProblem(422, "invalid_request", f"at: expected a finite time in seconds, got {at!r}")
        tree = ctx.live().tree
        twist = tree.velocity(frame, relative_to=relative_to, at=at, expressed_in=expressed_in)
        stamp = at if at is not None else tree.latest_time(frame, relative_to=relative_to)
        return JSON({"frame": frame, "relative_to": relative_to, "expressed_in": expressed_in or relative_to,
                     **({} if stamp is None else {"stamp": stamp}),
                     "linear": twist.linear.tolist(), "angular": twist.angular.tolist()})

    @router.post("/transform", dependencies=reads, responses=_errors(400, 401, 404, 409, 413, 422),
                 openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": {
                     "type": "object", "required": ["points", "from_frame", "to_frame"],
                     "properties": {"points": {"type": "array", "items": {
                         "type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}},
                         "from_frame": {"type": "string"}, "to_frame": {"type": "string"}}}}}}},
                 summary="points written in from_frame, expressed in to_frame")
    async def transform(request: Request) -> JSON:
        raw = await read_body(request, ctx.max_body_bytes)
        points, single, src, dst = await run_in_threadpool(_transform_request, raw)
        tf = ctx.live().tree.pose(src, relative_to=dst)  # (checks both frames, even for no points)
        return await run_in_threadpool(_transform_reply, tf, points, single, src, dst)

    @router.get("/scene", dependencies=reads, responses={
        200: {"content": {"application/yaml": {}}, "description": "the scene file"}, **_errors(401)},
        summary="the scene file as YAML, exactly as saved")
    async def scene() -> Response:
        return Response(ctx.live().text.encode("utf-8"), media_type="application/yaml; charset=utf-8")

    @router.get("/events", dependencies=reads, responses={
        200: {"content": {"text/event-stream": {}}, "description": "one server-sent event per change"},
        **_errors(401)}, summary="server-sent events: one per committed change (frame, kind, new pose) "
        "or batch of samples; Last-Event-ID resumes")
    async def events(request: Request, samples: Literal["json", "packed"] = Query(
            "json", description="how samples events carry their samples: JSON lists, or packed float64")
    ) -> StreamingResponse:
        ctx.live()
        queue = ctx.broker.subscribe(request.headers.get("last-event-id"))
        return StreamingResponse(sse_stream(ctx.broker, queue, packed=samples == "packed"), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})

    return router
