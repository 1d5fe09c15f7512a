"""The bearer tokens a service accepts, each with a name and scopes (``serve --token-file``).

A token file holds one token a line::

    # name     scopes              token, or sha256: and its hash
    viewer     read                3f9c1e0b7a52d8e4
    robot      read,samples        sha256:5e884898da28047151d0e56f8dc6292773603d0d6aabbdd62a11ef721d1542d8
    operator   read,write,samples  9b2d51f4e07c6a83

Fields are separated by spaces or tabs; a line whose first character (after blanks) is
``#`` is a comment, and so is the rest of a line from a ``#`` after a blank. The scopes,
comma-separated, are ``read`` (every read, when ``--token-reads`` guards them),
``write`` (the scene file: ``PUT``/``DELETE /frames``, ``PUT /joints``) and ``samples``
(``POST``/``DELETE /samples``). The token is written as is, or as ``sha256:`` and the
64 hex digits of its SHA-256 (``printf %s TOKEN | sha256sum``), so the file need not hold
it. A name is letters, digits, ``.``, ``_`` and ``-`` (it is the ``source`` of the events
its writes make, so ``local``, ``file``, ``bus``, ``service``, ``mixed`` and ``api`` are
taken); names and tokens are unique. ``--token TOKEN`` is the one-token shortcut: a token
named ``token`` with every scope.

A bad line is a ``FrameTreeError`` naming ``FILE:LINE:COL``; a token is never written
into a message. While serving, the file is looked at on each guarded request (one
``stat``): when it changed it is read again, and a version that does not load is
logged once and the tokens before it kept. Every given token is hashed and compared
with every known hash (``hmac.compare_digest``), so the time taken says nothing about
which token, or which part of one, was near.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
import re
from dataclasses import dataclass

import frametree as ft

from .watcher import file_stamp

__all__ = ["SCOPES", "RESERVED_NAMES", "Token", "Tokens", "parse_tokens", "token_digest"]

log = logging.getLogger("frametree.service")

#: What a token may be allowed.
SCOPES = ("read", "write", "samples")
#: Names that are already ``source`` values of events.
RESERVED_NAMES = frozenset({"local", "file", "bus", "service", "mixed", "api"})
#: The name of ``--token``'s token.
SHORTCUT_NAME = "token"

_NAME = re.compile(r"[A-Za-z0-9._-]{1,64}")
_HASH = re.compile(r"sha256:([0-9a-fA-F]{64})")
_FIELD = re.compile(r"[^ \t]+")


@dataclass(frozen=True)
class Token:
    """One accepted token: its ``name``, its ``scopes`` and the SHA-256 ``digest`` of its text."""

    name: str
    scopes: frozenset[str]
    digest: bytes


def token_digest(token: str) -> bytes:
    """The SHA-256 of ``token``'s UTF-8 text (what a token file's ``sha256:`` holds, in hex)."""
    return hashlib.sha256(token.encode("utf-8", "surrogateescape")).digest()


def parse_tokens(text: str, path: str, taken: frozenset[str] = frozenset()) -> list[Token]:
    """The tokens of a token file's ``text`` (``path`` names it in messages).

    Parameters
    ----------
    taken : frozenset of str
        Names used already (``--token``'s).

    Raises
    ------
    FrameTreeError
        ``FILE:LINE:COL: expected ..., got ...`` for the first bad line.
    """
    tokens: list[Token] = []
    names: set[str] = set(taken)
    digests: dict[bytes, str] = {}
    for number, line in enumerate(text.splitlines(), 1):
        fields = []
        for match in _FIELD.finditer(line):
            if match.group().startswith("#"):
                break
            fields.append(match)
        if not fields:
            continue
        if len(fields) != 3:
            at = fields[3].start() if len(fields) > 3 else len(line)
            raise ft.FrameTreeError(f"{path}:{number}:{at + 1}: expected three fields (name, scopes, token or "
                                    f"sha256:HASH), got {len(fields)}")
        name_m, scopes_m, secret_m = fields

        def where(match: re.Match[str], number: int = number) -> str:
            return f"{path}:{number}:{match.start() + 1}"
        name = name_m.group()
        if not _NAME.fullmatch(name):
            raise ft.FrameTreeError(f"{where(name_m)}: expected a name of letters, digits, '.', '_' or '-' "
                                    f"(at most 64), got {name[:80]!r}")
        if name in RESERVED_NAMES or name in names:
            why = "taken by an event source" if name in RESERVED_NAMES else \
                "taken by --token" if name in taken else "given on an earlier line"
            raise ft.FrameTreeError(f"{where(name_m)}: expected a unique name, got {name!r} ({why})")
        scopes = scopes_m.group().split(",")
        for scope in scopes:
            if scope not in SCOPES:
                raise ft.FrameTreeError(f"{where(scopes_m)}: expected scopes from {', '.join(SCOPES)} separated "
                                        f"by commas, got {scope[:40]!r}")
        secret = secret_m.group()
        hashed = _HASH.fullmatch(secret)
        if secret.lower().startswith("sha256:") and hashed is None:
            raise ft.FrameTreeError(f"{where(secret_m)}: expected sha256: and 64 hex digits, got sha256: and "
                                    f"{len(secret) - 7} characters that are not")
        digest = bytes.fromhex(hashed.group(1)) if hashed else token_digest(secret)
        if digest in digests:
            raise ft.FrameTreeError(f"{where(secret_m)}: expected a token of its own, got the token of "
                                    f"{digests[digest]!r} again")
        digests[digest] = name
        names.add(name)
        tokens.append(Token(name, frozenset(scopes), digest))
    return tokens


class Tokens:
    """The tokens one service accepts: ``--token``'s and a token file's, kept up to date.

    Parameters
    ----------
    token : str, optional
        The one-token shortcut: named ``token``, every scope.
    path : path, optional
        A token file (see the module's text), read now and again whenever it changes.

    Raises
    ------
    FrameTreeError
        An empty ``token``, or a token file that cannot be read or has a bad line.
    """

    def __init__(self, token: str | None = None, path: str | os.PathLike[str] | None = None) -> None:
        if token is not None and not token.strip():
            raise ft.FrameTreeError(f"token: expected a non-empty token, got {token!r}")
        self._fixed = [Token(SHORTCUT_NAME, frozenset(SCOPES), token_digest(token.strip()))] if token else []
        self.path = None if path is None else os.fspath(path)
        self._file: list[Token] = []
        self._seen: tuple[int, int, int] | None = None
        self._problem: str | None = None
        if self.path is not None:
            self._seen = file_stamp(self.path)
            self._file = self._read()

    @property
    def configured(self) -> bool:
        """Whether any token guards the service."""
        return bool(self._fixed) or self.path is not None

    def _read(self) -> list[Token]:
        assert self.path is not None
        try:
            with open(self.path, encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as exc:
            why = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
            raise ft.FrameTreeError(f"--token-file {self.path}: expected a readable token file, got {why}") from None
        return parse_tokens(text, self.path, frozenset(t.name for t in self._fixed))

    def refresh(self) -> None:
        """Read the token file again if it changed since last seen; keep the tokens before if it
        does not load (logged once per problem)."""
        if self.path is None:
            return
        stat = file_stamp(self.path)
        if stat == self._seen:
            return
        self._seen = stat
        try:
            self._file = self._read()
        except ft.FrameTreeError as exc:
            if str(exc) != self._problem:
                log.warning("token file not reloaded, keeping its %d token(s) from before: %s", len(self._file), exc)
            self._problem = str(exc)
            return
        self._problem = None
        log.info("token file %s reloaded: %d token(s)", self.path, len(self._file))

    def lookup(self, given: str) -> Token | None:
        """The token whose text is ``given``, or ``None``; every known token is compared."""
        self.refresh()
        digest = token_digest(given)
        found = None
        for token in (*self._fixed, *self._file):
            if hmac.compare_digest(digest, token.digest):
                found = token
        return found
