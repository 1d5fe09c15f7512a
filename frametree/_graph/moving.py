"""What ``FrameTree`` does with dynamic frames: anchors, kinds, and questions about time.

``MovingFrames`` is the part of ``FrameTree`` that knows frames move; it works on the
tree's own storage (see ``tree``) and keeps one ``EdgeHistory`` per dynamic frame in
``_dynamic``. Every frame has an *anchor*, the nearest frame at or above it that is a
root or dynamic; cached poses are kept in the anchor's frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._errors import FrameTreeError, TransformError
from .._transform import Transform
from . import timed
from .common import _ALWAYS, _IDENTITY, _ROOT, _single
from .history import EdgeHistory, check_method, seconds
from .store import FrameStore

__all__ = ["MovingFrames"]


class MovingFrames(FrameStore):
    """Dynamic frames: the mixin half of ``FrameTree`` over the edge histories its storage holds."""


    def _set_anchor(self, i: int) -> None:
        """Set ``i``'s anchor from its parent's; an anchor's cached pose is the identity."""
        p = self._parent[i]
        if p == _ROOT or i in self._dynamic:
            self._anchor[i] = i
            self._world[i] = _IDENTITY
            self._wstamp[i] = _ALWAYS
        else:
            self._anchor[i] = self._anchor[p]
            self._wstamp[i] = -1

    def _reanchor(self, i: int) -> None:
        """Anchors (and stale caches) of ``i``'s whole subtree, after ``i`` moved or changed kind."""
        stack = [i]
        while stack:
            k = stack.pop()
            self._set_anchor(k)
            stack.extend(self._index[c] for c in self._graph.successors(self._names[k]))

    def _new_history(self, name: str, pid: int, interpolation: str | None) -> EdgeHistory:
        if pid == _ROOT:
            raise FrameTreeError(f"frame {name!r}: a root (no parent) cannot move; give it a parent")
        return EdgeHistory(check_method("linear" if interpolation is None else interpolation, name))

    def _samples(self, name: str, transform: Any, stamp: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(stamps, dqs)``: one transform at one stamp, or a stack at as many stamps."""
        stamps = seconds(stamp, f"frame {name!r}: stamp")
        if not isinstance(transform, Transform):
            raise TransformError(f"frame {name!r}: expected a Transform, got {type(transform).__name__}")
        if transform.single != (stamps.ndim == 0):
            raise TransformError(f"frame {name!r}: expected one transform per stamp, got "
                                 f"{'one transform' if transform.single else f'a stack of {len(transform)}'}"
                                 f" and {'one stamp' if stamps.ndim == 0 else f'{len(stamps)} stamps'}")
        return stamps, transform._dq

    def _history_of(self, name: str) -> EdgeHistory | None:
        return self._dynamic.get(self._id(name))

    def make_dynamic(self, name: str, *, interpolation: str = "linear", stamp: Any = None) -> None:
        """Turn static frame ``name`` dynamic: its edge becomes a history of samples.

        With ``stamp``, the edge it holds now becomes the first sample, at ``stamp``;
        without, the history starts empty (queries raise ``ExtrapolationError`` until a
        sample arrives).

        A joint frame becomes a moving joint: its history is one of joint positions,
        given by ``set_joint_positions(..., stamp=t)``, and a query at a time interpolates
        the position (``"linear"`` in joint space, the long way round if the joint went
        so, or ``"step"``), then makes the edge ``origin * motion(position)``. Joints
        that mimic it move with it; with ``stamp``, its present position is the first sample.
        """
        i = self._id(name)
        if i in self._dynamic:
            raise FrameTreeError(f"frame {name!r} is dynamic already")
        if i in self._joints:
            self._joint_dynamic(name, i, interpolation, stamp)
            return
        history = self._new_history(name, self._parent[i], interpolation)
        if stamp is not None:
            history.insert(seconds(stamp, f"frame {name!r}: stamp"), self._local[i].copy(), self.history, name)
        self._dynamic[i] = history
        self._stamp[i] = self._bump()
        self._reanchor(i)

    def make_static(self, name: str, transform: Transform | None = None) -> None:
        """Turn dynamic frame ``name`` static, dropping its samples.

        Its edge becomes ``transform``, or by default its newest sample. A moving joint
        (and the joints that mimic it) keeps its newest position.
        """
        i = self._id(name)
        history = self._dynamic.get(i)
        if history is None:
            raise FrameTreeError(f"frame {name!r} is static already")
        if i in self._joints:
            self._joint_static(name, i, transform)
            return
        if transform is None and history.latest() is None:
            raise FrameTreeError(f"frame {name!r} holds no samples: give the transform it should keep")
        self._local[i] = history.latest() if transform is None else _single(transform, name)
        del self._dynamic[i]
        self._covariances.drop_samples(i)
        self._stamp[i] = self._bump()
        self._reanchor(i)

    def remove_sample(self, name: str, stamp: float) -> None:
        """Drop dynamic frame ``name``'s sample at ``stamp`` (exactly that time, in seconds).

        Its last sample stays: to drop that too, turn the frame static (``make_static``)
        or remove the frame. On a moving joint the sample is a joint position, dropped with
        the positions at ``stamp`` of the joints that mimic it.
        """
        i = self._id(name)
        history = self._dynamic.get(i)
        if history is None:
            raise FrameTreeError(f"frame {name!r} is static: it holds one transform, not samples")
        t = float(seconds(stamp, f"frame {name!r}: stamp"))
        if t not in history.stamps:
            raise FrameTreeError(f"frame {name!r} has no sample at t={t:g}; its samples are at "
                                 f"{_stamps_text(history.stamps)}")
        if len(history) == 1:
            raise FrameTreeError(f"frame {name!r}: t={t:g} is its only sample; keep a pose with "
                                 f"make_static({name!r}) or remove the frame")
        if i in self._joints:
            self._joint_remove_sample(i, t)
            return
        history.remove(t)
        self._covariances.remove_sample(i, t)
        self._local[i] = history.latest()
        self._stamp[i] = self._bump()

    def clear_samples(self, name: str | None = None) -> list[str]:
        """Drop every sample of dynamic frame ``name`` (of every dynamic frame by default): tf2's
        answer to a clock that jumped back. The frame stays dynamic, its samples start again
        with the next ``set_transform(..., stamp=)``; until then a query at a time raises
        ``ExtrapolationError`` (as after ``make_dynamic`` without a stamp). A moving joint
        drops its positions, and those of the joints that mimic it. The frames cleared.
        """
        if name is not None:
            i = self._id(name)
            if i not in self._dynamic:
                raise FrameTreeError(f"frame {name!r} is static: it holds one transform, not samples")
            joint = self._joints.joint.get(i)
            if joint is not None and joint.mimic is not None:
                raise FrameTreeError(f"joint {joint.name!r} mimics {joint.mimic.joint!r}: its positions are that "
                                     "one's; clear the samples there")
            slots = self._with_followers(i) if joint is not None else [i]
        else:
            slots = list(self._dynamic)
        version = self._bump()
        for k in slots:
            self._dynamic[k].clear()
            self._covariances.drop_samples(k)
            self._stamp[k] = version
        return [str(self._names[k]) for k in slots]

    def jumps_back(self, name: str, stamp: Any) -> bool:
        """Whether samples of dynamic frame ``name`` at ``stamp`` (seconds, one or an array) go
        back more than ``jump_back`` before its newest sample, so that ``set_transform`` (or
        ``set_joint_positions``) clears its samples first; ``False`` without ``jump_back``."""
        history = self._history_of(name)
        if history is None:
            raise FrameTreeError(f"frame {name!r} is static: it holds one transform, not samples")
        return self.jump_back is not None and history.jumps_back(
            np.atleast_1d(seconds(stamp, f"frame {name!r}: stamp")), self.jump_back)

    def _clear_if_jumped(self, i: int, stamps: np.ndarray) -> None:
        """Clear slot ``i``'s samples (and its followers', for a moving joint) if ``stamps`` jump back."""
        if self.jump_back is not None and self._dynamic[i].jumps_back(np.atleast_1d(stamps), self.jump_back):
            self.clear_samples(self._names[i])

    def is_dynamic(self, name: str) -> bool:
        """Whether ``name``'s edge is a history of stamped samples."""
        return self._history_of(name) is not None

    def interpolation(self, name: str) -> str | None:
        """How ``name``'s samples are interpolated; ``None`` for a static frame."""
        history = self._history_of(name)
        return None if history is None else history.interpolation

    def time_range(self, name: str) -> tuple[float, float] | None:
        """``(first, last)`` stamp of ``name``'s samples; ``None`` for a static frame or no samples."""
        history = self._history_of(name)
        return None if history is None else history.time_range()

    def samples(self, name: str) -> tuple[np.ndarray, Transform]:
        """A dynamic frame's stamps ``(N,)`` and samples (a stack of N), in time order (copies)."""
        history = self._history_of(name)
        if history is None:
            raise FrameTreeError(f"frame {name!r} is static: it holds one transform, not samples")
        return history.stamps.copy(), Transform._wrap(history.samples.copy())

    def latest_time(self, frame: str, *, relative_to: str) -> float | None:
        """The time ``pose(frame, relative_to=...)`` uses by default: the latest for which
        every dynamic edge on the path has data; ``None`` on a static path."""
        return timed.latest_time(self, self._id(frame), self._id(relative_to))


def _stamps_text(stamps: np.ndarray, most: int = 6) -> str:
    """``t=0, 0.5, 1`` (at most ``most`` of them, with how many more)."""
    shown = ", ".join(f"{float(t):g}" for t in stamps[:most])
    return "t=" + shown + (f" and {len(stamps) - most} more" if len(stamps) > most else "")
