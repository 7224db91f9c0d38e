"""Parameters of the report stage (params.yaml section `report`)."""
from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class ReportConfig:
    title: str = "PSAG report"
    # stages whose metrics, pictures and parameter version the page shows, in this order
    # (a stage that has not run yet is shown as such)
    stages: tuple[str, ...] = ("corpus", "shapes", "perceive", "depth", "graph", "ground", "transfer",
                               "execute", "evaluate")
    browser_check: bool = True       # open the written page in headless Chromium: console errors, images
    chromium: str = "/usr/bin/chromium"  # Debian's `chromium` (scripts/setup.sh installs it)
    screenshot_width: int = 1280     # px; the screenshot is the whole page at this width
