"""What the frame graph's modules share: slot markers, the identity, and argument checks."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._errors import FrameTreeError, TransformError
from .._metadata import MetadataError, clean_metadata
from .._transform import Transform

__all__ = ["_ALWAYS", "_DEAD", "_IDENTITY", "_ROOT", "_clean_metadata", "_is_identity", "_seconds", "_single"]

_ROOT = -1  # parent pointer of a root
_DEAD = -2  # parent pointer of a freed slot
_IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
_ALWAYS = 2**62  # cache stamp of an anchor: its pose in itself is always the identity


def _single(transform: Transform | None, frame: str) -> np.ndarray:
    if transform is None:
        return _IDENTITY
    if not isinstance(transform, Transform):
        raise TransformError(f"frame {frame!r}: expected a Transform, got {type(transform).__name__}")
    if not transform.single:
        raise TransformError(f"frame {frame!r}: expected a single Transform, got a stack of {len(transform)}")
    return transform._dq


def _seconds(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0 or value == np.inf:
        raise FrameTreeError(f"{what}: expected a non-negative number of seconds, got {value!r}")
    return float(value)


def _is_identity(dq: np.ndarray) -> bool:
    """σ is the identity, up to sign (σ and −σ are the same transform)."""
    return bool(np.array_equal(dq, _IDENTITY) or np.array_equal(dq, -_IDENTITY))


def _clean_metadata(metadata: Mapping[str, Any] | None, frame: str) -> dict[str, Any] | None:
    """A checked plain copy of ``metadata`` (see ``_metadata``); ``None`` stays ``None``."""
    if metadata is None:
        return None
    try:
        return clean_metadata(metadata)
    except MetadataError as exc:
        raise FrameTreeError(f"frame {frame!r}: metadata{'.' if exc.path else ': '}{exc}") from None
