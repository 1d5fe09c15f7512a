"""Every example in the README and in the documentation (``docs/**/*.md``) runs as
written, on its own, and leaves the repository alone.

* ```` ```pycon ```` blocks are doctests. Each runs in a fresh interpreter, unless the
  paragraph just before it says it is continuing from the block above on the same page
  (the word "continuing"): then it runs in the same session as that block;
* ```` ```console ```` blocks are shell sessions: each ``$ command`` runs in bash and
  must print exactly the lines that follow it (a line ``...`` matches any lines).
  A command ending in ``&`` starts in the background (a server, say); the block waits
  for the ``--port`` it names and stops it at the end;
* ```` ```python ```` blocks are scripts for the service: each runs against a real
  ``frametree serve`` of a copy of ``scenes/prop_in_container.yaml`` on port 8765, and must
  print what its ``# ...`` comments after ``print(...)`` calls say.

Other fences (``yaml``, ``text``, ``bash``, ``sh``) are shown, not run.

Each test runs in a fresh scratch folder holding a copy of ``scenes/`` and
``tests/data/``, and checks afterwards that the copies are byte for byte what the
repository holds and that nothing was added beside them: an example that edits or litters
the repository fails. Examples write their own files under ``/tmp/`` and talk to port
8765; the test gives each its own folder and a free port in their place, so two runs at
once do not meet.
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
PAGES = {path.relative_to(ROOT).as_posix(): path.read_text()
         for path in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]}
BLOCK = re.compile(r"^```(pycon|console|python)\n(.*?)^```", re.S | re.M)
COPIED = ("scenes", "tests/data")
PORT = "8765"


def blocks(kind: str) -> list[tuple[str, int, str]]:
    """Every ``kind`` block of every page: (page, line of its fence, text)."""
    return [(page, text[: m.start()].count("\n") + 1, m.group(2))
            for page, text in PAGES.items() for m in BLOCK.finditer(text) if m.group(1) == kind]


def _id(value: object) -> str:
    return value if isinstance(value, str) and value.endswith(".md") else f"line{value}" if isinstance(value, int) else ""


def _files(top: Path) -> dict[str, bytes]:
    return {path.relative_to(top).as_posix(): path.read_bytes() for path in sorted(top.rglob("*")) if path.is_file()}


@pytest.fixture
def scratch(tmp_path: Path) -> Iterator[Path]:
    where = tmp_path / "repo"
    for part in COPIED:
        shutil.copytree(ROOT / part, where / part)
    yield where
    want = {f"{part}/{name}": data for part in COPIED for name, data in _files(ROOT / part).items()}
    got = _files(where)
    changed = sorted(name for name in want if got.get(name) != want[name])
    added = sorted(set(got) - set(want))
    assert not changed, f"an example changed the repository's own files: {changed}"
    assert not added, f"an example left files in the repository: {added}"


@pytest.fixture
def private(tmp_path: Path) -> dict[str, str]:
    """What stands in for an example's ``/tmp/`` and port 8765 in this test."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return {"/tmp/": f"{folder}/", PORT: str(port)}


def _localise(text: str, private: dict[str, str]) -> str:
    for old, new in private.items():
        text = text.replace(old, new)
    return text


def test_the_pages_have_examples() -> None:
    assert len(blocks("pycon")) >= 10 and len(blocks("console")) >= 10 and blocks("python")
    assert {page for page, _, _ in blocks("pycon")} >= {"README.md", "docs/guides/library.md"}


def pycon_sessions() -> list[tuple[str, int, str]]:
    """The pycon blocks grouped into sessions: a block joins the one before it on its page
    only when the paragraph introducing it says it is continuing from it."""
    sessions: list[tuple[str, int, str]] = []
    for page, line, text in blocks("pycon"):
        before = PAGES[page].splitlines()[: line - 1]
        while before and not before[-1].strip():
            before.pop()
        paragraph: list[str] = []
        while before and before[-1].strip() and not before[-1].startswith("```"):
            paragraph.insert(0, before.pop())
        if sessions and sessions[-1][0] == page and "continuing" in " ".join(paragraph).lower():
            sessions[-1] = (page, sessions[-1][1], sessions[-1][2] + text)
        else:
            sessions.append((page, line, text))
    return sessions


RUN_DOCTEST = """
import doctest, sys
text = open(sys.argv[1]).read()
test = doctest.DocTestParser().get_doctest(text, {}, sys.argv[2], sys.argv[4], int(sys.argv[3]))
runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
runner.run(test)
failed, attempted = runner.summarize(verbose=False)
sys.exit(1 if failed or not attempted else 0)
"""


@pytest.mark.parametrize("page,line,text", pycon_sessions(), ids=_id)
def test_pycon_session_in_a_fresh_interpreter(page: str, line: int, text: str, scratch: Path) -> None:
    source = scratch.parent / "session.txt"
    source.write_text(text)
    done = subprocess.run([sys.executable, "-c", RUN_DOCTEST, str(source), f"{page}:{line}", str(line), page],
                          cwd=scratch, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{page}:{line}: doctest failed\n{done.stdout}{done.stderr}"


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


@pytest.mark.parametrize("page,line,text", blocks("console"), ids=_id)
def test_console_block(page: str, line: int, text: str, scratch: Path, private: dict[str, str]) -> None:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
               COLUMNS="100")
    background: list[subprocess.Popen[bytes]] = []
    try:
        for command, expected in _session(_localise(text, private)):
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
                f"{page}:{line}: `{command}` printed:\n" + "\n".join(actual)
                + "\n\nexpected:\n" + "\n".join(expected)
            )
    finally:
        for proc in background:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("page,line,text", blocks("python"), ids=_id)
def test_python_block_against_a_live_service(page: str, line: int, text: str, scratch: Path,
                                             private: dict[str, str]) -> None:
    expected = [m.group(1).strip() for m in re.finditer(r"^\s*print\(.*\)\s*# (.*)$", text, re.M)]
    script = scratch.parent / "example.py"
    script.write_text(_localise(text, private))
    served = shutil.copy(scratch / "scenes" / "prop_in_container.yaml", scratch.parent / "served.yaml")
    server = subprocess.Popen([sys.executable, "-m", "frametree", "serve", "--scene", served,
                               "--port", private[PORT]], cwd=scratch,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_port(int(private[PORT]))
        done = subprocess.run([sys.executable, str(script)], cwd=scratch, capture_output=True, text=True,
                              timeout=120)
    finally:
        server.terminate()
        server.wait(timeout=10)
    assert done.returncode == 0, done.stderr
    actual = [row.strip() for row in done.stdout.splitlines()]
    assert actual[: len(expected)] == expected, f"{page}:{line}: printed {actual}, expected {expected}"
