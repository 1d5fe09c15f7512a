"""Scene files: the YAML schema (version 1), loading with errors that point at the
line, and saving that keeps what people wrote.

Modules: ``_text`` (reading the file, the limits), ``_fast`` (the fast path: valid files
of the common shapes, no YAML library, read as key lines and JSON), ``_bulk`` (their
frames, column by column, into a tree), ``_bulk_keyframes`` (their moving frames'
keyframes, in bulk), ``_entry`` (``load_scene``, ``loads_scene``),
``_models`` (pydantic schema, JSON Schema), ``_yaml`` (reading and parsing),
``_nesting`` (refusing text nested too deeply for the C parser),
``_problems`` (error messages), ``_convert`` (bulk pose conversion), ``_load``
(the careful path and ``parse_frame``), ``_render`` (the canonical form),
``_layout`` (where each frame sits in the text), ``_atomic`` (atomic writes) and
``_save`` (``save_scene``, ``dumps_scene``, ``SceneFile``).

Only the fast path is imported with the package; pydantic and ruamel come with the rest,
on first use (``__getattr__``), so a query on a plain file never loads them.
"""

from .._lazy import lazy_getattr
from ._entry import load_scene, loads_scene
from ._text import SCENE_VERSION

_LAZY = {"parse_frame": "._load", "scene_json_schema": "._models", "SceneFile": "._save",
         "dumps_scene": "._save", "save_scene": "._save", "parse_samples": "._samples"}


__getattr__ = lazy_getattr(__name__, _LAZY)


__all__ = [
    "SCENE_VERSION",
    "SceneFile",
    "dumps_scene",
    "load_scene",
    "loads_scene",
    "parse_frame",
    "parse_samples",
    "save_scene",
    "scene_json_schema",
]
