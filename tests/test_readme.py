"""Every example in the README runs as written, on its own, and leaves the repository alone.

* ```` ```pycon ```` blocks are doctests. Each runs in a fresh interpreter, unless the
  paragraph just before it says it is continuing from the block above (the word
  "continuing"): then it runs in the same session as that block;
* ```` ```console ```` blocks are shell sessions: each ``$ command`` runs in bash and
  must print exactly the lines that follow it (a line ``...`` matches any lines).
  A command ending in ``&`` starts in the background (a server, say); the block waits
  for the ``--port`` it names and stops it at the end;
* ```` ```python ```` blocks are scripts for the service: each runs against a real
  ``frametree serve`` of a copy of ``scenes/prop_in_container.yaml`` on port 8765, and must
  print what its ``# ...`` comments after ``print(...)`` calls say.

Each test runs in a fresh scratch folder holding a copy of ``scenes/`` (and
``tests/data/``), and checks afterwards that the copy of ``scenes/`` is byte for byte
what the repository holds: an example that edits the repository's own files fails.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCK = re.compile(r"^```(pycon|console|python)\n(.*?)^```", re.S | re.M)


def blocks(kind: str) -> list[tuple[int, str]]:
    return [(README[: m.start()].count("\n") + 1, m.group(2)) for m in BLOCK.finditer(README) if m.group(1) == kind]


@pytest.fixture
def scratch(tmp_path: Path) -> Iterator[Path]:
    where = tmp_path / "repo"
    shutil.copytree(ROOT / "scenes", where / "scenes")
    shutil.copytree(ROOT / "tests" / "data", where / "tests" / "data")
    yield where
    changed = sorted(path.name for path in (ROOT / "scenes").iterdir()
                     if (where / "scenes" / path.name).read_bytes() != path.read_bytes())
    assert not changed, f"a README example changed the repository's own scene files: {changed}"


def test_readme_has_examples() -> None:
    assert len(blocks("pycon")) >= 3 and len(blocks("console")) >= 3


def pycon_sessions() -> list[tuple[int, str]]:
    """The pycon blocks grouped into sessions: a block joins the one before it only when
    the paragraph introducing it says it is continuing from it."""
    sessions: list[tuple[int, str]] = []
    for line, text in blocks("pycon"):
        before = README.splitlines()[: line - 1]
        while before and not before[-1].strip():
            before.pop()
        paragraph: list[str] = []
        while before and before[-1].strip() and not before[-1].startswith("```"):
            paragraph.insert(0, before.pop())
        if sessions and "continuing" in " ".join(paragraph).lower():
            sessions[-1] = (sessions[-1][0], sessions[-1][1] + text)
        else:
            sessions.append((line, text))
    return sessions


RUN_DOCTEST = """
import doctest, sys
text = open(sys.argv[1]).read()
test = doctest.DocTestParser().get_doctest(text, {}, sys.argv[2], "README.md", int(sys.argv[3]))
runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
runner.run(test)
failed, attempted = runner.summarize(verbose=False)
sys.exit(1 if failed or not attempted else 0)
"""


@pytest.mark.parametrize("line,text", pycon_sessions(), ids=lambda v: f"line{v}" if isinstance(v, int) else "")
def test_pycon_session_in_a_fresh_interpreter(line: int, text: str, scratch: Path) -> None:
    source = scratch.parent / "session.txt"
    source.write_text(text)
    done = subprocess.run([sys.executable, "-c", RUN_DOCTEST, str(source), f"README.md:{line}", str(line)],
                          cwd=scratch, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"README.md:{line}: doctest failed\n{done.stdout}{done.stderr}"


def _wait_for_port(port: int, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as sock:
            if sock.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise AssertionError(f"nothing listened on port {port} within {timeout} s")


def _matches(expected: list[str], actual: list[str]) -> bool:
    if not expected:
        return not actual
    if expected[0] == "...":
        return any(_matches(expected[1:], actual[i:]) for i in range(len(actual) + 1))
    return bool(actual) and expected[0] == actual[0] and _matches(expected[1:], actual[1:])


def _session(text: str) -> list[tuple[str, list[str]]]:
    steps: list[tuple[str, list[str]]] = []
    for line in text.splitlines():
        if line.startswith("$ "):
            steps.append((line[2:], []))
        elif steps:
            steps[-1][1].append(line.rstrip())
    return steps


@pytest.mark.parametrize("line,text", blocks("console"), ids=lambda v: f"line{v}" if isinstance(v, int) else "")
def test_console_block(line: int, text: str, scratch: Path) -> None:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
               COLUMNS="100")
    background: list[subprocess.Popen[bytes]] = []
    try:
        for command, expected in _session(text):
            if command.endswith("&"):
                proc = subprocess.Popen(["bash", "-c", f"exec {command[:-1]}"], cwd=scratch, env=env,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                        start_new_session=True)
                background.append(proc)
                port = re.search(r"--port\s+(\d+)", command)
                if port:
                    _wait_for_port(int(port.group(1)))
                continue
            done = subprocess.run(["bash", "-c", command], cwd=scratch, env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, timeout=120)
            actual = [row.rstrip() for row in done.stdout.splitlines()]
            while expected and expected[-1] == "":
                expected.pop()
            assert _matches(expected, actual), (
                f"README.md:{line}: `{command}` printed:\n" + "\n".join(actual)
                + "\n\nexpected:\n" + "\n".join(expected)
            )
    finally:
        for proc in background:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("line,text", blocks("python"), ids=lambda v: f"line{v}" if isinstance(v, int) else "")
def test_python_block_against_a_live_service(line: int, text: str, scratch: Path) -> None:
    expected = [m.group(1).strip() for m in re.finditer(r"^\s*print\(.*\)\s*# (.*)$", text, re.M)]
    script = scratch / "example.py"
    script.write_text(text)
    served = shutil.copy(scratch / "scenes" / "prop_in_container.yaml", scratch.parent / "served.yaml")
    server = subprocess.Popen([sys.executable, "-m", "frametree", "serve", "--scene", served,
                               "--port", "8765"], cwd=scratch,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_port(8765)
        done = subprocess.run([sys.executable, str(script)], cwd=scratch, capture_output=True, text=True,
                              timeout=120)
    finally:
        server.terminate()
        server.wait(timeout=10)
    assert done.returncode == 0, done.stderr
    actual = [row.strip() for row in done.stdout.splitlines()]
    assert actual[: len(expected)] == expected, f"README.md:{line}: printed {actual}, expected {expected}"
