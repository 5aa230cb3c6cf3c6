"""Headless Chromium for the tests that look at a page as a person does (the report, the documentation site)."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]


def executable() -> str:
    """The Chromium binary; the test fails (never skips) where there is none."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("headless Chromium is needed for this test: install Debian's `chromium` package (.ci/run does)")


def probe(page: Path, width: int, profile: Path, *flags: str, budget_ms: int = 10000, timeout: int = 180) -> Any:
    """Load `page` (which sets a `data-probe` attribute of its body to JSON once it has looked) in headless
    Chromium with a window fit for frames `width` px wide (Chromium's windows are at least 500 px), and return
    that JSON."""
    dom = subprocess.run(
        [
            executable(),
            *FLAGS,
            *flags,
            f"--user-data-dir={profile}",
            f"--virtual-time-budget={budget_ms}",
            f"--window-size={max(width, 500) + 20},1300",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    ).stdout
    m = re.search(r'data-probe="([^"]*)"', dom)
    assert m, f"the probe did not run in {page.name}"
    return json.loads(html.unescape(m.group(1)))
