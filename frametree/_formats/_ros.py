"""ROS transforms: ``TransformStamped`` / ``TFMessage`` as JSON, and tf2's frame listing.

A ``geometry_msgs/TransformStamped`` is ``tf_parent_child`` with ``header.frame_id`` the
parent and ``child_frame_id`` the child (the same edge frametree stores), its rotation
``(x, y, z, w)``. The JSON keeps ROS's field layout::

    {"transforms": [{"header": {"stamp": {"sec": 12, "nanosec": 500000000}, "frame_id": "map"},
                     "child_frame_id": "odom",
                     "transform": {"translation": {"x": 1.0, "y": 0.0, "z": 0.0},
                                   "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}]}

Stamps are ROS 2's ``sec``/``nanosec`` or ROS 1's ``secs``/``nsecs`` (a missing stamp is
0). One leading ``/`` in a frame id is dropped, as tf2 does (``/base_link`` is
``base_link``). A rotation whose squared norm is more than 0.01 from 1 is refused (tf2's
rule); others are normalised. Every reader yields ``TfSample`` s in the order read;
``tree_from_tf`` makes a moving frame of each child sent from ``/tf`` at several stamps
and keeps the last value of the others (``latest_only=True`` of every edge).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

import numpy as np

from .._errors import CycleError, FormatError, FrameTreeError, Problem
from .._scene._atomic import atomic_write
from .._transform import Transform
from .._graph import FrameTree
from .._names import MAX_NAME_LENGTH, name_problem
from ._edges import Edge, edges_of, edges_of_samples, from_xyzw, in_bulk, metres_per_unit, pose_samples, scale_lengths
from ._json import Checker, parse_json, read_bytes, type_name
from ._kinds import with_prefix

__all__ = ["TfColumns", "TfSample", "columns_of", "dumps_tf_json", "load_tf_frames", "load_tf_json", "read_tf_json",
           "save_tf_json", "tf_messages", "tree_from_columns", "tree_from_tf"]

NS = 1_000_000_000
QUATERNION_TOL = 0.01  # tf2: |‖q‖² − 1| above this is an invalid quaternion
_STAMP_KEYS = {2: ("sec", "nanosec"), 1: ("secs", "nsecs")}
# The seconds a stamp's message type holds: builtin_interfaces/Time's int32 sec (ROS 2),
# ROS 1's uint32 secs.
_SECONDS = {2: (-2**31, 2**31 - 1), 1: (0, 2**32 - 1)}
_IDENTITY = Transform.identity()


class TfSample(NamedTuple):
    """One transform as ROS sends it: ``tf_parent_child`` at ``stamp_ns``.

    ``static`` says it came from ``/tf_static`` (``False`` when the source cannot tell).
    """

    stamp_ns: int
    parent: str
    child: str
    transform: Transform
    static: bool = False


def frame_id(value: Any, place: str, c: Checker) -> str | None:
    """A ROS frame id as a frame name: one leading ``/`` dropped, as tf2 does."""
    if not isinstance(value, str):
        c.add(place, f"expected a frame id string, got {type_name(value)}")
        return None
    name = value[1:] if value.startswith("/") else value
    if name_problem(name):
        c.add(place, f"expected a non-empty frame id of at most {MAX_NAME_LENGTH} printable characters, got "
              + (repr(value) if len(value) <= 80 else f"{value[:40]!r}... ({len(value)} characters)"))
        return None
    return name


class Checked(NamedTuple):
    """A sample whose numbers passed the checks, before its ``Transform`` is made (in bulk)."""

    stamp_ns: int
    parent: str
    child: str
    translation: list[float]
    rotation_xyzw: list[float]
    static: bool
    place: str


def check_sample(c: Checker, place: str, stamp_ns: int, parent: Any, child: Any, translation: Any,
                 rotation_xyzw: Any, static: bool = False) -> Checked | None:
    """The sample's checked numbers, or ``None`` after recording what is wrong at ``place``."""
    p = frame_id(parent, f"{place}.header.frame_id", c)
    k = frame_id(child, f"{place}.child_frame_id", c)
    t = c.numbers(translation, 3, f"{place}.transform.translation", "(x, y, z)")
    r = c.numbers(rotation_xyzw, 4, f"{place}.transform.rotation", "(x, y, z, w)")
    if p is not None and p == k:
        c.add(place, f"expected a child frame other than its parent, got {p!r} for both")
        return None
    if r is not None and abs(sum(v * v for v in r) - 1.0) > QUATERNION_TOL:
        c.add(f"{place}.transform.rotation", f"expected a unit quaternion (x, y, z, w), got {r}")
        return None
    if p is None or k is None or t is None or r is None:
        return None
    return Checked(stamp_ns, p, k, t, r, static, f"{place}.transform")


def samples_of(checked: list[Checked], file: str) -> list[TfSample]:
    """``TfSample`` s of checked numbers, their transforms made in one call."""
    if not checked:
        return []
    columns = [[s.translation for s in checked], [s.rotation_xyzw for s in checked]]
    tfs = in_bulk(from_xyzw, columns, [s.place for s in checked], file)
    return [TfSample(s.stamp_ns, s.parent, s.child, tf, s.static) for s, tf in zip(checked, tfs)]


# --------------------------------------------------------------------------- JSON
def _fields(value: Any, keys: str, place: str, c: Checker) -> list[Any] | None:
    if not isinstance(value, dict) or not all(key in value for key in keys):
        c.add(place, f"expected an object with {', '.join(keys)}, got "
              + (json.dumps(sorted(value)) + " keys" if isinstance(value, dict) else type_name(value)))
        return None
    return [value[key] for key in keys]


def _stamp(header: dict[str, Any], place: str, c: Checker) -> int | None:
    stamp = header.get("stamp", {})
    forms = [keys for keys in _STAMP_KEYS.values() if isinstance(stamp, dict) and any(k in stamp for k in keys)]
    if not isinstance(stamp, dict) or len(forms) > 1 or (stamp and not forms):
        c.add(f"{place}.header.stamp", "expected {sec, nanosec} (ROS 2) or {secs, nsecs} (ROS 1), got "
              + (json.dumps(stamp) if isinstance(stamp, dict) else type_name(stamp)))
        return None
    ros = next((r for r, keys in _STAMP_KEYS.items() if keys == forms[0]), 2) if forms else 2
    sec_key, ns_key = _STAMP_KEYS[ros]
    sec, ns = stamp.get(sec_key, 0), stamp.get(ns_key, 0)
    low, high = _SECONDS[ros]
    if (not all(isinstance(v, int) and not isinstance(v, bool) for v in (sec, ns)) or not 0 <= ns < NS
            or not low <= sec <= high):
        c.add(f"{place}.header.stamp", f"expected whole {sec_key} from {low} to {high} (ROS {ros}'s "
              f"{'int32' if ros == 2 else 'uint32'}) and {ns_key} from 0 to 999999999, got {json.dumps(stamp)}")
        return None
    return sec * NS + ns


def _transform_stamped(msg: Any, place: str, c: Checker) -> Checked | None:
    if not isinstance(msg, dict) or "header" not in msg or "transform" not in msg:
        c.add(place, "expected a TransformStamped object (header, child_frame_id, transform), got "
              + (json.dumps(sorted(msg)) + " keys" if isinstance(msg, dict) else type_name(msg)))
        return None
    header = msg["header"]
    if not isinstance(header, dict) or "frame_id" not in header:
        c.add(f"{place}.header", f"expected an object with frame_id and stamp, got {type_name(header)}")
        return None
    stamp = _stamp(header, place, c)
    transform = msg["transform"]
    parts = _fields(transform, ("translation", "rotation"), f"{place}.transform", c) or [None, None]
    t = _fields(parts[0], "xyz", f"{place}.transform.translation", c) if parts[0] is not None else None
    r = _fields(parts[1], "xyzw", f"{place}.transform.rotation", c) if parts[1] is not None else None
    if stamp is None or t is None or r is None:
        return None
    return check_sample(c, place, stamp, header["frame_id"], msg.get("child_frame_id"), t, r)


def read_tf_json(path: str | os.PathLike[str]) -> list[TfSample]:
    """Every transform in a JSON file of ROS messages, in file order.

    The file holds a ``tf2_msgs/TFMessage`` (``{"transforms": [...]}``), a
    ``geometry_msgs/TransformStamped``, or an array of either.

    Raises
    ------
    FormatError
        Not JSON, or a message that is not one of those; every problem, each named by
        its place (``transforms[2].transform.rotation: ...``).
    """
    file = os.fspath(path)
    doc = parse_json(read_bytes(file), file)
    c = Checker(file)
    samples: list[Checked] = []
    messages = doc if isinstance(doc, list) else [doc]
    for m, msg in enumerate(messages):
        where = f"[{m}]" if isinstance(doc, list) else ""
        if isinstance(msg, dict) and "transforms" in msg:
            stamped = [(f"{where}.transforms[{k}]".lstrip("."), ts)
                       for k, ts in enumerate(c.array(msg["transforms"], f"{where}.transforms".lstrip("."),
                                                      "TransformStamped objects"))]
        else:
            stamped = [(where or "message", msg)]
        for place, ts in stamped:
            sample = _transform_stamped(ts, place, c)
            if sample is not None:
                samples.append(sample)
    c.raise_if_any()
    return samples_of(samples, file)


def load_tf_json(path: str | os.PathLike[str], *, latest_only: bool = False, prefix: str = "") -> FrameTree:
    """A tree of the transforms in a JSON file of ROS messages (see ``read_tf_json`` and ``tree_from_tf``);
    ``prefix`` goes before every frame name."""
    return with_prefix(lambda: tree_from_tf(read_tf_json(path), source=os.fspath(path), latest_only=latest_only),
                       prefix)


def tree_from_tf(samples: Iterable[TfSample], *, source: str | None = None,
                 latest_only: bool = False, interpolation: Mapping[str, str] | None = None) -> FrameTree:
    """A tree of the transforms in ``samples``, moving frames holding every stamp.

    A child sent from ``/tf`` (``static`` false, as for every JSON sample) at two or more
    stamps becomes a dynamic frame holding each sample at ``stamp_ns / 1e9`` seconds,
    correctly rounded (a float: about 0.24 µs apart at today's Unix times, so stamps
    closer than that merge),
    interpolated as tf2 does (``"linear"``: lerp and SLERP, unless ``interpolation`` names
    another method for it, as a file frametree wrote records); a later sample at a stamp
    already held replaces it. A child sent at one stamp only, or from ``/tf_static``,
    is static with its last value (and, for ``/tf_static``, its last parent, as tf2's
    static transforms replace each other). With ``latest_only`` every edge is static,
    its last value and parent.

    Frames come in the order they are first named; a frame that is only ever a parent is
    a root. ``source`` names the file in errors.

    Raises
    ------
    FormatError
        The edges make a cycle; or (unless ``latest_only``) a child sent on both ``/tf``
        and ``/tf_static``, or a ``/tf`` child whose parent changes: tf2 allows that,
        a frametree frame has one parent over its whole history, so it is refused
        naming the child and both parents rather than dropping the samples of either.
    """
    return tree_from_columns(columns_of(samples), source=source, latest_only=latest_only,
                             interpolation=interpolation)


class TfColumns(NamedTuple):
    """Transforms as ROS sends them, column by column (what ``tree_from_columns`` reads).

    ``names`` are the frames in the order they are first named (parent before child);
    ``parent`` and ``child`` index them; ``stamp_ns`` (int64), ``transforms`` (a stack)
    and ``static`` (bool) are each sample's, in the order they came.
    """

    names: list[str]
    stamp_ns: np.ndarray
    parent: np.ndarray
    child: np.ndarray
    transforms: Transform
    static: np.ndarray


def columns_of(samples: Iterable[TfSample]) -> TfColumns:
    """``samples`` as columns."""
    ids: dict[str, int] = {}
    stamps, parents, children, dqs, statics = [], [], [], [], []
    for s in samples:
        parents.append(ids.setdefault(s.parent, len(ids)))
        children.append(ids.setdefault(s.child, len(ids)))
        stamps.append(s.stamp_ns)
        dqs.append(s.transform.dual_quaternion)
        statics.append(s.static)
    dq = np.reshape(dqs, (-1, 8)) if dqs else np.tile(_IDENTITY.dual_quaternion, (0, 1))
    return TfColumns(list(ids), np.array(stamps, dtype=np.int64), np.array(parents, dtype=np.int64),
                     np.array(children, dtype=np.int64), Transform.from_dual_quaternion(dq), np.array(statics, dtype=bool))


def tree_from_columns(columns: TfColumns, *, source: str | None = None, latest_only: bool = False,
                      interpolation: Mapping[str, str] | None = None) -> FrameTree:
    """The tree ``tree_from_tf`` documents, from ``columns``: grouped by child in bulk, each
    moving frame's samples set in one call."""
    names, child, parent, static = columns.names, columns.child, columns.parent, columns.static
    order = np.argsort(child, kind="stable")  # each child's samples together, in the order they came
    kids = child[order]
    first = np.flatnonzero(np.r_[True, kids[1:] != kids[:-1]]) if len(kids) else np.zeros(0, dtype=np.int64)
    stop = np.r_[first[1:], len(kids)]
    last = order[stop - 1] if len(kids) else order
    if not latest_only and len(kids):
        same = kids[1:] == kids[:-1]
        rows, before = order[1:][same], order[:-1][same]  # each sample and the one before it of its child
        mixed = static[rows] != static[before]
        moved = ~static[rows] & (parent[rows] != parent[before])
        wrong = np.flatnonzero(mixed | moved)
        if len(wrong):
            k = wrong[np.argmin(rows[wrong])]  # the first in the order they came
            row, prev = rows[k], before[k]
            name = names[child[row]]
            if mixed[k]:
                raise FormatError(Problem(f"frame {name!r}: expected it on one of /tf and /tf_static, got it "
                                          "on both (latest_only=True, frametree import --latest, keeps its last "
                                          "transform)", file=source))
            raise FormatError(Problem(
                f"frame {name!r}: expected one parent over its samples, got {names[parent[prev]]!r} and then "
                f"{names[parent[row]]!r} at stamp {int(columns.stamp_ns[row])} ns (a moving frame keeps one "
                "parent; latest_only=True, frametree import --latest, keeps its last transform)", file=source))
    dq = np.tile(_IDENTITY.dual_quaternion, (len(names), 1))  # roots at identity, each child its last
    parents: list[str | None] = [None] * len(names)
    if len(last):
        dq[child[last]] = columns.transforms.dual_quaternion.reshape(-1, 8)[last]
        for kid, row in zip(child[last].tolist(), last.tolist()):
            parents[kid] = names[parent[row]]
    try:
        tree = FrameTree.from_frames(names, parents, Transform.from_dual_quaternion(dq) if names else None)
    except CycleError as exc:
        raise FormatError(Problem(f"the last parent of each frame makes a cycle: {exc}", file=source)) from None
    if latest_only:
        return tree
    stamps_ns = columns.stamp_ns
    for a, b in zip(first.tolist(), stop.tolist()):
        rows = order[a:b]
        if static[rows[0]] or b - a < 2 or np.all(stamps_ns[rows] == stamps_ns[rows[0]]):
            continue  # static, or at one stamp: its last value
        name = names[child[rows[0]]]
        tree.make_dynamic(name, interpolation=(interpolation or {}).get(name, "linear"))
        tree.set_transform(name, columns.transforms[rows], stamp=[seconds(v) for v in stamps_ns[rows].tolist()])
    return tree


def seconds(stamp_ns: int) -> float:
    """The float nearest ``stamp_ns`` nanoseconds in seconds (one correct rounding)."""
    return stamp_ns / NS  # Python's int / int is correctly rounded, whatever the size


def nanoseconds(stamp: float) -> int:
    """The whole number of nanoseconds nearest ``stamp`` seconds, from the float's exact value.

    ``seconds(nanoseconds(t)) == t`` for every stamp ``t`` that is the float nearest a whole
    number of nanoseconds (any stamp read from ROS, any decimal with 9 places or fewer) and
    for every stamp from 2**23 s (97 days) on, where floats are more than 1 ns apart.
    """
    p, q = stamp.as_integer_ratio()  # exact: q is a power of two
    n, r = divmod(p * NS, q)
    return n + (2 * r > q or (2 * r == q and n % 2 == 1))  # ties to even


def _message(edge: Edge, stamp_ns: int, ros: int, metres: float) -> dict[str, Any]:
    sec_key, ns_key = _STAMP_KEYS[ros]
    sec, ns = divmod(stamp_ns, NS)
    header: dict[str, Any] = {"stamp": {sec_key: sec, ns_key: ns}, "frame_id": edge.parent}
    if ros == 1:
        header = {"seq": 0, **header}
    x, y, z = scale_lengths(np.array(edge.translation), metres).tolist()
    qx, qy, qz, qw = edge.rotation_xyzw
    return {"header": header, "child_frame_id": edge.child,
            "transform": {"translation": {"x": x, "y": y, "z": z},
                          "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}


def dumps_tf_json(tree: FrameTree, *, stamp_ns: int = 0, ros: int = 2) -> str:
    """Every edge of ``tree`` as one ``tf2_msgs/TFMessage`` in JSON.

    A static edge is written once, stamped ``stamp_ns``; a moving frame's edge once per
    sample, at the sample's own stamp (seconds, split exactly into the nearest whole
    nanoseconds: ``nanoseconds``), so ``load_tf_json`` gives the moving frame back, every
    stamp the same float (see ``nanoseconds`` for which stamps that covers) (one with a single sample comes back
    static, as any frame sent at one stamp does). ``ros=2`` writes ``sec``/``nanosec``
    stamps, ``ros=1`` ROS 1's ``seq`` and ``secs``/``nsecs``. Translations are written in
    metres (ROS's unit, REP 103), converted from the tree's length unit (one of
    ``LENGTH_UNITS``; another is refused, naming it). Frame metadata has no place in the
    message and is not written.

    Raises
    ------
    FrameTreeError
        A length unit that does not convert to metres, a bad ``ros`` or ``stamp_ns``, or a moving frame with a sample before time 0 or
        after the last second the stamp holds (``2**31 - 1`` for ROS 2, ``2**32 - 1``
        for ROS 1), which a ROS stamp cannot hold.
    """
    return _text(tf_messages(tree, stamp_ns, ros))


def tf_messages(tree: FrameTree, stamp_ns: int, ros: int) -> list[dict[str, Any]]:
    """The ``TransformStamped`` messages of ``dumps_tf_json``, in order (checked as it says)."""
    if ros not in _STAMP_KEYS:
        raise FrameTreeError(f"ros: expected 1 or 2, got {ros!r}")
    latest = (_SECONDS[ros][1] + 1) * NS - 1  # the last stamp the message's seconds hold
    if not isinstance(stamp_ns, int) or isinstance(stamp_ns, bool) or not 0 <= stamp_ns <= latest:
        raise FrameTreeError(f"stamp_ns: expected a whole number of nanoseconds from 0 to {latest} (ROS {ros}'s "
                             f"stamps), got {stamp_ns!r}")
    metres = metres_per_unit(tree, "ROS")
    transforms = []
    for edge in edges_of(tree):
        if not tree.is_dynamic(edge.child):
            transforms.append(_message(edge, stamp_ns, ros, metres))
            continue
        stamps, samples = pose_samples(tree, edge.child)
        if stamps.size and stamps[0] < 0:
            raise FrameTreeError(f"frame {edge.child!r}: a ROS stamp is a time >= 0, got a sample at "
                                 f"t={float(stamps[0])!r} s")
        stamps_ns = [nanoseconds(stamp) for stamp in stamps.tolist()]
        if stamps_ns and stamps_ns[-1] > latest:
            raise FrameTreeError(f"frame {edge.child!r}: a ROS {ros} stamp is a time up to {_SECONDS[ros][1]}"
                                 f".999999999 s, got a sample at t={float(stamps[-1])!r} s")
        for edge_at, stamp in zip(edges_of_samples(edge.parent, edge.child, samples), stamps_ns):
            transforms.append(_message(edge_at, stamp, ros, metres))
    return transforms


def _text(transforms: list[dict[str, Any]]) -> str:
    return json.dumps({"transforms": transforms}, indent=2) + "\n"


def save_tf_json(tree: FrameTree, path: str | os.PathLike[str], *, stamp_ns: int = 0, ros: int = 2) -> int:
    """Write ``dumps_tf_json(tree, ...)`` to ``path`` atomically; return how many messages it holds
    (a moving frame's edge is one per sample)."""
    transforms = tf_messages(tree, stamp_ns, ros)
    atomic_write(path, _text(transforms).encode("utf-8"))
    return len(transforms)


# --------------------------------------------------------------------------- tf2 listing
_FRAME_LINE = re.compile(r"(?P<name>\S.*?):\s*$")
_FIELD_LINE = re.compile(r"  (?P<key>[a-z_]+): (?P<value>.*?)\s*$")
_TEXT_FIELDS = ("parent", "broadcaster")
_NUMBER_FIELDS = ("rate", "most_recent_transform", "oldest_transform", "transform_delay", "buffer_length")


def load_tf_frames(path: str | os.PathLike[str], *, prefix: str = "") -> FrameTree:
    """The frame hierarchy of tf2's ``allFramesAsYAML`` listing (``Buffer.all_frames_as_yaml()``).

    The listing names each frame's parent and, about its transforms, only
    ``broadcaster``, ``rate``, ``most_recent_transform``, ``oldest_transform``,
    ``buffer_length`` (and ``transform_delay``); it holds **no poses**. So every edge of
    the tree is the identity, and each frame's metadata holds those fields under
    ``tf2``, with ``pose: unknown``. A frame only named as a parent is a root.

    Raises
    ------
    FormatError
        A line that is not part of such a listing, named by its line number.
    """
    file = os.fspath(path)
    try:
        text = read_bytes(file).decode("utf-8-sig")
    except UnicodeDecodeError:
        raise FormatError(Problem("expected UTF-8 text, got bytes that are not", file=file)) from None
    problems: list[Problem] = []
    frames: dict[str, dict[str, Any]] = {}
    current: dict[str, Any] | None = None
    for number, line in enumerate(text.splitlines(), 1):
        field = _FIELD_LINE.match(line)
        frame = _FRAME_LINE.match(line)
        if not line.strip() or (line.strip() == "[]" and not frames):  # tf2 prints [] for no frames
            continue
        if field and current is not None:
            key, value = field["key"], field["value"]
            if key in _TEXT_FIELDS and len(value) >= 2 and value[0] == value[-1] == "'":
                current[key] = value[1:-1]
            elif key in _NUMBER_FIELDS:
                try:
                    current[key] = float(value)
                except ValueError:
                    problems.append(Problem(f"{key}: expected a number, got {value!r}", file=file, line=number))
            else:
                problems.append(Problem(f"expected one of {', '.join(_TEXT_FIELDS + _NUMBER_FIELDS)} "
                                        f"('parent' and 'broadcaster' quoted), got {line.strip()!r}",
                                        file=file, line=number))
        elif frame and not line.startswith(" "):
            name = frame["name"].removeprefix("/")
            if name in frames:
                problems.append(Problem(f"frame {name!r} listed twice", file=file, line=number))
            current = frames.setdefault(name, {"line": number})
        else:
            problems.append(Problem(f"expected 'FRAME:' or an indented '  key: value', got {line!r}",
                                    file=file, line=number))
    for name, fields in frames.items():
        if "parent" not in fields:
            problems.append(Problem(f"frame {name!r}: expected a parent line", file=file, line=fields["line"]))
    if problems:
        raise FormatError(problems, file=file)
    c = Checker(file)
    samples = []
    for name, fields in frames.items():
        line = fields.pop("line")
        parent = frame_id(fields.pop("parent"), f"line {line}: parent", c)
        if parent is not None:
            samples.append(TfSample(0, parent, name, _IDENTITY))
        fields.update(pose="unknown")
        frames[name] = {"tf2": fields}
    c.raise_if_any()
    tree = tree_from_tf(samples, source=file)
    for name, metadata in frames.items():
        tree.set_metadata(name, metadata)
    return with_prefix(lambda: tree, prefix)
