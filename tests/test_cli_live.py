"""``frametree echo``, ``frametree monitor`` and ``where --url`` against a real service and a
scripted publisher (the real CLI in a subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from service_helpers import SEED_SCENE, ServiceProcess

import frametree as ft

CLI = [sys.executable, "-m", "frametree"]


@pytest.fixture
def service(tmp_path) -> Iterator[ServiceProcess]:
    scene = tmp_path / "scene.yaml"
    scene.write_text(SEED_SCENE)
    with ServiceProcess(scene) as svc:
        with ft.Client(svc.url) as c:
            c.add_samples(declare=[{"frame": "arm", "parent": "scene", "interpolation": "linear"}])
        yield svc


def publish(client: ft.Client, count: int, period: float, source: str = "scripted") -> list[float]:
    """``count`` samples of ``arm``, one a batch every ``period`` s, stamped with the wall clock;
    sample ``k`` is ``k`` cm up. The stamps sent."""
    stamps = []
    for k in range(count):
        t = time.time()
        client.add_samples(client.sample_list("arm", ft.Transform.from_translation([0, 0, k]), t), source=source)
        stamps.append(t)
        time.sleep(period)
    return stamps


def test_echo_prints_the_pose_each_time_it_changes(service) -> None:
    echo = subprocess.Popen([*CLI, "echo", "arm", "--in", "scene", "--url", service.url, "--count", "3",
                             "--format", "json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = echo.stderr.readline()  # it is following: says what it waits for
        assert first.startswith("frametree: waiting: cannot look up frame 'arm'")
        with ft.Client(service.url) as c:
            sent = publish(c, 3, 0.3)
        out, _ = echo.communicate(timeout=60)
    finally:
        echo.kill()
    assert echo.returncode == 0
    reports = [json.loads(line) for line in out.splitlines()]
    assert [r["stamp"] for r in reports] == sent  # each change, in order, none missed at this pace
    for k, r in enumerate(reports):
        np.testing.assert_allclose(r["matrix"], [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, k], [0, 0, 0, 1]], atol=1e-12)
        assert r["path"] == ["scene", "arm"]


def test_echo_text_and_rate(service) -> None:
    with ft.Client(service.url) as c:
        publish(c, 1, 0.0)
    done = subprocess.run([*CLI, "echo", "arm", "--in", "scene", "--url", service.url, "--count", "2",
                           "--rate", "20"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    blocks = done.stdout.strip().split("\n\n")
    assert len(blocks) == 2 and blocks[0] == blocks[1]  # at a rate: printed even when it did not change
    assert blocks[0].splitlines()[0].startswith("arm in scene at t=")
    assert "translation     (0, 0, 0) cm" in blocks[0]


def test_monitor_once_shows_rate_delay_samples_and_publisher(service) -> None:
    with ft.Client(service.url) as c:
        sent = publish(c, 40, 0.05)
    rate = (len(sent) - 1) / (sent[-1] - sent[0])  # the publisher's own rate
    before = time.time()
    done = subprocess.run([*CLI, "monitor", "--once", "--url", service.url], capture_output=True, text=True,
                          timeout=60)
    after = time.time()
    assert done.returncode == 0, done.stderr
    head, row = done.stdout.splitlines()
    assert head.split() == ["frame", "parent", "rate", "(Hz)", "delay", "(s)", "samples", "publisher"]
    frame, parent, shown_rate, delay, samples, publisher = row.split()
    assert (frame, parent, samples, publisher) == ("arm", "scene", "40", "scripted")
    assert abs(float(shown_rate) - rate) <= 0.1 * rate
    assert before - sent[-1] - 0.01 <= float(delay) <= after - sent[-1] + 0.01
    stats = httpx.get(service.url + "/stats").json()  # the same numbers over HTTP
    (arm,) = stats["frames"]
    assert arm["samples"] == 40 and arm["publisher"] == "scripted" and arm["live"] and arm["newest"] == sent[-1]
    assert abs(arm["rate"] - rate) <= 1e-9 * rate


def test_where_asks_a_running_service(service, tmp_path) -> None:
    by_file = subprocess.run([*CLI, "where", "prop", "--in", "scene", "--scene", str(service.scene)],
                             capture_output=True, text=True, timeout=60)
    by_url = subprocess.run([*CLI, "where", "prop", "--in", "scene", "--url", service.url],
                            capture_output=True, text=True, timeout=60)
    assert by_url.returncode == 0 and by_url.stdout == by_file.stdout
    assert "translation     (50, 0, 86.6025) cm" in by_url.stdout
    waiting = subprocess.Popen([*CLI, "where", "arm", "--in", "scene", "--url", service.url, "--at", "1.5",
                                "--wait", "60", "--format", "json"], stdout=subprocess.PIPE, text=True)
    time.sleep(0.5)
    with ft.Client(service.url) as c:
        c.add_samples(c.sample_list("arm", ft.Transform.from_translation([[0, 0, 1], [0, 0, 2]]), [1.0, 2.0]))
    out, _ = waiting.communicate(timeout=60)
    assert json.loads(out)["translation"] == [0.0, 0.0, 1.5]
    both = subprocess.run([*CLI, "where", "prop", "--url", service.url, "--scene", str(service.scene)],
                          capture_output=True, text=True, timeout=60)
    assert both.returncode == 2 and "give no --scene or --joint with it" in both.stderr
    rooted = subprocess.run([*CLI, "where", "prop", "--url", service.url], capture_output=True, text=True, timeout=60)
    assert rooted.stdout == by_url.stdout  # --in: the frame's root by default, as on a file
