"""Every error the service answers with, mapped to an HTTP status here and only here.

Every error reply is JSON ``{"error": CODE, "detail": TEXT, ...}`` where ``CODE`` is a
stable machine-readable word and ``TEXT`` says what is wrong; some carry more fields
(``frame``, ``parent``, ``children``, ``problems``) so a client can rebuild the
library's exception. No traceback ever reaches a client: anything unexpected is logged
on the server and answered ``500 {"error": "internal", ...}``.

======  =====================  =============================================
status  error                  raised for
======  =====================  =============================================
400     malformed_json         a body that is not JSON (or not an object)
400     invalid_host           a Host header that is not an allowed name, or two
400     invalid_path           a path or query whose escapes are not UTF-8
400     headers_too_large      a request line and headers over 16 KiB (as they
                               were parsed: also ones that came in one read)
401     unauthorized           a missing or unknown bearer token
403     forbidden              a token without the scope the route needs
                               (``scope``: the one it lacks; ``token``: its name)
404     unknown_frame          a frame name the tree does not hold
404     not_found              a path the service does not serve (a mesh the frame
                               does not have, or whose file is not on disk)
405     method_not_allowed     a method the path does not take
408     timeout                a request body that did not arrive in time
409     cycle                  a parent that would make a cycle
409     has_children           deleting a frame that has children
409     no_path                two frames under different roots
409     duplicate_frame        a name that exists already
409     not_live               clearing the samples of a file frame or a static
                               live frame
409     included_frame         a frame an include: brings (``owner``: the file to edit;
                               its joints' positions may be set, PUT /joints)
409     extrapolation          a time a moving frame has no data for
                               (``kind``: past, future, no data, no overlap;
                               ``ranges`` lists each edge's data for no overlap)
409     wait_timeout           a ``wait=`` that ran out before the data came
                               (TransformTimeoutError: ``reason``, ``timeout``)
413     too_large              a body, metadata or point list over its limit, or a
                               mesh file (GET /viewer/meshes) over MAX_MESH_BYTES
415     unsupported_media_type a PUT or POST body that is not JSON, or a mesh whose
                               file is not one the viewer reads (.stl, .obj, ...)
422     invalid_frame          a frame body that does not validate (SceneError),
                               a number beyond the float range, a lone surrogate
422     invalid_transform      points or numbers that are not valid (TransformError)
422     invalid_name           an empty, too long or unprintable frame name
422     invalid_request        a missing or malformed query parameter
422     invalid                any other FrameTreeError
500     internal               a bug: logged on the server
503     scene_unavailable      the file on disk is broken or could not be saved
======  =====================  =============================================
"""

from __future__ import annotations

import json
import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

import frametree as ft

__all__ = ["HTTPProblem", "install_error_handlers", "problem_body", "problem_response", "ERROR_SCHEMA"]

log = logging.getLogger("frametree.service")


class HTTPProblem(Exception):
    """An error the service answers on purpose: a status, a code and a message."""

    def __init__(self, status: int, error: str, detail: str, *,
                 headers: dict[str, str] | None = None, **extra: Any) -> None:
        super().__init__(detail)
        self.status = status
        self.error = error
        self.detail = detail
        self.headers = headers
        self.extra = extra


#: (exception class, status, error code), most specific first.
_LIBRARY_ERRORS: list[tuple[type[ft.FrameTreeError], int, str]] = [
    (ft.UnknownFrameError, 404, "unknown_frame"),
    (ft.CycleError, 409, "cycle"),
    (ft.FrameHasChildrenError, 409, "has_children"),
    (ft.NoPathError, 409, "no_path"),
    (ft.DuplicateFrameError, 409, "duplicate_frame"),
    (ft.ExtrapolationError, 409, "extrapolation"),
    (ft.TransformTimeoutError, 409, "wait_timeout"),
    (ft.IncludedFrameError, 409, "included_frame"),
    (ft.SceneError, 422, "invalid_frame"),
    (ft.TransformError, 422, "invalid_transform"),
    (ft.FrameTreeError, 422, "invalid"),
]

_HTTP_CODES = {400: "bad_request", 401: "unauthorized", 403: "forbidden", 404: "not_found", 405: "method_not_allowed",
               413: "too_large", 415: "unsupported_media_type", 422: "invalid_request"}

#: JSON Schema of an error reply, for the OpenAPI page.
ERROR_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["error", "detail"],
    "properties": {
        "error": {"type": "string", "description": "A stable code, e.g. unknown_frame, cycle."},
        "detail": {"type": "string", "description": "What is wrong, for a person."},
    },
}


def problem_body(exc: ft.FrameTreeError) -> tuple[int, dict[str, Any]]:
    """The status and JSON body for a library error."""
    status, code = next((s, c) for cls, s, c in _LIBRARY_ERRORS if isinstance(exc, cls))
    body: dict[str, Any] = {"error": code, "detail": str(exc)}
    for attr in ("frame", "parent", "relative_to", "children", "kind", "time", "data_range", "ranges", "reason",
                 "timeout", "owner"):
        if hasattr(exc, attr):
            body[attr] = getattr(exc, attr)
    if isinstance(exc, ft.SceneError):
        body["problems"] = [
            {"message": p.message, "frame": p.frame, "location": [*p.location]}
            for p in exc.problems
        ]
    return status, body


class _ProblemJSON(JSONResponse):
    """An error reply; text that is not UTF-8 (a lone surrogate) is escaped, never a 500."""

    def render(self, content: Any) -> bytes:
        return json.dumps(content, ensure_ascii=False, separators=(",", ":"), default=str).encode(
            "utf-8", "backslashreplace")


def _reply(status: int, body: dict[str, Any], headers: dict[str, str] | None = None) -> JSONResponse:
    return _ProblemJSON(body, status_code=status, headers=headers)


def problem_response(exc: HTTPProblem) -> JSONResponse:
    """The reply for ``exc`` (also used by the gate, which runs before the handlers)."""
    return _reply(exc.status, {"error": exc.error, "detail": exc.detail, **exc.extra}, exc.headers)


async def _on_problem(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, HTTPProblem)
    return problem_response(exc)


async def _on_library(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ft.FrameTreeError)
    return _reply(*problem_body(exc))


async def _on_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    parts = []
    for err in exc.errors():
        where = ".".join(str(p) for p in err.get("loc", ()))
        parts.append(f"{where}: {err.get('msg', 'invalid')}")
    return _reply(422, {"error": "invalid_request", "detail": "; ".join(parts) or "invalid request"})


async def _on_http(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    code = _HTTP_CODES.get(exc.status_code, "http_error")
    detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
    if exc.status_code == 404 and detail == "Not Found":
        detail = f"no such path: {request.method} {request.url.path}"
    return _reply(exc.status_code, {"error": code, "detail": detail}, getattr(exc, "headers", None))


async def _on_anything(request: Request, exc: Exception) -> JSONResponse:
    # Starlette re-raises after replying, so the server log gets the traceback too.
    log.error("internal error on %s %s: %r", request.method, request.url.path, exc)
    return _reply(500, {"error": "internal",
                        "detail": f"internal error ({type(exc).__name__}); see the server log"})


def install_error_handlers(app: FastAPI) -> None:
    """Register every handler above on ``app``."""
    app.add_exception_handler(HTTPProblem, _on_problem)
    app.add_exception_handler(ft.FrameTreeError, _on_library)
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(StarletteHTTPException, _on_http)
    app.add_exception_handler(Exception, _on_anything)
