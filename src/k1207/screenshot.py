"""Render a page (e.g. the viewer's ``--html`` file) to PNG with headless Chromium.

WebGL runs on the CPU through SwiftShader (``--use-gl=angle --use-angle=swiftshader
--enable-unsafe-swiftshader``), so no GPU or display is needed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["CHROMIUM_NAMES", "find_chromium", "screenshot"]

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = "install Chromium (Debian: apt-get install chromium) or set K1207_CHROMIUM to its path"


def find_chromium() -> str | None:
    """``$K1207_CHROMIUM`` if set, else the first of :data:`CHROMIUM_NAMES` on PATH, else None."""
    explicit = os.environ.get("K1207_CHROMIUM")
    if explicit:
        return explicit if shutil.which(explicit) else None
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(
    page: str | Path,
    out: str | Path,
    size: tuple[int, int] = (1200, 900),
    budget_ms: int = 8000,
    chromium: str | None = None,
    timeout: float = 180.0,
) -> Path:
    """Write a PNG of ``page`` (a local HTML file) at ``size`` pixels, after ``budget_ms`` of page time."""
    browser = chromium or find_chromium()
    if browser is None:
        raise FileNotFoundError(f"no Chromium found to take a screenshot: {INSTALL_HINT}")
    page, out = Path(page).resolve(), Path(out).resolve()
    if not page.is_file():
        raise FileNotFoundError(f"no page to render at {page}")
    width, height = (int(v) for v in size)
    if width <= 0 or height <= 0:
        raise ValueError(f"screenshot size must be two positive integers, got {size!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        out.unlink()
    with tempfile.TemporaryDirectory(prefix="k1207-chromium-") as profile:
        cmd = [
            browser,
            "--headless",
            "--no-sandbox",  # needed as root and in containers
            "--use-gl=angle",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--virtual-time-budget={int(budget_ms)}",
            f"--screenshot={out}",
            page.as_uri(),
        ]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    if not out.is_file():
        tail = "\n".join(result.stderr.splitlines()[-10:])
        raise RuntimeError(f"Chromium wrote no screenshot (exit code {result.returncode}):\n{tail}")
    return out
