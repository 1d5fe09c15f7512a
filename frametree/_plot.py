"""``plot_frames``: a 3-D picture of a frame tree with matplotlib (the ``plot`` extra).

Each frame is an axis triad (x red, y green, z blue) at its origin, labelled with its
name; a thin grey line joins each frame to its parent. The axes have equal scales, so a
unit cube looks like a cube, and the triad length follows the scene's extent. Triads and
links are three line collections and one more, whatever the number of frames, so a
10 000-frame scene draws in seconds; labels are thinned to one per region of space. Each
drawn frame's visual boxes, cylinders, spheres and meshes (``tree.geometry``) are drawn too, in
their colours (grey without one), shaded by a light from above: one polygon collection for all.
Mesh files are read by trimesh (the ``meshes`` extra; without it they are left out with one
warning), each once, a large one decimated (``_mesh_files``). A trail is the path of each
moving frame's origin over a span of time: one line collection for all.

matplotlib is imported here, so ``import frametree`` stays light; ``frametree.plot_frames``
loads this module on first use.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ._errors import FrameTreeError, MissingExtraError
from ._geometry import Geometry, GeometryWarning
from ._graph import FrameTree
from ._mesh_files import MeshFiles
from ._tessellate import triangles
from ._transform import Transform

try:
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
except ModuleNotFoundError as exc:  # the CLI maps this to one line and exit code 6
    raise ModuleNotFoundError(
        f"plotting needs matplotlib, which is not installed ({exc}): pip install 'frametree[plot]'",
        name="matplotlib") from exc

__all__ = ["plot_frames", "AXIS_COLORS", "MAX_LABELS", "TRAIL_COLOR", "TRAIL_POINTS"]

#: Colours of the x, y and z axes of every triad (the de-facto RGB convention).
AXIS_COLORS = ("#d62728", "#2ca02c", "#1f5fd6")
#: Labels drawn at most; beyond that, one label per region of space.
MAX_LABELS = 60
_LINK_COLOR = "#7f7f7f"
#: Colour of every trail.
TRAIL_COLOR = "#9467bd"
#: Times a trail is drawn at, at most: evenly spread, with the data's own stamps in the span.
TRAIL_POINTS = 400


def _extent(origins: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and side of the smallest cube holding ``origins`` (side 1 for a single point)."""
    low, high = origins.min(axis=0), origins.max(axis=0)
    side = float((high - low).max())
    return (low + high) / 2, side if side > 0 else 1.0


def _label_groups(names: list[str], origins: np.ndarray, side: float, max_labels: int) -> list[tuple[str, int]]:
    """The labels to draw, as ``(text, index of the frame it sits at)``.

    Frames sharing an origin share one label ("a, b"). When there are more than
    ``max_labels`` places, space is cut into cells and only the first frame (in tree
    order, so roots and frames near the top come first) of each cell gets a label, with
    cells made coarser until at most ``max_labels`` remain.
    """
    places: dict[tuple[int, ...], list[int]] = {}
    for i, key in enumerate(map(tuple, np.round(origins / (side * 1e-6)).astype(np.int64))):
        places.setdefault(key, []).append(i)
    groups = list(places.values())
    if len(groups) > max_labels:
        firsts = np.array([g[0] for g in groups])
        cells = 2 * int(np.ceil(max_labels ** (1 / 3)))
        low = origins.min(axis=0)
        while True:
            cell = np.floor((origins[firsts] - low) / side * cells).astype(np.int64)
            _, keep = np.unique(cell, axis=0, return_index=True)
            if len(keep) <= max_labels or cells <= 1:
                break
            cells -= 1
        groups = [groups[k] for k in sorted(keep)[:max_labels]]
    return [(", ".join(names[i] for i in g), g[0]) for g in groups]


def plot_frames(tree: FrameTree, *, relative_to: str | None = None, frames: Iterable[str] | None = None,
                axis_length: float | None = None, max_labels: int = MAX_LABELS, ax: Any = None,
                title: str | None = None, at: float | None = None, geometry: bool = True,
                mesh_dir: str | os.PathLike[str] | None = None, package_dirs: Sequence[str | os.PathLike[str]] = (),
                trail: tuple[float, float] | None = None) -> Figure:
    """Draw the frames of ``tree`` as axis triads in 3-D.

    Parameters
    ----------
    tree : FrameTree
        The frames to draw, moving frames at time ``at``.
    relative_to : str, optional
        The frame whose axes are the plot's axes; by default the root of the first of
        ``frames``, or the first root.
    frames : iterable of str, optional
        The frames to draw; by default every frame that hangs from the same root as
        ``relative_to``. A link is drawn to a frame's parent when both are drawn.
    axis_length : float, optional
        Length of each triad's axes in the scene's length unit; by default 8 % of the
        side of the cube holding every drawn origin, or 60 % of the median distance
        from a frame to its parent when that is shorter.
    max_labels : int
        Names drawn at most (frames at one origin share a label); 0 draws none.
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        Axes to draw into; by default a new figure with one 3-D axes.
    title : str, optional
        The axes' title; by default "N frames in REF", with "at t=T s" when a drawn
        frame moves.
    at : float, optional
        The time, in seconds, at which moving frames are drawn; by default the latest
        time every moving frame on the drawn paths has data for (tf2's latest common
        time, as ``FrameTree.poses``), which the default title then names.
    geometry : bool
        Draw the drawn frames' visual boxes, cylinders, spheres and meshes (default);
        collision shapes are not drawn. A mesh needs trimesh (``pip install
        'frametree[meshes]'``): without it, meshes are left out with one
        ``GeometryWarning``, as is each mesh whose file is not found or does not read.
    mesh_dir : path-like, optional
        The folder that mesh paths written relative are relative to: the scene file's
        (``load_urdf`` keeps absolute paths); by default the working folder.
    package_dirs : sequence of path-like
        Folders to find ``package://`` meshes in, as ``load_urdf``'s.
    trail : (float, float), optional
        A span of time ``(start, end)`` in seconds: each drawn frame whose origin moves in
        ``relative_to`` during it gets a line along its origin's path, through the data's
        own stamps inside the span and times spread evenly between (``TRAIL_POINTS`` in all
        at most).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (``fig.savefig("scene.png")`` writes it).

    Raises
    ------
    FrameTreeError
        The tree is empty, or ``trail`` is not two finite times, the first the earlier.
    UnknownFrameError
        ``relative_to`` or a name in ``frames`` is not in the tree.
    NoPathError
        A frame in ``frames`` hangs from another root than ``relative_to``.
    ExtrapolationError
        A moving frame on a drawn path has no data at ``at``, or during ``trail``.
    """
    roots = tree.roots()
    names = None if frames is None else list(dict.fromkeys(frames))
    if relative_to is None:
        if not roots:
            raise FrameTreeError("plot_frames: expected a tree with at least one frame, got an empty tree")
        relative_to = _root(tree, names[0]) if names else roots[0]
    if names is None:
        names = list(tree) if len(roots) == 1 else _same_tree(tree, relative_to)
    when = ""
    if at is not None:
        when = f" at t={float(at):g} s"
    elif any(tree.is_dynamic(n) for n in tree):
        times = [t for n in names if (t := tree.latest_time(n, relative_to=relative_to)) is not None]
        if times:
            at = min(times)
            when = f" at t={at:g} s (latest common time)"
    poses = tree.poses(names, relative_to=relative_to, at=at)
    origins = np.asarray(poses.translation, dtype=float).reshape(-1, 3)
    axes = np.asarray(poses.as_rotation_matrix(), dtype=float).reshape(-1, 3, 3)
    solids = _solids(tree, names, poses, MeshFiles(mesh_dir, package_dirs)) if geometry else None
    trails = _trails(tree, names, relative_to, trail) if trail is not None else []
    shown = [origins, *([] if solids is None else [solids[0].reshape(-1, 3)]), *trails]
    center, side = _extent(np.concatenate(shown)) if len(names) else (np.zeros(3), 1.0)
    where = {name: i for i, name in enumerate(names)}
    pairs = np.array([(where[p], i) for i, n in enumerate(names) if (p := tree.parent(n)) is not None and p in where],
                     dtype=np.int64).reshape(-1, 2)  # (parent, child) rows
    length = float(axis_length) if axis_length is not None else _axis_length(origins, pairs, side)

    if ax is None:
        fig = Figure(figsize=(7.5, 6.5), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.figure
    for k, color in enumerate(AXIS_COLORS):
        tips = origins + length * axes[:, :, k]  # column k of R: the frame's axis k in REF
        ax.add_collection3d(Line3DCollection(np.stack([origins, tips], axis=1), colors=color,
                                             linewidths=1.8, label=f"_triad_{'xyz'[k]}", zorder=2))
    if solids is not None:
        ax.add_collection3d(Poly3DCollection(solids[0], facecolors=solids[1], edgecolors=solids[1], linewidths=0.3,
                                             label="_geometry", zorder=0))
    if len(pairs):
        ax.add_collection3d(Line3DCollection(np.stack([origins[pairs[:, 0]], origins[pairs[:, 1]]], axis=1),
                                             colors=_LINK_COLOR, linewidths=0.8, linestyles="--",
                                             label="_links", zorder=1))
    if trails:
        ax.add_collection3d(Line3DCollection(trails, colors=TRAIL_COLOR, linewidths=1.5, label="_trails", zorder=1))
    half = 0.55 * side + length
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-58)
    unit = tree.length_unit
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.set_zlabel(f"z ({unit})")
    ax.set_title(title if title is not None else f"{len(names)} frames in {relative_to}{when}")
    handles = [Line2D([], [], color=c, lw=1.8, label=f"{a} axis") for a, c in zip("xyz", AXIS_COLORS)]
    handles.append(Line2D([], [], color=_LINK_COLOR, lw=0.8, ls="--", label="parent - child"))
    if trails and trail is not None:
        handles.append(Line2D([], [], color=TRAIL_COLOR, lw=1.5, label=f"trail t={trail[0]:g} to {trail[1]:g} s"))
    ax.legend(handles=handles, loc="upper left", fontsize=8,
              title=f"lengths in {unit}; axes {length:.3g} {unit}", title_fontsize=8)
    if max_labels > 0 and names:
        _draw_labels(ax, _label_groups(names, origins, side, max_labels), origins, 0.15 * length)
    return fig


_GREY = (0.62, 0.62, 0.62, 1.0)
_LIGHT = np.array([0.3, -0.45, 0.84])  # from above, a little in front


def _solids(tree: FrameTree, names: list[str], poses: Transform,
            files: MeshFiles) -> tuple[np.ndarray, np.ndarray] | None:
    """The drawn frames' visual shapes as triangles in the plot's frame (m, 3, 3) and a
    shaded colour each (m, 4), or ``None`` when there are none."""
    where = {name: i for i, name in enumerate(names)}
    faces, colors = [], []
    unread: list[str] = []  # meshes left out for want of trimesh
    for frame in tree.frames_with_geometry():
        if frame not in where:
            continue
        pose = poses if poses.single else poses[where[frame]]
        for g in tree.geometry(frame):
            if g.role != "visual":
                continue
            shape = _shape(g, frame, files, unread)
            if shape is None:
                continue
            corners = pose.apply(shape[0])[shape[1]]
            normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
            lit = np.abs(normal @ _LIGHT) / np.maximum(np.linalg.norm(normal, axis=1), 1e-300)
            rgba = np.array(g.material.rgba if g.material is not None and g.material.rgba is not None else _GREY)
            shade = (0.45 + 0.55 * lit)[:, None]
            colors.append(np.hstack([rgba[:3] * shade, np.full((len(corners), 1), rgba[3])]))
            faces.append(corners)
    if unread:
        warnings.warn(f"plot: {unread[0]}; {len(unread)} mesh{'es' if len(unread) > 1 else ''} not drawn",
                      GeometryWarning, stacklevel=3)
    if not faces:
        return None
    return np.concatenate(faces), np.concatenate(colors)


def _shape(g: Geometry, frame: str, files: MeshFiles, unread: list[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """Shape ``g``'s vertices in its frame and its triangles; ``None`` for a mesh not drawn
    (warned about here, or, for want of trimesh, added to ``unread``)."""
    if g.shape != "mesh":
        points, _, triangle = triangles(g)
        return points, triangle
    path = files.where(g)
    if path is None:
        base = os.path.abspath(files.base if files.base is not None else os.curdir)
        warnings.warn(f"plot: frame {frame!r}: mesh {g.file!r} not found (relative to {base}); not drawn",
                      GeometryWarning, stacklevel=4)
        return None
    try:
        return files.triangles(g, path)
    except MissingExtraError as exc:
        unread.append(str(exc))
    except Exception as exc:  # noqa: BLE001 (whatever trimesh raises for a file it cannot read: the rest is drawn)
        warnings.warn(f"plot: frame {frame!r}: mesh {g.file!r} not drawn: {exc}", GeometryWarning, stacklevel=4)
    return None


def _trails(tree: FrameTree, names: list[str], relative_to: str, span: tuple[float, float]) -> list[np.ndarray]:
    """The path (k, 3) of each of ``names`` whose origin moves in ``relative_to`` during ``span``."""
    try:
        start, end = (float(t) for t in span)
    except (TypeError, ValueError):
        start = end = math.nan
    if not (math.isfinite(start) and math.isfinite(end) and start < end):
        raise FrameTreeError(f"plot_frames: trail: expected (start, end), two finite times in seconds with start "
                             f"before end, got {span!r}")
    moving, edges = [], set()
    for name in names:
        dynamic = {f for f in tree.path(name, relative_to=relative_to) if tree.is_dynamic(f)}
        if dynamic:
            moving.append(name)
            edges |= dynamic
    if not moving:
        return []
    tree.poses(moving, relative_to=relative_to, at=np.array([start, end]))  # no data at an end: the error names it
    stamps = np.concatenate([tree.samples(f)[0] for f in sorted(edges)])
    stamps = np.unique(stamps[(stamps > start) & (stamps < end)])
    if len(stamps) > TRAIL_POINTS // 2:  # as many of the data's own as times between
        stamps = stamps[np.linspace(0, len(stamps) - 1, TRAIL_POINTS // 2).round().astype(np.int64)]
    times = np.unique(np.concatenate([np.linspace(start, end, TRAIL_POINTS - len(stamps)), stamps]))
    paths = tree.poses(moving, relative_to=relative_to, at=times)
    out = [np.asarray(p.translation, dtype=float).reshape(-1, 3) for p in paths]
    return [p for p in out if np.ptp(p, axis=0).max() > 1e-9 * max(1.0, float(np.abs(p).max()))]


def _axis_length(origins: np.ndarray, pairs: np.ndarray, side: float) -> float:
    """8 % of the scene's side, or less where frames sit closer: 60 % of the median link."""
    links = np.linalg.norm(origins[pairs[:, 1]] - origins[pairs[:, 0]], axis=1)
    links = links[links > 1e-9 * side]
    return min(0.08 * side, 0.6 * float(np.median(links))) if len(links) else 0.08 * side


def _draw_labels(ax: Any, labels: list[tuple[str, int]], origins: np.ndarray, offset: float) -> None:
    """Name labels beside their origins, nudged up or down (with a leader line) so they do not overlap.

    The nudge is worked out once, for the default view, in screen space; labels and
    leaders are 3-D artists, so they stay attached when the view is turned.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.transforms import Bbox
    from mpl_toolkits.mplot3d import proj3d

    ax.computed_zorder = False  # names over the triads, not sorted in among them by depth
    box = {"boxstyle": "square,pad=0.1", "facecolor": "white", "edgecolor": "none", "alpha": 0.7}
    texts = [ax.text(*(origins[i] + offset), text, fontsize=7.5, color="#222222", gid="frame-label",
                     zorder=10, bbox=box) for text, i in labels]
    fig = ax.figure
    if not hasattr(fig.canvas, "get_renderer"):
        FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()

    def screen(point: np.ndarray) -> np.ndarray:
        x, y, _ = proj3d.proj_transform(*point, ax.get_proj())
        return ax.transData.transform((x, y))

    placed: list[Any] = []
    leaders = []
    for text, (_, i) in zip(texts, labels):
        anchor = origins[i] + offset
        size = text.get_window_extent(renderer)  # (its size; Text3D's own position is not on screen)
        box = Bbox.from_bounds(*screen(anchor), size.width, size.height).padded(1.5)
        step = box.height * 1.15
        per_unit = abs(screen(anchor + [0, 0, 1])[1] - screen(anchor)[1]) or 1.0
        for k in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6):
            moved = box.translated(0, k * step)
            if not any(moved.overlaps(other) for other in placed):
                break
        placed.append(moved)
        if k:
            anchor = anchor + [0, 0, k * step / per_unit]
            text.set_position_3d(anchor)
            leaders.append((origins[i], anchor))
    if leaders:
        ax.add_collection3d(Line3DCollection(np.array(leaders), colors="#b0b0b0", linewidths=0.5,
                                             label="_leaders", zorder=1))


def _root(tree: FrameTree, name: str) -> str:
    while (parent := tree.parent(name)) is not None:
        name = parent
    return name


def _same_tree(tree: FrameTree, name: str) -> list[str]:
    """Every frame hanging from the same root as ``name``, in tree order."""
    root = _root(tree, name)
    seen, todo = {root}, [root]
    while todo:
        for child in tree.children(todo.pop()):
            seen.add(child)
            todo.append(child)
    return [n for n in tree if n in seen]
