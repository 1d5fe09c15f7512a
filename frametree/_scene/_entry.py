"""``load_scene`` and ``loads_scene``: the fast path (``_fast``) first, the careful one
(``_load``, with ruamel and pydantic, imported only then) for anything else."""

from __future__ import annotations

import os

from .._graph import FrameTree
from ._bulk import fast_frames
from ._text import DEFAULT_MAX_ALIAS_NODES, DEFAULT_MAX_BYTES, read_text

__all__ = ["load_scene", "loads_scene"]


def load_scene(path: str | os.PathLike[str], *, max_bytes: int = DEFAULT_MAX_BYTES,
               max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> FrameTree:
    """Load the scene file at ``path`` into a ``FrameTree``.

    Parameters
    ----------
    path : str or PathLike
        A scene file (YAML, schema version 1; see ``scene_json_schema``).
    max_bytes : int
        Refuse files larger than this (256 MiB by default: room for a million frames).
    max_alias_nodes : int
        How many values YAML aliases may add when expanded (10 000 by default).

    Raises
    ------
    SceneError
        With every problem in the file, each ``FILE:LINE:COLUMN: frame 'b': ...``.
    """
    source = os.fspath(path)
    text = read_text(source, max_bytes)
    return loads_scene(text, source=source, max_alias_nodes=max_alias_nodes)


def loads_scene(text: str, *, source: str = "<string>",
                max_alias_nodes: int = DEFAULT_MAX_ALIAS_NODES) -> FrameTree:
    """Load a scene from a string; ``source`` names it in error messages."""
    fast = fast_frames(text.removeprefix("\ufeff"))
    if fast is not None:
        return fast[0]
    from ._load import load_text

    return load_text(text, source, max_alias_nodes=max_alias_nodes, try_fast=False).tree
