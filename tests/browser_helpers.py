"""Headless Chromium driven by selenium, for the tests of the web viewer.

Chromium renders WebGL in software (SwiftShader). Install the browser with
``.ci/install-browser`` (Debian's ``chromium`` and ``chromium-driver``); without it the
browser tests skip and say why. A test module makes its ``browser`` fixture with
``yield from chromium()``; the page exposes its state on ``window.frametreeViewer`` for
the checks.
"""

from __future__ import annotations

import io
import shutil
import tempfile
from pathlib import Path

import pytest
from service_helpers import ServiceProcess, wait_until

__all__ = ["BROWSER_MISSING", "needs_browser", "chromium", "serve_copy", "open_viewer", "viewer_frames",
           "errors_in_log", "canvas_pixels"]

CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None)
CHROMEDRIVER = shutil.which("chromedriver")
try:
    import selenium
    SELENIUM = selenium is not None
except ImportError:
    SELENIUM = False
BROWSER_MISSING = (
    "selenium is not installed (pip install -e '.[test]')" if not SELENIUM else
    "chromium is not installed (run .ci/install-browser, or apt-get install chromium chromium-driver)"
    if CHROMIUM is None else
    "chromedriver is not installed (run .ci/install-browser, or apt-get install chromium-driver)"
    if CHROMEDRIVER is None else None)
needs_browser = pytest.mark.skipif(BROWSER_MISSING is not None, reason=str(BROWSER_MISSING))

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--disable-dev-shm-usage", "--window-size=1280,800", "--hide-scrollbars",
                  "--force-device-scale-factor=1"]


def serve_copy(tmp_path_factory: pytest.TempPathFactory, scene: Path):
    """A service over a copy of ``scene`` (the tests write to it)."""
    path = tmp_path_factory.mktemp("viewer") / scene.name
    path.write_text(scene.read_text())
    with ServiceProcess(path) as proc:
        yield proc


def chromium():
    """A headless Chromium (a generator for a module's ``browser`` fixture: ``yield from chromium()``)."""
    if BROWSER_MISSING is not None:
        pytest.skip(BROWSER_MISSING)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="frametree-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(30)
    driver.set_script_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def open_viewer(driver, url: str, *, status: str = "live") -> None:
    driver.get(url)
    wait_until(lambda: driver.execute_script("return window.frametreeViewer && window.frametreeViewer.state.status")
               == status, timeout=15)


def viewer_frames(driver) -> dict:
    return driver.execute_script("return window.frametreeViewer.frames()")


def errors_in_log(driver) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def canvas_pixels(driver):
    from PIL import Image
    from selenium.webdriver.common.by import By

    png = driver.find_element(By.ID, "scene").screenshot_as_png
    return Image.open(io.BytesIO(png)).convert("RGB")


