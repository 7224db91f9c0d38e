"""Open the written page in headless Chromium (Debian's `chromium`, driven by Playwright without a
browser download): console errors, failed requests, every image loaded, the tables; a screenshot."""
from __future__ import annotations

import os
import pathlib
import shutil


def find_chromium(path: str) -> str | None:
    """The Chromium executable at `path` (or on PATH by that name), None when it is not installed."""
    if os.path.isfile(path) and os.access(path, os.X_OK):
        return path
    return shutil.which(path)


def inspect(page: pathlib.Path, chromium: str, screenshot: pathlib.Path | None = None,
            width: int = 1280, timeout_s: float = 60.0) -> dict:
    """What a browser sees of `page`: {console_errors, page_errors, failed_requests, images,
    broken_images, tables}; the whole page as a PNG into `screenshot` when given."""
    from playwright.sync_api import sync_playwright

    seen = {"console_errors": [], "page_errors": [], "failed_requests": []}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox"], timeout=timeout_s * 1000)
        try:
            tab = browser.new_page(viewport={"width": width, "height": 900})
            tab.on("console", lambda m: m.type == "error" and seen["console_errors"].append(m.text))
            tab.on("pageerror", lambda e: seen["page_errors"].append(str(e)))
            tab.on("requestfailed", lambda r: seen["failed_requests"].append(r.url))
            tab.goto(pathlib.Path(page).resolve().as_uri(), wait_until="load", timeout=timeout_s * 1000)
            images = tab.eval_on_selector_all(
                "img", "els => els.map(e => [e.getAttribute('src'), e.complete && e.naturalWidth > 0])")
            seen["images"] = len(images)
            seen["broken_images"] = [src for src, ok in images if not ok]
            seen["tables"] = tab.eval_on_selector_all("table", "els => els.length")
            if screenshot is not None:
                screenshot.parent.mkdir(parents=True, exist_ok=True)
                tab.screenshot(path=str(screenshot), full_page=True, type="jpeg", quality=60)
        finally:
            browser.close()
    return seen
