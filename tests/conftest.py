"""Fixtures shared by the service tests: a seed scene, one server per module, its client."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from service_helpers import SEED_SCENE, ServiceProcess


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    """A fresh copy of the seed scene in a temporary folder."""
    path = tmp_path / "scene.yaml"
    path.write_text(SEED_SCENE)
    return path


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    """One service for the whole module, over its own copy of the seed scene."""
    path = tmp_path_factory.mktemp("service") / "scene.yaml"
    path.write_text(SEED_SCENE)
    with ServiceProcess(path) as proc:
        yield proc


@pytest.fixture(scope="module")
def http(server: ServiceProcess):
    """An httpx client of the module's service."""
    with httpx.Client(base_url=server.url, timeout=30) as client:
        yield client
