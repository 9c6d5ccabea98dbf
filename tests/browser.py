"""Headless Debian Chromium through selenium, for the browser tests (the annotation tool,
the studies); .ci/provision_browser.sh installs both in CI."""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

#: Flags every browser test starts Chromium with: headless, no GPU, nothing fetched.
BASE_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


@contextmanager
def headless_chrome(
    profile: Path,
    window: str,
    flags: Iterable[str] = (),
    prefs: dict[str, Any] | None = None,
) -> Iterator[Any]:
    """A headless Chromium with a fresh ``profile`` folder and a ``window`` size
    (``"W,H"``), plus ``flags``; skips the test where Chromium, its driver or selenium is
    missing."""
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver is None:
        pytest.skip("Debian chromium + chromium-driver not installed (.ci/provision_browser.sh)")
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium not installed")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (*BASE_FLAGS, *flags, f"--user-data-dir={profile}", f"--window-size={window}"):
        options.add_argument(flag)
    if prefs:
        options.add_experimental_option("prefs", prefs)
    chrome = webdriver.Chrome(service=Service(executable_path=driver), options=options)
    try:
        yield chrome
    finally:
        chrome.quit()
