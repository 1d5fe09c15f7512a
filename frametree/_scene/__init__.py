"""Scene files: the YAML schema (version 1), loading with errors that point at the
line, and saving that keeps what people wrote.

Modules: ``_models`` (pydantic schema, JSON Schema), ``_yaml`` (reading and parsing),
``_nesting`` (refusing text nested too deeply for the C parser),
``_problems`` (error messages), ``_convert`` (bulk pose conversion), ``_load``
(``load_scene``, ``loads_scene``, ``parse_frame``), ``_render`` (the canonical form),
``_layout`` (where each frame sits in the text), ``_atomic`` (atomic writes) and
``_save`` (``save_scene``, ``dumps_scene``, ``SceneFile``).
"""

from ._load import load_scene, loads_scene, parse_frame
from ._models import SCENE_VERSION, scene_json_schema
from ._samples import parse_samples
from ._save import SceneFile, dumps_scene, save_scene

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
