"""The benchmark runs end to end at tiny sizes (no timing assertions: only that it reports)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # bench/ is a folder of the repository, not an installed package
    sys.path.insert(0, str(ROOT))

import pytest  # noqa: E402

import bench  # noqa: E402
from bench.__main__ import main  # noqa: E402


@pytest.fixture(scope="module")
def tiny() -> bench.Results:
    """One run of every section at tiny sizes (half a minute), for both tests."""
    return bench.run(bench.TINY, strict=True, profile=True)


def test_tiny_run_produces_every_row(tiny):
    results = tiny
    whats = [row.what for row in results.rows]
    assert len(whats) >= 10
    for expected in ("build a random", "from translations and quaternions", "one `Transform.from_components",
                     "one composition", "one point", "one query in the", "`poses` of all", "scene file", "trajectory file", "memory of a",
                     "ingest into the service", "during a packed ingest", "visible in a `client.mirror()`",
                     "`mirror.pose(at=)`", "visible in a `BusMirror` in another process",
                     "to `serve --zenoh` visible in a bus mirror",
                     "service reload of a", "`GET /pose` requests/s"):
        assert any(expected in w for w in whats), expected
    for row in results.rows:
        assert row.ours, row.what  # a time, a size or a "skipped: ..." reason
    text = results.markdown()
    assert text.count("\n| ") >= len(results.rows) + 2
    assert "Memory breakdown" in text


def test_main_writes_markdown(tmp_path, monkeypatch, capsys, tiny):
    """``--quick --markdown FILE`` runs the quick sizes and prints and writes the report (the
    run itself is the one above: ``run`` is given back its results here)."""
    calls = []
    monkeypatch.setattr(bench.__main__, "run", lambda *args, **kwargs: calls.append((args, kwargs)) or tiny)
    out = tmp_path / "bench.md"
    assert main(["--quick", "--markdown", str(out)]) == 0
    assert calls == [((bench.QUICK,), {"strict": False, "profile": False, "progress": True})]
    assert out.read_text() == capsys.readouterr().out == tiny.markdown()
    assert out.read_text().startswith("**")


def test_the_bus_section_says_why_it_is_skipped_without_zenoh(monkeypatch):
    from bench import bus

    monkeypatch.setitem(sys.modules, "zenoh", None)  # import zenoh raises ImportError
    rows = bus.rows(bench.TINY)
    why = "skipped: the zenoh extra is not installed (pip install 'frametree[zenoh]')"
    assert [row.ours for row in rows] == [why, why]
    assert all(row.goal == "< 10 ms" and row.met is None for row in rows)
