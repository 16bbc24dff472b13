"""Static equilibrium of the quasi-static tensions (docs/model.md §4), checked by free bodies.

The free-body computation below is written independently of
:mod:`liftsim_ros.physics.tension`: every section's per-rope tension is
built from the weight (and inertia) of what hangs below its top end.
"""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.tension import quasi_static_tensions, static_residuals_n

HEIGHTS_M = (0.0, 0.5, 50.0, 84.0, 118.0, 200.0, 236.0)


@pytest.fixture
def case(highrise_dict) -> LiftCase:
    c = parse_case(highrise_dict, "highrise")
    assert isinstance(c, LiftCase)
    return c


@pytest.fixture
def unbalanced(highrise_dict) -> LiftCase:
    """Different ropes and masses on every body, so no symmetry can hide a swapped term."""
    inst = highrise_dict["installation"]
    inst["suspension_ropes"].update(count=8, mass_per_length_kg_m=1.6)
    inst["compensating_ropes"].update(count=4, mass_per_length_kg_m=3.1)
    inst["masses"].update(car_kg=9100.0, comp_sheave_kg=5200.0, counterweight_kg=11800.0)
    inst["geometry"].update(cw_offset_m=3.0, diverter_drop_m=1.2)
    c = parse_case(highrise_dict, "unbalanced")
    assert isinstance(c, LiftCase)
    return c


def _weight_n(case: LiftCase) -> float:
    inst = case.installation
    return (inst.car_kg + inst.comp_sheave_kg + inst.counterweight_kg) * inst.gravity_m_s2


@pytest.mark.parametrize("which", ["case", "unbalanced"])
@pytest.mark.parametrize("ht", HEIGHTS_M)
def test_static_residuals_vanish(request, which, ht):
    case = request.getfixturevalue(which)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    res = static_residuals_n(inst, lengths)
    assert set(res) == {"car", "comp_sheave", "counterweight", "traction_sheave"}
    scale = _weight_n(case)
    for body, r in res.items():
        assert abs(r) <= 1e-9 * scale, f"{body}: residual {r} N at ht = {ht} m"


def _free_body_tensions(case: LiftCase, ht: float, a_car: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-rope (top, bottom) tensions from free bodies cut just below each section's top end.

    Everything hanging from a cut moves rigidly with the body it belongs to: the
    car-side rope loop and the car accelerate with a_car, the counterweight side
    with -a_car; the compensating sheave is fixed in height (a = 0) and hangs in
    2 n2 rope ends, so each end carries M2 g / (2 n2).
    """
    inst = case.installation
    g = inst.gravity_m_s2
    geo = inst.geometry
    n1, n2 = inst.suspension.count, inst.compensating.count
    m1, m2 = inst.suspension.mass_per_length_kg_m, inst.compensating.mass_per_length_kg_m
    z_cw = geo.travel_m - ht + geo.cw_offset_m
    l1 = geo.sheave_height_m - ht
    l2 = ht + geo.comp_sheave_depth_m
    l3 = z_cw + geo.comp_sheave_depth_m
    l4 = geo.sheave_height_m - geo.diverter_drop_m - z_cw
    a_cw = -a_car
    # bottom ends of the compensating ropes: half the sheave per rope end
    t2_bot = t3_bot = inst.comp_sheave_kg * g / (2 * n2)
    # top of section 2 (at the car): the rope below moves with the car
    t2_top = t2_bot + m2 * l2 * (g + a_car)
    t3_top = t3_bot + m2 * l3 * (g + a_cw)
    # car: n1 T1_bot - n2 T2_top - M1 g = M1 a_car
    t1_bot = (inst.car_kg * (g + a_car) + n2 * t2_top) / n1
    t4_bot = (inst.counterweight_kg * (g + a_cw) + n2 * t3_top) / n1
    t1_top = t1_bot + m1 * l1 * (g + a_car)
    t4_top = t4_bot + m1 * l4 * (g + a_cw)
    return np.array([t1_top, t2_top, t3_top, t4_top]), np.array([t1_bot, t2_bot, t3_bot, t4_bot])


@pytest.mark.parametrize("which", ["case", "unbalanced"])
@pytest.mark.parametrize("ht", (0.0, 84.0, 236.0))
@pytest.mark.parametrize("a_car", (0.0, 1.8, -1.8))
def test_quasi_static_tensions_match_free_bodies(request, which, ht, a_car):
    case = request.getfixturevalue(which)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, a_car)
    top, bot = _free_body_tensions(case, ht, a_car)
    np.testing.assert_allclose(ten.top_n, top, rtol=1e-12)
    np.testing.assert_allclose(ten.bottom_n, bot, rtol=1e-12)
    np.testing.assert_allclose(ten.mean_n, 0.5 * (top + bot), rtol=1e-12)


@pytest.mark.parametrize("ht", HEIGHTS_M)
def test_traction_sheave_carries_total_weight(case, ht):
    """n1 (T1_top + T4_top) = g (M1 + M2 + M3 + every rope's mass), summed independently here."""
    inst = case.installation
    g = inst.gravity_m_s2
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    n1, n2 = inst.suspension.count, inst.compensating.count
    rope_kg = n1 * inst.suspension.mass_per_length_kg_m * (lengths[0] + lengths[3])
    rope_kg += n2 * inst.compensating.mass_per_length_kg_m * (lengths[1] + lengths[2])
    total_n = (inst.car_kg + inst.comp_sheave_kg + inst.counterweight_kg + rope_kg) * g
    assert n1 * (ten.top_n[0] + ten.top_n[3]) == pytest.approx(total_n, rel=1e-12)
    # the rope loop is closed: its total length does not depend on the car position
    assert lengths[0] + lengths[3] == pytest.approx(2 * 248.0 - 0.5 - 236.0 - 0.0, rel=1e-12)
    assert lengths[1] + lengths[2] == pytest.approx(236.0 + 2 * 8.30, rel=1e-12)


def test_traction_sheave_load_with_acceleration(case):
    """Accelerating, the sheave carries weight + M a of the car side − M a of the cw side (rigid bodies)."""
    inst = case.installation
    g, a = inst.gravity_m_s2, 1.8
    ht = 100.0
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, a)
    n1, n2 = inst.suspension.count, inst.compensating.count
    m1, m2 = inst.suspension.mass_per_length_kg_m, inst.compensating.mass_per_length_kg_m
    car_side_kg = inst.car_kg + n1 * m1 * lengths[0] + n2 * m2 * lengths[1]
    cw_side_kg = inst.counterweight_kg + n1 * m1 * lengths[3] + n2 * m2 * lengths[2]
    expected = car_side_kg * (g + a) + cw_side_kg * (g - a) + inst.comp_sheave_kg * g
    assert n1 * (ten.top_n[0] + ten.top_n[3]) == pytest.approx(expected, rel=1e-12)


def test_tensions_positive_everywhere(case):
    inst = case.installation
    shaft = ShaftGeometry(inst.geometry)
    for ht in np.linspace(0.0, inst.geometry.travel_m, 25):
        for a in (-1.8, 0.0, 1.8):
            ten = quasi_static_tensions(inst, shaft.lengths_m(ht), a)
            assert np.all(ten.top_n > 0) and np.all(ten.bottom_n > 0)
            assert np.all(ten.top_n >= ten.bottom_n) or a < -inst.gravity_m_s2
