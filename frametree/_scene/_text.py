"""What reading a scene file needs before any parsing: its text, the limits, the version.

Kept apart from ``_yaml`` so that the fast path (``_fast``) and ``load_scene`` need neither
ruamel nor pydantic.
"""

from __future__ import annotations

import os

from .._errors import Problem, SceneError

__all__ = ["DEFAULT_MAX_ALIAS_NODES", "DEFAULT_MAX_BYTES", "SCENE_VERSION", "read_text"]

#: The scene format version this frametree reads and writes.
SCENE_VERSION = 1
#: Files larger than this are refused unless ``max_bytes`` says otherwise (256 MiB; a
#: 100 000-frame scene is about 11 MB).
DEFAULT_MAX_BYTES = 256 * 1024 * 1024
#: How many values alias references (``*name``) may add to a document when expanded.
DEFAULT_MAX_ALIAS_NODES = 10_000


def read_text(path: str | os.PathLike[str], max_bytes: int = DEFAULT_MAX_BYTES) -> str:
    """The text of the scene file at ``path``; ``SceneError`` if it is missing, unreadable,
    too large or not UTF-8."""
    source = os.fspath(path)

    def fail(message: str, line: int | None = None, column: int | None = None) -> SceneError:
        return SceneError(Problem(message, file=source, line=line, column=column))

    try:
        with open(source, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > max_bytes:
                raise fail(f"file too large: expected at most {max_bytes} bytes, got {size} "
                           "(pass max_bytes= to allow more)")
            raw = f.read(size + 1)  # (not max_bytes + 1: read allocates what it is asked for)
            if len(raw) > size:  # the file grew while being read: read on, up to the limit
                raw += f.read(max_bytes + 1 - len(raw))
    except FileNotFoundError:
        raise fail("no such file") from None
    except IsADirectoryError:
        raise fail("is a directory, not a scene file") from None
    except PermissionError:
        raise fail("cannot read the file: permission denied") from None
    except OSError as exc:
        raise fail(f"cannot read the file: {exc.strerror or exc}") from None
    if len(raw) > max_bytes:
        raise fail(f"file too large: expected at most {max_bytes} bytes, got more")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise fail(f"not UTF-8 text: expected UTF-8, got byte 0x{raw[exc.start]:02x}", line, column) from None
