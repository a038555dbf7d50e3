"""Bad input is refused with a message that says what was expected."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import K1207, UnknownFrame


@pytest.mark.parametrize(
    ("q", "message"),
    [
        (np.zeros(6), r"shape \(7,\) or \(N, 7\)"),
        (np.zeros((2, 3)), r"shape \(7,\) or \(N, 7\)"),
        (np.zeros((2, 7, 1)), r"shape"),
        (np.array([0, 0, 0, np.nan, 0, 0, 0]), "finite"),
        (np.array([0, 0, 0, np.inf, 0, 0, 0]), "finite"),
        (["a"] * 7, "real numbers"),
        ([1j] * 7, "real numbers"),
        (None, "real numbers"),
    ],
)
@pytest.mark.parametrize("method", ["fk", "link_transforms", "jacobian", "elbow_angle", "augmented_jacobian"])
def test_bad_q_is_refused(offset_arm, q, message, method):
    with pytest.raises(ValueError, match=message):
        getattr(offset_arm, method)(q)


@pytest.mark.parametrize("bad", [-1, 8, 2.5, "link_9", True])
def test_point_and_frame_outside_0_to_7(offset_arm, bad):
    with pytest.raises(ValueError, match="point"):
        offset_arm.jacobian(np.zeros(7), point=bad)
    with pytest.raises(ValueError, match="frame"):
        offset_arm.jacobian(np.zeros(7), frame=bad)


def test_unknown_frame_is_a_value_error():
    assert issubclass(UnknownFrame, ValueError)


@pytest.mark.parametrize("vertical", [(0, 0, 0), (1, 0), (np.nan, 0, 1)])
def test_bad_vertical(vertical):
    with pytest.raises(ValueError, match="vertical"):
        K1207(vertical=vertical)
