"""Headless Chromium (Debian's `chromium` package) driven by playwright for the report's browser tests.

Where Chromium is missing, the tests skip and say so (locally); in CI (CI set) they fail: CI must run them
(`.ci/run` installs the package)."""
from __future__ import annotations

import os
import shutil
from contextlib import contextmanager

import pytest

CHROMIUM = next((p for p in (os.environ.get("HDOPT_CHROMIUM"), shutil.which("chromium"), "/usr/bin/chromium")
                 if p and os.path.exists(p)), None)
# no GPU here: WebGL (the scatter matrix, the 3-D view) by SwiftShader; no network: no background fetches
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]


def need_chromium() -> str:
    if CHROMIUM is None:
        why = ("Chromium is not installed (apt-get install chromium, as root): the report's browser tests did not "
               "run")
        if os.environ.get("CI"):
            pytest.fail(why + " - and CI must run them")
        pytest.skip(why)
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        pytest.fail("playwright is not installed (the test extras: pip install -e '.[test]')")
    return CHROMIUM


@contextmanager
def browser_page(width: int = 1400, height: int = 1000):
    """(page, errors): a fresh page of headless Chromium, and the console errors and page errors it logs."""
    from playwright.sync_api import sync_playwright

    path = need_chromium()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=path, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            yield page, errors
        finally:
            browser.close()
