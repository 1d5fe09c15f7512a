"""Mesh files as triangles, for the plot: read by trimesh (the ``meshes`` extra), thinned to a budget.

``MeshFiles`` reads each file once (a plot may draw one file many times): STL, OBJ, glTF and
GLB, and Collada (DAE) where trimesh's own reader for it (pycollada) is installed. A whole
file is its every mesh, posed as its nodes pose them; a glTF's ``file.glb#meshes/3`` (how a
glTF import refers to a node's mesh) is that mesh alone, in its own coordinates, as the viewer
draws it. A mesh of more than ``MAX_FACES`` triangles is decimated by vertex clustering
(``decimate``): its vertices merged on a grid made coarser until it fits, which keeps its
outline, so a large scan draws in about the time of a small part.
"""

from __future__ import annotations

import io
import json
import os
import struct
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np

from ._errors import MissingExtraError
from ._geometry import Geometry

__all__ = ["MAX_FACES", "MeshFiles", "decimate"]

#: Triangles drawn at most per mesh; a larger one is decimated to fit.
MAX_FACES = 5000
_MARK = "frametree_mesh"  # put in each glTF mesh's extras, which trimesh copies to its meshes' metadata


def decimate(vertices: np.ndarray, faces: np.ndarray, most: int = MAX_FACES) -> tuple[np.ndarray, np.ndarray]:
    """``vertices`` (n, 3) and ``faces`` (m, 3) with at most ``most`` faces, by vertex clustering.

    Vertices in one cell of a grid over the mesh's bounding cube merge into their mean;
    faces left with two corners in one cell are dropped, as are repeats. The grid starts at
    ``sqrt(most)`` cells a side and is made coarser until the faces fit. Faces keep no
    winding order (the plot shades both sides alike).
    """
    if len(faces) <= most:
        return vertices, faces
    low = vertices.min(axis=0)
    side = float((vertices.max(axis=0) - low).max()) or 1.0
    cells = max(int(np.sqrt(most)), 2)
    while True:
        key = np.minimum(np.floor((vertices - low) / side * cells), cells - 1).astype(np.int64)
        cluster = (key[:, 0] * cells + key[:, 1]) * cells + key[:, 2]
        used, cluster = np.unique(cluster, return_inverse=True)
        merged = cluster.ravel()[faces]
        merged = merged[(merged[:, 0] != merged[:, 1]) & (merged[:, 1] != merged[:, 2]) & (merged[:, 0] != merged[:, 2])]
        merged = np.unique(np.sort(merged, axis=1), axis=0)
        if len(merged) <= most or cells <= 2:
            break
        cells = max(int(cells * 0.8), 2)
    counts = np.bincount(cluster.ravel(), minlength=len(used)).astype(float)
    centres = np.stack([np.bincount(cluster.ravel(), weights=vertices[:, k], minlength=len(used))
                        for k in range(3)], axis=1) / counts[:, None]
    return centres, merged[:most]


def _trimesh() -> ModuleType:
    try:
        import trimesh
    except ModuleNotFoundError:
        raise MissingExtraError("trimesh", "drawing meshes", "meshes") from None
    return trimesh


class MeshFiles:
    """The triangles of mesh geometries, each file read once.

    Parameters
    ----------
    base : path-like, optional
        The folder relative mesh paths are relative to (a scene file's); by default the
        working folder.
    package_dirs : sequence of path-like
        Where ``package://`` meshes are looked for (see ``resolve_file``).
    """

    def __init__(self, base: str | os.PathLike[str] | None = None,
                 package_dirs: Sequence[str | os.PathLike[str]] = ()) -> None:
        self.base = base
        self.package_dirs = package_dirs
        self._read: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def where(self, g: Geometry) -> str | None:
        """The file of mesh ``g`` on disk, or ``None`` when it is not found."""
        return g.find_file(self.base, self.package_dirs)

    def triangles(self, g: Geometry, path: str) -> tuple[np.ndarray, np.ndarray]:
        """Mesh ``g``'s vertices (n, 3), scaled and posed by its origin in its frame, and its
        triangles (m, 3), ``path`` being its file (``where``).

        Raises
        ------
        MissingExtraError
            trimesh is not installed.
        ValueError, OSError
            The file does not read as a mesh (the reason from trimesh).
        """
        part = g.file.partition("#")[2] if g.file is not None else ""
        key = f"{path}#{part}"
        if key not in self._read:
            vertices, faces = _read(_trimesh(), path, part)
            self._read[key] = decimate(vertices, faces)
        vertices, faces = self._read[key]
        return g.origin.apply(vertices * np.asarray(g.scale)), faces


def _read(trimesh: ModuleType, path: str, part: str) -> tuple[np.ndarray, np.ndarray]:
    """The vertices and triangles of the file at ``path`` (its ``meshes/k`` for a glTF ``part``)."""
    ext = os.path.splitext(path)[1].lower()
    if part:
        if ext not in (".glb", ".gltf") or not part.startswith("meshes/") or not part[len("meshes/"):].isdigit():
            raise ValueError(f"expected a part meshes/<index> of a .glb or .gltf file, got #{part}")
        return _gltf_mesh(trimesh, path, int(part[len("meshes/"):]))
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except ImportError as exc:  # a reader trimesh lacks (Collada's, pycollada)
        raise ValueError(f"{exc}: pip install 'frametree[meshes]'") from None
    return _arrays(mesh, path)


def _arrays(mesh: Any, path: str) -> tuple[np.ndarray, np.ndarray]:
    vertices = np.asarray(getattr(mesh, "vertices", ()), dtype=float).reshape(-1, 3)
    faces = np.asarray(getattr(mesh, "faces", ()), dtype=np.int64).reshape(-1, 3)
    if not len(faces):
        raise ValueError(f"expected triangles in {os.path.basename(path)}, got none")
    return vertices, faces


def _gltf_mesh(trimesh: ModuleType, path: str, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Mesh ``k`` of a glTF file, in its own coordinates: each mesh is marked in its extras
    (which trimesh keeps in the metadata of the meshes it makes of its primitives)."""
    from ._formats._gltf import _BIN_CHUNK, _GLB_MAGIC, _JSON_CHUNK, _glb_chunks

    with open(path, "rb") as f:
        data = f.read()
    text, binary = _glb_chunks(data, path) if data[:4] == _GLB_MAGIC else (data, None)
    doc = json.loads(text)
    meshes = doc.get("meshes", [])
    if not 0 <= k < len(meshes):
        raise ValueError(f"expected a mesh index below {len(meshes)}, got meshes/{k}")
    for i, mesh in enumerate(meshes):
        extras = mesh.get("extras")
        mesh["extras"] = {**(extras if isinstance(extras, dict) else {}), _MARK: i}
    marked = json.dumps(doc).encode()
    marked += b" " * (-len(marked) % 4)
    if binary is None:
        file, kind = io.BytesIO(marked), "gltf"
    else:
        chunks = struct.pack("<II", len(marked), _JSON_CHUNK) + marked + struct.pack("<II", len(binary), _BIN_CHUNK) \
            + binary + b"\0" * (-len(binary) % 4)
        file, kind = io.BytesIO(struct.pack("<4sII", _GLB_MAGIC, 2, 12 + len(chunks)) + chunks), "glb"
    scene = trimesh.load(file, file_type=kind, force="scene", process=False,
                         resolver=trimesh.resolvers.FilePathResolver(path))
    parts = [m for m in scene.geometry.values() if m.metadata.get(_MARK) == k and len(getattr(m, "faces", ()))]
    if not parts:
        raise ValueError(f"expected triangles in meshes/{k}, got none")
    vertices, faces = zip(*(_arrays(m, path) for m in parts))
    offsets = np.cumsum([0] + [len(v) for v in vertices[:-1]])
    return np.concatenate(vertices), np.concatenate([f + o for f, o in zip(faces, offsets)])
