"""URDF robots: read (``load_urdf``) and write (``dumps_urdf``, ``save_urdf``) their kinematics.

The XML is parsed here with the standard library's expat, strictly: a document type
declaration or an entity is refused (no entity expansion, no external fetches), and every
problem names its ``FILE:LINE``.

Mapping (see also docs/guides/formats.md):

* Every ``<link>`` is a frame of the same name; the one link that is no joint's child is
  the root (its metadata holds ``urdf.robot``, the robot's name).
* Every ``<joint>`` makes its child link's edge a ``Joint`` of the same type, ``axis``
  (default ``1 0 0``) and name; its ``<origin xyz rpy>`` is the joint's origin, with
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``. Revolute and prismatic ``<limit lower upper>``
  become the joint's limits (a missing ``<limit>`` means none); ``effort`` and
  ``velocity`` are kept in the child frame's metadata (``urdf.effort``,
  ``urdf.velocity``) and written back. ``<mimic>`` is honoured: the joint follows its
  leader. Each joint starts at 0, or at the limit nearest 0 when 0 is outside them.
* ``floating`` and ``planar`` joints are refused, as are leftover xacro (``$(...)``,
  ``${...}``, ``xacro:`` tags), two roots, a link with two parents, a joint whose parent
  or child link is missing, and any number that does not read.
* ``visuals=True`` adds each link's ``<visual>`` and ``<collision>`` origins as child
  frames ``<link>/visual_<k>`` and ``<link>/collision_<k>`` (k counts from 0), with the
  geometry's element and attributes in their metadata (``urdf.geometry``).

Writing makes every frame a link and every edge a joint: a frame's own joint, else a
fixed joint named after its child frame; re-reading gives the same kinematics.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any
from xml.parsers import expat
from xml.sax.saxutils import quoteattr

from .._errors import FormatError, FrameTreeError, Problem
from .._graph import FrameTree, Joint, Mimic
from .._names import name_problem
from .._scene._atomic import atomic_write
from .._transform import Transform
from ._json import read_bytes

__all__ = ["dumps_urdf", "load_urdf", "save_urdf"]

_XACRO = re.compile(r"\$[({]")


@dataclass
class _Node:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_Node] = field(default_factory=list)

    def all(self, tag: str) -> list[_Node]:
        return [c for c in self.children if c.tag == tag]

    def one(self, tag: str) -> _Node | None:
        found = self.all(tag)
        return found[0] if found else None

    def walk(self) -> Iterator[_Node]:
        yield self
        for child in self.children:
            yield from child.walk()


def _parse_xml(data: bytes, file: str) -> _Node:
    """The element tree of ``data``, each element with its line; no DTDs, no entities."""
    parser = expat.ParserCreate()
    stack: list[_Node] = []
    top: list[_Node] = []

    def refuse(*_: Any) -> None:
        raise FormatError(Problem("a document type declaration or entity: expected plain XML (URDF needs "
                                  "neither, and they are how XML bombs work)", file=file,
                                  line=parser.CurrentLineNumber))

    def start(tag: str, attrs: dict[str, str]) -> None:
        node = _Node(tag, attrs, parser.CurrentLineNumber)
        (stack[-1].children if stack else top).append(node)
        stack.append(node)

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.ExternalEntityRefHandler = refuse
    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise FormatError(Problem(f"not well-formed XML: {expat.ErrorString(exc.code)}", file=file,
                                  line=exc.lineno, column=exc.offset + 1)) from None
    return top[0]


class _Reader:
    """Reads one URDF document, collecting every problem with its line."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.problems: list[Problem] = []

    def problem(self, node: _Node, message: str) -> None:
        self.problems.append(Problem(message, file=self.file, line=node.line))

    def floats(self, node: _Node | None, attr: str, n: int, default: tuple[float, ...], what: str
               ) -> tuple[float, ...]:
        if node is None or attr not in node.attrs:
            return default
        text = node.attrs[attr]
        try:
            values = tuple(float(v) for v in text.split())
        except ValueError:
            values = ()
        if len(values) != n or not all(math.isfinite(v) for v in values):
            self.problem(node, f"{what}: {attr}: expected {n} finite number{'s' if n > 1 else ''}, got {text!r}")
            return default
        return values

    def name(self, node: _Node, what: str) -> str | None:
        name = node.attrs.get("name")
        problem = name_problem(name)
        if problem:
            self.problem(node, f"{what}: {problem.replace('frame name', 'name')}")
            return None
        return name

    def origin(self, node: _Node, what: str) -> Transform:
        origin = node.one("origin")
        xyz = self.floats(origin, "xyz", 3, (0.0, 0.0, 0.0), what + " origin")
        rpy = self.floats(origin, "rpy", 3, (0.0, 0.0, 0.0), what + " origin")
        return Transform.from_rpy(rpy, translation=xyz)


def load_urdf(path: str | os.PathLike[str], *, visuals: bool = False) -> FrameTree:
    """Read a URDF file's links and joints into a new ``FrameTree``.

    Parameters
    ----------
    path : path-like
        The ``.urdf`` file (plain URDF: run xacro first).
    visuals : bool
        Also add each link's visual and collision origins as child frames.

    Raises
    ------
    FormatError
        The file is not well-formed URDF; one ``Problem`` per place, each ``FILE:LINE``.
    """
    file = os.fspath(path)
    return _tree_of(_parse_xml(read_bytes(file), file), file, visuals)


def _tree_of(robot: _Node, file: str, visuals: bool) -> FrameTree:
    reader = _Reader(file)
    for node in robot.walk():
        if ":" in node.tag and node.tag.startswith("xacro"):
            reader.problem(node, f"leftover xacro <{node.tag}>: expected plain URDF (run xacro on it first)")
        for attr, value in node.attrs.items():
            if _XACRO.search(value):
                reader.problem(node, f"{node.tag} {attr}: leftover xacro {value!r}: expected plain URDF "
                                     "(run xacro on it first)")
    if robot.tag != "robot":
        reader.problem(robot, f"expected a <robot> element at the top, got <{robot.tag}>")
    if reader.problems:
        raise FormatError(reader.problems, file=file)
    links: dict[str, _Node] = {}
    for node in robot.all("link"):
        name = reader.name(node, "link")
        if name is None:
            continue
        if name in links:
            reader.problem(node, f"link {name!r}: a second link of that name (the first is on line "
                                 f"{links[name].line})")
        links[name] = node
    joints: dict[str, tuple[_Node, str, str, Joint, Transform, dict[str, float]]] = {}
    parent_of: dict[str, str] = {}
    for node in robot.all("joint"):
        name = reader.name(node, "joint")
        if name is None:
            continue
        what = f"joint {name!r}"
        if name in joints:
            reader.problem(node, f"{what}: a second joint of that name (the first is on line {joints[name][0].line})")
            continue
        ends = []
        for end in ("parent", "child"):
            element = node.one(end)
            link = None if element is None else element.attrs.get("link")
            if link is None:
                reader.problem(node, f"{what}: expected a <{end} link=...>, got none")
            elif link not in links:
                reader.problem(element, f"{what}: {end} link {link!r}: no such link")
                link = None
            ends.append(link)
        joint, extra = _joint(reader, node, name, what)
        origin = reader.origin(node, what)
        parent, child = ends
        if parent is None or child is None or joint is None:
            continue
        if child in parent_of:
            reader.problem(node, f"{what}: link {child!r} has a parent already (joint "
                                 f"{next(j for j, v in joints.items() if v[2] == child)!r}): a URDF is a tree")
            continue
        parent_of[child] = parent
        joints[name] = (node, parent, child, joint, origin, extra)
    for name, (node, *_rest) in joints.items():
        mimic = _rest[2].mimic
        if mimic is not None and mimic.joint not in joints:
            reader.problem(node, f"joint {name!r}: mimic: no joint named {mimic.joint!r}")
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1 and links and not reader.problems:
        if roots:
            listed = ", ".join(f"{r!r} (line {links[r].line})" for r in roots)
            reader.problem(links[roots[1]], f"expected one root link (a link no joint has as its child), got "
                                            f"{len(roots)}: {listed}")
        else:
            reader.problem(robot, "expected one root link, got none: the joints form a loop")
    if not links and not reader.problems:
        reader.problem(robot, "expected at least one <link>, got none")
    if reader.problems:
        raise FormatError(reader.problems, file=file)
    return _build(reader, robot, links, joints, roots[0], visuals)


def _joint(reader: _Reader, node: _Node, name: str, what: str) -> tuple[Joint | None, dict[str, float]]:
    kind = node.attrs.get("type")
    if kind in ("floating", "planar"):
        reader.problem(node, f"{what}: type {kind!r}: not supported (expected fixed, revolute, continuous or "
                             "prismatic)")
        return None, {}
    if kind not in ("fixed", "revolute", "continuous", "prismatic"):
        reader.problem(node, f"{what}: type: expected fixed, revolute, continuous or prismatic, got {kind!r}")
        return None, {}
    axis = reader.floats(node.one("axis"), "xyz", 3, (1.0, 0.0, 0.0), what + " axis")
    limit = node.one("limit")
    extra = {}
    for key in ("effort", "velocity"):
        value = reader.floats(limit, key, 1, (), what + " limit")
        if value:
            extra[key] = value[0]
    limits = None
    if kind in ("revolute", "prismatic") and limit is not None and ("lower" in limit.attrs or "upper" in limit.attrs):
        lower = reader.floats(limit, "lower", 1, (0.0,), what + " limit")[0]
        upper = reader.floats(limit, "upper", 1, (0.0,), what + " limit")[0]
        if lower > upper:
            reader.problem(limit, f"{what}: limit: expected lower <= upper, got lower={lower!r}, upper={upper!r}")
            return None, {}
        limits = (lower, upper)
    mimic = None
    element = node.one("mimic")
    if element is not None and kind != "fixed":
        leader = element.attrs.get("joint")
        if not leader:
            reader.problem(element, f"{what}: mimic: expected a joint=..., got none")
            return None, {}
        multiplier = reader.floats(element, "multiplier", 1, (1.0,), what + " mimic")[0]
        offset = reader.floats(element, "offset", 1, (0.0,), what + " mimic")[0]
        mimic = Mimic(leader, multiplier, offset)
    position = 0.0 if limits is None else min(max(0.0, limits[0]), limits[1])
    try:
        joint = Joint(kind, axis=axis, limits=limits, position=position, name=name, mimic=mimic)
    except FrameTreeError as exc:
        reader.problem(node, str(exc))
        return None, {}
    return joint, extra


def _build(reader: _Reader, robot: _Node, links: dict[str, _Node], joints: dict[str, Any], root: str,
           visuals: bool) -> FrameTree:
    tree = FrameTree()
    robot_name = robot.attrs.get("name")
    tree.add_frame(root, metadata={"urdf": {"robot": robot_name}} if robot_name else None)
    below: dict[str, list[str]] = {}
    for name, (_node, parent, *_rest) in joints.items():
        below.setdefault(parent, []).append(name)
    stack = list(reversed(below.get(root, [])))
    order = [root]
    while stack:  # depth first, siblings in the file's order
        _node, parent, child, joint, origin, extra = joints[stack.pop()]
        alone = dataclasses.replace(joint, mimic=None)  # mimics come once their leaders are in
        tree.add_frame(child, parent, origin, joint=alone, metadata={"urdf": extra} if extra else None)
        order.append(child)
        stack.extend(reversed(below.get(child, [])))
    if visuals:
        for link in order:
            for kind in ("visual", "collision"):
                for k, node in enumerate(links[link].all(kind)):
                    frame = f"{link}/{kind}_{k}"
                    while frame in tree:
                        frame += "_"
                    geometry = node.one("geometry")
                    shape = geometry.children[0] if geometry is not None and geometry.children else None
                    meta = {"urdf": {kind: k, **({"geometry": {shape.tag: dict(shape.attrs)}} if shape else {})}}
                    tree.add_frame(frame, link, reader.origin(node, f"link {link!r} {kind}"), metadata=meta)
    if reader.problems:
        raise FormatError(reader.problems, file=reader.file)
    followers = [(child, joint) for _node, _parent, child, joint, _origin, _extra in joints.values()
                 if joint.mimic is not None]
    for child, joint in followers:
        try:
            tree.set_joint(child, joint)
        except FrameTreeError as exc:  # a loop of mimics
            reader.problem(joints[joint.name][0], str(exc))
    if reader.problems:
        raise FormatError(reader.problems, file=reader.file)
    return tree


def _numbers(values: Any) -> str:
    return " ".join(repr(float(v)) for v in values)


def dumps_urdf(tree: FrameTree, *, robot: str | None = None) -> str:
    """The URDF text of ``tree``: every frame a link, every edge a joint (fixed for frames without one).

    ``robot`` names the robot (default: the root's ``urdf.robot`` metadata, else the root's
    name). A tree with several roots is refused (a URDF has one), as are dynamic frames.
    """
    roots = tree.roots()
    if len(roots) != 1:
        raise FrameTreeError(f"a URDF holds one tree: expected one root, got {len(roots)} ({', '.join(roots)})")
    taken = set(tree.joints())
    name = robot or tree.metadata(roots[0]).get("urdf", {}).get("robot") or roots[0]
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(str(name))}>"]
    lines += [f"  <link name={quoteattr(frame)}/>" for frame in tree]
    for frame in tree:
        parent = tree.parent(frame)
        if parent is None:
            continue
        if tree.is_dynamic(frame) and tree.joint(frame) is None:  # a moving joint is still a joint
            raise FrameTreeError(f"frame {frame!r} is dynamic: a URDF holds fixed origins and joints, "
                                 "not histories")
        joint = tree.joint(frame) or Joint("fixed", name=_free_name(frame, taken))
        origin = tree.joint_origin(frame)
        lines.append(f"  <joint name={quoteattr(joint.name)} type={quoteattr(joint.type)}>")
        lines.append(f'    <origin xyz="{_numbers(origin.translation)}" rpy="{_numbers(origin.as_rpy())}"/>')
        lines.append(f"    <parent link={quoteattr(parent)}/>")
        lines.append(f"    <child link={quoteattr(frame)}/>")
        lines.append(f'    <axis xyz="{_numbers(joint.axis)}"/>')
        extra = tree.metadata(frame).get("urdf", {})
        limit = {k: extra[k] for k in ("effort", "velocity") if isinstance(extra.get(k), (int, float))}
        if joint.limits is not None:
            limit = {"lower": joint.limits[0], "upper": joint.limits[1], **limit}
        if limit and joint.type != "fixed":
            lines.append("    <limit " + " ".join(f'{k}="{float(v)!r}"' for k, v in limit.items()) + "/>")
        if joint.mimic is not None:
            lines.append(f"    <mimic joint={quoteattr(joint.mimic.joint)} "
                         f'multiplier="{joint.mimic.multiplier!r}" offset="{joint.mimic.offset!r}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _free_name(frame: str, taken: set[str]) -> str:
    name = frame
    while name in taken:
        name += "_joint"
    taken.add(name)
    return name


def save_urdf(tree: FrameTree, path: str | os.PathLike[str], *, robot: str | None = None) -> None:
    """Write ``dumps_urdf(tree)`` to ``path`` atomically."""
    atomic_write(os.fspath(path), dumps_urdf(tree, robot=robot).encode())
