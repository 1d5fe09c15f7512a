"""The documentation site builds in strict mode with no warning, offline, and its generated
pages say what the code says: the CLI reference holds every command's ``--help`` as the
parser prints it, and the API reference documents every public name.

The build runs ``mkdocs build --strict`` into a scratch folder with every proxy pointed at
a closed port, so a theme or plugin that fetched anything (fonts, inventories, social
cards) would fail the build instead of passing on a connected machine only.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import frametree
from frametree._cli import _parser
from frametree._cli_complete import subcommands

ROOT = Path(__file__).resolve().parents[1]
CLOSED = "http://127.0.0.1:9"  # the discard port: nothing listens there


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install '.[docs]'")
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", http_proxy=CLOSED, https_proxy=CLOSED,
               HTTP_PROXY=CLOSED, HTTPS_PROXY=CLOSED, no_proxy="", NO_PROXY="",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    log = done.stdout + done.stderr
    assert done.returncode == 0, log[-4000:]
    return out, log


def test_the_site_builds_strict_with_no_warning(site: tuple[Path, str]) -> None:
    out, log = site
    assert not [line for line in log.splitlines() if "WARNING" in line or "ERROR" in line], log[-4000:]
    for page in ("index.html", "getting-started/index.html", "conventions/index.html", "cli/index.html",
                 "api/index.html", "scene-files/index.html", "benchmarks/index.html", "changelog/index.html",
                 "guides/streams/index.html", "images/robot_arm.png", "images/viewer.png"):
        assert (out / page).is_file(), page


def test_no_page_loads_anything_from_another_site(site: tuple[Path, str]) -> None:
    out, _ = site
    for page in out.rglob("*.html"):
        text = page.read_text()
        fetched = re.findall(r'<(?:script|link|img)[^>]+(?:src|href)="(https?://[^"]+)"', text)
        assert not fetched, f"{page.relative_to(out)} loads {fetched[:3]}"


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    return subcommands(_parser())


def test_the_cli_reference_holds_every_command_and_flag(site: tuple[Path, str]) -> None:
    out, _ = site
    page = (out / "cli" / "index.html").read_text()
    for name, sub in _subcommands().items():
        assert f"frametree {name}" in page, name
        for action in sub._actions:
            for flag in action.option_strings:
                assert flag in page, f"{name} {flag}"


def test_the_api_reference_documents_every_public_name(site: tuple[Path, str]) -> None:
    out, _ = site
    page = (out / "api" / "index.html").read_text()
    missing = [name for name in frametree.__all__ if name != "__version__" and f'id="frametree.{name}"' not in page]
    assert not missing


def test_every_file_the_readme_links_to_is_there() -> None:
    """The README is read on a forge, not built: its relative links and pictures are
    checked here, as the strict build checks the site's."""
    text = (ROOT / "README.md").read_text()
    targets = [t.split("#")[0] for t in re.findall(r"\]\(([^)\s]+)\)", text) if "://" not in t and not t.startswith("#")]
    assert "docs/images/viewer.png" in targets and "docs/cli.md" in targets
    assert not [t for t in targets if not (ROOT / t).exists()]
