"""The default tolerances refuse what J^ψ cannot give to a stated accuracy: W nearly on S."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207, ElbowAngleUndefined, ElbowTolerances

FOLDED = np.array([0.4, 1.0, 0.3, np.pi, 0.2, 0.3, 0.1])  # zero-offset arm, q4 = π: W = S exactly


def _near_fold(d: float) -> np.ndarray:
    q = FOLDED.copy()
    q[3] = np.pi - d  # ‖w‖ ≈ 0.546 m · d
    return q


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_w_nearly_on_s_is_refused_by_default(backend):
    """At ‖w‖ = 5.5e-9 m (above the collinear 1e-9) J^ψ once came out with relative error 1.2."""
    arm = K1207(zero_offset=True, backend=backend)
    q = _near_fold(1e-8)
    assert 1e-9 < float(arm.margins(q)["w_norm"]) < ElbowTolerances().shoulder_wrist
    for method in (arm.elbow_angle, arm.elbow_jacobian, arm.augmented_jacobian):
        with pytest.raises(ElbowAngleUndefined, match="W coincides with S") as info:
            method(q)
        assert info.value.case == "vertical"  # no line SW, so no vertical plane through it
    assert not arm.margins(q[None])["defined"][0] and np.isnan(arm.elbow_jacobian(q[None])).all()
    stereo = K1207(zero_offset=True, backend=backend, sew="stereographic")
    with pytest.raises(ElbowAngleUndefined, match="shoulder_wrist tolerance") as info:
        stereo.elbow_jacobian(q)
    assert info.value.case == "collinear" and info.value.tolerance == ElbowTolerances().shoulder_wrist


def test_above_the_shoulder_wrist_tolerance_j_psi_is_accurate():
    """Just above the default 1e-5 m, two independent roundings of J^ψ (compiled, Pinocchio) agree to
    1e-6 relative; measured 1.4e-10 … 3.4e-7 between 5e-6 and 5e-4 m (the bound ~1e-17 m²/‖w‖²)."""
    fast, ref = K1207(zero_offset=True), K1207(zero_offset=True, backend="pinocchio")
    for d in (2e-5, 1e-4, 1e-3):
        q = _near_fold(d)
        assert float(fast.margins(q)["w_norm"]) > ElbowTolerances().shoulder_wrist
        J, R = fast.elbow_jacobian(q), ref.elbow_jacobian(q)
        assert np.abs(J - R).max() <= 1e-6 * np.abs(R).max()


def test_the_shoulder_wrist_tolerance_is_settable():
    q = _near_fold(1e-8)
    loose = K1207(zero_offset=True, tolerances=ElbowTolerances(shoulder_wrist=1e-9))
    assert np.isfinite(loose.elbow_angle(q))  # the caller takes the risk knowingly
    with pytest.raises(ValueError, match="shoulder_wrist"):
        ElbowTolerances(shoulder_wrist=-1.0)
