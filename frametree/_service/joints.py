"""``GET /joints`` and ``PUT /joints``: a scene's joints, and moving several of them at once.

``PUT /joints`` takes ``{"positions": {"joint name": value, ...}, "clamp": false}``, the
values in the scene file's angle unit (its length unit for prismatic joints), as
``PUT /frames`` takes angles. It is one write: all the joints move, in one version step
and one save, or none does (an unknown joint is 404, a position outside its limits 422,
also when it is a mimicking joint's: the reply names that joint and its limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from fastapi import APIRouter, Depends, Request
from starlette.concurrency import run_in_threadpool

import frametree as ft

from .auth import source_of
from .errors import HTTPProblem
from .routes import JSON, Context, _errors, _object, _request_problem, parse_json, read_body
from .changes import frame_event

__all__ = ["make_joints_router"]


def _joints_view(tree: ft.FrameTree, angle_unit: str) -> dict[str, Any]:
    joints = {}
    for name, frame in tree.joints().items():
        joint = tree.joint(frame)
        scale = 180 / math.pi if angle_unit == "deg" and joint.type in ("revolute", "continuous") else 1.0
        joints[name] = {"frame": frame, "type": joint.type, "axis": list(joint.axis),
                        "position": joint.position * scale,
                        "limits": None if joint.limits is None else [v * scale for v in joint.limits],
                        "mimic": None if joint.mimic is None else joint.mimic.joint}
    return {"units": angle_unit, "joints": joints}


@dataclass
class _SetJoints:
    """Move joints (``PUT /joints``): the tree's ``set_joint_positions``, all or nothing."""

    positions: dict[str, float]  # in the file's units
    clamp: bool
    angle_unit: str

    def validate(self) -> None:
        """Nothing to check outside the tree."""

    def check(self, tree: ft.FrameTree) -> None:
        """``set_joint_positions`` checks everything before it changes anything."""

    def apply(self, tree: ft.FrameTree) -> list[dict[str, Any]]:
        radians = {}
        frames = tree.joints()
        for name, value in self.positions.items():
            joint = tree.joint(frames[name]) if name in frames else None  # (unknown: refused below)
            turns = joint is not None and joint.type in ("revolute", "continuous")
            radians[name] = math.radians(value) if turns and self.angle_unit == "deg" else value
        before = {frame: tree.joint(frame).position for frame in frames.values()}
        tree.set_joint_positions(radians, clamp=self.clamp)
        return [frame_event(tree, frame, "replaced") for frame, position in before.items()
                if tree.joint(frame).position != position]

    def reply(self, tree: ft.FrameTree, events: list[dict[str, Any]]) -> dict[str, Any]:
        return {**_joints_view(tree, self.angle_unit), "moved": [e["frame"] for e in events]}


def _joints_request(raw: bytes) -> tuple[dict[str, float], bool]:
    body = _object(parse_json(raw, _request_problem), "joints body")
    extra = set(body) - {"positions", "clamp"}
    if extra:
        raise HTTPProblem(422, "invalid_request", f"unknown key(s) {sorted(extra)} (expected positions, clamp)")
    positions = body.get("positions")
    if not isinstance(positions, dict):
        raise HTTPProblem(422, "invalid_request", "positions: expected an object of joint names to numbers, "
                          f"got {type(positions).__name__ if positions is not None else 'none'}")
    for name, value in positions.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise HTTPProblem(422, "invalid_request", f"positions.{name}: expected a number, got {value!r}")
    clamp = body.get("clamp", False)
    if not isinstance(clamp, bool):
        raise HTTPProblem(422, "invalid_request", f"clamp: expected true or false, got {clamp!r}")
    return {name: float(value) for name, value in positions.items()}, clamp


def make_joints_router(ctx: Context) -> APIRouter:
    """``GET /joints`` and ``PUT /joints``, bound to ``ctx``."""
    router = APIRouter()
    reads = [Depends(ctx.guard.read)] if ctx.guard.token_reads else []
    writes = [Depends(ctx.guard.write)]

    @router.get("/joints", dependencies=reads, responses=_errors(401),
                summary="every joint: its frame, type, axis, position and limits, in the file's units")
    async def get_joints() -> JSON:
        store = ctx.live()
        return JSON(_joints_view(store.tree, store.angle_unit))

    @router.put("/joints", dependencies=writes, responses=_errors(400, 401, 403, 404, 413, 422, 503),
                openapi_extra={"requestBody": {"required": True, "content": {"application/json": {"schema": {
                    "type": "object", "required": ["positions"], "additionalProperties": False,
                    "properties": {"positions": {"type": "object", "additionalProperties": {"type": "number"}},
                                   "clamp": {"type": "boolean"}}}}}}},
                summary="move several joints at once, atomically (values in the file's angle unit)")
    async def put_joints(request: Request) -> JSON:
        store = ctx.live()
        raw = await read_body(request, ctx.max_body_bytes)
        positions, clamp = await run_in_threadpool(_joints_request, raw)
        return JSON(await store.submit(_SetJoints(positions, clamp, store.angle_unit), source=source_of(request)))

    return router
