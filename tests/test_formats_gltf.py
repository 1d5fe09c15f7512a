"""glTF 2.0 node hierarchies: read, refused, written, and read back.

Oracles: every node's world matrix as the product of 4x4 matrices built here from
pygltflib's reading of the file (an independent parser) and scipy's quaternion matrices;
numbers worked out by hand for the small files written in the tests.
"""

from __future__ import annotations

import json
import math
import struct
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import frametree as ft

SAMPLES = Path("/usr/share/assimp/models/glTF2")
needs_samples = pytest.mark.skipif(
    not SAMPLES.is_dir(), reason="Debian's assimp-testmodels is not installed (.ci/install-formats-data installs it)")


def sample_files() -> list[Path]:
    return sorted(p for p in SAMPLES.rglob("*") if p.suffix in (".gltf", ".glb")) if SAMPLES.is_dir() else []


def oracle_nodes(path: Path) -> list[dict[str, Any]]:
    """The file's nodes, read without frametree: the standard library's json for .gltf,
    pygltflib (an independent parser of the GLB container) for .glb."""
    if path.suffix == ".gltf":
        return json.loads(path.read_text(encoding="utf-8")).get("nodes", [])
    pygltflib = pytest.importorskip("pygltflib")
    keys = ("matrix", "translation", "rotation", "scale", "children")
    return [{k: getattr(n, k) for k in keys if getattr(n, k) is not None}
            for n in pygltflib.GLTF2().load(str(path)).nodes]


def local_matrix(node: dict[str, Any]) -> np.ndarray:
    """A node's local matrix: its column-major ``matrix``, or T * R * S."""
    if "matrix" in node:
        return np.array(node["matrix"], dtype=float).reshape(4, 4, order="F")
    m = np.eye(4)
    rotation = Rotation.from_quat(node.get("rotation", [0, 0, 0, 1]))  # scipy's order is x, y, z, w too
    m[:3, :3] = rotation.as_matrix() @ np.diag(node.get("scale", [1, 1, 1]))
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def world_matrices(path: Path) -> dict[int, np.ndarray]:
    """Every node's matrix in the scene's space, by walking the children lists."""
    nodes = oracle_nodes(path)
    child_nodes = {c for node in nodes for c in node.get("children", [])}
    out: dict[int, np.ndarray] = {}

    def walk(i: int, parent: np.ndarray) -> None:
        out[i] = parent @ local_matrix(nodes[i])
        for c in nodes[i].get("children", []):
            walk(c, out[i])

    for i in range(len(nodes)):
        if i not in child_nodes:
            walk(i, np.eye(4))
    return out


def rigid(m: np.ndarray) -> np.ndarray:
    """``m`` with the lengths of its rotation columns taken out (a leaf's mesh scale)."""
    out = m.copy()
    out[:3, :3] /= np.linalg.norm(out[:3, :3], axis=0)
    return out


def check_against_oracle(path: Path) -> int:
    tree = ft.load_gltf(path)
    root = tree.roots()[0]
    oracle = world_matrices(path)
    by_node = {tree.metadata(n)["gltf"]["node"]: n for n in tree if n != root}
    assert set(by_node) == set(oracle)
    for i, frame in by_node.items():
        got = tree.pose(frame, relative_to=root).as_matrix()
        want = rigid(oracle[i])
        size = max(1.0, float(np.abs(want[:3, 3]).max()))
        np.testing.assert_allclose(got[:3, :3], want[:3, :3], atol=1e-6, err_msg=f"{path.name} node {i}")
        np.testing.assert_allclose(got[:3, 3], want[:3, 3], atol=1e-6 * size, err_msg=f"{path.name} node {i}")
    return len(by_node)


# --------------------------------------------------------------------------- real files
@needs_samples
def test_engine_every_node_matches_the_matrix_product() -> None:
    # 82 nodes given as column-major matrices, nested up to several levels
    assert check_against_oracle(SAMPLES / "2CylinderEngine-glTF-Binary" / "2CylinderEngine.glb") == 82


@needs_samples
def test_trs_nodes_cameras_and_leaf_scales_match_the_matrix_product() -> None:
    assert check_against_oracle(SAMPLES / "cameras" / "Cameras.gltf") == 3
    assert check_against_oracle(SAMPLES / "textureTransform" / "TextureTransformTest.gltf") == 12
    tree = ft.load_gltf(SAMPLES / "cameras" / "Cameras.gltf")
    assert [tree.metadata(f"node_{i}")["gltf"].get("camera") for i in range(3)] == [None, 0, 1]
    assert tree.metadata("node_0")["gltf"]["mesh"] == 0


# The samples refused, and the place each error names. Everything else loads.
REFUSED = {
    "RecursiveNodes.gltf": "nodes[0]: the children lists make a cycle: nodes[0] -> nodes[1] -> nodes[0]",
    "sceneWrongType.gltf": "scene: expected an index into scenes, got a string",
    "NoScene.gltf": "scene: expected an index into scenes, got 0, but the file has none",
    "badString.gltf": "scenes[0].name: expected a string, got a number",
}


@needs_samples
def test_sweep_every_sample_loads_or_is_refused_naming_the_place() -> None:
    files = sample_files()
    outcome: Counter[str] = Counter()
    nodes = 0
    for path in files:
        if path.name in REFUSED:
            with pytest.raises(ft.FormatError) as err:
                ft.load_gltf(path)
            assert REFUSED[path.name] in str(err.value)
            assert all(p.file == str(path) for p in err.value.problems)
            outcome["refused"] += 1
        else:
            nodes += check_against_oracle(path)
            outcome["loaded"] += 1
            tree = ft.load_gltf(path)  # and the scene file written from it loads back the same
            back = ft.loads_scene(ft.dumps_scene(tree))
            assert list(back) == list(tree)
            for name in tree:
                assert back.parent(name) == tree.parent(name) and back.metadata(name) == tree.metadata(name)
                assert back.transform(name).approx_equal(tree.transform(name), atol=1e-12)
    print(f"glTF2 samples: {len(files)} files, {outcome['loaded']} loaded ({nodes} nodes, each against the "
          f"matrix product), {outcome['refused']} refused")
    assert outcome["refused"] == len(REFUSED) and outcome["loaded"] == len(files) - len(REFUSED) >= 40


# --------------------------------------------------------------------------- hand-made files
def write(tmp_path: Path, doc: Any, name: str = "t.gltf") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return path


def gltf(nodes: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    roots = [i for i in range(len(nodes)) if all(i not in n.get("children", []) for n in nodes)]
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": roots}], "nodes": nodes, **extra}


def errors(path: Path) -> str:
    with pytest.raises(ft.FormatError) as err:
        ft.load_gltf(path)
    return str(err.value)


def test_rotation_is_read_as_xyzw_and_translation_follows_it(tmp_path: Path) -> None:
    s = math.sqrt(0.5)
    path = write(tmp_path, gltf([{"name": "arm", "rotation": [0, 0, s, s], "translation": [1, 2, 3],
                                  "children": [1]}, {"name": "hand", "translation": [1, 0, 0]}]))
    tree = ft.load_gltf(path)
    np.testing.assert_allclose(tree.transform("arm").rotation, [s, 0, 0, s])  # wxyz: 90 deg about +z
    # hand: (1, 0, 0) turned 90 deg about z is (0, 1, 0), then + (1, 2, 3)
    np.testing.assert_allclose(tree.pose("hand", relative_to="scene").translation, [1, 3, 3], atol=1e-15)


def test_matrix_is_read_column_by_column(tmp_path: Path) -> None:
    # columns: x -> y, y -> -x, z -> z (90 deg about z), then the translation (4, 5, 6)
    path = write(tmp_path, gltf([{"name": "m", "matrix": [0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 4, 5, 6, 1]}]))
    tf = ft.load_gltf(path).transform("m")
    np.testing.assert_allclose(tf.translation, [4, 5, 6])
    np.testing.assert_allclose(tf.apply([1, 0, 0]), [4, 6, 6], atol=1e-15)


def test_names_unnamed_duplicates_and_root(tmp_path: Path) -> None:
    nodes = [{"name": "wheel"}, {}, {"name": "wheel"}, {"name": "scene"}, {"name": "node_1"}, {"name": ""}]
    tree = ft.load_gltf(write(tmp_path, gltf(nodes)))
    assert list(tree) == ["scene", "wheel", "node_1", "wheel_2", "scene_3", "node_1_4", "node_5"]
    assert tree.metadata("wheel_2")["gltf"] == {"node": 2, "name": "wheel"}
    assert tree.metadata("node_5")["gltf"] == {"node": 5, "name": ""}
    assert tree.roots() == ["scene"] and tree.children("scene") == list(tree)[1:]
    named = gltf([{"name": "a"}])
    named["scenes"][0]["name"] = "lab"
    assert ft.load_gltf(write(tmp_path, named)).roots() == ["lab"]
    assert ft.load_gltf(write(tmp_path, named), root="world").roots() == ["world"]


def test_extras_become_metadata_and_nodes_no_scene_lists_are_kept(tmp_path: Path) -> None:
    doc = gltf([{"name": "a", "extras": {"colour": "red"}}, {"name": "b", "extras": [1, 2]}])
    doc["scenes"][0]["nodes"] = [0]  # b is in no scene: still a frame, under the root
    tree = ft.load_gltf(write(tmp_path, doc))
    assert tree.metadata("a") == {"colour": "red", "gltf": {"node": 0}}
    assert tree.metadata("b") == {"gltf": {"node": 1, "extras": [1, 2]}}
    assert tree.parent("b") == "scene"
    assert tree.metadata("scene") == {"gltf": {"scenes": [{"nodes": ["a"]}], "scene": 0}}


def test_scale_on_a_leaf_is_kept_in_metadata_and_refused_above_children(tmp_path: Path) -> None:
    nodes = [{"name": "box", "scale": [2, 2, 2], "translation": [1, 0, 0]},
             {"name": "group", "scale": [1, 3, 1], "children": [2]}, {"name": "inside"},
             {"name": "squashed", "matrix": [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], "children": [4]},
             {"name": "in_squashed"}]
    text = errors(write(tmp_path, gltf(nodes)))
    assert "nodes[1] 'group'.scale: expected no scale on a node with children" in text and "[1.0, 3.0, 1.0]" in text
    assert "nodes[3] 'squashed'.matrix: expected no scale on a node with children" in text
    assert "box" not in text
    tree = ft.load_gltf(write(tmp_path, gltf(nodes[:1])))
    assert tree.metadata("box")["gltf"]["scale"] == [2.0, 2.0, 2.0]
    np.testing.assert_allclose(tree.transform("box").translation, [1, 0, 0])


@pytest.mark.parametrize(("nodes", "message"), [
    ([{"children": [1]}, {"children": [0]}], "the children lists make a cycle: nodes[0] -> nodes[1] -> nodes[0]"),
    ([{"children": [0]}], "nodes[0].children[0]: a node cannot be its own child"),
    ([{"children": [2]}, {"children": [2]}, {}], "nodes[2]: expected one parent, but nodes[1] and nodes[0] both list it"),
    ([{"children": [1, 1]}, {}], "nodes[1]: expected one parent, but nodes[0] lists it twice"),
    ([{"children": [5]}], "nodes[0].children[0]: expected an index into nodes (0 to 0), got 5"),
    ([{"name": "a", "rotation": [0, 0, 0]}], "nodes[0] 'a'.rotation: expected 4 numbers (x, y, z, w, glTF's order), got [0, 0, 0]"),
    ([{"rotation": [0, 0, 0, 0]}], "nodes[0].rotation: expected a unit quaternion (x, y, z, w), got [0.0, 0.0, 0.0, 0.0]"),
    ([{"rotation": [0, 0, 0, 2]}], "expected a unit quaternion"),
    ([{"translation": [1, "2", 3]}], 'nodes[0].translation: expected 3 numbers (x, y, z), got [1, "2", 3]'),
    ([{"translation": [1, True, 3]}], "expected 3 numbers"),
    ([{"matrix": [1, 0, 0, 0] * 4}], "expected a last row of [0, 0, 0, 1]"),
    ([{"matrix": [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}], "got a reflection"),
    ([{"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1]},
      {"name": "sheared", "matrix": [1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}],
     "nodes[1] 'sheared'.matrix: 4x4 matrix's rotation block: expected a rotation (orthonormal, determinant +1), "
     "got columns that are not orthogonal"),
    ([{"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], "translation": [1, 2, 3]}],
     "expected either matrix or translation/rotation/scale, got matrix and translation"),
    ([{"mesh": 0}], "nodes[0].mesh: expected an index into meshes, got 0, but the file has none"),
    ([{}, {"name": "far", "translation": [1e200, 0, 0]}], "nodes[1] 'far': translation: expected components within ±1e+150"),
    ([{"translation": [10**400, 0, 0]}], "nodes[0].translation: expected 3 finite numbers (x, y, z)"),
    ([{"camera": -1}], "nodes[0].camera: expected an index into cameras"),
    ([{"name": 7}], "nodes[0]: name: expected a string, got a number"),
    (["node"], "nodes[0]: expected a node object, got a string"),
])
def test_malformed_nodes_are_refused_naming_the_place(tmp_path: Path, nodes: list[Any], message: str) -> None:
    doc = {"asset": {"version": "2.0"}, "nodes": nodes}
    assert message in errors(write(tmp_path, doc))


def test_a_file_without_nodes_is_just_its_root(tmp_path: Path) -> None:
    assert list(ft.load_gltf(write(tmp_path, {"asset": {"version": "2.0"}}))) == ["scene"]


def test_every_problem_is_reported_at_once(tmp_path: Path) -> None:
    doc = {"asset": {"version": "2.0"}, "nodes": [{"rotation": [0, 0, 0, 0]}, {"translation": [1]}]}
    with pytest.raises(ft.FormatError) as err:
        ft.load_gltf(write(tmp_path, doc))
    assert len(err.value.problems) == 2


def test_scene_root_nodes_must_be_roots(tmp_path: Path) -> None:
    doc = {"asset": {"version": "2.0"}, "scenes": [{"nodes": [1]}], "nodes": [{"children": [1]}, {}]}
    assert "scenes[0].nodes[0]: expected a root node, got nodes[1], a child of nodes[0]" in errors(write(tmp_path, doc))


@pytest.mark.parametrize(("text", "message"), [
    ('{"asset": {"version": "2.0"}, "nodes": [', "t.gltf:1:"),
    ('{"asset": {"version": "2.0"}, "nodes": [{"translation": [NaN, 0, 0]}]}', "expected a finite number, got NaN"),
    ('{"asset": {"version": "2.0"}, "asset": {}}', "key 'asset' given twice"),
    ('[]', "expected a glTF object at the top, got an array"),
    ('{"nodes": []}', "asset: expected an object with a version string"),
    ('{"asset": {"version": "1.0"}}', "asset.version: expected glTF 2.x, got '1.0'"),
])
def test_malformed_files_are_refused(tmp_path: Path, text: str, message: str) -> None:
    assert message in errors(write(tmp_path, text))


def test_glb_container_is_checked(tmp_path: Path) -> None:
    body = json.dumps(gltf([{"name": "a", "translation": [1, 2, 3]}])).encode()
    body += b" " * (-len(body) % 4)
    good = struct.pack("<4sII", b"glTF", 2, 20 + len(body)) + struct.pack("<II", len(body), 0x4E4F534A) + body
    (tmp_path / "a.glb").write_bytes(good)
    np.testing.assert_allclose(ft.load_gltf(tmp_path / "a.glb").transform("a").translation, [1, 2, 3])
    for data, message in [(good[:10], "expected a 12-byte header"), (good[:-4], "the header gives a length of"),
                          (good[:4] + struct.pack("<I", 1) + good[8:], "expected version 2, got 1"),
                          (good[:16] + struct.pack("<I", 7) + good[20:], "expected the JSON chunk first")]:
        (tmp_path / "b.glb").write_bytes(data)
        assert message in errors(tmp_path / "b.glb")
    (tmp_path / "c.glb").write_bytes(b"glTF\x89\x00")
    assert "GLB container" in errors(tmp_path / "c.glb")
    (tmp_path / "d.gltf").write_bytes(b"\x89PNG")
    assert "expected UTF-8 JSON text" in errors(tmp_path / "d.gltf")
    assert "no such file" in errors(tmp_path / "missing.gltf")


# --------------------------------------------------------------------------- writing
def random_tree(rng: np.random.Generator, n: int) -> ft.FrameTree:
    tree = ft.FrameTree()
    tree.add_frame("world")
    for i in range(n):
        parent = "world" if i == 0 else f"f{rng.integers(i)}"
        q = rng.normal(size=4)
        tree.add_frame(f"f{i}", parent, ft.Transform.from_quaternion(q / np.linalg.norm(q), translation=rng.normal(size=3) * 10),
                       metadata={"index": i} if i % 3 == 0 else None)
    return tree


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_export_then_import_gives_the_same_poses(tmp_path: Path, suffix: str) -> None:
    tree = random_tree(np.random.default_rng(12), 40)
    tree.set_metadata("world", {"site": "lab 3"})
    path = tmp_path / f"out{suffix}"
    ft.save_gltf(tree, path)
    back = ft.load_gltf(path)
    assert list(back) == list(tree) and back.roots() == ["world"]
    for name in tree:
        assert back.parent(name) == tree.parent(name)
        assert back.pose(name, relative_to="world").approx_equal(tree.pose(name, relative_to="world"), atol=1e-12)
        assert {k: v for k, v in back.metadata(name).items() if k != "gltf"} == tree.metadata(name)
    # and an independent reader computes the same world matrices
    oracle = world_matrices(path)
    for i, name in enumerate(n for n in tree if n != "world"):
        np.testing.assert_allclose(oracle[i], tree.pose(name, relative_to="world").as_matrix(), atol=1e-9)


def test_export_writes_plain_trs_and_the_length_unit(tmp_path: Path) -> None:
    tree = ft.FrameTree(length_unit="mm")
    tree.add_frame("lab")
    tree.add_frame("cam", "lab", ft.Transform.from_axis_angle([0, 0, 1], 90, degrees=True, translation=[0, 0, 100]))
    tree.add_frame("tip", "cam")
    doc = json.loads(ft.dumps_gltf(tree))
    assert doc["scenes"] == [{"name": "lab", "nodes": [0]}]
    cam, tip = doc["nodes"]
    assert cam["name"] == "cam" and cam["children"] == [1]
    np.testing.assert_allclose(cam["translation"], [0, 0, 0.1], rtol=1e-15)  # glTF's lengths are metres
    np.testing.assert_allclose(cam["rotation"], [0, 0, math.sqrt(0.5), math.sqrt(0.5)])  # xyzw
    assert tip == {"name": "tip"}
    assert doc["asset"]["extras"] == {"frametree": {"length_unit": "mm", "lengths": "m"}}
    ft.save_gltf(tree, tmp_path / "lab.gltf")
    back = ft.load_gltf(tmp_path / "lab.gltf")
    assert back.length_unit == "mm"
    np.testing.assert_allclose(back.transform("cam").translation, [0, 0, 100], rtol=1e-15)


def test_export_refuses_metadata_json_cannot_hold(tmp_path: Path) -> None:
    tree = ft.FrameTree()
    tree.add_frame("a")
    tree.add_frame("b", "a", metadata={"when": b"raw"})
    with pytest.raises(ft.FrameTreeError, match="frame 'b': metadata: expected values JSON can hold"):
        ft.save_gltf(tree, tmp_path / "x.gltf")
    assert not (tmp_path / "x.gltf").exists()
