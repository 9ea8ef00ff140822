"""Headless Chromium (Debian's `chromium` package) driven by playwright for the report's browser tests.

Where Chromium is missing, the tests skip and say so (locally); in CI (CI set) they fail: CI must run them
(`.ci/run` installs the package). Also what the tests read of a page: its data block and plotly's arrays."""
from __future__ import annotations

import base64
import json
import os
import re
import shutil
from contextlib import contextmanager
from pathlib import Path

import numpy as np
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


def embedded(path) -> dict:
    """A report page's data block, as the page reads it."""
    text = Path(path).read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="hdopt-data">(.*?)</script>', text, re.S)
    return json.loads(m.group(1).replace("<\\/", "</"))


def values(v) -> np.ndarray:
    """A plotly figure's array as floats (None: NaN): a plain list, or plotly's typed array {dtype, bdata}."""
    if isinstance(v, dict) and "bdata" in v:
        return np.frombuffer(base64.b64decode(v["bdata"]), dtype=v["dtype"]).astype(float)
    return np.array([np.nan if x is None else x for x in v], dtype=float)
