"""Regenerate the README's viewer screenshots with the project's own command (headless Chromium).

python viz/screenshot.py          # writes viz/sew_plane.png, viz/psi_undefined.png, viz/panda_stereographic.png
"""

from __future__ import annotations

import sys
from pathlib import Path

from k1207.cli import main

HERE = Path(__file__).resolve().parent
SHOTS = {
    "sew_plane.png": [],  # the sample configuration of `k1207 fk`: ψ ≈ −78°
    "psi_undefined.png": ["--zero-offset", "--q", "0,0,0,0,0,0,0"],  # S, E, W on the vertical line
    # the Panda (extra 'panda') with its wrist straight above the shoulder, where only the
    # stereographic angle is defined; q from arm.ik for that hand pose at ψ = 1 rad (6 decimals)
    "panda_stereographic.png": [
        "--panda",
        "--sew",
        "stereographic",
        "--q",
        "1.014269,-1.101643,0.042318,-1.750183,-0.49757,0.994935,0.690996",
    ],
}

if __name__ == "__main__":
    for name, args in SHOTS.items():
        code = main(["screenshot", "--out", str(HERE / name), *args])
        if code:
            sys.exit(code)
