"""Random trees against a 4×4-matrix oracle kept by the test itself.

The oracle is a plain model: a parent dict and one 4×4 matrix per edge (built from scipy
numbers, never from frametree). A pose is found by walking parents up to the lowest
common ancestor, multiplying edge matrices walked parent-to-child and *inverted*
matrices walked child-to-parent. Every edit (set_transform, reparent, remove, add) is
applied to both the tree and the model, and the tree's answers (single poses, batch
poses, transform_points, structure, the networkx graph) must agree after every edit,
so any cached fast path inside the tree is checked against the slow truth.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from oracles import homogeneous

from frametree import (
    CycleError,
    FrameTree,
    NoPathError,
    Transform,
    UnknownFrameError,
    DuplicateFrameError,
    FrameTreeError,
)

ATOL = 1e-9


# --- the oracle --------------------------------------------------------------------------


def matrices_of(tf: Transform) -> np.ndarray:
    """(N, 4, 4) (or (4, 4)) from frametree's rotation (w,x,y,z) and translation, via scipy."""
    q = np.atleast_2d(tf.rotation)
    t = np.atleast_2d(tf.translation)
    m = np.tile(np.eye(4), (len(q), 1, 1))
    m[:, :3, :3] = Rotation.from_quat(q, scalar_first=True).as_matrix()
    m[:, :3, 3] = t
    return m[0] if tf.single else m


def random_edge(rng, scale=2.0):
    rot = Rotation.random(rng=rng)
    t = rng.uniform(-scale, scale, 3)
    q = rot.as_quat(scalar_first=True) * rng.choice([-1.0, 1.0])  # either sign: same rotation
    return Transform.from_components(translation=t, rotation=q), homogeneous(rot.as_matrix(), t)


class Model:
    """Parents and 4×4 edges, with the slow, obvious pose computation."""

    def __init__(self):
        self.parent: dict[str, str | None] = {}
        self.edge: dict[str, np.ndarray] = {}
        self.order: list[str] = []

    def add(self, name, parent, matrix):
        self.parent[name] = parent
        self.edge[name] = np.eye(4) if parent is None else matrix
        self.order.append(name)

    def children(self, name):
        return [c for c in self.order if self.parent[c] == name]

    def up(self, name):
        chain = [name]
        while self.parent[chain[-1]] is not None:
            chain.append(self.parent[chain[-1]])
        return chain

    def root(self, name):
        return self.up(name)[-1]

    def subtree(self, name):
        out, todo = [], [name]
        while todo:
            x = todo.pop()
            out.append(x)
            todo.extend(self.children(x))
        return out

    def pose(self, frame, ref):
        """tf_ref_frame by walking to the lowest common ancestor."""
        up_f, up_r = self.up(frame), self.up(ref)
        if up_f[-1] != up_r[-1]:
            return None
        on_ref_path = set(up_r)
        lca = next(x for x in up_f if x in on_ref_path)
        down = np.eye(4)  # tf_lca_frame: edges walked parent-to-child, used as stored
        for x in up_f[: up_f.index(lca)]:
            down = self.edge[x] @ down
        up = np.eye(4)  # tf_ref_lca: edges walked child-to-parent, inverted
        for x in up_r[: up_r.index(lca)]:
            up = up @ np.linalg.inv(self.edge[x])
        return up @ down

    def remove_handing_children_up(self, name):
        """What remove_frame(name, children="reparent") must do: children keep their poses."""
        for c in self.children(name):
            self.edge[c] = self.edge[name] @ self.edge[c]
            self.parent[c] = self.parent[name]
        del self.parent[name], self.edge[name]
        self.order.remove(name)

    def world(self, name):
        """tf_root_name."""
        m = np.eye(4)
        for x in self.up(name)[:-1]:
            m = self.edge[x] @ m
        return m


def build_random(rng, n, n_roots=3):
    tree, model = FrameTree(), Model()
    for r in range(n_roots):
        tree.add_frame(f"root{r}")
        model.add(f"root{r}", None, None)
    for i in range(n - n_roots):
        names = model.order
        # half uniform (bushy), half among the newest (deep)
        parent = names[rng.integers(len(names))] if rng.random() < 0.5 else names[-1 - rng.integers(min(5, len(names)))]
        tf, m = random_edge(rng)
        name = f"f{i}"
        tree.add_frame(name, parent, tf)
        model.add(name, parent, m)
    return tree, model


# --- checks --------------------------------------------------------------------------------


def check_structure(tree: FrameTree, model: Model):
    assert len(tree) == len(model.order)
    assert list(tree) == model.order
    for name in model.order:
        assert name in tree
        assert tree.parent(name) == model.parent[name]
        assert sorted(tree.children(name)) == sorted(model.children(name))
    assert sorted(tree.roots()) == sorted(n for n in model.order if model.parent[n] is None)
    g = tree.graph
    assert set(g.nodes) == set(model.order)
    expected_edges = {(p, c) for c, p in model.parent.items() if p is not None}
    assert set(g.edges) == expected_edges
    for name in model.order:
        assert list(g.predecessors(name)) == ([] if tree.parent(name) is None else [tree.parent(name)])


def check_edges(tree, model):
    names = [n for n in model.order if model.parent[n] is not None]
    got = matrices_of(Transform.concatenate([tree.transform(n) for n in names]))
    want = np.array([model.edge[n] for n in names])
    np.testing.assert_allclose(got, want, atol=1e-12)


def check_pairs(tree, model, pairs):
    for a, b in pairs:
        expected = model.pose(a, b)
        if expected is None:
            with pytest.raises(NoPathError):
                tree.pose(a, relative_to=b)
            continue
        got = tree.pose(a, relative_to=b)
        np.testing.assert_allclose(matrices_of(got), expected, atol=ATOL, err_msg=f"pose({a!r}, relative_to={b!r})")


def check_batch(tree, model, ref):
    same_root = [n for n in model.order if model.root(n) == model.root(ref)]
    batch = tree.poses(same_root, relative_to=ref)
    assert len(batch) == len(same_root)
    want = np.array([model.pose(n, ref) for n in same_root])
    np.testing.assert_allclose(matrices_of(batch), want, atol=ATOL, err_msg=f"poses(relative_to={ref!r})")


def random_pairs(rng, names, k):
    idx = rng.integers(len(names), size=(k, 2))
    return [(names[i], names[j]) for i, j in idx]


# --- every pair ------------------------------------------------------------------------------


def test_every_pair_of_a_random_tree_matches_the_matrix_oracle():
    rng = np.random.default_rng(1)
    tree, model = build_random(rng, 200, n_roots=2)
    assert max(len(model.up(n)) for n in model.order) > 10  # some long paths, not a star
    check_structure(tree, model)
    check_edges(tree, model)
    names = model.order
    check_pairs(tree, model, [(a, b) for a in names for b in names])


def test_every_pair_via_batch_poses_in_a_larger_tree():
    rng = np.random.default_rng(2)
    tree, model = build_random(rng, 400, n_roots=1)
    names = model.order
    world = np.array([model.world(n) for n in names])  # tf_root_n by walking parents
    world_inv = np.linalg.inv(world)
    for j, ref in enumerate(names):
        batch = tree.poses(names, relative_to=ref)
        want = world_inv[j] @ world  # tf_ref_n = tf_ref_root tf_root_n
        np.testing.assert_allclose(matrices_of(batch), want, atol=ATOL, err_msg=ref)
    # and the default (every frame, in iteration order)
    np.testing.assert_allclose(matrices_of(tree.poses(relative_to=names[0])), world, atol=ATOL)


def test_transform_points_in_a_random_tree():
    rng = np.random.default_rng(3)
    tree, model = build_random(rng, 150, n_roots=1)
    pts = rng.uniform(-5, 5, (20, 3))
    hom = np.c_[pts, np.ones(len(pts))]
    for a, b in random_pairs(rng, model.order, 100):
        m = model.pose(a, b)  # maps a-coordinates to b-coordinates
        np.testing.assert_allclose(
            tree.transform_points(pts, a, b), (m @ hom.T).T[:, :3], atol=ATOL
        )
        np.testing.assert_allclose(tree.transform_points(pts[0], a, b), (m @ hom[0])[:3], atol=ATOL)


# --- random edits ----------------------------------------------------------------------------


def test_random_edits_keep_the_tree_and_the_oracle_in_agreement():
    rng = np.random.default_rng(4)
    tree, model = build_random(rng, 300, n_roots=3)
    counter = [0]
    counts = {}
    removed: list[str] = []  # names removed earlier, re-used by "readd" (a stale cache would show)

    def new_name():
        counter[0] += 1
        return f"new{counter[0]}"

    for step in range(160):
        names = model.order
        non_roots = [n for n in names if model.parent[n] is not None]
        # warm whatever the tree caches before editing it
        check_pairs(tree, model, random_pairs(rng, names, 10))
        kind = rng.choice(
            ["set", "reparent", "reparent_cycle", "reparent_keep_transform", "reparent_root",
             "remove_reparent", "remove_leaf", "remove_delete", "add", "add_root", "readd"],
            p=[0.22, 0.2, 0.05, 0.05, 0.03, 0.12, 0.08, 0.03, 0.12, 0.03, 0.07],
        )
        counts[kind] = counts.get(kind, 0) + 1
        if kind == "set":
            x = non_roots[rng.integers(len(non_roots))]
            tf, m = random_edge(rng)
            tree.set_transform(x, tf)
            model.edge[x] = m
        elif kind in ("reparent", "reparent_keep_transform"):
            x = non_roots[rng.integers(len(non_roots))]
            sub = set(model.subtree(x))
            if kind == "reparent":
                candidates = [n for n in names if n not in sub and model.root(n) == model.root(x)]
            else:
                candidates = [n for n in names if n not in sub]
            if not candidates:
                continue
            p = candidates[rng.integers(len(candidates))]
            if kind == "reparent":
                new_edge = np.linalg.inv(model.world(p)) @ model.world(x)
                tree.reparent(x, p)
                model.edge[x] = new_edge
            else:
                tree.reparent(x, p, keep="transform")
            model.parent[x] = p
        elif kind == "reparent_cycle":
            x = non_roots[rng.integers(len(non_roots))]
            sub = model.subtree(x)
            target = sub[rng.integers(len(sub))]
            with pytest.raises(CycleError) as exc_info:
                tree.reparent(x, target)
            assert x in str(exc_info.value)
            assert target in str(exc_info.value)
        elif kind == "reparent_root":
            x = non_roots[rng.integers(len(non_roots))]
            tree.reparent(x, None)
            model.parent[x] = None
            model.edge[x] = np.eye(4)
        elif kind == "remove_reparent":
            x = non_roots[rng.integers(len(non_roots))]
            tree.remove_frame(x, children="reparent")
            model.remove_handing_children_up(x)
            removed.append(x)
        elif kind == "remove_leaf":
            leaves = [n for n in non_roots if not model.children(n)]
            x = leaves[rng.integers(len(leaves))]
            tree.remove_frame(x)
            del model.parent[x], model.edge[x]
            model.order.remove(x)
            removed.append(x)
        elif kind == "remove_delete":
            x = non_roots[rng.integers(len(non_roots))]
            sub = model.subtree(x)
            if len(sub) > 30:
                continue
            if len(sub) > 1:
                with pytest.raises(FrameTreeError):
                    tree.remove_frame(x)
            tree.remove_frame(x, children="delete")
            for n in sub:
                del model.parent[n], model.edge[n]
                model.order.remove(n)
            removed.extend(sub)
        elif kind in ("add", "add_root", "readd"):
            if kind == "readd":
                if not removed:
                    continue
                name = removed.pop(rng.integers(len(removed)))
                kind = "add"
            else:
                name = new_name()
            if kind == "add":
                p = names[rng.integers(len(names))]
                tf, m = random_edge(rng)
                tree.add_frame(name, p, tf)
                model.add(name, p, m)
            else:
                tree.add_frame(name)
                model.add(name, None, None)
        # after every edit
        check_structure(tree, model)
        names = model.order
        check_pairs(tree, model, random_pairs(rng, names, 40))
        # pairs touching the most recently edited region are the likeliest to go stale
        if step % 10 == 0:
            check_edges(tree, model)
            check_batch(tree, model, names[rng.integers(len(names))])
    check_edges(tree, model)
    check_pairs(tree, model, random_pairs(rng, model.order, 2000))
    assert counts.get("reparent", 0) > 10 and counts.get("set", 0) > 10
    assert counts.get("remove_reparent", 0) > 5 and counts.get("add", 0) > 10
    assert counts.get("readd", 0) > 3


def test_edits_deep_in_a_cached_subtree():
    """Edit near the root of a big subtree after everything below has been queried."""
    rng = np.random.default_rng(5)
    tree, model = build_random(rng, 300, n_roots=1)
    names = model.order
    for step in range(25):
        for n in names:  # query everything (fills any per-frame cache)
            tree.pose(n, relative_to="root0")
        check_batch(tree, model, "root0")
        # pick a frame with a large subtree
        sizes = {n: len(model.subtree(n)) for n in names if model.parent[n] is not None}
        biggest = sorted(sizes, key=sizes.get, reverse=True)[:10]
        x = biggest[rng.integers(len(biggest))]
        op = step % 3
        if op == 0:
            tf, m = random_edge(rng)
            tree.set_transform(x, tf)
            model.edge[x] = m
        elif op == 1:
            sub = set(model.subtree(x))
            candidates = [n for n in names if n not in sub]
            p = candidates[rng.integers(len(candidates))]
            new_edge = np.linalg.inv(model.world(p)) @ model.world(x)
            tree.reparent(x, p)
            model.edge[x], model.parent[x] = new_edge, p
        else:
            tree.remove_frame(x, children="reparent")
            model.remove_handing_children_up(x)
            names = model.order
        check_structure(tree, model)
        for n in names:
            np.testing.assert_allclose(
                matrices_of(tree.pose(n, relative_to="root0")), model.world(n), atol=ATOL, err_msg=n
            )
        check_batch(tree, model, names[rng.integers(len(names))])


# --- a long chain ----------------------------------------------------------------------------


CHAIN = 3000


@pytest.fixture(scope="module")
def chain():
    rng = np.random.default_rng(6)
    tree = FrameTree()
    tree.add_frame("c0")
    edges = [np.eye(4)]
    tfs = [None]
    for i in range(1, CHAIN):
        rot = Rotation.from_rotvec(rng.normal(scale=0.3, size=3))
        t = rng.uniform(-1, 1, 3)
        tf = Transform.from_components(translation=t, rotation=rot.as_quat(scalar_first=True))
        tree.add_frame(f"c{i}", f"c{i - 1}", tf)
        edges.append(homogeneous(rot.as_matrix(), t))
        tfs.append(tf)
    world = np.empty((CHAIN, 4, 4))
    acc = np.eye(4)
    for i, m in enumerate(edges):
        acc = acc @ m
        world[i] = acc
    return tree, edges, tfs, world


def test_chain_there_and_back_is_identity(chain):
    tree, _, _, _ = chain
    end, start = f"c{CHAIN - 1}", "c0"
    there = tree.pose(end, relative_to=start)
    back = tree.pose(start, relative_to=end)
    np.testing.assert_allclose((there * back).as_matrix(), np.eye(4), atol=1e-8)
    np.testing.assert_allclose((back * there).as_matrix(), np.eye(4), atol=1e-8)
    assert (there * back).approx_equal(Transform.identity(), atol=1e-8)
    mid = f"c{CHAIN // 2}"
    np.testing.assert_allclose(
        (tree.pose(end, relative_to=mid) * tree.pose(mid, relative_to=end)).as_matrix(), np.eye(4), atol=1e-8
    )


def test_chain_matches_the_matrix_product(chain):
    tree, _, _, world = chain
    end = f"c{CHAIN - 1}"
    scale = max(1.0, np.abs(world[:, :3, 3]).max())
    np.testing.assert_allclose(matrices_of(tree.pose(end, relative_to="c0")), world[-1], atol=1e-9 * scale)
    np.testing.assert_allclose(
        matrices_of(tree.pose("c0", relative_to=end)), np.linalg.inv(world[-1]), atol=1e-9 * scale
    )
    mid = CHAIN // 3
    np.testing.assert_allclose(
        matrices_of(tree.pose(end, relative_to=f"c{mid}")),
        np.linalg.inv(world[mid]) @ world[-1],
        atol=1e-9 * scale,
    )
    batch = tree.poses(relative_to="c0")
    assert len(batch) == CHAIN
    np.testing.assert_allclose(matrices_of(batch), world, atol=1e-9 * scale)
    assert len(tree.path(end, relative_to="c0")) == CHAIN


def test_chain_edit_near_the_root_moves_the_end(chain):
    tree, edges, tfs, world = chain
    end = f"c{CHAIN - 1}"
    tree.pose(end, relative_to="c0")  # cached
    tf, m = random_edge(np.random.default_rng(7))
    try:
        tree.set_transform("c1", tf)
        expected = m @ np.linalg.inv(edges[1]) @ world[-1]  # tf_c0_c1 replaced
        scale = max(1.0, np.abs(expected[:3, 3]).max())
        np.testing.assert_allclose(matrices_of(tree.pose(end, relative_to="c0")), expected, atol=1e-9 * scale)
        # relative poses below the edit do not change
        np.testing.assert_allclose(
            matrices_of(tree.pose(end, relative_to="c1")),
            np.linalg.inv(world[1]) @ world[-1],
            atol=1e-9 * scale,
        )
    finally:
        tree.set_transform("c1", tfs[1])
    np.testing.assert_allclose(
        matrices_of(tree.pose(end, relative_to="c0")), world[-1], atol=1e-9 * max(1.0, np.abs(world[-1]).max())
    )


def test_chain_from_frames_in_reverse_order(chain):
    tree, _, tfs, world = chain
    names = [f"c{i}" for i in range(CHAIN)][::-1]
    parents = [None if i == 0 else f"c{i - 1}" for i in range(CHAIN)][::-1]
    transforms = tfs[::-1]
    bulk = FrameTree.from_frames(names, parents, transforms)
    assert len(bulk) == CHAIN
    assert bulk.parent("c5") == "c4"
    assert bulk.roots() == ["c0"]
    scale = max(1.0, np.abs(world[:, :3, 3]).max())
    np.testing.assert_allclose(
        matrices_of(bulk.pose(f"c{CHAIN - 1}", relative_to="c0")), world[-1], atol=1e-9 * scale
    )


# --- bulk construction -----------------------------------------------------------------------


def test_from_frames_random_tree_in_shuffled_order():
    rng = np.random.default_rng(8)
    _, model = build_random(rng, 250, n_roots=2)
    order = list(rng.permutation(model.order))
    names = [str(n) for n in order]
    parents = [model.parent[n] for n in names]
    rots = [Rotation.from_matrix(model.edge[n][:3, :3]) for n in names]
    tfs = [
        None if model.parent[n] is None
        else Transform.from_components(model.edge[n][:3, 3], r.as_quat(scalar_first=True))
        for n, r in zip(names, rots)
    ]
    meta = [{"i": i} for i in range(len(names))]
    tree = FrameTree.from_frames(names, parents, tfs, metadata=meta, length_unit="mm")
    assert tree.length_unit == "mm"
    assert list(tree) == names  # insertion order is the order given
    assert tree.metadata(names[7]) == {"i": 7}
    for n in names:
        assert tree.parent(n) == model.parent[n]
    # same check with the model in the given order
    model.order = names
    check_structure(tree, model)
    check_pairs(tree, model, random_pairs(rng, names, 1500))
    # a stack of transforms works too
    stack = Transform.concatenate([Transform.identity() if t is None else t for t in tfs])
    tree2 = FrameTree.from_frames(names, parents, stack)
    check_pairs(tree2, model, random_pairs(rng, names, 300))
    # and the tree built in one go is editable like any other
    leaf = next(n for n in names if not model.children(n))
    tree2.add_frame("extra", leaf, Transform.from_translation([1, 0, 0]))
    np.testing.assert_allclose(
        matrices_of(tree2.pose("extra", relative_to=leaf)), homogeneous(np.eye(3), [1, 0, 0]), atol=1e-12
    )


def test_from_frames_children_before_parents():
    tree = FrameTree.from_frames(
        ["c", "b", "a"], ["b", "a", None],
        [Transform.from_translation([0, 0, 1]), Transform.from_translation([0, 1, 0]), None],
    )
    assert list(tree) == ["c", "b", "a"]
    assert tree.parent("c") == "b" and tree.parent("b") == "a" and tree.parent("a") is None
    np.testing.assert_allclose(tree.pose("c", relative_to="a").translation, [0, 1, 1], atol=1e-15)
    ident = FrameTree.from_frames(["x", "y"], [None, "x"])
    np.testing.assert_allclose(ident.pose("y", relative_to="x").as_matrix(), np.eye(4))


def test_from_frames_unknown_parent():
    with pytest.raises(UnknownFrameError) as exc_info:
        FrameTree.from_frames(["a", "b"], [None, "ghost"])
    assert "ghost" in str(exc_info.value)


def test_from_frames_cycle():
    with pytest.raises(CycleError) as exc_info:
        FrameTree.from_frames(["a", "b", "c", "r"], ["c", "a", "b", None])
    msg = str(exc_info.value)
    assert any(n in msg for n in ("a", "b", "c"))
    with pytest.raises(CycleError):
        FrameTree.from_frames(["a"], ["a"])


def test_from_frames_duplicates():
    with pytest.raises(DuplicateFrameError) as exc_info:
        FrameTree.from_frames(["a", "b", "a"], [None, "a", None])
    assert "a" in str(exc_info.value)


def test_from_frames_mismatched_lengths():
    with pytest.raises((ValueError, FrameTreeError)):
        FrameTree.from_frames(["a", "b"], [None])
    with pytest.raises((ValueError, FrameTreeError)):
        FrameTree.from_frames(["a", "b"], [None, "a"], [Transform.identity()])
