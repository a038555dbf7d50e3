"""Live demo: a meshcat server on 127.0.0.1, and a loop that moves the arm; every overlay follows.

    python viz/demo_sew_plane.py      # prints the URL; Ctrl-C to stop

Joint 1 turns everything about V̂ (ψ stays), then joint 3 turns the elbow plane (ψ changes).
"""

from __future__ import annotations

import time

import numpy as np

from k1207 import K1207
from k1207.cli import SAMPLE_Q
from k1207.viewer import SEWScene

if __name__ == "__main__":
    scene = SEWScene(K1207())
    q0 = np.array(SAMPLE_Q)
    scene.show(q0)
    scene.fit_camera()
    print(f"open {scene.url()}  (Ctrl-C to stop)")
    try:
        for k in range(10**9):
            t = 0.05 * k
            q = q0.copy()
            q[0] += 0.5 * np.sin(0.5 * t)
            q[2] += 0.5 * np.sin(0.3 * t)
            pose = scene.show(q)
            if k % 20 == 0:
                print(pose.caption, flush=True)
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        scene.close()
