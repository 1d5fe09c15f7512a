"""Waits on a bus mirror (``BusMirror``): real zenoh sessions on loopback, as ``test_zenoh``."""

from __future__ import annotations

import asyncio
import threading

import numpy as np
import pytest
from test_wait import LONG, along, oracle
from test_zenoh import WAIT, buses, until  # noqa: F401  (buses: the fixture)

import frametree as ft

pytest.importorskip("zenoh", reason="the zenoh extra is not installed: pip install 'frametree[zenoh]'")


def connected(publisher: ft.Bus, mirror: ft.BusMirror) -> None:
    """The publisher's messages reach the mirror (subscriptions take a moment to propagate)."""
    probe = f"probe-{publisher.session.zid()}"
    until(lambda: publisher.publish(probe, ft.Transform.identity(), 0.0, parent="probes"),
          lambda: mirror.wait_for(probe, 0.0, 0.05))


def test_a_bus_mirror_wait_is_answered_by_a_message_sent_after_it_began(buses) -> None:  # noqa: F811
    robot = buses()
    m = buses().mirror()
    connected(robot, m)
    assert "unknown frame 'arm'" in m.can_transform("arm", relative_to="base").reason
    later = threading.Timer(0.2, lambda: robot.publish("arm", along([1.0, 2.0]), [1.0, 2.0], parent="base"))
    later.start()
    got = m.wait_for_transform("arm", relative_to="base", at=1.5, timeout=LONG)
    later.join()
    np.testing.assert_allclose(got.as_matrix(), oracle(1.5), atol=1e-12)

    async def main() -> ft.Transform:
        waiting = asyncio.create_task(m.wait_for_transform_async("arm", relative_to="base", at=2.5, timeout=LONG))
        await asyncio.sleep(0.1)
        robot.publish("arm", along(3.0), 3.0)
        return await waiting

    np.testing.assert_allclose(asyncio.run(main()).as_matrix(), oracle(2.5), atol=1e-12)
    assert m.pending_waits() == 0
    m.close()


def test_a_bus_mirror_wait_times_out_or_fails_at_once_with_the_reason(buses) -> None:  # noqa: F811
    robot = buses()
    m = buses().mirror(history=5.0)
    connected(robot, m)
    robot.publish("arm", along([10.0, 11.0]), [10.0, 11.0], parent="base")
    assert m.wait_for("arm", 11.0, WAIT)
    with pytest.raises(ft.TransformTimeoutError) as raised:
        m.wait_for_transform("arm", relative_to="base", at=12.0, timeout=0.2)
    assert raised.value.reason.endswith("its data runs from t=10.0 to t=11.0; extrapolation into the future")
    with pytest.raises(ft.ExtrapolationError, match="older than the 5 s history window"):
        m.wait_for_transform("arm", relative_to="base", at=1.0, timeout=LONG)
    m.close()


def test_a_filter_on_a_bus_mirror(buses) -> None:  # noqa: F811
    robot = buses()
    m = buses().mirror()
    connected(robot, m)
    released: list[ft.Stamped] = []
    with m.message_filter("base", callback=released.append) as f:
        for t in (1.25, 1.5, 1.75):
            f.add("arm", t, payload=t)
        robot.publish("arm", along([1.0, 2.0]), [1.0, 2.0], parent="base")
        until(lambda: None, lambda: len(released) == 3)
    assert [r.payload for r in released] == [1.25, 1.5, 1.75]
    for r in released:
        np.testing.assert_allclose(r.pose.as_matrix(), oracle(r.stamp), atol=1e-12)
    m.close()
