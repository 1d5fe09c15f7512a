"""tf2's latest common time when the moving edges on a path share no time: no answer.

``a`` is sampled only at 5 s and ``b`` only at 7 s, both under ``w``. The newest time both
have reached is 5 s, before ``b``'s first sample: tf2 refuses the look-up
(``ExtrapolationException``), and so must every surface here (library, CLI ``where``
without ``--at``, the service and a mirror), naming each edge's time range.
"""

from __future__ import annotations

import subprocess
import sys

import httpx
import numpy as np
import pytest
from service_helpers import ServiceProcess

import frametree as ft
from frametree import ExtrapolationError, FrameTree, Transform

APART = """\
frametree: 1
frames:
  w: {}
  a:
    parent: w
    keyframes:
      - {t: 5, translation: [1, 0, 0]}
  b:
    parent: w
    keyframes:
      - {t: 7, translation: [0, 1, 0]}
"""


def _says_each_range(text: str) -> None:
    assert "share no time" in text
    assert "frame 'a' in 'w': t=5.0 to t=5.0" in text and "frame 'b' in 'w': t=7.0 to t=7.0" in text


def _apart(**kwargs) -> FrameTree:
    tree = FrameTree(**kwargs)
    tree.add_frame("w")
    tree.add_frame("a", "w", Transform.from_translation([1, 0, 0]), stamp=5.0)
    tree.add_frame("b", "w", Transform.from_translation([0, 1, 0]), stamp=7.0)
    return tree


def test_the_library_refuses_a_latest_time_no_edge_pair_shares():
    tree = _apart()
    for ask in (lambda: tree.pose("a", relative_to="b"), lambda: tree.latest_time("a", relative_to="b"),
                lambda: tree.poses(["a", "b"], relative_to="w"), lambda: tree.transform_points([0, 0, 0], "a", "b")):
        with pytest.raises(ExtrapolationError) as err:
            ask()
        assert err.value.kind == ExtrapolationError.NO_OVERLAP and err.value.time is None
        assert (err.value.frame, err.value.parent, err.value.data_range) == ("b", "w", (7.0, 7.0))
        assert err.value.ranges == [("a", "w", (5.0, 5.0)), ("b", "w", (7.0, 7.0))]
        _says_each_range(str(err.value))
    # each alone has a latest time; and at one explicit time, the usual past/future error
    np.testing.assert_array_equal(tree.pose("a", relative_to="w").translation, [1, 0, 0])
    assert tree.latest_time("b", relative_to="w") == 7.0
    with pytest.raises(ExtrapolationError) as err:
        tree.pose("a", relative_to="b", at=5.0)
    assert err.value.kind == ExtrapolationError.PAST


def test_an_extrapolation_that_bridges_the_gap_answers_at_the_earliest_end():
    tree = _apart(extrapolation=2.0)  # the end samples hold 2 s: b's reaches back to 5 s
    assert tree.latest_time("a", relative_to="b") == 5.0
    # oracle: a at (1, 0, 0) and b at (0, 1, 0) in w, both unrotated
    np.testing.assert_array_equal(tree.pose("a", relative_to="b").translation, [1, -1, 0])
    with pytest.raises(ExtrapolationError):
        _apart(extrapolation=1.999).pose("a", relative_to="b")


def test_overlapping_ranges_still_answer_at_the_earliest_end():
    tree = _apart()
    tree.set_transform("a", Transform.from_translation([3, 0, 0]), stamp=9.0)  # a now runs 5 to 9
    assert tree.latest_time("a", relative_to="b") == 7.0
    np.testing.assert_allclose(tree.pose("a", relative_to="b").translation, [2, -1, 0], atol=1e-15)


def _where(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "frametree", "where", *args], capture_output=True, text=True,
                          timeout=120)


def test_cli_where_without_at_fails_naming_each_range(tmp_path):
    scene = tmp_path / "apart.yaml"
    scene.write_text(APART)
    for extra in ((), ("--format", "json")):
        proc = _where("a", "--in", "b", "--scene", str(scene), *extra)
        assert proc.returncode == 4 and proc.stdout == "" and "Traceback" not in proc.stderr
        _says_each_range(proc.stderr)
    proc = _where("a", "--in", "b", "--scene", str(scene), "--at", "5")
    assert proc.returncode == 4 and "past" in proc.stderr


def test_the_service_and_a_mirror_refuse_it_too(tmp_path):
    scene = tmp_path / "apart.yaml"
    scene.write_text(APART)
    with ServiceProcess(scene) as srv, ft.Client(srv.url) as client:
        reply = httpx.get(srv.url + "/pose", params={"frame": "a", "relative_to": "b"}, timeout=30)
        assert reply.status_code == 409
        body = reply.json()
        assert body["error"] == "extrapolation" and body["kind"] == "no overlap"
        assert body["ranges"] == [["a", "w", [5.0, 5.0]], ["b", "w", [7.0, 7.0]]]
        _says_each_range(body["detail"])
        reply = httpx.post(srv.url + "/poses", json={"frames": ["a"], "relative_to": "b"}, timeout=30)
        assert reply.status_code == 409 and reply.json()["kind"] == "no overlap"
        with pytest.raises(ExtrapolationError) as err:
            client.pose("a", relative_to="b")
        assert err.value.kind == "no overlap" and err.value.ranges == [("a", "w", (5.0, 5.0)), ("b", "w", (7.0, 7.0))]
        np.testing.assert_array_equal(client.pose("b", relative_to="w").translation, [0, 1, 0])
        with client.mirror() as mirror:
            for ask in (lambda: mirror.pose("a", relative_to="b"), lambda: mirror.latest_time("a", relative_to="b")):
                with pytest.raises(ExtrapolationError) as err:
                    ask()
                assert err.value.kind == "no overlap"
                _says_each_range(str(err.value))
            assert mirror.latest_time("a", relative_to="w") == 5.0
