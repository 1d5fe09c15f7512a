"""Importing a ROS bag: ``load_rosbag`` of a bag of ``/tf`` transforms against ``rosbags``
alone reading and deserializing the same messages (what any reader of the bag pays).

The bag is written once (rosbags' own writer, ROS 2 sqlite3 storage): ``sizes.large * 10``
transforms (10⁶ in the full run) in messages of ten, a chain of ten moving frames at
100 Hz. The two sides take turns (rosbags, frametree, rosbags, ...), each a whole read of
the file, so both see the same page cache and the same load; the row keeps the best of
each and the ratio of the best.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import frametree

from .report import Row, compare, skipped
from .sizes import Sizes
from .timing import Timing

__all__ = ["rows", "BAG_GOAL"]

BAG_GOAL = 2.0  # times rosbags' own read and deserialization
PER_MESSAGE = 10


def write_bag(path: Path, transforms: int) -> None:
    """A ROS 2 bag of ``transforms`` /tf transforms, ``PER_MESSAGE`` a message."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    tf_type = "tf2_msgs/msg/TFMessage"
    rng = np.random.default_rng(26)
    quaternions = rng.normal(size=(transforms, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    with Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection("/tf", tf_type, typestore=store)
        for m in range(transforms // PER_MESSAGE):
            ns = 1_700_000_000_000_000_000 + m * 10_000_000
            stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
            items = []
            for j in range(PER_MESSAGE):
                w, x, y, z = quaternions[m * PER_MESSAGE + j]
                items.append(T["geometry_msgs/msg/TransformStamped"](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="base" if j == 0 else f"link{j - 1}"),
                    child_frame_id=f"link{j}",
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=T["geometry_msgs/msg/Vector3"](x=float(j), y=0.1, z=0.2),
                        rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))))
            writer.write(conn, ns, store.serialize_cdr(T[tf_type](transforms=items), tf_type))


def rosbags_alone(path: Path) -> int:
    """Read and deserialize every /tf message with rosbags; the transforms seen."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    count = 0
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        connections = [c for c in reader.connections if c.topic == "/tf"]
        for conn, _, raw in reader.messages(connections=connections):
            count += len(reader.deserialize(raw, conn.msgtype).transforms)
    return count


def rows(sizes: Sizes) -> list[Row]:
    """The bag-import row."""
    what = "import a ROS 2 bag"
    try:
        import rosbags  # noqa: F401
    except ImportError:
        return [skipped(what, "rosbags (the formats extra) is not installed", f"≤ {BAG_GOAL:g}×")]
    import time

    transforms = sizes.large * 10
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "tf"
        write_bag(path, transforms)
        theirs, ours = [], []
        for _ in range(max(2, sizes.slow_repeat)):
            start = time.perf_counter()
            seen = rosbags_alone(path)
            theirs.append(time.perf_counter() - start)
            start = time.perf_counter()
            tree = frametree.load_rosbag(path)
            ours.append(time.perf_counter() - start)
        if seen != transforms or len(tree.samples("link9")[0]) != transforms // PER_MESSAGE:
            raise AssertionError("the bag did not read back whole")

    def timing(times: list[float]) -> Timing:
        return Timing(best=min(times), median=float(np.median(times)), repeat=len(times), number=1)

    return [compare(f"{what} of {transforms:,} /tf transforms", timing(ours), "rosbags read + deserialize",
                    timing(theirs), kind="floor", goal=BAG_GOAL)]
