"""Live frames: moving frames whose samples stream in, held in memory, never in the file.

``POST /samples`` declares live frames and adds samples to them, a batch at a time::

    {"declare": [{"frame": "arm", "parent": "base", "interpolation": "linear"}],
     "samples": [{"frame": "arm", "stamp": 12.5, "translation": [0, 0, 1],
                  "rotation": {"wxyz": [1, 0, 0, 0]}}, ...],
     "units": {"angle": "deg"}}

Each sample takes any pose form of a scene file's frame (``frametree.parse_samples``).
The same batch may come packed (``Content-Type: application/x-frametree-samples``, see
``frametree._packed``): a small JSON header ``{"declare", "samples": [{"frame",
"count"}, ...]}`` and the stacks' stamps and dual quaternions as raw float64, parsed with
``numpy.frombuffer`` and checked as the JSON stacks are (what ``Client.add_samples``
sends for stacks: no float to parse, so the GIL, and with it the event loop, is free).
A sample's frame must be live: declared before, or in ``declare`` of the same request
(declaring a live frame again with the same parent and interpolation is allowed and
does nothing). An empty stack names its frame all the same (it is refused for a frame
that is not live, and changes nothing for one that is). The batch is all or nothing:
one bad sample, an unknown frame, a sample older than the history window, and nothing
changes; the error names it. The window is counted from the frame's newest sample once
the batch is in (held before or in the batch itself), so a batch whose own samples
span more than the window, a new frame's first one too, is refused: no sample of an
accepted batch is dropped at once, and the reply's ``accepted`` counts samples held.

A **static live frame** (``{"frame", "parent", "static": true}`` in ``declare``; what
``serve --ros2`` makes of a robot's ``/tf_static``) holds one pose and no history: each
batch's last sample of it replaces its pose (its stamp is not kept, and no window applies),
as tf2 keeps a static transform. Its changes are ``created`` and ``replaced`` frame events
(with ``"live": true``), as a file frame's, before the batch's ``samples`` event; it
may hang below a moving live frame declared in an earlier request only.

A live frame is a dynamic frame of the served tree, below any frame (static or live),
but only in memory: it is not in the scene file, it is gone when the service stops,
and its samples older than the history window (``serve --history``, counted from each
frame's newest sample) are dropped. A file frame cannot hang below a live frame (the
file would not load without it); deleting a file frame deletes the live frames below
it. Each accepted batch is one ``samples`` event. ``GET /snapshot`` gives every frame
with its samples and the ``seq`` of the last event it reflects, for a replica to start
from (``client.mirror()``).

``DELETE /frames/{live frame}`` removes a live frame (``?children=delete`` with the live
frames below it), one ``deleted`` event each (with ``"live": true``), deepest first.
``DELETE /samples`` (``?frame=NAME``, repeatable; none: every live frame) drops a live
frame's samples and keeps it declared, tf2's answer to a clock that jumped back: one
``cleared`` event, ``{"kind": "cleared", "frames": [...], "reason": "request"}``. With
``serve --jump-back SECONDS`` a batch whose samples of a frame go back more than that
before its newest sample (a publisher whose clock restarted, a looping bag, a simulator
reset, one stray future stamp before) clears that frame first instead of being refused
as older than the window: a ``cleared`` event with ``"reason": "jump_back"`` comes just
before the batch's ``samples`` event. Mirrors apply both.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from typing import Any, Literal

import anyio
import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from starlette.concurrency import run_in_threadpool

import frametree as ft

from .. import _packed
from .auth import audit, source_of
from .errors import ERROR_SCHEMA, HTTPProblem
from .events import RAW_FRAMES, joint_data
from .live import STATIC, Batch, LiveFrames, problem
from .poses import MAX_POSES, poses_request
from .routes import JSON, BigJSON, Context, _angle_unit, _object, _string, check_name, media_type, parse_json, read_body
from .waiting import WAIT_HELP, answerable

__all__ = ["make_samples_router", "off_the_loop", "MAX_SAMPLES",
           "SAMPLE_BODY_BYTES", "MAX_POSES", "INLINE_POSES", "BIG_READS"]

#: Most (source, frame) pairs whose first batch the log names.
MAX_ANNOUNCED = 10_000
#: Most samples one ``POST /samples`` takes (413 beyond).
MAX_SAMPLES = 200_000
#: Largest ``POST /samples`` body, in bytes (413 beyond).
SAMPLE_BODY_BYTES = 32 * 1024 * 1024
#: Largest packed body checked on the event loop itself (about 2000 samples: a
#: millisecond or so); a bigger one is checked in a worker thread.
INLINE_BYTES = 2000 * 72 + 4096
#: Poses (frames times times) a ``POST /poses`` computes on the event loop itself (a
#: millisecond or so); more are computed in a worker thread, over a copy of the tree.
INLINE_POSES = 256
#: Big reads (more poses than that, and every ``GET /snapshot``) computed at once, each in a
#: worker thread; more wait their turn, holding nothing.
BIG_READS = 2


def _declaration(item: Any, k: int) -> tuple[str, str, str]:
    where = f"declare[{k}]"
    if not isinstance(item, dict) or set(item) - {"frame", "parent", "interpolation", "static"}:
        raise HTTPProblem(422, "invalid_request", f"{where}: expected {{frame, parent, interpolation}} or "
                          f"{{frame, parent, static: true}}, got {json.dumps(item)[:80]}")
    name = check_name(_string(item, "frame"), creating=True)
    parent = _string(item, "parent")
    static = item.get("static", False)
    if not isinstance(static, bool) or static and "interpolation" in item:
        raise HTTPProblem(422, "invalid_request", f"{where}.static: expected true or false (a static live frame "
                          f"has no interpolation), got {json.dumps(item)[:80]}")
    if static:
        return name, parent, STATIC
    interpolation = item.get("interpolation", "linear")
    if interpolation not in ("linear", "sclerp", "step"):
        raise HTTPProblem(422, "invalid_request", f"{where}.interpolation: expected linear, sclerp or step, "
                          f"got {json.dumps(interpolation)[:40]}")
    return name, parent, interpolation


def _samples_request(raw: bytes, angle_unit: str, length_unit: str | None) -> Batch:
    """A POST /samples body checked in full (a worker thread)."""
    body = dict(_object(parse_json(raw, problem), "samples body"))
    extra = set(body) - {"declare", "samples", "units"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"unknown key(s) {sorted(extra)} (expected declare, samples, units)")
    angle_unit = _angle_unit(body.get("units"), angle_unit, length_unit)
    declare = body.get("declare", [])
    items = body.get("samples", [])
    if not isinstance(declare, list) or not isinstance(items, list):
        raise HTTPProblem(422, "invalid_request", "declare and samples: expected lists")
    if len(items) > MAX_SAMPLES:
        raise HTTPProblem(413, "too_large", f"samples: expected at most {MAX_SAMPLES} a request, got {len(items)}")
    decls = [_declaration(item, k) for k, item in enumerate(declare)]
    try:
        names, stamps, transforms, covariances = ft.parse_samples(items, angle_unit=angle_unit, covariances=True)
    except ft.SceneError as exc:  # each problem's place, from the body's top
        raise ft.SceneError([ft.Problem(p.message, location=("samples", *p.location)) for p in exc.problems]) from None
    stacked = [(item["frame"], len(item["stamps"]), True) if "stamps" in item else (item["frame"], 1, False)
               for item in items]  # parse_samples's rule: an item with stamps is a stack
    return Batch.of(decls, names, stamps, transforms, stacked, covariances)


def _packed_request(raw: bytes) -> Batch:
    """A packed POST /samples body checked in full (on the event loop if small, else in a
    worker thread): the same checks and errors as the JSON form's stacks."""
    try:
        header, payload = _packed.split(raw)
    except _packed.PackedError as exc:
        raise HTTPProblem(400, "malformed_json", f"request body: {exc}") from None
    header = dict(_object(parse_json(header, problem, "packed samples header"), "packed samples header"))
    extra = set(header) - {"declare", "samples"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"header: unknown key(s) {sorted(extra)} (expected declare, "
                          "samples)")
    declare, items = header.get("declare", []), header.get("samples", [])
    if not isinstance(declare, list) or not isinstance(items, list):
        raise HTTPProblem(422, "invalid_request", "header: declare and samples: expected lists")
    entries = []
    for i, item in enumerate(items):
        if (not isinstance(item, dict) or set(item) != {"frame", "count"} or not isinstance(item["frame"], str)
                or isinstance(item["count"], bool) or not isinstance(item["count"], int) or item["count"] < 0):
            raise ft.SceneError(ft.Problem(f"expected {{frame: NAME, count: N >= 0}}, got {json.dumps(item)[:80]}",
                                           location=("samples", i)))
        entries.append((item["frame"], item["count"]))
    if sum(n for _, n in entries) > MAX_SAMPLES:
        raise HTTPProblem(413, "too_large", f"samples: expected at most {MAX_SAMPLES} a request, got "
                          f"{sum(n for _, n in entries)}")
    decls = [_declaration(item, k) for k, item in enumerate(declare)]
    names, stamps, transforms = _packed.checked(entries, payload)
    return Batch.of(decls, names, stamps, transforms, [(frame, n, True) for frame, n in entries])


async def off_the_loop(limiter: anyio.CapacityLimiter, read: Callable[[], tuple[ft.FrameTree, Any]],
                       work: Callable[[ft.FrameTree, Any], Any]) -> Any:
    """``work(tree, state)`` in a worker thread (at most ``limiter``'s many at once), over a copy
    of the served ``tree`` and the ``state`` read with it by ``read()`` on the event loop.

    The copy is taken on the loop, where every change to the served tree is made, so the
    work sees whole batches, as it would on the loop; it costs O(frames), not O(samples)
    (a history's samples are shared until the served tree writes to it). A big read so
    holds the loop no longer than that copy.
    """
    async with limiter:  # (waiting here holds no copy)
        tree, state = read()
        return await run_in_threadpool(work, tree.copy(), state)


def snapshot(tree: ft.FrameTree, live: LiveFrames, seq: int, instance: str, packed: bool = False) -> dict[str, Any]:
    """Every frame with its edge (a dual quaternion, or interpolation, stamps and samples;
    with ``packed``, a dynamic frame's samples as ``packed``, as in a packed event).

    A joint frame also has its ``joint`` (``events.joint_data``: type, axis, limits,
    position, name, mimic, origin). A moving joint has its ``interpolation`` and, instead
    of edge samples, its ``stamps`` and joint ``positions`` (with ``packed``,
    ``packed_positions``), none for one that mimics another (it follows its leader).
    Stamps, samples and positions are numpy arrays: ``BigJSON`` writes them.
    """
    frames = []
    for name in tree:
        item: dict[str, Any] = {"name": name, "parent": tree.parent(name)}
        joint = joint_data(tree, name)
        if joint is not None:
            item["joint"] = joint
        if joint is not None and tree.is_dynamic(name):
            item["interpolation"] = tree.interpolation(name)
            if joint["mimic"] is None:
                item.update(_joint_positions(*tree.joint_samples(name), packed))
        elif tree.is_dynamic(name):
            stamps, samples = tree.samples(name)
            dq = samples.dual_quaternion.reshape(-1, 8)
            item["interpolation"] = tree.interpolation(name)
            if packed:
                item["packed"] = _packed.encode_frames({name: (stamps, dq)})
            else:
                item.update(stamps=stamps, dual_quaternions=dq)  # (arrays: BigJSON writes them a piece at a time)
        else:
            item["dual_quaternion"] = tree.transform(name).dual_quaternion.tolist()
        frames.append(item)
    return {"instance": instance, "seq": seq, "history": live.history, "length_unit": tree.length_unit,
            "live": list(live.frames), "frames": frames}


def _joint_positions(stamps: np.ndarray, positions: np.ndarray, packed: bool) -> dict[str, Any]:
    """A moving joint's stamped positions as a snapshot holds them."""
    if packed:
        return {"packed_positions": _packed.encode_positions(stamps, positions)}
    return {"stamps": stamps, "positions": positions}


def _announce(announced: set[tuple[str, str]], who: str, frames: Iterable[str]) -> None:
    """Log the first batch each source sends for each live frame (not every batch: a publisher
    sends hundreds a second)."""
    new = [frame for frame in frames if (who, frame) not in announced]
    if new and len(announced) < MAX_ANNOUNCED:
        announced.update((who, frame) for frame in new)
        shown = ", ".join(new[:10]) + (f" and {len(new) - 10} more" if len(new) > 10 else "")
        audit.info("samples of %s from %s", shown, who)


def make_samples_router(ctx: Context, live: LiveFrames) -> APIRouter:
    """``POST /samples``, ``POST /poses`` and ``GET /snapshot``, bound to ``ctx``."""
    router = APIRouter()
    reads = [Depends(ctx.guard.read)] if ctx.guard.token_reads else []
    errors = {s: {"description": "error", "content": {"application/json": {"schema": ERROR_SCHEMA}}}
              for s in (400, 401, 403, 404, 409, 413, 422)}
    announced: set[tuple[str, str]] = set()  # (source, frame) pairs the log has named

    @router.post("/samples", dependencies=[Depends(ctx.guard.samples)], responses=errors,
                 summary="declare live frames and add a batch of samples, all or nothing (in memory only)")
    async def post_samples(request: Request, source: str | None = Query(
            None, max_length=200, description="who publishes these samples (GET /stats, frametree monitor)")) -> JSON:
        store = ctx.live()
        raw = await read_body(request, SAMPLE_BODY_BYTES, also=_packed.MEDIA_TYPE)
        if media_type(request) == _packed.MEDIA_TYPE and len(raw) <= INLINE_BYTES:
            batch = _packed_request(raw)  # a few hundred µs of numpy: cheaper than handing the GIL around
        elif media_type(request) == _packed.MEDIA_TYPE:
            batch = await run_in_threadpool(_packed_request, raw)
        else:
            batch = await run_in_threadpool(_samples_request, raw, store.angle_unit, store.tree.length_unit)
        who = source_of(request)
        events = live.ingest(store.tree, batch, source=who)
        for event in events:
            if event.get("kind") == "samples":
                if source:
                    event["publisher"] = source
                _announce(announced, who, event[RAW_FRAMES].frames)
        ctx.broker.publish(events)
        return JSON({"accepted": len(batch.stamps), "seq": ctx.broker.seq})

    @router.delete("/samples", dependencies=[Depends(ctx.guard.clear)], responses=errors,
                   summary="drop live frames' samples, keeping them declared (a clock that jumped back)")
    async def clear_samples(request: Request, frame: list[str] | None = Query(
            None, description="a live frame (repeatable); none: every live frame")) -> JSON:
        events = live.clear(ctx.live().tree, frame, source=source_of(request))
        ctx.broker.publish(events)
        return JSON({"cleared": events[0]["frames"] if events else [], "seq": ctx.broker.seq})

    big_reads = anyio.CapacityLimiter(BIG_READS)

    @router.post("/poses", dependencies=reads, responses=errors,
                 summary="many frames' poses in relative_to, each at one time or a list of times, and with "
                         "\"velocity\": true their velocities")
    async def poses(request: Request, wait: float | None = Query(None, description=WAIT_HELP)) -> JSON:
        raw = await read_body(request, ctx.max_body_bytes)
        asked = await run_in_threadpool(poses_request, raw)
        frames, relative_to, at = asked.frames, asked.relative_to, asked.at
        await answerable(ctx.broker, lambda: ctx.live().tree, frames, relative_to, at, wait)  # (with wait=)
        count = len(frames) * (len(at) if isinstance(at, np.ndarray) else 1)

        def answer(tree: ft.FrameTree, _: Any = None) -> list[dict[str, Any]]:
            out = []
            for name in frames:
                item: dict[str, Any] = {"frame": name}
                if asked.covariance is False:
                    item["dual_quaternion"] = tree.pose(name, relative_to=relative_to, at=at).dual_quaternion
                else:  # (the pose and its covariance, from one walk of the path)
                    found = tree.pose(name, relative_to=relative_to, at=at, covariance=asked.covariance)
                    item.update(dual_quaternion=found.pose.dual_quaternion, covariance=found.covariance)
                if asked.velocity:  # GET /velocity's twist
                    twist = tree.velocity(name, relative_to=relative_to, at=at, expressed_in=asked.expressed_in)
                    item.update(linear=twist.linear, angular=twist.angular)
                out.append(item)
            return out

        if count <= INLINE_POSES:
            out = answer(ctx.live().tree)
        else:
            out = await off_the_loop(big_reads, lambda: (ctx.live().tree, None), answer)
        head = {"relative_to": relative_to, "at": at}
        if asked.velocity:
            head["expressed_in"] = asked.expressed_in or relative_to
        return await run_in_threadpool(lambda: BigJSON({**head, "poses": out}))

    @router.get("/snapshot", dependencies=reads, responses=errors,
                summary="every frame with its edge or samples, and the seq of the last event it reflects")
    async def get_snapshot(samples: Literal["json", "packed"] = Query(
            "json", description="how live frames carry their samples: JSON lists, or packed float64")) -> JSON:
        def read() -> tuple[ft.FrameTree, tuple[LiveFrames, int]]:  # the seq and live frames of that tree
            return ctx.live().tree, (live.copy(), ctx.broker.seq)

        def answer(tree: ft.FrameTree, state: tuple[LiveFrames, int]) -> JSON:
            return BigJSON(snapshot(tree, *state, ctx.broker.instance, packed=samples == "packed"))

        return await off_the_loop(big_reads, read, answer)

    return router
