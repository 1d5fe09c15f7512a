"""The canonical form: how frametree writes a frame it has to write.

A frame that was edited (or added, or a whole tree built in code) is written as::

    name:
      parent: container                      # omitted for a root
      translation: [0.0, 0.0, 100.0]         # always, for a frame with a parent
      rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]} # always, for a frame with a parent
      geometry: {box: [0.1, 0.1, 0.1]}       # only when there is some (``_geometry``)
      metadata:                              # only when there is some, block style
        mesh: prop.obj

and a root without metadata as ``name: {}``. A joint frame's pose is its joint's origin, and its
joint follows on one line, angles in the file's unit::

      elbow:
        parent: upper_arm
        translation: [0.0, 0.0, 0.4]
        rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}
        joint: {type: revolute, axis: [0.0, 1.0, 0.0], position: 30.0, limits: [-90.0, 90.0], name: j2}

An edge with a covariance has it after the pose and the joint, ``covariance: {diagonal: [...]}``
when the matrix is diagonal, else its six rows one a line (``- [0.01, 0.0, ...]``); a keyframe
whose sample has one ends with it, on its line (``covariance: [[...], ...]`` when not diagonal).

 A moving frame is written with its
keyframes, one a line, in place of ``translation`` and ``rotation``::

    turntable:
      parent: scene
      interpolation: sclerp
      keyframes:
        - {t: 0.0, translation: [0.0, 0.0, 0.0], rotation: {wxyz: [1.0, 0.0, 0.0, 0.0]}}

 Numbers are written with ``repr`` (the
shortest text that reads back as the same float). The quaternion is the stored one,
sign included, so it reads back exactly. The translation is ``t = 2 d r*``, worked out
from the stored dual quaternion, and carries rounding noise of about 1e-16 (0.1 can come
out as 0.09999999999999998). So each component is rounded to 15 significant digits of
the largest one, when that moves it by at most 1e-13 (well inside the 1e-12 that load ->
save -> load promises); otherwise it is written unrounded.

Names are written plain when YAML 1.2 reads them back as the same string (letters,
digits, ``_ . - /``, starting with a letter or ``_``, and not a word such as ``true``
or ``null``), double-quoted otherwise.
"""

from __future__ import annotations

import io
import json
import math
import re
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.representer import SafeRepresenter

from .._transform import Transform
from .._geometry import Geometry, Inertial
from .._graph import FrameTree, Joint
from ._geometry import geometry_lines
from ._models import SCENE_VERSION

__all__ = ["flow", "format_float", "format_name", "keyframes_of", "pose_flow", "render_frame", "render_scene", "render_tree_frame",
           "translation_text"]

#: A moving frame's keyframes: (interpolation, stamps (N,), samples (a stack of N)); a moving
#: joint's: (interpolation, stamps (N,), positions (N,) in radians or length units)
Keyframes = tuple[str, np.ndarray, Any]

_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_./\-]*")
_RESERVED = {"true", "false", "null", "yes", "no", "on", "off", "y", "n", "nan", "inf", "infinity"}
_BREAKS = ("\x85", "\u2028", "\u2029")  # line breaks to YAML 1.1 (libyaml), not to 1.2
_IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])


def format_float(value: float) -> str:
    """``repr`` of a finite float, with ``-0.0`` written ``0.0``."""
    v = float(value) + 0.0
    return repr(v)


def format_name(name: str) -> str:
    """A frame name (or other string) as a YAML 1.2 scalar that reads back as ``name``."""
    if _PLAIN.fullmatch(name) and name.lower() not in _RESERVED:
        return name
    # Double-quoted, keeping printable non-ASCII as written; characters some YAML readers
    # take for line breaks are escaped.
    quoted = json.dumps(name, ensure_ascii=False)
    for char in _BREAKS:
        quoted = quoted.replace(char, f"\\u{ord(char):04x}")
    return quoted


def translation_text(t: np.ndarray) -> str:
    """``[x, y, z]``, each rounded to 15 significant digits of the largest component when
    that moves it by at most 1e-13 (so rounding noise goes, information does not)."""
    scale = float(np.max(np.abs(t)))
    if scale > 0:
        decimals = 14 - math.floor(math.log10(scale))
        rounded = np.round(t, decimals)
        t = np.where(np.abs(rounded - t) <= 1e-13, rounded, t)
    return "[" + ", ".join(format_float(v) for v in t) + "]"


class _Representer(SafeRepresenter):
    """ruamel's safe representer, but strings holding a character YAML 1.1 readers (libyaml)
    take for a line break are double-quoted, where they are escaped, not written raw."""

    def represent_str(self, data: str) -> Any:
        if any(c in data for c in _BREAKS):
            return self.represent_scalar("tag:yaml.org,2002:str", data, style='"')
        return super().represent_str(data)


_Representer.add_representer(str, _Representer.represent_str)


def _metadata_lines(metadata: Mapping[Any, Any], indent: str) -> list[str]:
    yaml = YAML(typ="safe", pure=True)
    yaml.Representer = _Representer
    yaml.default_flow_style = False
    yaml.width = 1 << 16
    yaml.allow_unicode = True
    yaml.sort_base_mapping_type_on_output = False  # keep the user's key order
    yaml.indent(mapping=2, sequence=4, offset=2)
    yaml.representer.ignore_aliases = lambda data: True  # spell shared values out: no anchors to clash
    buf = io.StringIO()
    yaml.dump(dict(metadata), buf)  # plain data: the tree holds only what ``_metadata`` allows
    return [indent + line if line else line for line in buf.getvalue().rstrip("\n").split("\n")]


def _pose_text(transform: Transform) -> tuple[str, str]:
    dq = transform.dual_quaternion
    return translation_text(transform.translation), f"{{wxyz: [{', '.join(format_float(v) for v in dq[:4])}]}}"


def _unit_per_radian(joint: Joint, angle_unit: str) -> float:
    """What one of ``joint``'s positions (radians or lengths) is worth in the file's units."""
    return 180 / math.pi if angle_unit == "deg" and joint.type in ("revolute", "continuous") else 1.0


def _joint_text(joint: Joint, angle_unit: str, moving: bool = False) -> str:
    """``{type: ..., axis: [...], position: ...}``, angles in ``angle_unit`` (no position when ``moving``)."""
    scale = _unit_per_radian(joint, angle_unit)
    parts = [f"type: {joint.type}", f"axis: [{', '.join(format_float(v) for v in joint.axis)}]"]
    if joint.type != "fixed" and joint.mimic is None and not moving:
        parts.append(f"position: {format_float(joint.position * scale)}")
    if joint.limits is not None:
        parts.append(f"limits: [{format_float(joint.limits[0] * scale)}, {format_float(joint.limits[1] * scale)}]")
    if joint.name is not None:
        parts.append(f"name: {format_name(joint.name)}")
    if joint.mimic is not None:
        m = joint.mimic
        parts.append(f"mimic: {{joint: {format_name(m.joint)}, multiplier: {format_float(m.multiplier)}, "
                     f"offset: {format_float(m.offset * scale)}}}")
    return "{" + ", ".join(parts) + "}"


def render_frame(name: str, parent: str | None, transform: Transform, metadata: Mapping[Any, Any] | None,
                 *, indent: int = 2, step: int = 2, newline: str = "\n", keyframes: Keyframes | None = None,
                 joint: Joint | None = None, angle_unit: str = "deg",
                 include: Mapping[str, Any] | None = None, geometry: Sequence[Geometry] = (),
                 inertial: Inertial | None = None, covariance: np.ndarray | None = None,
                 sample_covariances: Mapping[float, np.ndarray] | None = None) -> str:
    """One frame in the canonical form, every line ending in ``newline``.

    With ``include`` (``{file, prefix, joints}``) the frame's ``include:`` is written too, and
    with ``geometry`` and ``inertial`` its ``geometry:`` and ``inertial:`` (``_geometry``).

    With ``covariance`` (6x6) the edge's covariance is written after the pose and the joint:
    ``{diagonal: [...]}`` when it is diagonal, else its six rows, one a line. With
    ``sample_covariances`` (by stamp) a keyframe whose sample has one ends with it, on its line.

    With ``keyframes`` the frame is a moving one, written with them instead of ``transform``.
    With ``joint``, ``transform`` is the joint's origin and the joint is written after it;
    with both, the keyframes are the joint's positions (``{t: 0.0, position: 90.0}``).
    """
    pad = " " * indent
    inner = " " * (indent + step)
    key = format_name(name) + ":"
    lines: list[str] = []
    if parent is not None:
        lines.append(f"{inner}parent: {format_name(parent)}")
    if parent is not None and (keyframes is None or joint is not None):
        translation, rotation = _pose_text(transform)
        lines.append(f"{inner}translation: {translation}")
        lines.append(f"{inner}rotation: {rotation}")
    if keyframes is not None:
        interpolation, stamps, samples = keyframes
        lines.append(f"{inner}interpolation: {interpolation}")
        lines.append(f"{inner}keyframes:" + ("" if len(stamps) else " []"))
        for t, sample in zip(stamps, samples):
            if joint is not None:
                lines.append(f"{inner}{' ' * step}- {{t: {format_float(t)}, "
                             f"position: {format_float(sample * _unit_per_radian(joint, angle_unit))}}}")
                continue
            translation, rotation = _pose_text(sample)
            cov = (sample_covariances or {}).get(float(t))
            lines.append(f"{inner}{' ' * step}- {{t: {format_float(t)}, translation: {translation}, "
                         f"rotation: {rotation}" + ("" if cov is None else f", covariance: {_covariance_flow(cov)}")
                         + "}")
    if joint is not None:
        lines.append(f"{inner}joint: {_joint_text(joint, angle_unit, keyframes is not None)}")
    if covariance is not None:
        lines.extend(_covariance_lines(covariance, inner, " " * step))
    if include is not None:
        lines.append(f"{inner}include: {_include_text(include)}")
    if geometry or inertial is not None:
        lines += geometry_lines(geometry, inertial, inner, " " * step, format_float, format_name, _pose_text)
    if metadata:
        lines.append(f"{inner}metadata:")
        lines.extend(_metadata_lines(metadata, inner + " " * step))
    if not lines:
        return f"{pad}{key} {{}}{newline}"
    return newline.join([pad + key, *lines]) + newline


def _numbers(values: np.ndarray) -> str:
    return "[" + ", ".join(format_float(v) for v in values) + "]"


def _diagonal(cov: np.ndarray) -> bool:
    return not np.any(cov - np.diag(np.diag(cov)))


def _covariance_lines(cov: np.ndarray, inner: str, step: str) -> list[str]:
    """``covariance: {diagonal: [...]}`` for a diagonal matrix, else ``covariance:`` and its rows."""
    if _diagonal(cov):
        return [f"{inner}covariance: {_covariance_flow(cov)}"]
    return [f"{inner}covariance:", *(f"{inner}{step}- {_numbers(row)}" for row in cov)]


def _covariance_flow(cov: np.ndarray) -> str:
    """A covariance on one line: ``{diagonal: [...]}`` for a diagonal matrix, else ``[[...], ...]``."""
    if _diagonal(cov):
        return f"{{diagonal: {_numbers(np.diag(cov))}}}"
    return "[" + ", ".join(_numbers(row) for row in cov) + "]"


def _include_text(include: Mapping[str, Any]) -> str:
    parts = [f"file: {format_name(include['file'])}"]
    if include.get("prefix"):
        parts.append(f"prefix: {format_name(include['prefix'])}")
    if include.get("joints"):
        parts.append("joints: {" + ", ".join(f"{format_name(k)}: {format_float(v)}"
                                             for k, v in include["joints"].items()) + "}")
    if include.get("poses"):  # each already flow text (``pose_flow`` or ``flow``)
        parts.append("poses: {" + ", ".join(f"{format_name(k)}: {v}" for k, v in include["poses"].items()) + "}")
    return "{" + ", ".join(parts) + "}"


def pose_flow(transform: Transform) -> str:
    """``{translation: [...], rotation: {wxyz: [...]}}``: a pose in the canonical form, on one line."""
    translation, rotation = _pose_text(transform)
    return f"{{translation: {translation}, rotation: {rotation}}}"


def flow(value: Any) -> str:
    """``value`` (mappings, lists, numbers and names, as a validated model dumps them) as flow YAML."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{format_name(str(k))}: {flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(flow(v) for v in value) + "]"
    if isinstance(value, bool) or value is None:
        return {True: "true", False: "false", None: "null"}[value]
    if isinstance(value, (int, float)):
        return format_float(float(value)) if isinstance(value, float) else str(value)
    return format_name(str(value))


def keyframes_of(tree: FrameTree, name: str) -> Keyframes | None:
    """``name``'s keyframes as the tree holds them, ``None`` for a static frame (and for a joint
    that mimics another: it moves with its leader, so the file holds no keyframes of its own)."""
    if not tree.is_dynamic(name):
        return None
    joint = tree.joint(name)
    if joint is not None:
        return None if joint.mimic is not None else (tree.interpolation(name), *tree.joint_samples(name))
    return (tree.interpolation(name), *tree.samples(name))


def render_tree_frame(tree: FrameTree, name: str, **layout: Any) -> str:
    """Frame ``name`` of ``tree`` in the canonical form (``layout``: ``render_frame``'s keywords)."""
    return render_frame(name, tree.parent(name), tree.joint_origin(name), tree.metadata(name),
                        keyframes=keyframes_of(tree, name), joint=tree.joint(name), geometry=tree.geometry(name),
                        inertial=tree.inertial(name), covariance=tree.covariance(name),
                        sample_covariances=tree.sample_covariances(name), **layout)


def render_scene(tree: FrameTree, *, angle_unit: str = "deg", newline: str = "\n",
                 includes: Mapping[str, Mapping[str, Any]] | None = None, skip: Collection[str] = ()) -> str:
    """A whole scene file for ``tree`` in the canonical form.

    ``includes``: the ``include:`` of each including frame; ``skip``: the frames they bring
    (which their files hold, not this one).
    """
    head = [f"frametree: {SCENE_VERSION}",
            f"units: {{angle: {angle_unit}, length: {format_name(tree.length_unit)}}}"]
    names = [n for n in tree if n not in skip] if skip else list(tree)
    if not names:
        return newline.join([*head, "frames: {}"]) + newline
    includes = includes or {}
    body = "".join(render_tree_frame(tree, n, newline=newline, angle_unit=angle_unit, include=includes.get(n))
                   for n in names)
    return newline.join([*head, "frames:"]) + newline + body
