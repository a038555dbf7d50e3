"""Regenerate the README's viewer screenshots with the project's own command (headless Chromium).

python viz/screenshot.py          # writes viz/sew_plane.png and viz/psi_undefined.png
"""

from __future__ import annotations

import sys
from pathlib import Path

from k1207.cli import main

HERE = Path(__file__).resolve().parent
SHOTS = {
    "sew_plane.png": [],  # the sample configuration of `k1207 fk`: ψ ≈ −78°
    "psi_undefined.png": ["--zero-offset", "--q", "0,0,0,0,0,0,0"],  # S, E, W on the vertical line
}

if __name__ == "__main__":
    for name, args in SHOTS.items():
        code = main(["screenshot", "--out", str(HERE / name), *args])
        if code:
            sys.exit(code)
