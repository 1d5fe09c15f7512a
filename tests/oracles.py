"""Independent oracles for the tests: rotation and homogeneous matrices written out by hand.

Nothing here touches frametree, so a test that compares frametree against these compares
it against textbook matrices, not against itself.
"""

from __future__ import annotations

import math

import numpy as np


def rx(a: float) -> np.ndarray:
    """Active rotation by ``a`` radians about x (right-handed)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    """Active rotation by ``a`` radians about y (right-handed)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    """Active rotation by ``a`` radians about z (right-handed)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def homogeneous(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The 4x4 matrix ``[[R, t], [0, 0, 0, 1]]``."""
    m = np.eye(4)
    m[:3, :3] = R
    m[:3, 3] = t
    return m
