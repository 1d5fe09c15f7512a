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
  leader. Each joint starts at its ``<frametree:position value>`` when it has one (what
  ``dumps_urdf`` writes: URDF has no place for positions), else at 0, or at the limit
  nearest 0 when 0 is outside them.
* ``floating`` and ``planar`` joints are refused, as are leftover xacro (``$(...)``,
  ``${...}``, ``xacro:`` tags), a ``<robot>`` without a name, two roots, a loop of
  joints (with every link below it), a link with two parents, a joint whose parent or
  child link is missing, a second ``<origin>`` (``<axis>``, ``<limit>``, ...) in one
  element that says otherwise than the first, elements nested more than ``MAX_NESTING``
  deep, and any number that does not read as urdfdom reads numbers (decimal digits, an
  optional point and exponent: not ``1_0``, ``inf`` or ``0x10``).
* Each link's ``<visual>``, ``<collision>`` and ``<inertial>`` are its frame's geometry and
  inertial (``tree.geometry``, ``tree.inertial``; ``_urdf_geometry`` says how, and what is
  refused). A mesh file is kept as the absolute path where it was found (relative to the
  file; ``package://`` in ``package_dirs``, then around the file); one not found is kept as
  written and is a ``GeometryWarning``, as is a shape other than box, cylinder, sphere and
  mesh (pybullet's ``<plane>``), which is left out.
* ``visuals=True`` also adds each link's ``<visual>`` and ``<collision>`` origins as child
  frames ``<link>/visual_<k>`` and ``<link>/collision_<k>`` (k counts from 0), with the
  geometry's element and attributes in their metadata (``urdf.geometry``).

Writing makes every frame a link and every edge a joint: a frame's own joint, else a
fixed joint named after its child frame, and keeps each joint's position not 0 in a
``<frametree:position>``; each frame's geometry and inertial go in its link; re-reading gives the same kinematics at the same positions.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any
from xml.parsers import expat
from xml.sax.saxutils import quoteattr

from .._errors import FormatError, FrameTreeError, Problem
from .._graph import FrameTree, Joint, Mimic
from .._names import name_problem
from .._scene._atomic import atomic_write
from .._transform import Transform
from ._edges import metres_per_unit, scale_lengths
from ._json import read_bytes
from ._kinds import with_prefix
from ._urdf_geometry import geometry_lines, read_link, read_materials, warn_geometry

__all__ = ["dumps_urdf", "load_urdf", "save_urdf"]

_XACRO = re.compile(r"\$[({]")
# A number as urdfdom reads one (C++ streams in the classic locale): decimal digits, an
# optional point and exponent; no "1_0", "inf", "nan", "0x1p3" or digits of other scripts.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_SPACES = re.compile(r"[ \t\n\r]+")  # XML's white space
#: How deep elements may nest in a URDF file (``robot/link/visual/geometry/mesh`` is 5).
MAX_NESTING = 100
#: frametree's own element in a ``<joint>``: the joint's position, which URDF has no place for.
POSITION_TAG = "frametree:position"
_NAMESPACE = "urn:frametree"


@dataclass
class _Node:
    tag: str
    attrs: dict[str, str]
    line: int
    children: list[_Node] = field(default_factory=list)

    def all(self, tag: str) -> list[_Node]:
        return [c for c in self.children if c.tag == tag]

    def walk(self) -> Iterator[_Node]:
        """This element and every one inside it, depth first, in the file's order."""
        stack = [self]
        while stack:
            node = stack.pop()
            yield node
            stack.extend(reversed(node.children))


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
        if len(stack) == MAX_NESTING:
            raise FormatError(Problem(f"<{tag}>: nested too deeply: expected at most {MAX_NESTING} levels of "
                                      "elements, got more", file=file, line=parser.CurrentLineNumber,
                                      column=parser.CurrentColumnNumber + 1))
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

    def __init__(self, file: str, package_dirs: Sequence[str | os.PathLike[str]] = ()) -> None:
        self.file = file
        self.problems: list[Problem] = []
        # (line, what, the mesh not found and its folder, if it is one): warned about once the file is read
        self.notes: list[tuple[int, str, tuple[str, str] | None]] = []
        self.package_dirs = package_dirs  # where package:// meshes are looked for

    def problem(self, node: _Node, message: str) -> None:
        self.problems.append(Problem(message, file=self.file, line=node.line))

    def quiet(self) -> _Reader:
        """A reader of the same file whose problems go nowhere (for a look ahead; the same
        elements are read again, and their problems reported, in their turn)."""
        return _Reader(self.file, self.package_dirs)

    def floats(self, node: _Node | None, attr: str, n: int, default: tuple[float, ...], what: str
               ) -> tuple[float, ...]:
        if node is None or attr not in node.attrs:
            return default
        text = node.attrs[attr]
        words = [w for w in _SPACES.split(text) if w]
        values = tuple(float(w) for w in words) if all(_NUMBER.fullmatch(w) for w in words) else ()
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

    def one(self, node: _Node, tag: str, what: str) -> _Node | None:
        """``node``'s ``<tag>`` element, or ``None``; a second one that says otherwise is a problem."""
        found = node.all(tag)
        for other in found[1:]:
            if other.attrs != found[0].attrs or other.children:
                self.problem(other, f"{what}: a second <{tag}> (the first is on line {found[0].line}): expected "
                                    "one")
        return found[0] if found else None

    def origin(self, node: _Node, what: str) -> Transform:
        origin = self.one(node, "origin", what)
        xyz = self.floats(origin, "xyz", 3, (0.0, 0.0, 0.0), what + " origin")
        rpy = self.floats(origin, "rpy", 3, (0.0, 0.0, 0.0), what + " origin")
        return Transform.from_rpy(rpy, translation=xyz)


def load_urdf(path: str | os.PathLike[str], *, visuals: bool = False, prefix: str = "",
              package_dirs: Sequence[str | os.PathLike[str]] = ()) -> FrameTree:
    """Read a URDF file's links and joints into a new ``FrameTree``.

    Parameters
    ----------
    path : path-like
        The ``.urdf`` file (plain URDF: run xacro first).
    visuals : bool
        Also add each link's visual and collision origins as child frames.
    prefix : str
        Put before every frame and joint name (``"left/"`` gives ``left/base_link``), to
        load one robot twice; it follows the frame-name rule.
    package_dirs : list of path-like
        Folders to look for ``package://`` meshes in (ROS's package path): ``package://pkg/x``
        is ``<dir>/pkg/x``, or ``<dir>/x`` for a ``dir`` named ``pkg``; then the folders around
        the file are tried. A mesh not found is a ``GeometryWarning`` naming it, kept as written.

    Raises
    ------
    FormatError
        The file is not well-formed URDF; one ``Problem`` per place, each ``FILE:LINE``.
    """
    file = os.fspath(path)
    reader = _Reader(file, package_dirs)
    tree = with_prefix(lambda: _tree_of(_parse_xml(read_bytes(file), file), reader, visuals), prefix)
    warn_geometry(file, reader.notes)
    return tree


def _tree_of(robot: _Node, reader: _Reader, visuals: bool) -> FrameTree:
    file = reader.file
    for node in robot.walk():
        if ":" in node.tag and node.tag.startswith("xacro"):
            reader.problem(node, f"leftover xacro <{node.tag}>: expected plain URDF (run xacro on it first)")
        for attr, value in node.attrs.items():
            if _XACRO.search(value):
                reader.problem(node, f"{node.tag} {attr}: leftover xacro {value!r}: expected plain URDF "
                                     "(run xacro on it first)")
    if robot.tag != "robot":
        reader.problem(robot, f"expected a <robot> element at the top, got <{robot.tag}>")
    elif not robot.attrs.get("name"):
        reader.problem(robot, "robot: expected a name=... (a URDF's robot is named), got "
                              + ("an empty one" if "name" in robot.attrs else "none"))
    if reader.problems:
        raise FormatError(reader.problems, file=file)
    materials = read_materials(reader, robot)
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
            element = reader.one(node, end, what)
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
    if len(roots) > 1 and not reader.problems:
        listed = ", ".join(f"{r!r} (line {links[r].line})" for r in roots)
        reader.problem(links[roots[1]], f"expected one root link (a link no joint has as its child), got "
                                        f"{len(roots)}: {listed}")
    if len(roots) <= 1 and links and not reader.problems:
        _refuse_loops(reader, links, joints, parent_of)
    if not links and not reader.problems:
        reader.problem(robot, "expected at least one <link>, got none")
    if reader.problems:
        raise FormatError(reader.problems, file=file)
    return _build(reader, robot, links, joints, roots[0], visuals, materials)


def _refuse_loops(reader: _Reader, links: dict[str, _Node], joints: dict[str, Any], parent_of: dict[str, str]
                  ) -> None:
    """A problem for each loop of joints, naming its links and every link that hangs from it.

    Each link has one parent by now, so a link whose parents never end at a root is in a
    loop or below one: not part of the tree, and never dropped silently.
    """
    joint_of = {child: name for name, (_node, _parent, child, *_rest) in joints.items()}
    done: dict[str, bool] = {}  # link -> whether it hangs from the root
    below: dict[str, list[str]] = {}  # first link of a loop -> the links hanging from it
    for start in links:
        walk: list[str] = []
        link: str | None = start
        while link is not None and link not in done and link not in walk:
            walk.append(link)
            link = parent_of.get(link)
        if link is None or link in done:
            rooted = link is None or done[link]
            loop = None if rooted or link is None else next(k for k, v in below.items() if link in v)
        else:  # came back to this walk: a new loop
            rooted, cycle = False, walk[walk.index(link):]
            loop = min(cycle)
            below[loop] = []
        for k in walk:
            done[k] = rooted
            if loop is not None:
                below[loop].append(k)
    order = {link: i for i, link in enumerate(links)}.__getitem__
    for first, hanging in below.items():
        cycle = [first]
        while parent_of[cycle[-1]] != first:
            cycle.append(parent_of[cycle[-1]])
        shown = " -> ".join(repr(k) for k in [first, *reversed(cycle[1:]), first])
        names = ", ".join(repr(joint_of[k]) for k in reversed(cycle))
        rest = sorted(set(hanging) - set(cycle), key=order)
        extra = f"; so do {', '.join(map(repr, rest))}, below the loop" if rest else ""
        reader.problem(links[first], f"links {', '.join(repr(k) for k in sorted(cycle, key=order))} hang from no "
                                     f"root: joints {names} make a loop {shown} (a URDF is a tree){extra}")


def _joint(reader: _Reader, node: _Node, name: str, what: str) -> tuple[Joint | None, dict[str, float]]:
    kind = node.attrs.get("type")
    if kind in ("floating", "planar"):
        reader.problem(node, f"{what}: type {kind!r}: not supported (expected fixed, revolute, continuous or "
                             "prismatic)")
        return None, {}
    if kind not in ("fixed", "revolute", "continuous", "prismatic"):
        reader.problem(node, f"{what}: type: expected fixed, revolute, continuous or prismatic, got {kind!r}")
        return None, {}
    axis = reader.floats(reader.one(node, "axis", what), "xyz", 3, (1.0, 0.0, 0.0), what + " axis")
    limit = reader.one(node, "limit", what)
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
    element = reader.one(node, "mimic", what)
    if element is not None and kind != "fixed":
        leader = element.attrs.get("joint")
        if not leader:
            reader.problem(element, f"{what}: mimic: expected a joint=..., got none")
            return None, {}
        multiplier = reader.floats(element, "multiplier", 1, (1.0,), what + " mimic")[0]
        offset = reader.floats(element, "offset", 1, (0.0,), what + " mimic")[0]
        mimic = Mimic(leader, multiplier, offset)
    position = 0.0 if limits is None else min(max(0.0, limits[0]), limits[1])
    given = reader.one(node, POSITION_TAG, what)
    if given is not None:
        if kind == "fixed" or mimic is not None:
            reader.problem(given, f"{what}: <{POSITION_TAG}>: expected none on a "
                                  + ("fixed joint" if kind == "fixed" else "mimic joint (it follows its leader)"))
            return None, {}
        if "value" not in given.attrs:
            reader.problem(given, f"{what}: <{POSITION_TAG}>: expected a value=..., got none")
            return None, {}
        position = reader.floats(given, "value", 1, (position,), f"{what} {POSITION_TAG}")[0]
    try:
        joint = Joint(kind, axis=axis, limits=limits, position=position, name=name, mimic=mimic)
    except FrameTreeError as exc:
        reader.problem(node, str(exc))
        return None, {}
    return joint, extra


def _build(reader: _Reader, robot: _Node, links: dict[str, _Node], joints: dict[str, Any], root: str,
           visuals: bool, materials: dict[str, Any]) -> FrameTree:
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
    for link in order:
        geometries, inertial = read_link(reader, link, links[link], materials)
        if geometries or inertial is not None:
            tree.set_geometry(link, [g for g, _line in geometries])
            tree.set_inertial(link, inertial)
    if visuals:
        for link in order:
            for kind in ("visual", "collision"):
                for k, node in enumerate(links[link].all(kind)):
                    frame = f"{link}/{kind}_{k}"
                    while frame in tree:
                        frame += "_"
                    geometry = reader.one(node, "geometry", f"link {link!r} {kind}")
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
    name). A tree with several roots is refused (a URDF has one), as are dynamic frames
    that are not joints (a moving joint is written at its present position).

    Lengths are written in metres (URDF's unit), converted from the tree's length unit
    (one of ``LENGTH_UNITS``; another is refused, naming it): joint origins, a prismatic
    joint's limits, velocity limit, position and mimic terms, and each frame's geometry
    (sizes, origins, mesh scales) and inertial (origin, inertia) in its link.

    URDF has no place for a joint's position: each joint whose position is not 0 (and
    that follows no mimic leader) gets a ``<frametree:position value="..."/>`` element
    (namespace ``urn:frametree``, declared on ``<robot>``), which ``load_urdf`` reads back
    and other URDF readers ignore: they start every joint at 0.
    """
    roots = tree.roots()
    if len(roots) != 1:
        raise FrameTreeError(f"a URDF holds one tree: expected one root, got {len(roots)} ({', '.join(roots)})")
    metres = metres_per_unit(tree, "URDF")
    taken = set(tree.joints())
    name = robot or tree.metadata(roots[0]).get("urdf", {}).get("robot") or roots[0]
    moved = any(_written_position(tree.joint(frame)) for frame in tree.joints().values())
    space = f" xmlns:frametree={quoteattr(_NAMESPACE)}" if moved else ""
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(str(name))}{space}>"]
    for frame in tree:
        inside = geometry_lines(tree.geometry(frame), tree.inertial(frame), metres)
        lines += [f"  <link name={quoteattr(frame)}>", *inside, "  </link>"] if inside else \
            [f"  <link name={quoteattr(frame)}/>"]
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
        lines.append(f'    <origin xyz="{_numbers(scale_lengths(origin.translation, metres))}" rpy="{_numbers(origin.as_rpy())}"/>')
        lines.append(f"    <parent link={quoteattr(parent)}/>")
        lines.append(f"    <child link={quoteattr(frame)}/>")
        lines.append(f'    <axis xyz="{_numbers(joint.axis)}"/>')
        length = _length(joint, metres)  # a prismatic joint's positions are lengths
        extra = tree.metadata(frame).get("urdf", {})
        limit = {k: extra[k] for k in ("effort", "velocity") if isinstance(extra.get(k), (int, float))}
        if "velocity" in limit:
            limit["velocity"] = scale_lengths(limit["velocity"], length)
        if joint.limits is not None:
            limit = {"lower": scale_lengths(joint.limits[0], length), "upper": scale_lengths(joint.limits[1], length), **limit}
        if limit and joint.type != "fixed":
            lines.append("    <limit " + " ".join(f'{k}="{float(v)!r}"' for k, v in limit.items()) + "/>")
        if joint.mimic is not None:
            leader = _length(tree.joint(tree.joints()[joint.mimic.joint]), metres)
            lines.append(f"    <mimic joint={quoteattr(joint.mimic.joint)} "
                         f'multiplier="{joint.mimic.multiplier * length / leader!r}" '
                         f'offset="{scale_lengths(joint.mimic.offset, length)!r}"/>')
        if _written_position(joint):
            lines.append(f'    <{POSITION_TAG} value="{scale_lengths(float(joint.position), length)!r}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _length(joint: Joint | None, metres: float) -> float:
    """What ``joint``'s positions are multiplied by in the file: ``metres`` for a prismatic joint, else 1."""
    return metres if joint is not None and joint.type == "prismatic" else 1.0


def _written_position(joint: Joint | None) -> bool:
    """Whether ``joint``'s position goes in the file: one of its own, not 0 (a mimic's follows its leader)."""
    return joint is not None and joint.type != "fixed" and joint.mimic is None and joint.position != 0.0


def _free_name(frame: str, taken: set[str]) -> str:
    name = frame
    while name in taken:
        name += "_joint"
    taken.add(name)
    return name


def save_urdf(tree: FrameTree, path: str | os.PathLike[str], *, robot: str | None = None) -> None:
    """Write ``dumps_urdf(tree)`` to ``path`` atomically."""
    atomic_write(os.fspath(path), dumps_urdf(tree, robot=robot).encode())
