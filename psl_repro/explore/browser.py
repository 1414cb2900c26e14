"""A headless Chromium under Selenium, for the browser tests and ``bench explore`` (docs/explore.md).

Chromium and its driver come from the distribution's packages (Debian: ``apt-get install
chromium chromium-driver``); Selenium from the ``test`` extra. :func:`missing` says in one
line what is absent, so callers can skip with that line.
"""

from __future__ import annotations

import os
import shutil

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
DRIVERS = ("chromedriver", "chromium-driver")


def _which(names, env: str) -> str | None:
    given = os.environ.get(env)
    if given:
        return given if os.path.exists(given) else None
    return next((p for p in map(shutil.which, names) if p), None)


def browser_path() -> str | None:
    return _which(BROWSERS, "PSL_REPRO_CHROMIUM")


def driver_path() -> str | None:
    p = _which(DRIVERS, "PSL_REPRO_CHROMEDRIVER")
    if p is None and os.path.exists("/usr/lib/chromium/chromedriver"):
        p = "/usr/lib/chromium/chromedriver"
    return p


def missing() -> str | None:
    """None when a browser test can run, else one line on what is missing and how to get it."""
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "no browser test: selenium is not installed (pip install -e \".[test]\")"
    if browser_path() is None or driver_path() is None:
        what = "Chromium" if browser_path() is None else "chromedriver"
        return (f"no browser test: {what} not found (Debian: apt-get install chromium chromium-driver; "
                "or set PSL_REPRO_CHROMIUM / PSL_REPRO_CHROMEDRIVER)")
    return None


def make_driver(width: int = 1500, height: int = 950):
    """A headless Chromium with its console log readable (goog:loggingPrefs browser ALL)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = browser_path()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              f"--window-size={width},{height}", "--force-device-scale-factor=1", "--no-first-run"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver_path()), options=opts)


def wait_for(driver, script: str, timeout: float = 60.0, poll: float = 0.05):
    """Poll ``return <script>`` until truthy; its value, or TimeoutError naming the script."""
    import time

    deadline = time.monotonic() + timeout
    while True:
        value = driver.execute_script("return " + script)
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"waited {timeout:g} s for: {script}")
        time.sleep(poll)
