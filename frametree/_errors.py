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
    ├── SceneChangedError               saving over a scene file whose content changed
    │                                   since it was read (someone else saved it)
    └── SceneError                      a scene file (or a frame body) that does not
                                        validate; carries every ``Problem`` found

Messages say what was expected and what was given, and name the frames involved.
The CLI maps these to exit codes and the service to HTTP statuses, each in one
place.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "FrameTreeError",
    "TransformError",
    "UnknownFrameError",
    "DuplicateFrameError",
    "NoPathError",
    "CycleError",
    "FrameHasChildrenError",
    "SceneChangedError",
    "SceneError",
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
