"""Every error frametree raises, in one place.

The hierarchy::

    FrameTreeError                      base of everything below
    ├── TransformError (ValueError)     a value is not a rigid transform: zero or
    │                                   non-finite quaternion, wrong shape, a matrix
    │                                   with scale or reflection, stacks mixed wrongly
    ├── UnknownFrameError (KeyError)    a frame name the tree does not hold
    ├── DuplicateFrameError             adding a name the tree already holds
    ├── NoPathError                     two frames in different trees (no common root)
    ├── CycleError                      a parent change that would close a loop
    ├── FrameHasChildrenError           removing a frame that still has children
    ├── ExtrapolationError              a query at a time a moving frame holds no data
    │                                   for: ``kind`` is "past", "future" or "no data"
    ├── TransformTimeoutError           a wait for a pose (``wait_for_transform``,
    │   (TimeoutError)                  ``wait=`` over HTTP) that gave up: ``reason``
    │                                   says what was still missing
    ├── SceneChangedError               saving over a scene file whose content changed
    │                                   since it was read (someone else saved it)
    └── SceneError                      a scene file (or a frame body) that does not
        │                               validate; carries every ``Problem`` found
        ├── FormatError                 a foreign file (glTF, ROS transforms, a bag) that
        │                               cannot be read faithfully: malformed, a cycle, a scale
        └── IncludedFrameError          an edit of a frame another file brings (``include:``):
                                        that file says where it is

    ModuleNotFoundError (ImportError)
    └── MissingExtraError               a part that needs an install extra not installed
                                        (``pip install 'frametree[formats]'``); the CLI
                                        gives it one line and exit code 6

Messages say what was expected and what was given, and name the frames involved.
The CLI maps these to exit codes and the service to HTTP statuses, each in one
place.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "FrameTreeError",
    "TransformError",
    "UnknownFrameError",
    "DuplicateFrameError",
    "NoPathError",
    "CycleError",
    "FrameHasChildrenError",
    "ExtrapolationError",
    "TransformTimeoutError",
    "SceneChangedError",
    "SceneError",
    "FormatError",
    "IncludedFrameError",
    "MissingExtraError",
    "Problem",
]


class FrameTreeError(Exception):
    """Base class of every error frametree raises on purpose."""


class TransformError(FrameTreeError, ValueError):
    """A value that is not a valid rigid transform (or stack of them)."""


class UnknownFrameError(FrameTreeError, KeyError):
    """A frame name that the tree does not hold."""

    def __init__(self, frame: str, message: str | None = None) -> None:
        self.frame = frame
        super().__init__(message or f"unknown frame {frame!r}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class DuplicateFrameError(FrameTreeError):
    """Adding a frame whose name the tree already holds."""

    def __init__(self, frame: str) -> None:
        self.frame = frame
        super().__init__(f"frame {frame!r} already exists")


class NoPathError(FrameTreeError):
    """Two frames with no path between them (they hang from different roots)."""

    def __init__(self, frame: str, relative_to: str, roots: tuple[str, str]) -> None:
        self.frame = frame
        self.relative_to = relative_to
        super().__init__(
            f"no path from {frame!r} to {relative_to!r}: {frame!r} hangs from root "
            f"{roots[0]!r} and {relative_to!r} from root {roots[1]!r}"
        )


class CycleError(FrameTreeError):
    """A parent change that would make a frame its own ancestor."""

    def __init__(self, frame: str, parent: str) -> None:
        self.frame = frame
        self.parent = parent
        what = "itself" if frame == parent else f"{parent!r}, one of its own descendants"
        super().__init__(f"cannot make {frame!r} a child of {what}: that would make a cycle")


class FrameHasChildrenError(FrameTreeError):
    """Removing a frame that still has children, without saying what to do with them."""

    def __init__(self, frame: str, children: list[str]) -> None:
        self.frame = frame
        self.children = children
        shown = ", ".join(repr(c) for c in children[:5]) + (", ..." if len(children) > 5 else "")
        super().__init__(
            f"frame {frame!r} has {len(children)} child frame(s) ({shown}); say whether to "
            "delete them with it or hand them to its parent (children: delete or reparent)"
        )


class ExtrapolationError(FrameTreeError):
    """A query at a time for which a dynamic frame's edge has no sample to interpolate.

    ``kind`` tells the cases apart: ``"past"`` (before the first sample), ``"future"``
    (after the last), ``"no data"`` (the frame holds no samples) or ``"no overlap"``
    (asked for the latest common time, but the moving edges on the path share no time:
    one's data ends before another's begins, as tf2 refuses too). ``frame`` and
    ``parent`` name the edge, ``time`` is the requested time (the first offending one
    of an array; ``None`` when asking for the latest time), ``data_range`` the
    ``(first, last)`` stamps held, ``None`` with no data. For ``"no overlap"``,
    ``frame`` is the edge whose data begins last and ``ranges`` lists every moving edge
    on the path as ``(frame, parent, (first, last))``; it is ``None`` otherwise.
    """

    PAST = "past"
    FUTURE = "future"
    NO_DATA = "no data"
    NO_OVERLAP = "no overlap"

    def __init__(self, kind: str, frame: str, parent: str | None, time: float | None,
                 data_range: tuple[float, float] | None, *, count: int = 1,
                 ranges: Sequence[tuple[str, str | None, tuple[float, float]]] | None = None) -> None:
        self.kind = kind
        self.frame = frame
        self.parent = parent
        self.time = time
        self.data_range = data_range
        self.ranges = ranges
        edge = f"frame {frame!r} (its pose in {parent!r})"
        when = "at the latest time" if time is None else f"at t={time!r}"
        many = f" (and {count - 1} more requested time(s))" if count > 1 else ""
        if kind == self.NO_DATA:
            why = ("it holds no samples yet (add one with set_transform(name, tf, stamp=t); a moving "
                   "joint's with set_joint_positions({joint: position}, stamp=t))")
        elif kind == self.NO_OVERLAP:
            super().__init__(_no_overlap(ranges) if ranges else
                             f"cannot look up {edge} at the latest common time: the moving edges on the path "
                             "share no time")
            return
        else:
            first, last = data_range
            span = f"its data runs from t={first!r} to t={last!r}"
            if kind == self.PAST:
                why = f"that is {first - time:.6g} s before its first sample: {span}; extrapolation into the past"
            else:
                why = f"that is {time - last:.6g} s after its last sample: {span}; extrapolation into the future"
        super().__init__(f"cannot look up {edge} {when}{many}: {why}")


def _no_overlap(ranges: Sequence[tuple[str, str | None, tuple[float, float]]], most: int = 8) -> str:
    """The message of an ``ExtrapolationError`` of kind ``"no overlap"``: every edge's range."""
    ends = min(ranges, key=lambda r: r[2][1])
    starts = max(ranges, key=lambda r: r[2][0])
    shown = "; ".join(f"frame {f!r} in {p!r}: t={a!r} to t={b!r}" for f, p, (a, b) in ranges[:most])
    more = f"; and {len(ranges) - most} more" if len(ranges) > most else ""
    return (f"cannot look up the latest common time: the moving edges on the path share no time "
            f"(the data of frame {ends[0]!r} ends at t={ends[2][1]!r}, before that of frame {starts[0]!r} "
            f"begins at t={starts[2][0]!r}); their data: {shown}{more}; expected samples at a time they all share, "
            f"or an extrapolation of at least {starts[2][0] - ends[2][1]:.6g} s (the end samples then hold)")


def _when(at: Any) -> str:
    """``at the latest time``, ``at t=1.5`` or ``at 3 times from t=1 to t=2``."""
    if at is None:
        return "at the latest time"
    try:
        times = [float(t) for t in at]
    except TypeError:
        return f"at t={at!r}"
    return f"at {len(times)} times from t={min(times)!r} to t={max(times)!r}" if times else "at no time"


class TransformTimeoutError(FrameTreeError, TimeoutError):
    """A wait for a pose that gave up after ``timeout`` seconds.

    ``frame``, ``relative_to`` and ``at`` are the pose waited for; ``reason`` says what
    was still missing when the wait gave up (the words of the error a query would have
    raised then: the frame never appeared, its data stops at t0, ...).
    """

    def __init__(self, frame: str, relative_to: str, at: Any, timeout: float, reason: str) -> None:
        self.frame = frame
        self.relative_to = relative_to
        self.at = at
        self.timeout = timeout
        self.reason = reason
        super().__init__(f"waited {timeout:g} s for the pose of {frame!r} in {relative_to!r} {_when(at)}, "
                         f"gave up: {reason}")


class SceneChangedError(FrameTreeError):
    """A save refused because the file's content is no longer the one that was read.

    Nothing was written. ``file`` is the scene file's path.
    """

    def __init__(self, file: str, message: str | None = None) -> None:
        self.file = file
        super().__init__(message or f"{file}: the file changed on disk since it was read (someone else "
                         "saved it); expected to save over the version read, so nothing was written")


@dataclass(frozen=True)
class Problem:
    """One problem in a scene file or frame body.

    ``line`` and ``column`` are 1-based; either may be ``None`` when unknown.
    ``location`` is the path of keys inside the document (``("frames", "b", "rotation")``).
    """

    message: str
    file: str | None = None
    line: int | None = None
    column: int | None = None
    frame: str | None = None
    location: tuple[str | int, ...] = ()

    def __str__(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        elif self.location:
            where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in self.location).lstrip(".") + ": "
        frame = f"frame {self.frame!r}: " if self.frame is not None else ""
        return f"{where}{frame}{self.message}"


class SceneError(FrameTreeError):
    """A scene file, or a frame body, that does not validate.

    ``problems`` holds every problem found, not just the first; ``str()`` gives one
    line per problem, each ``FILE:LINE:COLUMN: frame 'b': what is wrong``.
    """

    def __init__(self, problems: list[Problem] | Problem | str, *, file: str | None = None) -> None:
        if isinstance(problems, str):
            problems = [Problem(problems, file=file)]
        elif isinstance(problems, Problem):
            problems = [problems]
        self.problems: list[Problem] = list(problems)
        self.file = file if file is not None else (self.problems[0].file if self.problems else None)
        super().__init__("\n".join(str(p) for p in self.problems))


class FormatError(SceneError):
    """A foreign file (glTF, ROS transforms, a bag) that cannot be read faithfully.

    Like ``SceneError`` it carries every ``Problem`` found; each names the place in the
    file (``nodes[3] 'wheel': rotation: ...``).
    """


class IncludedFrameError(SceneError):
    """Changing, adding below or removing a frame that an ``include:`` brings into a scene.

    The frame belongs to the included file: edit that file (``owner``), or, for a joint's
    position, let the including scene override it (``include: {..., joints: {...}}``,
    which ``set_joint_positions`` and a save write). ``frame`` is the frame, ``owner``
    the file that defines it; the one problem is located at the ``include:`` that brings it.
    """

    def __init__(self, frame: str, owner: str, *, file: str, line: int | None = None, column: int | None = None,
                 including: str | None = None) -> None:
        self.frame = frame
        self.owner = owner
        self.including = including
        by = f" by the include of frame {including!r}" if including is not None else ""
        super().__init__(Problem(f"frame {frame!r} belongs to {owner}, brought here{by}: expected an edit of "
                                 f"that file (this scene may only override its joints' positions and its "
                                 "static frames' poses, in include: joints: and poses:)", file=file, line=line, column=column), file=file)


class MissingExtraError(ModuleNotFoundError):
    """A part whose package is an install extra that is not installed.

    Not a ``FrameTreeError``: nothing is wrong with the data, only with the installation,
    so code that handles bad input does not swallow it.
    """

    def __init__(self, package: str, what: str, extra: str = "formats") -> None:
        super().__init__(f"{what} needs the {package!r} package: pip install 'frametree[{extra}]'", name=package)
