"""The web viewer: the page at ``/``, its script, the vendored three.js, and its snapshot.

The page and its files hold no scene data, so they are served without a token; the
scene reaches the page only through guarded reads: ``GET /viewer/snapshot`` (every
frame with its pose in its parent, a moving frame's newest sample with the ``time_range``
of its samples, and the ``seq`` of the last event, so the page can join the ``GET /events``
stream without missing or repeating a change; a frame's ``geometry`` when it has some (each
shape with its size, role, origin and colour, a mesh with its file and scale: the page
draws the boxes, cylinders and spheres, and reads the meshes from ``GET /viewer/meshes``); a moving live frame is marked ``live`` with its ``age``, the seconds since the
service last received samples for it, and ``history`` is the live frames' window), ``GET
/pose`` for the numbers of a clicked frame, and ``GET /viewer/edges?at=T`` for every moving
frame's edge at the time its time line is set to (in one request, each at its nearest sample
when ``T`` is outside its data: the end samples hold), ``POST /poses`` for a frame's trail,
and ``GET /viewer/meshes/{frame}/{k}`` for the bytes of the mesh file of a frame's ``k``th shape
(found in the tree, relative to the scene file, ``package://`` in the service's package folders
and then around the scene file: never a path from the request; a glTF's ``file.glb#meshes/3``
serves the ``.glb``, the page picks the mesh; a file not found is a 404 naming it and the
folders looked in, and the page marks that shape failed).
With ``--token-reads`` the page sends the token the user gives it (a field, or
``#token=...`` in the address, which never leaves the browser) as ``Authorization:
Bearer``; it reads ``/events`` with ``fetch``, because ``EventSource`` cannot send that
header.
"""

from __future__ import annotations

import base64
import hashlib
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import anyio
from fastapi import APIRouter, Depends, Query
from fastapi.responses import Response

import frametree as ft

from .errors import HTTPProblem
from .routes import JSON, Context
from .live import LiveFrames
from .samples import BIG_READS, INLINE_POSES, off_the_loop

__all__ = ["make_viewer_router", "STATIC", "MAX_MESH_BYTES", "MESH_TYPES"]

#: The page, its ES modules (``app.js`` and those it imports) and style, and ``vendor/three`` (see the README there).
STATIC = Path(__file__).with_name("static")
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".md": "text/plain; charset=utf-8", "": "text/plain; charset=utf-8"}


#: Largest mesh file ``GET /viewer/meshes/{frame}/{k}`` serves (413 beyond).
MAX_MESH_BYTES = 256 * 1024 * 1024
#: The mesh files ``GET /viewer/meshes`` serves (others: 415), with their media types.
MESH_TYPES = {".stl": "model/stl", ".obj": "model/obj", ".dae": "model/vnd.collada+xml",
              ".gltf": "model/gltf+json", ".glb": "model/gltf-binary"}


def _csp(page: str) -> str:
    """A Content-Security-Policy allowing only this origin, plus the page's inline import map (and
    ``data:``/``blob:`` URLs, which fetch nothing: a glTF's embedded buffers and images)."""
    match = re.search(r'<script type="importmap">(.*?)</script>', page, re.S)
    hashes = ""
    if match:
        digest = base64.b64encode(hashlib.sha256(match.group(1).encode()).digest()).decode()
        hashes = f" 'sha256-{digest}'"
    return ("default-src 'none'; script-src 'self'" + hashes + "; style-src 'self'; connect-src 'self' data:; "
            "img-src 'self' data: blob:; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


def _shape(g: ft.Geometry) -> dict[str, Any]:
    """One geometry as the page draws it: shape, size, role, origin (``[w, x, y, z]``), colour."""
    rgba = None if g.material is None or g.material.rgba is None else list(g.material.rgba)
    out = {"shape": g.shape, "size": list(g.size), "role": g.role, "name": g.name, "rgba": rgba,
           "translation": [float(v) for v in g.origin.translation], "rotation": [float(v) for v in g.origin.rotation]}
    if g.file is not None:
        out.update(file=g.file, scale=list(g.scale))
    return out


def make_viewer_router(ctx: Context, live: LiveFrames,
                       package_dirs: Sequence[str | os.PathLike[str]] = ()) -> APIRouter:
    """The viewer's endpoints, bound to ``ctx`` (its token policy and live scene), its ``live`` frames
    and the folders its ``package://`` meshes are found in (``package_dirs``)."""
    router = APIRouter()
    package_dirs = [os.path.abspath(os.fspath(d)) for d in package_dirs]
    reads = [Depends(ctx.guard.read)] if ctx.guard.token_reads else []
    files = {p.relative_to(STATIC).as_posix(): p for p in STATIC.rglob("*") if p.is_file()}
    cache: dict[str, bytes] = {}
    page = (STATIC / "index.html").read_text(encoding="utf-8")
    page_headers = {"Content-Security-Policy": _csp(page), "Cache-Control": "no-cache",
                    "Referrer-Policy": "no-referrer", "X-Content-Type-Options": "nosniff"}

    @router.get("/", include_in_schema=False)
    async def index() -> Response:
        return Response(page.encode("utf-8"), media_type=_TYPES[".html"], headers=page_headers)

    @router.get("/viewer/snapshot", dependencies=reads,
                summary="every frame with its pose in its parent, and the seq of the last event (the viewer's start)")
    async def snapshot() -> JSON:
        tree = ctx.live().tree
        looks = {name: [_shape(g) for g in tree.geometry(name)] for name in tree.frames_with_geometry()}
        frames = []
        for name in tree:
            edge = tree.transform(name)
            item: dict[str, Any] = {"name": name, "parent": tree.parent(name),
                                    "translation": [float(v) for v in edge.translation],
                                    "rotation": [float(v) for v in edge.rotation]}
            if tree.is_dynamic(name):  # the edge is its newest sample; the page's time line spans these
                span = tree.time_range(name)
                item["time_range"] = None if span is None else [float(span[0]), float(span[1])]
            if name in live.frames and not live.is_static(name):  # (a static live frame never fades)
                item["live"], item["age"] = True, live.age(name)
            if looks.get(name):
                item["geometry"] = looks[name]
            frames.append(item)
        return JSON({"seq": ctx.broker.seq, "length_unit": tree.length_unit, "history": live.history,
                     "frames": frames})

    big_reads = anyio.CapacityLimiter(BIG_READS)

    @router.get("/viewer/edges", dependencies=reads,
                summary="every moving frame's pose in its parent at `at` (at its nearest sample outside its data)")
    async def edges(at: float | None = Query(None, description="seconds; none: each frame's newest sample")) -> JSON:
        if at is not None and not math.isfinite(at):
            raise HTTPProblem(422, "invalid_request", f"at: expected a finite time in seconds, got {at}")
        tree = ctx.live().tree
        if sum(map(tree.is_dynamic, tree)) <= INLINE_POSES:
            return JSON(_edges_at(tree, at))
        return JSON(await off_the_loop(big_reads, lambda: (ctx.live().tree, None), lambda t, _: _edges_at(t, at)))

    @router.get("/viewer/meshes/{frame:path}/{k}", dependencies=reads, response_class=Response,
                summary="the bytes of the mesh file of a frame's `k`th shape (a .glb for a glTF's mesh)")
    async def mesh(frame: str, k: int) -> Response:
        live = ctx.live()
        file = _mesh_file(live.tree, frame, k, os.path.dirname(os.path.abspath(live.path)), package_dirs)
        size = os.stat(file).st_size
        if size > MAX_MESH_BYTES:
            raise HTTPProblem(413, "too_large", f"frame {frame!r}: mesh {k}: expected a file of at most "
                              f"{MAX_MESH_BYTES} bytes, got {file} of {size}")
        data = await anyio.to_thread.run_sync(Path(file).read_bytes)
        return Response(data, media_type=MESH_TYPES[Path(file).suffix.lower()],
                        headers={"Cache-Control": "no-cache", "X-Content-Type-Options": "nosniff"})

    @router.get("/viewer/{path:path}", include_in_schema=False)
    async def asset(path: str) -> Response:
        file = files.get(path)
        if file is None:
            raise HTTPProblem(404, "not_found", f"no viewer file {path!r}")
        if path not in cache:
            cache[path] = file.read_bytes()
        return Response(cache[path], media_type=_TYPES.get(file.suffix, "application/octet-stream"),
                        headers={"Cache-Control": "no-cache", "X-Content-Type-Options": "nosniff"})

    return router


def _mesh_file(tree: ft.FrameTree, frame: str, k: int, base: str, package_dirs: Sequence[str]) -> str:
    """Where the mesh of ``frame``'s ``k``th shape is on disk, ``base`` the scene file's folder (404
    naming what is missing and where it was looked for; 415 for a file that is not one of
    ``MESH_TYPES``, so no other file the scene might name is served)."""
    if frame not in tree:
        raise HTTPProblem(404, "unknown_frame", f"frame {frame!r}: no such frame")
    shapes = tree.geometry(frame)
    if not 0 <= k < len(shapes) or shapes[k].shape != "mesh":
        have = [i for i, g in enumerate(shapes) if g.shape == "mesh"]
        raise HTTPProblem(404, "not_found", f"frame {frame!r}: expected the index of one of its meshes "
                          f"({', '.join(map(str, have)) or 'it has none'}), got {k}")
    written = cast(str, shapes[k].file)
    file = shapes[k].find_file(base, package_dirs)
    if file is None:
        where = (f"in the package folders ({', '.join(package_dirs) or 'none given: serve --package-path DIR'}), "
                 f"then in {base} and the folders above it" if written.startswith("package://")
                 else "no such file" if os.path.isabs(written) else f"relative to {base}")
        raise HTTPProblem(404, "not_found", f"frame {frame!r}: mesh {k}: file {written!r} not found ({where})")
    if Path(file).suffix.lower() not in MESH_TYPES:  # (a file the scene names, but not one the page reads)
        raise HTTPProblem(415, "unsupported_media_type", f"frame {frame!r}: mesh {k}: expected a "
                          f"{', '.join(MESH_TYPES)} file, got {shapes[k].file!r}")
    return file


def _edges_at(tree: ft.FrameTree, at: float | None) -> dict[str, Any]:
    """``GET /viewer/edges``: each moving frame with samples in its parent at ``at`` (``None``: at
    its newest sample), clamped into its own samples' span (``clamped`` says when it was).

    The frames at one time under one root are posed together (``FrameTree.poses`` interpolates
    each moving edge once), each edge then the parent's pose inverted times the frame's.
    """
    times: dict[str, float] = {}
    groups: dict[tuple[str, float], list[tuple[str, str]]] = {}
    for name in tree:
        span = tree.time_range(name) if tree.is_dynamic(name) else None
        parent = tree.parent(name)
        if span is None or parent is None:
            continue
        times[name] = float(span[1]) if at is None else min(max(at, float(span[0])), float(span[1]))
        groups.setdefault((_root(tree, name), times[name]), []).append((name, parent))
    edges: dict[str, ft.Transform] = {}
    for (root, t), names in groups.items():
        edges.update(_group_edges(tree, names, root, t))
    return {"at": at, "edges": [{"name": name, "translation": [float(v) for v in edges[name].translation],
                                 "rotation": [float(v) for v in edges[name].rotation],
                                 "clamped": at is not None and times[name] != at} for name in times]}


def _root(tree: ft.FrameTree, name: str) -> str:
    parent = tree.parent(name)
    while parent is not None:
        name, parent = parent, tree.parent(parent)
    return name


def _group_edges(tree: ft.FrameTree, frames: list[tuple[str, str]], root: str, at: float) -> dict[str, ft.Transform]:
    """The edges of ``frames`` (names and parents, below ``root``) at ``at``, from their and their
    parents' poses in ``root``; one by one if an edge above one of them has no data then."""
    names, parents = [n for n, _ in frames], [p for _, p in frames]
    order = list(dict.fromkeys([*names, *parents]))
    try:
        poses = cast(ft.Transform, tree.poses(order, relative_to=root, at=at))  # (one time: one stack)
    except ft.ExtrapolationError:
        return {n: tree.pose(n, relative_to=p, at=at) for n, p in frames}
    index = {n: i for i, n in enumerate(order)}
    stacked = poses[[index[p] for p in parents]].inv() * poses[[index[n] for n in names]]
    return {n: stacked[i] for i, n in enumerate(names)}
