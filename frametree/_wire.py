"""The JSON forms of frames that the service's snapshot and events, and the bus, carry, read
back into the library's objects: a joint (``joint_of``) and a moving joint's stamped
positions (``positions_of``, either form). The mirror and the bus both read them; neither
imports the other for it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

import frametree as ft

from . import _packed

__all__ = ["joint_of", "positions_of"]


def joint_of(data: Mapping[str, Any]) -> ft.Joint:
    """The ``Joint`` of a snapshot's or an event's ``joint``."""
    mimic = data["mimic"]
    return ft.Joint(data["type"], axis=tuple(data["axis"]),
                    limits=None if data["limits"] is None else tuple(data["limits"]),
                    position=data["position"], name=data["name"],
                    mimic=None if mimic is None else ft.Mimic(mimic["joint"], mimic["multiplier"], mimic["offset"]))


def positions_of(item: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """A moving joint's stamps and positions, from either snapshot form (JSON lists or packed)."""
    if "packed_positions" in item:
        return _packed.decode_positions(item["packed_positions"])
    return np.asarray(item["stamps"], dtype=float), np.asarray(item["positions"], dtype=float)
