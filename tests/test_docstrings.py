"""Every example in the public API's docstrings (what the API reference page shows) runs
as written, each docstring on its own, in a scratch folder holding a copy of ``scenes/``.

The docstrings are found from ``frametree.__all__`` by ``doctest.DocTestFinder``, which
also visits each class's methods and properties; an example marked ``+SKIP`` (one that
needs a running service) is shown, not run. The oracle is each example's printed output.
"""

from __future__ import annotations

import doctest
import shutil
from pathlib import Path

import pytest

import frametree

ROOT = Path(__file__).resolve().parents[1]


def _docstring_tests() -> list[doctest.DocTest]:
    finder = doctest.DocTestFinder(exclude_empty=True)
    found: dict[str, doctest.DocTest] = {}
    for name in frametree.__all__:
        if name != "__version__":
            for test in finder.find(getattr(frametree, name), f"frametree.{name}", globs={}):
                found.setdefault(test.name, test)
    return sorted(found.values(), key=lambda test: test.name)


TESTS = _docstring_tests()


def test_the_api_has_examples() -> None:
    assert len(TESTS) >= 50


@pytest.mark.parametrize("test", TESTS, ids=lambda test: test.name)
def test_docstring_example(test: doctest.DocTest, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    shutil.copytree(ROOT / "scenes", tmp_path / "scenes")
    monkeypatch.chdir(tmp_path)
    test.globs = {}  # a fresh namespace for each docstring
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    result = runner.run(test, out=report.append)
    assert result.failed == 0, "".join(report)
