"""A standalone animated page: joint 3 swept about the sample configuration, overlays key-framed.

python viz/demo_animation.py      # writes out/animation.html (no server); open it in a browser
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from k1207 import K1207
from k1207.cli import SAMPLE_Q
from k1207.viewer import RecordingWindow, SEWScene

OUT = Path(__file__).resolve().parents[1] / "out" / "animation.html"

if __name__ == "__main__":
    scene = SEWScene(K1207(), viewer=RecordingWindow())
    qs = np.tile(SAMPLE_Q, (80, 1))
    qs[:, 2] += 0.5 * np.sin(np.linspace(0, 2 * np.pi, 80))
    scene.show(qs[0])
    scene.fit_camera()
    scene.animate(qs, fps=20, repetitions=1000)
    print(scene.note)
    print(f"wrote {scene.write_html(OUT)}")
