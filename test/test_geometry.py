"""Shaft geometry: the four 1:1 sections (docs/model.md §1) and the n:1 free lengths."""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.geometry import ShaftGeometry, free_lengths_nroping_m


@pytest.fixture(scope="module")
def shaft() -> ShaftGeometry:
    return ShaftGeometry(load_lift_case("config/highrise.yaml").installation.geometry)


@pytest.mark.parametrize("ht", [0.0, 84.0, 236.0])
def test_section_lengths_follow_the_table(shaft: ShaftGeometry, ht: float) -> None:
    h0, b1, b2, trav = 248.0, 8.30, 0.50, 236.0
    z_cw = trav - ht  # c0 = 0: counterweight at its top when the car is at the bottom
    expected = [h0 - ht, ht + b1, z_cw + b1, h0 - b2 - z_cw]
    np.testing.assert_allclose(shaft.lengths_m(ht), expected, rtol=0, atol=1e-12)
    assert shaft.cw_height_m(ht) == pytest.approx(z_cw)


def test_lengths_close_and_material_moves_with_its_mass(shaft: ShaftGeometry) -> None:
    a = shaft.lengths_m(10.0)
    b = shaft.lengths_m(200.0)
    assert a[0] + a[3] == pytest.approx(b[0] + b[3])  # suspension rope length is constant
    assert a[1] + a[2] == pytest.approx(b[1] + b[2])  # compensating rope length is constant
    mo = shaft.motion(100.0, 4.0, 1.8)
    np.testing.assert_allclose(mo.w_m_s, [4.0, 4.0, -4.0, -4.0])  # car side up with the car, cw side down
    np.testing.assert_allclose(mo.length_rate_m_s, [-4.0, 4.0, -4.0, 4.0])
    np.testing.assert_allclose(mo.length_acc_m_s2, [-1.8, 1.8, -1.8, 1.8])
    # the top ends: sheave and diverter fixed, the car and the counterweight move
    np.testing.assert_allclose(mo.z_top_rate_m_s, [0.0, 4.0, -4.0, 0.0])
    np.testing.assert_allclose(mo.z_bot_m, [100.0, -8.30, -8.30, 136.0])


def test_nroping_free_lengths_change_n_times_faster() -> None:
    for n in (1, 2, 4):
        lf0, lc0 = free_lengths_nroping_m(n, 0.0, 40.0, 3.0, 5.0)
        lf1, lc1 = free_lengths_nroping_m(n, 1.0, 40.0, 3.0, 5.0)
        assert (lf0, lc0) == pytest.approx((3.0 + n * 40.0, 5.0))
        assert lf1 - lf0 == pytest.approx(-n)  # rope speed n·v
        assert lc1 - lc0 == pytest.approx(n)
    with pytest.raises(ConfigError, match=r"roping_ratio = 0: must be a whole number >= 1"):
        free_lengths_nroping_m(0, 0.0, 40.0, 3.0, 5.0)


def test_car_outside_the_shaft_is_refused(shaft: ShaftGeometry) -> None:
    with pytest.raises(ConfigError, match=r"car_height_m = 240.0: car outside the shaft: must be in \[0, 236.0\] m"):
        shaft.check_car_height(240.0)
