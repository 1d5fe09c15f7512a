"""Bearer-token guard: who may read, change the scene, and post samples.

With tokens configured (``--token``, ``--token-file``: see ``tokens``), each route declares
the scope it needs: ``write`` for the scene file (``PUT``/``DELETE /frames``, ``PUT
/joints``), ``samples`` for ``POST``/``DELETE /samples``, and ``read`` for every read when
``token_reads`` is set (reads stay open otherwise). A request without
``Authorization: Bearer TOKEN``, or with a token the service does not know, is a 401; a
known token without the scope is a 403 naming the scope it lacks. The token's name (or
``local`` without tokens) is the request's ``source``: the ``source`` of the events its
change makes, and a line in the service's log for each write. No token text is ever
logged, echoed in an error or put in an event. Without tokens nothing is guarded, which is
why the service listens on 127.0.0.1 by default and warns when told to bind anywhere else
without one.
"""

from __future__ import annotations

import ipaddress
import logging
from collections.abc import AsyncIterator, Callable
from typing import Any

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

import frametree as ft

from .errors import HTTPProblem
from .tokens import Tokens

__all__ = ["Guard", "is_loopback", "bind_warning", "plain_http_problem", "source_of", "LOCAL"]

#: Who changed what: one line a write, never flood-filtered (``frametree.service`` is).
audit = logging.getLogger("frametree.audit")

#: The ``source`` of a change made without tokens.
LOCAL = "local"

_bearer = HTTPBearer(auto_error=False, description="A token given to `frametree serve --token` or `--token-file`.")


def source_of(request: Request) -> str:
    """Who made ``request``: its token's name (set by the guard), else ``local``."""
    return str(getattr(request.state, "source", LOCAL))


class Guard:
    """The token policy of one app, as FastAPI dependencies ``read``, ``write``, ``samples`` and
    ``clear`` (``samples``, with a line in the log).

    Parameters
    ----------
    tokens : Tokens or None
        The accepted tokens; ``None`` (or none configured) guards nothing.
    token_reads : bool
        Require a token with the ``read`` scope for reads as well.

    Raises
    ------
    FrameTreeError
        ``token_reads`` without a token.
    """

    def __init__(self, tokens: Tokens | None, *, token_reads: bool = False) -> None:
        self.tokens = tokens if tokens is not None and tokens.configured else None
        if token_reads and self.tokens is None:
            raise ft.FrameTreeError("token_reads: expected a token to require, got none")
        self.token_reads = bool(token_reads)
        self.read = self._dependency("read", logged=False)
        self.write = self._dependency("write", logged=True)
        self.samples = self._dependency("samples", logged=False)  # (POST /samples logs a frame's first batch)
        self.clear = self._dependency("samples", logged=True)  # DELETE /samples

    def _dependency(self, scope: str, *, logged: bool) -> Callable[..., Any]:
        # async, so FastAPI runs it on the event loop instead of a worker thread
        async def check(request: Request,
                        credentials: HTTPAuthorizationCredentials | None = Depends(_bearer)) -> None:
            request.state.source = self.check(request.headers.get("authorization"), scope)

        if not logged:
            return check

        async def check_and_log(request: Request,
                                credentials: HTTPAuthorizationCredentials | None = Depends(_bearer),
                                ) -> AsyncIterator[None]:
            await check(request, credentials)
            yield  # (an error in the route is raised here, and nothing is logged)
            audit.info("%s %s by %s", request.method, request.url.path[:200], source_of(request))

        return check_and_log

    def grants(self, header: str | None) -> bool:
        """Whether a request with this ``Authorization`` header may read."""
        if not self.token_reads:
            return True
        try:
            self.check(header, "read")
        except HTTPProblem:
            return False
        return True

    def check(self, header: str | None, scope: str) -> str:
        """The name of the token in ``header`` if it has ``scope`` (``local`` without tokens);
        else a 401 (no token, or an unknown one) or a 403 (a token without ``scope``)."""
        if self.tokens is None:
            return LOCAL
        scheme, _, given = (header or "").partition(" ")
        if scheme.lower() != "bearer" or not given.strip():
            raise HTTPProblem(401, "unauthorized", f"this request needs 'Authorization: Bearer <token>' (a token "
                              f"with the {scope!r} scope)", headers={"WWW-Authenticate": "Bearer"})
        token = self.tokens.lookup(given.strip())
        if token is None:
            raise HTTPProblem(401, "unauthorized", "unknown bearer token",
                              headers={"WWW-Authenticate": 'Bearer error="invalid_token"'})
        if scope not in token.scopes:
            raise HTTPProblem(403, "forbidden", f"token {token.name!r} lacks the {scope!r} scope this request "
                              f"needs (it has: {', '.join(sorted(token.scopes))})", scope=scope, token=token.name,
                              headers={"WWW-Authenticate": f'Bearer error="insufficient_scope", scope="{scope}"'})
        return token.name


def is_loopback(host: str) -> bool:
    """Whether ``host`` names only this machine (127.0.0.0/8, ::1, localhost)."""
    if host.lower().rstrip(".") == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def bind_warning(host: str, token: str | bool | None, *, any_host: bool = False) -> str | None:
    """The warning to print before serving ``host`` without a token, or ``None``.

    ``any_host``: every ``Host`` name is served (``--allow-host '*'``), so a web page
    can reach even a loopback service by rebinding its own domain name.
    """
    if token or (is_loopback(host) and not any_host):
        return None
    if is_loopback(host):
        return ("frametree: warning: serving any Host name without a token: a web page can reach this "
                "service by DNS rebinding; pass --token (or set FRAMETREE_TOKEN) or name the hosts")
    return (f"frametree: warning: serving on {host} without a token: anyone who can reach this "
            "address can change the scene; pass --token (or set FRAMETREE_TOKEN)")


def plain_http_problem(host: str, tokens: bool, *, tls: bool, insecure_http: bool = False) -> str | None:
    """Why serving ``host`` is refused (one line), or ``None``: bearer tokens over plain HTTP
    on an address beyond loopback cross the network in clear text."""
    if not tokens or tls or insecure_http or is_loopback(host):
        return None
    return (f"--host {host}: refusing to serve bearer tokens over plain HTTP beyond loopback (anyone on the path "
            "reads them); expected --tls-cert FILE --tls-key FILE, or --insecure-http to serve in clear anyway")
