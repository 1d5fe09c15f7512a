"""The public API type-checks in strict mode: ``mypy --strict`` on ``frametree/__init__.py``
and on ``tests/typecheck/public_api.py``, a typed use of every part of the API (never run).

Only those two files are checked (``--follow-imports=silent``): the private modules
behind the namespace are read for their signatures, not held to strict mode here. The
oracle is mypy; its cache goes to a scratch folder, not the repository.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_public_api_passes_mypy_strict(tmp_path: Path) -> None:
    pytest.importorskip("mypy", reason="mypy is in the test extra: pip install '.[test]'")
    env = dict(os.environ, MYPYPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--follow-imports=silent",
                           "--cache-dir", str(tmp_path / "mypy"), "--no-error-summary",
                           str(ROOT / "frametree" / "__init__.py"), str(ROOT / "tests" / "typecheck" / "public_api.py")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
