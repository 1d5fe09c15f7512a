"""Boxes, cylinders and spheres (``Geometry``) as triangles: what glTF export writes and the plot draws.

``triangles(g)`` gives a shape's vertices (posed by its origin, in its frame), a unit normal
per vertex and the triangles (vertex indices, counter-clockwise seen from outside), flat
faces for a box, ``SEGMENTS`` around for a cylinder (about z) and a sphere.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._geometry import Geometry
from ._transform import Transform

__all__ = ["SEGMENTS", "triangles"]

#: Vertices around a cylinder or a sphere.
SEGMENTS = 24


def _box(size: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    points: list[np.ndarray] = []
    normals: list[np.ndarray] = []
    faces: list[tuple[int, int, int]] = []
    half = np.array(size) / 2
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.eye(3)[axis] * sign
            u, v = np.eye(3)[(axis + 1) % 3], np.eye(3)[(axis + 2) % 3]
            if sign < 0:  # counter-clockwise seen from outside
                u, v = v, u
            base = len(points)
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                points.append((n + a * u + b * v) * half)
                normals.append(n)
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(points), np.array(normals), np.array(faces)


def _cylinder(radius: float, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    angles = np.linspace(0, 2 * math.pi, SEGMENTS, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    z = np.array([0, 0, length / 2])
    side = np.concatenate([ring * radius - z, ring * radius + z])
    points: list[Any] = [side, ring * radius + z, ring * radius - z, [z, -z]]
    normals: list[Any] = [np.concatenate([ring, ring]), np.tile([0, 0, 1.0], (SEGMENTS, 1)),
               np.tile([0, 0, -1.0], (SEGMENTS, 1)), [[0, 0, 1.0], [0, 0, -1.0]]]
    k = np.arange(SEGMENTS)
    nxt = (k + 1) % SEGMENTS
    n = SEGMENTS
    top, bottom, centre = 2 * n, 3 * n, 4 * n
    faces = np.concatenate([np.stack([k, nxt, n + nxt], 1), np.stack([k, n + nxt, n + k], 1),
                            np.stack([np.full(n, centre), top + k, top + nxt], 1),
                            np.stack([np.full(n, centre + 1), bottom + nxt, bottom + k], 1)])
    return np.concatenate(points), np.concatenate(normals), faces


def _sphere(radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = SEGMENTS // 2
    theta = np.linspace(0, math.pi, rows + 1)
    phi = np.linspace(0, 2 * math.pi, SEGMENTS + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    normals = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rows), np.arange(SEGMENTS), indexing="ij")
    a = (i * (SEGMENTS + 1) + j).ravel()
    b, c, d = a + SEGMENTS + 1, a + SEGMENTS + 2, a + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return normals * radius, normals, faces


def triangles(g: Geometry, metres: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``g``'s vertices (n, 3) in its frame, their unit normals (n, 3) and its triangles (m, 3),
    lengths times ``metres``; a box, cylinder or sphere only."""
    size = [v * metres for v in g.size]
    points, normals, faces = (_box(tuple(size)) if g.shape == "box" else
                              _cylinder(size[0], size[1]) if g.shape == "cylinder" else _sphere(size[0]))
    origin = Transform.from_quaternion(g.origin.real, translation=g.origin.translation * metres)
    rotation = origin.as_rotation_matrix()
    return origin.apply(points), normals @ rotation.T, faces
