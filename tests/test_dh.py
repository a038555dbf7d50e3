"""Table 1 and the interlink transform, checked entry by entry against an independent product."""

from __future__ import annotations

import numpy as np
import pytest

from k1207 import INCH, dh
from k1207.dh import dh_table, interlink_transform


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rot_z(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def test_table1_inches_as_printed():
    lengths = dh.link_lengths_inches()
    assert lengths == {
        "a1": 4.850,
        "a2": -4.250,
        "a3": -3.125,
        "a4": 3.125,
        "a5": -1.937,
        "a6": 1.937,
        "d3": 21.5,
        "d5": 21.5,
    }
    alphas = [row.alpha_deg for row in dh.TABLE1_INCHES]
    assert alphas == [0, -90, 90, -90, 90, -90, 90]


def test_metres_are_inches_times_0_0254_exactly():
    assert INCH == 0.0254
    table = dh_table()
    inches = dh.link_lengths_inches()
    expected_a = [0.0] + [inches[f"a{i}"] * 0.0254 for i in range(1, 7)]
    assert table[:, 1].tolist() == expected_a
    assert table[:, 2].tolist() == [0, 0, 21.5 * 0.0254, 0, 21.5 * 0.0254, 0, 0]
    # the centimetre column of Table 1 is the rounded conversion
    assert table[1, 1] * 100 == pytest.approx(12.319, abs=5e-4)
    assert table[2, 2] * 100 == pytest.approx(54.61, abs=5e-3)


def test_zero_offset_table_zeroes_only_the_offsets():
    full, zero = dh_table(), dh_table(zero_offset=True)
    np.testing.assert_array_equal(zero[:, 1], 0.0)
    np.testing.assert_array_equal(zero[:, [0, 2]], full[:, [0, 2]])


@pytest.mark.parametrize("row", range(7))
def test_interlink_transform_is_craig_product(row):
    """Each entry of the paper's ^{i-1}T_i against Rot_x(α) Trans_x(a) Rot_z(θ) Trans_z(d).

    The paper prints α_{i-1} in entry (1, 4); the product shows it is a_{i-1} (erratum).
    """
    alpha, a, d = dh_table()[row]
    for theta in np.linspace(-3, 3, 13):
        expected = _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(theta) @ _trans(0, 0, d)
        np.testing.assert_allclose(interlink_transform(alpha, a, d, theta), expected, atol=1e-15)
        assert interlink_transform(alpha, a, d, theta)[0, 3] == a


def test_twist_cosines_are_exact():
    """Every α is 0 or ±90°, so the iteration uses exact 0/±1 for cos α and sin α."""
    for alpha in dh_table()[:, 0]:
        T = interlink_transform(alpha, 0.1, 0.2, 0.0)
        assert set(np.round(T[1:3, 2], 15)).issubset({-1.0, 0.0, 1.0})
        assert T[1, 2] in (-1.0, 0.0, 1.0)


def test_link_transforms_batch_matches_single(random_q):
    batch = dh.link_transforms(random_q[:50])
    for q, T in zip(random_q[:50], batch, strict=True):
        np.testing.assert_array_equal(dh.link_transforms(q), T)


def test_zero_configuration_is_figure_2():
    """At θ = 0 the zero-offset arm stands straight up: O_7 at height d3 + d5, on the z_0 axis."""
    T = dh.link_transforms(np.zeros(7), zero_offset=True)
    np.testing.assert_allclose(T[7][:3, 3], [0, 0, 43 * INCH], atol=1e-15)
    np.testing.assert_allclose(T[7][:3, :3], np.eye(3), atol=1e-15)


@pytest.mark.parametrize("bad", [-1, 8, 2.5, True, "link_3", None])
def test_reference_jacobian_refuses_point_and_frame_outside_0_to_7(bad):
    """-1 would silently index F_7, True F_1: both must be refused like the arm's own jacobian."""
    q = np.linspace(-1.0, 1.0, 7)
    with pytest.raises(ValueError, match="point"):
        dh.reference_jacobian(q, point=bad)
    with pytest.raises(ValueError, match="frame"):
        dh.reference_jacobian(q, frame=bad)
