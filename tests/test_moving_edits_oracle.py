"""One-time queries interleaved with every kind of edit, against 4×4 matrices.

``pose(at=t)`` keeps each pair's moving edges until the tree changes (``timed.path_of``) and
each edge's per-interval steps (``EdgeHistory._rel``) until its samples change. Random
programs of edits (frames added, removed and re-added in a freed slot, reparented, made
static and moving again, samples added one at a time and in unsorted batches, replaced,
removed in the middle, cleared, dropped by a history window or a clock that jumped back,
trees copied and both sides edited, samples whose quaternions flip sign, turns near a half
turn) are interleaved with one-time queries. Each answer must be the stacked query's
(``at=np.array([t])``) to the bit for linear and step, and the oracle's: an independent
model of the samples, each edge interpolated by scipy (``Slerp`` and a lerp of
translations; the earlier sample for step), composed as 4×4 matrices.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from quick import examples
from scipy.spatial.transform import Rotation, Slerp

from frametree import FrameTree, FrameTreeError, Transform

_STAMPS = [float(x) for x in np.arange(0.0, 10.25, 0.25)]
_OPS = ["add", "add", "sample", "batch", "remove_sample", "clear", "make_static", "make_dynamic", "reparent",
        "remove", "copy", *["query"] * 6]


def _matrix(rng: np.random.Generator, near: np.ndarray | None = None) -> np.ndarray:
    """A random pose; near ``near``, half the time: a little or almost a half turn away."""
    if near is not None and rng.random() < 0.5:
        turn = Rotation.from_rotvec(rng.normal(size=3) / np.sqrt(3) * rng.choice([0.0, 1e-9, 0.1, 3.14159]))
        rot = Rotation.from_matrix(near[:3, :3]) * turn
    else:
        rot = Rotation.from_rotvec(rng.normal(size=3))
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rot.as_matrix(), rng.normal(size=3)
    return m


def _transform(m: np.ndarray, flip: bool) -> Transform:
    """``m`` as a transform, its quaternion ``-q`` when ``flip`` (the same rotation)."""
    x, y, z, w = Rotation.from_matrix(m[:3, :3]).as_quat()
    return Transform.from_quaternion(np.array([w, x, y, z]) * (-1.0 if flip else 1.0), translation=m[:3, 3])


class Model:
    """What the tree should hold: parents, static matrices, methods and samples by stamp."""

    def __init__(self, window: float | None, jump: float | None, tolerance: float) -> None:
        self.window, self.jump, self.tolerance = window, jump, tolerance
        self.parent: dict[str, str | None] = {"root": None}
        self.static: dict[str, np.ndarray] = {"root": np.eye(4)}
        self.method: dict[str, str] = {}
        self.samples: dict[str, dict[float, np.ndarray]] = {}

    def copy(self) -> Model:
        other = Model(self.window, self.jump, self.tolerance)
        other.parent, other.static, other.method = dict(self.parent), dict(self.static), dict(self.method)
        other.samples = {k: dict(v) for k, v in self.samples.items()}
        return other

    def insert(self, name: str, stamps: list[float], mats: list[np.ndarray]) -> bool:
        """The samples as the tree takes them (a jump back clears first; a window refuses, then drops)."""
        held = self.samples[name]
        if held and self.jump is not None and min(stamps) < max(held) - self.jump:
            held.clear()
        if held and self.window is not None and min(stamps) < max(held) - self.window:
            return False
        held.update(zip(stamps, mats))
        if self.window is not None:
            for t in [t for t in held if t < max(held) - self.window]:
                del held[t]
        return True

    def up(self, f: str) -> list[str]:
        out = [f]
        while self.parent[out[-1]] is not None:
            out.append(self.parent[out[-1]])  # type: ignore[arg-type]
        return out

    def edge(self, f: str, t: float) -> np.ndarray | str:
        """``f``'s edge at ``t``, or why there is none: "none" (no data) or "half" (a half turn)."""
        if f not in self.method:
            return self.static[f]
        held = self.samples[f]
        stamps = sorted(held)
        if not stamps or not stamps[0] - self.tolerance <= t <= stamps[-1] + self.tolerance:
            return "none"
        if t <= stamps[0] or t >= stamps[-1] or t in held:
            return held[min(max(t, stamps[0]), stamps[-1])]
        k = int(np.searchsorted(stamps, t)) - 1
        m0, m1 = held[stamps[k]], held[stamps[k + 1]]
        if self.method[f] == "step":
            return m0
        rots = Rotation.from_matrix([m0[:3, :3], m1[:3, :3]])
        if abs((rots[0].inv() * rots[1]).magnitude() - np.pi) < 1e-3:
            return "half"  # (the shorter way is not defined: no oracle)
        s = (t - stamps[k]) / (stamps[k + 1] - stamps[k])
        out = np.eye(4)
        out[:3, :3] = Slerp([0.0, 1.0], rots)([s]).as_matrix()[0]
        out[:3, 3] = (1 - s) * m0[:3, 3] + s * m1[:3, 3]
        return out

    def oracle(self, a: str, b: str, t: float) -> np.ndarray | str:
        """``tf_b_a`` at ``t`` (4×4), or "path" (other trees), "none" or "half"."""
        up_a, up_b = self.up(a), self.up(b)
        if up_a[-1] != up_b[-1]:
            return "path"
        top = next(f for f in up_a if f in up_b)
        sides = []
        for up in (up_a, up_b):
            m = np.eye(4)
            for f in up[:up.index(top)]:
                e = self.edge(f, t)
                if isinstance(e, str):
                    return e
                m = e @ m
            sides.append(m)
        return np.linalg.inv(sides[1]) @ sides[0]


def _step(rng: np.random.Generator, tree: FrameTree, model: Model, op: str, counter: int) -> None:
    names = list(model.parent)
    moving = [n for n in names if n in model.method]
    pick = lambda options: options[int(rng.integers(len(options)))]  # noqa: E731
    if op == "add":
        name = f"f{rng.integers(5)}" if rng.random() < 0.5 else f"g{counter}"  # f*: names (slots) reused
        if name in model.parent:
            return
        parent, m = pick(names), _matrix(rng)
        tree.add_frame(name, parent, _transform(m, False))
        model.parent[name], model.static[name] = parent, m
        if rng.random() < 0.6:
            model.method[name] = str(rng.choice(["linear", "step", "sclerp"]))
            model.samples[name] = {}
            tree.make_dynamic(name, interpolation=model.method[name])
    elif op in ("sample", "batch") and moving:
        name = pick(moving)
        count = 1 if op == "sample" else int(rng.integers(2, 7))
        if count > 1 and model.jump is not None:
            return  # (a batch's jump back is the service's business: one sample at a time here)
        stamps = [float(t) for t in rng.choice(_STAMPS, size=count, replace=False)]
        last = list(model.samples[name].values())[-1:] or [None]
        mats = [last[0].copy() if last[0] is not None and rng.random() < 0.3 else _matrix(rng, last[0])
                for _ in stamps]
        flips = rng.random(count) < 0.4
        dq = np.array([_transform(m, f)._dq for m, f in zip(mats, flips)]).reshape(count, 8)
        try:
            tree.set_transform(name, Transform._wrap(dq if count > 1 else dq[0]),
                               stamp=np.array(stamps) if count > 1 else stamps[0])
            took = True
        except FrameTreeError:
            took = False
        assert took == model.insert(name, stamps, mats), (name, stamps)
        assert tree.samples(name)[0].tolist() == sorted(model.samples[name]), name
    elif op == "remove_sample" and [n for n in moving if len(model.samples[n]) > 1]:
        name = pick([n for n in moving if len(model.samples[n]) > 1])
        t = pick(sorted(model.samples[name])[:-1])  # (the newest stays)
        tree.remove_sample(name, t)
        del model.samples[name][t]
    elif op == "clear" and moving:
        name = pick(moving)
        tree.clear_samples(name)
        model.samples[name].clear()
    elif op == "make_static" and moving:
        name, m = pick(moving), _matrix(rng)
        tree.make_static(name, _transform(m, False))
        model.static[name] = m
        del model.method[name], model.samples[name]
    elif op == "make_dynamic" and len(names) > len(moving) + 1:
        name, t = pick([n for n in names if n not in model.method and n != "root"]), pick(_STAMPS)
        model.method[name] = str(rng.choice(["linear", "step", "sclerp"]))
        tree.make_dynamic(name, interpolation=model.method[name], stamp=t)
        model.samples[name] = {t: model.static[name]}
    elif op == "reparent" and len(names) > 1:
        name, parent = pick(names[1:]), pick(names)
        if name not in model.up(parent):
            tree.reparent(name, parent, keep="transform")
            model.parent[name] = parent
    elif op == "remove":
        leaves = [n for n in names[1:] if n not in model.parent.values()]
        if leaves:
            name = pick(leaves)
            tree.remove_frame(name)
            for table in (model.parent, model.static, model.method, model.samples):
                table.pop(name, None)  # type: ignore[attr-defined]
    elif op == "query":
        _query(rng, tree, model, pick(names), pick(names))


def _query(rng: np.random.Generator, tree: FrameTree, model: Model, a: str, b: str) -> None:
    t = float(rng.choice([*_STAMPS, *rng.uniform(-1.0, 11.0, 3)]))
    if rng.random() < 0.3:
        t = float(np.nextafter(t, rng.choice([-np.inf, np.inf])))
    want = model.oracle(a, b, t)
    try:
        got = tree.pose(a, relative_to=b, at=t)
    except FrameTreeError:
        assert isinstance(want, str) and want != "half", (a, b, t, want)
        return
    assert not isinstance(want, str) or want == "half", (a, b, t, want)
    stacked = tree.pose(a, relative_to=b, at=np.array([t]))
    if _sclerp_between(model, a, b):
        np.testing.assert_allclose(got._dq, stacked._dq.reshape(8), rtol=0, atol=1e-12)
        return
    assert got._dq.tobytes() == stacked._dq.reshape(8).tobytes(), (a, b, t)
    if not isinstance(want, str):
        np.testing.assert_allclose(got.as_matrix(), want, rtol=0, atol=1e-9, err_msg=f"{a} in {b} at {t}")


def _sclerp_between(model: Model, a: str, b: str) -> bool:
    """Whether a sclerp edge lies on the path (its own oracle is in test_moving_one_time)."""
    return any(model.method.get(f) == "sclerp" for f in {*model.up(a)} ^ {*model.up(b)})


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_one_time_queries_between_edits_are_the_stacked_ones_and_the_matrix_oracle(seed: int) -> None:
    rng = np.random.default_rng(seed)
    window = [None, 2.0, 5.0][int(rng.integers(3))]
    jump = 3.0 if window is None and rng.random() < 0.5 else None
    tolerance = float(rng.choice([0.0, 0.0, 0.5]))
    tree = FrameTree(history=window, jump_back=jump, extrapolation=tolerance)
    tree.add_frame("root")
    pairs = [(tree, Model(window, jump, tolerance))]
    for counter in range(250):
        tree, model = pairs[int(rng.integers(len(pairs)))]
        op = _OPS[int(rng.integers(len(_OPS)))]
        if op == "copy":
            if len(pairs) < 3:
                pairs.append((tree.copy(), model.copy()))
            continue
        _step(rng, tree, model, op, counter)
