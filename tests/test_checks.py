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


@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
@pytest.mark.parametrize(
    "method", ["fk", "link_transforms", "jacobian", "elbow_angle", "elbow_jacobian", "augmented_jacobian", "margins"]
)
def test_boolean_q_is_refused(backend, method):
    """True/False are not joint angles: a boolean array must not be read as 1.0/0.0 rad."""
    arm = K1207(backend=backend)
    for q in (np.ones(7, dtype=bool), [True] * 7, np.zeros((2, 7), dtype=bool)):
        with pytest.raises(ValueError, match="real numbers"):
            getattr(arm, method)(q)


def test_boolean_q_is_refused_by_the_reference_iteration():
    from k1207 import dh

    with pytest.raises(ValueError, match="real numbers"):
        dh.link_transforms(np.ones(7, dtype=bool))


@pytest.mark.parametrize(
    ("method", "shape"),
    [
        ("fk", (0, 4, 4)),
        ("link_transforms", (0, 8, 4, 4)),
        ("jacobian", (0, 6, 7)),
        ("elbow_angle", (0,)),
        ("elbow_jacobian", (0, 7)),
        ("augmented_jacobian", (0, 7, 7)),
    ],
)
@pytest.mark.parametrize("backend", ["fast", "pinocchio"])
def test_empty_batch_gives_empty_stacked_results(backend, method, shape):
    """A batch of N = 0 configurations returns N = 0 rows on both backends (numpy's convention)."""
    arm = K1207(backend=backend)
    assert getattr(arm, method)(np.zeros((0, 7))).shape == shape
    assert arm.margins(np.zeros((0, 7)))["defined"].shape == (0,)


@pytest.mark.parametrize("bad", ["False", "yes", None, 2, 0.5])
def test_zero_offset_must_be_a_boolean(bad):
    """K1207(zero_offset="False") must not silently build the zero-offset arm."""
    with pytest.raises(ValueError, match="zero_offset"):
        K1207(zero_offset=bad)


def test_zero_offset_accepts_booleans_and_0_1():
    assert K1207(zero_offset=np.bool_(True)).zero_offset is True
    assert K1207(zero_offset=0).zero_offset is False
