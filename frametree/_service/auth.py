"""Bearer-token guard: who may change (and, optionally, read) the scene.

With a token configured, every request that changes state needs
``Authorization: Bearer TOKEN``; the comparison runs in constant time
(``hmac.compare_digest``). Reads stay open unless ``token_reads`` is set. Without a
token nothing is guarded, which is why the service listens on 127.0.0.1 by default and
warns when told to bind anywhere else without one.
"""

from __future__ import annotations

import hmac
import ipaddress
from collections.abc import Awaitable, Callable

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

import frametree as ft

from .errors import HTTPProblem

__all__ = ["Guard", "is_loopback", "bind_warning", "plain_http_problem"]

_bearer = HTTPBearer(auto_error=False, description="The token given to `frametree serve --token`.")


class Guard:
    """The token policy of one app, as FastAPI dependencies ``read`` and ``write``.

    Parameters
    ----------
    token : str or None
        The bearer token; ``None`` guards nothing. An empty token is refused: it would
        silently guard nothing too.
    token_reads : bool
        Require the token for reads as well as writes.

    Raises
    ------
    FrameTreeError
        An empty token, or ``token_reads`` without a token.
    """

    def __init__(self, token: str | None, *, token_reads: bool = False) -> None:
        if token is not None and not token.strip():
            raise ft.FrameTreeError(f"token: expected a non-empty token, got {token!r}")
        if token_reads and token is None:
            raise ft.FrameTreeError("token_reads: expected a token to require, got none")
        self._token = token.encode() if token else None
        self.token_reads = bool(token_reads and token)
        self.read = self._dependency(self.token_reads)
        self.write = self._dependency(self._token is not None)

    def _dependency(self, required: bool) -> Callable[..., Awaitable[None]]:
        # async, so FastAPI runs it on the event loop instead of a worker thread
        async def check(request: Request,
                        credentials: HTTPAuthorizationCredentials | None = Depends(_bearer)) -> None:
            if required:
                self.check(request.headers.get("authorization"))
        return check

    def grants(self, header: str | None) -> bool:
        """Whether a request with this ``Authorization`` header may read."""
        if not self.token_reads:
            return True
        try:
            self.check(header)
        except HTTPProblem:
            return False
        return True

    def check(self, header: str | None) -> None:
        """Raise a 401 unless ``header`` is ``Bearer <the token>``."""
        assert self._token is not None
        scheme, _, given = (header or "").partition(" ")
        if scheme.lower() != "bearer" or not given.strip():
            raise HTTPProblem(401, "unauthorized", "this request needs 'Authorization: Bearer <token>'",
                              headers={"WWW-Authenticate": "Bearer"})
        if not hmac.compare_digest(given.strip().encode(), self._token):
            raise HTTPProblem(401, "unauthorized", "wrong bearer token",
                              headers={"WWW-Authenticate": 'Bearer error="invalid_token"'})


def is_loopback(host: str) -> bool:
    """Whether ``host`` names only this machine (127.0.0.0/8, ::1, localhost)."""
    if host.lower().rstrip(".") == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def bind_warning(host: str, token: str | None, *, any_host: bool = False) -> str | None:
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
