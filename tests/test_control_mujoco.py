"""MuJoCo closes the loop on the committed URDF (viz/track_mujoco.py): configuration control on
measured joint positions at 1 kHz over the 10 cm circle with ψ ± 60°. Needs mujoco (extra
'validate'); under CI the test runs (a missing mujoco fails it instead of skipping)."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from k1207.dh import link_transforms

REPO = Path(__file__).resolve().parents[1]

if os.environ.get("CI"):
    import mujoco  # noqa: F401  (CI installs the extra: fail, do not skip)
else:
    pytest.importorskip("mujoco")


def _example():
    spec = importlib.util.spec_from_file_location("track_mujoco", REPO / "viz" / "track_mujoco.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_mujoco_tracks_the_circle() -> None:
    """Pose error of MuJoCo's own link_7 ≤ 1e-3 m over 10 s (measured ≈ 5.0e-4 m, from the servo lag);
    MuJoCo's pose agrees with the D-H iteration at its measured q (≤ 1e-9 m: the same URDF)."""
    example = _example()
    out = example.run(10.0)
    pos, psi_err = example.errors(out)
    assert np.max(pos) <= 1e-3
    assert np.max(psi_err) <= 1e-2  # measured ≈ 4.9e-4 rad
    T_ref = link_transforms(out["q"][::500])[:, 7]
    assert np.max(np.abs(T_ref[:, :3, 3] - out["T_mujoco"][::500, :3, 3])) <= 1e-9
    assert np.all(np.abs(out["qdot"]) <= 1.0 + 1e-12)  # the URDF's velocity limits (1 rad/s)
