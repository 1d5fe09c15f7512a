"""Geometry kept per frame by the tree: set, replaced, cleared, copied, removed with its frame,
grafted with a prefix, seen by ``changed_since``; each value checked. (On main a tree held no
geometry: ``set_geometry`` did not exist.)"""

from __future__ import annotations

import numpy as np
import pytest

import frametree as ft

BOX = ft.Geometry("box", (0.4, 0.3, 0.1), origin=ft.Transform.from_translation([0, 0, 0.05]),
                  material=ft.Material("red", (1, 0, 0, 1)))
MESH = ft.Geometry("mesh", file="parts/gripper.stl", scale=0.001, role="collision")
MASS = ft.Inertial(2.0, ((1, 0, 0), (0, 2, 0), (0, 0, 3)), ft.Transform.from_translation([0, 0, 0.1]))


def tree_with_geometry() -> ft.FrameTree:
    tree = ft.FrameTree()
    tree.add_frame("base")
    tree.add_frame("link", "base", ft.Transform.from_translation([1, 0, 0]))
    tree.add_frame("tip", "link")
    tree.set_geometry("link", [BOX, MESH])
    tree.set_inertial("link", MASS)
    return tree


def test_set_read_replace_and_clear():
    tree = tree_with_geometry()
    assert tree.geometry("link") == (BOX, MESH) and tree.inertial("link") == MASS
    assert MESH.scale == (0.001, 0.001, 0.001) and BOX.material.rgba == (1.0, 0.0, 0.0, 1.0)
    assert tree.geometry("base") == () and tree.inertial("base") is None
    assert tree.frames_with_geometry() == ["link"]
    version = tree.version
    tree.set_geometry("link", BOX)
    assert tree.geometry("link") == (BOX,) and tree.inertial("link") == MASS  # the inertial stays
    assert tree.changed_since(version) == ({"link"}, set())
    tree.set_geometry("link", None)
    assert tree.frames_with_geometry() == ["link"]  # the inertial is still there
    tree.set_inertial("link", None)
    assert tree.frames_with_geometry() == []
    with pytest.raises(ft.UnknownFrameError):
        tree.geometry("nowhere")


def test_copies_removals_and_grafts_keep_it_with_its_frame():
    tree = tree_with_geometry()
    other = tree.copy()
    other.set_geometry("link", None)
    assert tree.geometry("link") == (BOX, MESH)  # the copy is independent
    tree.remove_frame("link", children="delete")
    assert tree.frames_with_geometry() == []
    tree.add_frame("link", "base")
    assert tree.geometry("link") == ()  # a new frame of the name has none
    from frametree._graph.graft import graft

    host = ft.FrameTree()
    host.add_frame("world")
    graft(host, tree_with_geometry(), under="world", prefix="left/")
    assert host.geometry("left/link") == (BOX, MESH) and host.inertial("left/link") == MASS


def test_scaling_to_another_length_unit():
    millimetres = BOX.scaled(1000.0)
    assert millimetres.size == pytest.approx((400, 300, 100))
    np.testing.assert_allclose(millimetres.origin.translation, [0, 0, 50])
    assert MESH.scaled(1000.0).scale == pytest.approx((1.0, 1.0, 1.0))
    assert MASS.scaled(10.0).inertia[1][1] == pytest.approx(200.0)


@pytest.mark.parametrize(("make", "message"), [
    (lambda: ft.Geometry("cone"), "geometry shape: expected one of box, cylinder, sphere, mesh, got 'cone'"),
    (lambda: ft.Geometry("box", (1, 2)), "box (x, y, z): expected 3 finite numbers, got (1, 2)"),
    (lambda: ft.Geometry("cylinder", (1, -2)), "cylinder (radius, length): expected numbers >= 0, got -2.0"),
    (lambda: ft.Geometry("sphere", (float("nan"),)), "sphere (radius): expected 1 finite number, got (nan,)"),
    (lambda: ft.Geometry("mesh"), "mesh: expected a file, got None"),
    (lambda: ft.Geometry("mesh", file="a.stl", scale=(1, 0, 1)), "mesh scale: expected numbers other than 0"),
    (lambda: ft.Geometry("box", (1, 1, 1), file="a.stl"), "box: a file goes with a mesh"),
    (lambda: ft.Geometry("box", (1, 1, 1), role="seen"), "geometry role: expected visual or collision"),
    (lambda: ft.Geometry("box", (1, 1, 1), origin=ft.Transform.identity(2)), "geometry origin: expected one Transform, got a stack of 2"),
    (lambda: ft.Material(rgba=(1, 1, 2, 1)), "material rgba: expected numbers in 0..1, got 2.0"),
    (lambda: ft.Inertial(-1.0), "inertial mass: expected a number >= 0, got -1.0"),
    (lambda: ft.Inertial(1.0, ((1, 2, 0), (0, 1, 0), (0, 0, 1))), "inertia: expected a symmetric matrix"),
])
def test_each_value_is_checked(make, message):
    with pytest.raises(ft.FrameTreeError) as info:
        make()
    assert str(info.value).startswith(message), str(info.value)


def test_set_geometry_takes_geometries_only():
    tree = tree_with_geometry()
    with pytest.raises(ft.FrameTreeError, match="frame 'link': geometry: expected a Geometry or a list of them"):
        tree.set_geometry("link", [BOX, "box"])
    with pytest.raises(ft.FrameTreeError, match="frame 'link': inertial: expected an Inertial or None"):
        tree.set_inertial("link", 2.0)
    assert tree.geometry("link") == (BOX, MESH)


@pytest.mark.parametrize(("file", "folder", "expected"), [
    ("meshes/a.stl", "parts", "parts/meshes/a.stl"),
    ("../shared/a.stl", "parts/arm", "parts/shared/a.stl"),
    ("a.glb#meshes/3", "parts", "parts/a.glb#meshes/3"),  # (the part of the file stays)
    ("file://meshes/a.stl", "parts", "file://parts/meshes/a.stl"),
    ("meshes/a.stl", "/robots/r", "/robots/r/meshes/a.stl"),  # (an absolute folder: an absolute path)
    ("meshes/a.stl", "", "meshes/a.stl"),
    ("/abs/a.stl", "parts", "/abs/a.stl"),
    ("file:///abs/a.stl", "parts", "file:///abs/a.stl"),
    ("package://robot/meshes/a.stl", "parts", "package://robot/meshes/a.stl"),
    ("https://example.org/a.stl", "parts", "https://example.org/a.stl"),
])
def test_a_relative_mesh_file_is_rebased_on_the_folder_it_was_written_in(file, folder, expected):
    from frametree._geometry import rebased_file

    assert rebased_file(file, folder) == expected  # (POSIX separators)
