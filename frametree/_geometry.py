"""What a frame looks like and weighs: ``Geometry`` (shapes with their materials) and ``Inertial``.

A frame may carry any number of geometries (URDF's ``<visual>`` and ``<collision>``) and one
inertial (URDF's ``<inertial>``), kept by the tree beside the frame (``tree.geometry``,
``tree.inertial``; a tree without any costs nothing). Each is posed by its ``origin``, the
shape's pose in its frame. Lengths (sizes, origins, a mesh's scale to the tree's unit) are in
the tree's length unit; angles do not appear (origins are transforms).

Shapes, as URDF has them:

* ``box``: ``size = (x, y, z)``, the edge lengths, centred on the origin;
* ``cylinder``: ``size = (radius, length)``, about the origin's z axis, centred;
* ``sphere``: ``size = (radius,)``;
* ``mesh``: ``file`` (as written: a path, relative to the file it came from, or a URI such
  as ``package://robot/meshes/link.stl``) and ``scale`` ``(sx, sy, sz)`` from the file's units
  to the tree's (not 0; a negative one mirrors); ``size`` is ``()``.

``resolve_file`` finds a mesh file on disk (``package://`` against a list of package folders);
``rebased_file`` makes a relative one relative to another folder (an included file's meshes,
brought into the including file's tree).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ._errors import FrameTreeError
from ._transform import Transform

__all__ = ["ROLES", "SHAPES", "Geometry", "GeometryWarning", "Inertial", "Material", "rebased_file", "resolve_file"]

#: The shapes a ``Geometry`` may have, and what its ``size`` holds for each.
SHAPES: dict[str, tuple[str, ...]] = {"box": ("x", "y", "z"), "cylinder": ("radius", "length"),
                                      "sphere": ("radius",), "mesh": ()}
#: What a geometry is for: seen (``visual``) or collided with (``collision``).
ROLES = ("visual", "collision")


class GeometryWarning(UserWarning):
    """Geometry read but not all there: a mesh file not on disk (kept as written), a shape
    frametree does not keep (left out). Each names the file and line; for a mesh, ``mesh`` is
    its file as written and the folder it was looked for from (``None`` otherwise), so that a
    reader who knows more package folders can tell whether it is there after all."""

    mesh: tuple[str, str] | None = None

    @classmethod
    def missing(cls, message: str, file: str, base: str) -> GeometryWarning:
        """The warning for mesh ``file`` not found from folder ``base``."""
        warning = cls(message)
        warning.mesh = (file, base)
        return warning


def _finite(values: Any, n: int, what: str, *, signed: bool = False) -> tuple[float, ...]:
    """``values`` as ``n`` finite floats, not negative (with ``signed``: not 0, a mirror allowed),
    else ``FrameTreeError``."""
    try:
        out = tuple(float(v) for v in (values if isinstance(values, (list, tuple, np.ndarray)) else [values]))
    except (TypeError, ValueError):
        out = ()
    if len(out) != n or isinstance(values, (str, bool)) or not all(math.isfinite(v) for v in out):
        raise FrameTreeError(f"{what}: expected {n} finite number{'s' if n != 1 else ''}, got {values!r}")
    low = [v for v in out if v == 0] if signed else [v for v in out if v < 0]
    if low:
        kind = ("numbers other than 0" if signed else "numbers >= 0") if n > 1 else \
            ("a number other than 0" if signed else "a number >= 0")
        raise FrameTreeError(f"{what}: expected {kind}, got {low[0]!r}")
    return out


def _text(value: Any, what: str) -> str | None:
    if value is not None and (not isinstance(value, str) or not value):
        raise FrameTreeError(f"{what}: expected a non-empty string, got {value!r}")
    return value


def _origin(value: Any, what: str) -> Transform:
    if not isinstance(value, Transform) or not value.single:
        got = f"a stack of {len(value)}" if isinstance(value, Transform) else type(value).__name__
        raise FrameTreeError(f"{what}: expected one Transform, got {got}")
    return value


@dataclass(frozen=True)
class Material:
    """How a visual looks: a ``name`` (URDF materials are named), a colour ``rgba`` (each in
    0..1) and a ``texture`` file; any may be ``None``."""

    name: str | None = None
    rgba: tuple[float, float, float, float] | None = None
    texture: str | None = None

    def __post_init__(self) -> None:
        _text(self.name, "material name")
        _text(self.texture, "material texture")
        if self.rgba is not None:
            rgba = _finite(self.rgba, 4, "material rgba")
            if max(rgba) > 1:
                raise FrameTreeError(f"material rgba: expected numbers in 0..1, got {max(rgba)!r}")
            object.__setattr__(self, "rgba", rgba)


@dataclass(frozen=True)
class Geometry:
    """One shape posed in its frame (see the module doc for the shapes and their ``size``).

    Examples
    --------
    >>> from frametree import Geometry, Transform
    >>> Geometry("box", (0.4, 0.3, 0.1), origin=Transform.from_translation([0, 0, 0.05])).size
    (0.4, 0.3, 0.1)
    """

    shape: str
    size: tuple[float, ...] = ()
    file: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    role: str = "visual"
    name: str | None = None
    origin: Transform = field(default_factory=Transform.identity)
    material: Material | None = None

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise FrameTreeError(f"geometry shape: expected one of {', '.join(SHAPES)}, got {self.shape!r}")
        keys = SHAPES[self.shape]
        if not keys and len(self.size):
            raise FrameTreeError(f"{self.shape}: a size goes with a box, cylinder or sphere (a mesh has its file "
                                 f"and scale), got {self.size!r}")
        object.__setattr__(self, "size", _finite(self.size, len(keys), f"{self.shape} ({', '.join(keys)})")
                           if keys else ())
        if self.shape == "mesh" and not self.file:
            raise FrameTreeError(f"mesh: expected a file, got {self.file!r}")
        if self.shape != "mesh" and self.file is not None:
            raise FrameTreeError(f"{self.shape}: a file goes with a mesh, got file {self.file!r}")
        _text(self.file, "mesh file")
        scale = self.scale
        object.__setattr__(self, "scale", _finite([scale] * 3 if isinstance(scale, (int, float)) else scale, 3,
                                                  "mesh scale", signed=True))
        if self.role not in ROLES:
            raise FrameTreeError(f"geometry role: expected visual or collision, got {self.role!r}")
        _text(self.name, "geometry name")
        _origin(self.origin, "geometry origin")
        if self.material is not None and not isinstance(self.material, Material):
            raise FrameTreeError(f"geometry material: expected a Material, got {type(self.material).__name__}")

    def find_file(self, base: str | os.PathLike[str] | None = None,
                  package_dirs: Sequence[str | os.PathLike[str]] = ()) -> str | None:
        """Where this mesh's file is on disk, as an absolute path (without a ``#fragment``), or
        ``None`` when it is not found or this is not a mesh; ``base`` is the folder of the file
        that names it (see ``resolve_file``)."""
        return None if self.file is None else resolve_file(self.file, base, package_dirs)

    def scaled(self, factor: float) -> Geometry:
        """The same geometry with every length multiplied by ``factor`` (a change of length unit)."""
        if factor == 1.0:
            return self
        sx, sy, sz = self.scale
        return replace(self, size=tuple(v * factor for v in self.size),
                       scale=(sx * factor, sy * factor, sz * factor) if self.shape == "mesh" else self.scale,
                       origin=_scaled_origin(self.origin, factor))


Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def _matrix3(rows: Any) -> Matrix3:
    """A 3x3 of numbers as a tuple of three float triples."""
    (a, b, c), (d, e, f), (g, h, i) = rows
    return ((float(a), float(b), float(c)), (float(d), float(e), float(f)), (float(g), float(h), float(i)))


@dataclass(frozen=True)
class Inertial:
    """A frame's mass (``mass``, >= 0), its 3x3 symmetric ``inertia`` tensor about the centre of
    mass, and where that centre sits and how the tensor's axes turn (``origin``, in the frame)."""

    mass: float
    inertia: Matrix3 = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    origin: Transform = field(default_factory=Transform.identity)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass", _finite(self.mass, 1, "inertial mass")[0])
        try:
            matrix = np.array(self.inertia, dtype=float)
        except (TypeError, ValueError):
            matrix = np.zeros(0)
        if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
            raise FrameTreeError(f"inertia: expected a 3x3 matrix of finite numbers, got {self.inertia!r}")
        if not np.array_equal(matrix, matrix.T):
            raise FrameTreeError("inertia: expected a symmetric matrix (ixy, ixz, iyz each once), got one "
                                 "that is not")
        object.__setattr__(self, "inertia", _matrix3(matrix.tolist()))
        _origin(self.origin, "inertial origin")

    def scaled(self, factor: float) -> Inertial:
        """The same inertial with lengths multiplied by ``factor`` (the tensor by ``factor**2``)."""
        if factor == 1.0:
            return self
        return replace(self, inertia=_matrix3([[v * factor * factor for v in row] for row in self.inertia]),
                       origin=_scaled_origin(self.origin, factor))


def _scaled_origin(origin: Transform, factor: float) -> Transform:
    return Transform.from_quaternion(origin.real, translation=origin.translation * factor)


def checked_geometry(value: Any, frame: str) -> tuple[Geometry, ...]:
    """``value`` (a ``Geometry``, a sequence of them, or ``None``) as a tuple, else ``FrameTreeError``."""
    items = () if value is None else (value,) if isinstance(value, Geometry) else value
    if not isinstance(items, Sequence) or isinstance(items, str) or \
            not all(isinstance(g, Geometry) for g in items):
        raise FrameTreeError(f"frame {frame!r}: geometry: expected a Geometry or a list of them, got "
                             f"{type(value).__name__}")
    return tuple(items)


def resolve_file(file: str, base: str | os.PathLike[str] | None = None,
                 package_dirs: Sequence[str | os.PathLike[str]] = ()) -> str | None:
    """Where mesh ``file`` is on disk, as an absolute path, or ``None`` if it is not found.

    ``package://pkg/path`` is looked for as ``<dir>/pkg/path`` and, for a ``dir`` named ``pkg``
    (the package itself), ``<dir>/path``, in each of ``package_dirs`` in turn (ROS's package
    path), then in ``base`` and the folders above it (a robot's file inside its package, or
    beside its ``pkg`` folder as pybullet's are). ``file://`` and plain paths are taken as
    they are, a relative one relative to ``base`` (the folder of the file that names it), and
    less a ``#fragment`` (a part of the file: ``robot.glb#meshes/3``).
    """
    if file.startswith("package://"):
        package, _, rest = file[len("package://"):].partition("/")
        folders = [os.fspath(d) for d in package_dirs]
        if base is not None:
            here = os.path.abspath(os.fspath(base))
            while True:
                folders.append(here)
                up = os.path.dirname(here)
                if up == here:
                    break
                here = up
        for folder in folders:
            for candidate in (os.path.join(folder, package, rest),
                              os.path.join(folder, rest) if os.path.basename(os.path.normpath(folder)) == package
                              else None):
                if candidate is not None and os.path.isfile(candidate):
                    return os.path.abspath(candidate)
        return None
    path = file.removeprefix("file://").partition("#")[0]  # a part of the file (a glTF's meshes/3): the file
    if "://" in path:
        return None
    if base is not None and not os.path.isabs(path):
        path = os.path.join(os.fspath(base), path)
    return os.path.abspath(path) if os.path.isfile(path) else None


def rebased_file(file: str, folder: str) -> str:
    """Mesh ``file``, written relative to a file in ``folder``, made relative to where ``folder`` is
    relative to (``folder`` itself when absolute): ``meshes/a.stl`` in ``parts`` is
    ``parts/meshes/a.stl``. A ``file://`` path keeps its scheme and a ``#fragment`` stays;
    ``package://`` and other URIs, and absolute paths, are returned as they are.
    """
    scheme = "file://" if file.startswith("file://") else ""
    path, hash_, fragment = file[len(scheme):].partition("#")
    if not folder or not path or "://" in path or os.path.isabs(path):
        return file
    return scheme + os.path.normpath(os.path.join(folder, path)) + hash_ + fragment
