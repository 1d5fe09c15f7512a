"""One frame's pose as plain JSON data: ``pose_report``.

The one place that turns a pose into JSON. The CLI (``frametree where --format json``),
the HTTP service (``GET /pose``, events) and anything else that prints a pose use it,
so the shape is the same everywhere::

    {
      "frame": "prop",
      "relative_to": "scene",
      "translation": [x, y, z],
      "rotation": {"w": w, "x": x, "y": y, "z": z},
      "dual_quaternion": {"real": [w, x, y, z], "dual": [w, x, y, z]},
      "matrix": [[...], [...], [...], [...]],
      "path": ["scene", "container", "prop"]
    }

On a path through moving frames the report also holds ``"stamp"``: the time, in
seconds, the pose is for (the one asked for, or the latest time every moving frame on
the path has data for). Numbers are Python floats at full precision (``json.dumps`` writes them so that they
read back to the same double). ``path`` runs from ``relative_to`` to ``frame``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from ._transform import Transform
    from ._graph import FrameTree

__all__ = ["pose_report", "transform_report"]


def transform_report(transform: Transform) -> dict[str, Any]:
    """The pose fields of ``pose_report`` for one transform, without names or path.

    Parameters
    ----------
    transform : Transform
        A single transform.

    Returns
    -------
    dict
        ``{"translation", "rotation", "dual_quaternion", "matrix"}`` as plain floats.
    """
    dq = [float(v) for v in transform.dual_quaternion]
    w, x, y, z = dq[:4]
    return {
        "translation": [float(v) for v in transform.translation],
        "rotation": {"w": w, "x": x, "y": y, "z": z},
        "dual_quaternion": {"real": dq[:4], "dual": dq[4:]},
        "matrix": [[float(v) for v in row] for row in transform.as_matrix()],
    }


def pose_report(tree: FrameTree, frame: str, *, relative_to: str, at: float | None = None) -> dict[str, Any]:
    """The pose of ``frame`` in ``relative_to`` (``tf_ref_frame``) as JSON-ready data.

    Parameters
    ----------
    tree : FrameTree
        The tree holding both frames.
    frame, relative_to : str
        The frame whose pose is reported and the frame it is expressed in.
    at : float, optional
        The time, in seconds, as in ``FrameTree.pose``.

    Returns
    -------
    dict
        ``{"frame", "relative_to", "translation", "rotation", "dual_quaternion",
        "matrix", "path"}``; see the module docstring.

    Raises
    ------
    UnknownFrameError
        Either name is not in the tree.
    NoPathError
        The two frames hang from different roots.

    Examples
    --------
    >>> from frametree import FrameTree, Transform, pose_report
    >>> tree = FrameTree()
    >>> tree.add_frame("scene")
    >>> tree.add_frame("prop", "scene", Transform.from_translation([0, 0, 100]))
    >>> pose_report(tree, "prop", relative_to="scene")["translation"]
    [0.0, 0.0, 100.0]
    """
    tf = tree.pose(frame, relative_to=relative_to, at=at)
    stamp = at if at is not None else tree.latest_time(frame, relative_to=relative_to)
    report = {
        "frame": frame,
        "relative_to": relative_to,
        **transform_report(tf),
        "path": tree.path(frame, relative_to=relative_to),
    }
    if stamp is not None:
        report["stamp"] = float(stamp)
    return report
