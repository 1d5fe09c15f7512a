"""``FrameTree.can_transform``: whether a pose can be answered now, and if not, why.

It runs the checks ``pose`` runs (both names known, one root, every moving edge on the
path holding data at the time asked for) and none of the arithmetic, so it costs a few
microseconds and never raises for a missing frame, path or time: the answer is a
``TransformCheck``, true when ``pose`` would answer, false with the ``reason`` the
error ``pose`` would raise says (its very words) and the ``error`` itself.

``never`` marks the cases no update can make answerable: a time older than the history
window before an edge's newest sample (the window drops such samples, and refuses new
ones), or an argument that is not a time at all. A wait gives up on those at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .._errors import ExtrapolationError, FrameTreeError, NoPathError, UnknownFrameError
from . import timed

if TYPE_CHECKING:
    from .store import FrameStore

__all__ = ["TransformCheck", "can_transform"]

#: The errors that say the data is not there (yet); any other is a bad argument.
_MISSING = (UnknownFrameError, NoPathError, ExtrapolationError)


@dataclass(frozen=True)
class TransformCheck:
    """Whether a pose can be answered: true or false (``bool()``), and why not.

    Attributes
    ----------
    reason : str
        Empty when it can be answered; else what ``pose`` would say (the message of
        ``error``).
    error : FrameTreeError or None
        The error ``pose`` would raise (``UnknownFrameError``, ``NoPathError``,
        ``ExtrapolationError``, ...), ``None`` when it can be answered.
    never : bool
        No update can make it answerable: the time is older than the history window
        keeps (or ``at`` is not a time).
    """

    reason: str = ""
    error: FrameTreeError | None = None
    never: bool = False

    def __bool__(self) -> bool:
        return self.error is None

    def __str__(self) -> str:
        return self.reason or "can be answered"


_YES = TransformCheck()


def can_transform(tree: FrameStore, frame: str, relative_to: str, at: Any) -> TransformCheck:
    """``tree.pose(frame, relative_to=relative_to, at=at)``'s checks, as a ``TransformCheck``."""
    try:
        i, r = tree._id(frame), tree._id(relative_to)
        edges = timed._edges(tree, [i], r, [frame], relative_to)[1]
        timed._times(tree, edges, at, "at")
    except _MISSING as exc:
        return _refused(tree, exc)
    except FrameTreeError as exc:  # not a time, not a name: no update helps
        return TransformCheck(str(exc), exc, True)
    return _YES


def _refused(tree: FrameStore, exc: FrameTreeError) -> TransformCheck:
    """The check for ``exc``; a time older than the window is marked ``never`` and says so."""
    window = tree.history
    if (isinstance(exc, ExtrapolationError) and exc.kind == ExtrapolationError.PAST and window is not None
            and exc.data_range is not None and exc.time is not None
            and exc.time < exc.data_range[1] - window - tree.extrapolation):
        exc.args = (f"{exc}; that is older than the {window:g} s history window before its newest sample "
                    f"(t={exc.data_range[1]!r}): no sample can come for it, so it can never be answered",)
        return TransformCheck(str(exc), exc, True)
    return TransformCheck(str(exc), exc)
