"""Each frame's geometry and inertial: the mixin half of ``FrameTree`` that keeps them.

They live in the tree's ``Structure`` by frame name, only for frames that have some, so a
tree without geometry holds one empty dict more and pays nothing per frame. They go with
their frame: removed with it, copied with the tree, grafted with it (``graft``). See
``frametree._geometry`` for what a ``Geometry`` and an ``Inertial`` hold.
"""

from __future__ import annotations

from collections.abc import Sequence

from .._errors import FrameTreeError
from .._geometry import Geometry, Inertial, checked_geometry
from .store import FrameStore

__all__ = ["Geometries"]


class Geometries(FrameStore):
    """``geometry``, ``inertial``, ``set_geometry`` and ``set_inertial`` of ``FrameTree``."""

    def geometry(self, frame: str) -> tuple[Geometry, ...]:
        """``frame``'s geometries (visual and collision, in the order given), ``()`` for none."""
        tree = self
        tree._id(frame)
        shapes = tree._graph.shapes(frame)
        return () if shapes is None else shapes[0]

    def inertial(self, frame: str) -> Inertial | None:
        """``frame``'s inertial (mass, inertia, centre of mass), ``None`` for none."""
        tree = self
        tree._id(frame)
        shapes = tree._graph.shapes(frame)
        return None if shapes is None else shapes[1]

    def set_geometry(self, frame: str, geometry: Geometry | Sequence[Geometry] | None) -> None:
        """Replace ``frame``'s geometries (one, a list, or ``None``/``[]`` for none)."""
        tree = self
        i = tree._id(frame)
        geometries = checked_geometry(geometry, frame)
        tree._graph.set_shapes(frame, (geometries, self.inertial(frame)))
        tree._stamp[i] = tree._bump()

    def set_inertial(self, frame: str, inertial: Inertial | None) -> None:
        """Replace ``frame``'s inertial (``None``: none)."""
        tree = self
        i = tree._id(frame)
        if inertial is not None and not isinstance(inertial, Inertial):
            raise FrameTreeError(f"frame {frame!r}: inertial: expected an Inertial or None, got "
                                 f"{type(inertial).__name__}")
        tree._graph.set_shapes(frame, (self.geometry(frame), inertial))
        tree._stamp[i] = tree._bump()

    def frames_with_geometry(self) -> list[str]:
        """The frames that have a geometry or an inertial, in the order they were given one."""
        tree = self
        return list(tree._graph._shapes)
