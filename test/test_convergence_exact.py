"""Convergence told truthfully (issue 14.8): the frequencies the README quotes against exact values.

Exact: the Bessel-function (J0/Y0) frequencies of a linearly tensioned string
(``fd_oracle.bessel_string_frequencies_hz``, test side, independent of the model code), with the
rig's end mass on its frame spring, and n/(2L)·√(T/m) for a uniform one. Checked:

- the rig's four in-plane modes at the shipped N = 4: f1-f3 within 0.1 % (f1 0.02 %), f4 +1.27 %
  (the README says so), and at the N ``rig_modes_needed`` reports all four within 0.1 %;
- every section of the high-rise at 0, 84, 200, 236 m: modes 1-3 within 0.1 % at N = 4, all four
  modes at the N :func:`~liftsim_ros.physics.convergence.modes_needed` reports (5-6), the 4th mode
  at N = 4 further off than 0.1 % somewhere (which is why 6 is needed);
- the Galerkin frequencies are upper bounds (Rayleigh-Ritz) and fall with N.
"""

from __future__ import annotations

import numpy as np
import pytest
from fd_oracle import bessel_string_frequencies_hz

from liftsim_ros.physics.config import LiftCase, RigCase, parse_case
from liftsim_ros.physics.convergence import modes_needed, rig_frequencies_hz, rig_modes_needed
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.tension import quasi_static_tensions

TOL = 1e-3


def _rig_exact(case: RigCase) -> np.ndarray:
    inst = case.installation
    g = inst.gravity_m_s2
    t_bot = inst.end_mass_kg * g
    t_top = t_bot + inst.mass_per_length_kg_m * g * inst.length_m
    return bessel_string_frequencies_hz(
        inst.length_m, inst.mass_per_length_kg_m, t_top, t_bot, 4, inst.end_mass_kg, inst.frame_stiffness_in_plane_n_m
    )


def test_rig_modes_against_bessel(rig_dict):
    case = parse_case(rig_dict, "rig")
    assert isinstance(case, RigCase)
    exact = _rig_exact(case)
    shipped = case.scenario.model.n_modes
    rel4 = rig_frequencies_hz(case, shipped) / exact - 1.0
    need = rig_modes_needed(case)
    n_all = int(need.max())
    rel_need = rig_frequencies_hz(case, n_all) / exact - 1.0
    print(f"rig exact {np.round(exact, 5)} Hz; N = {shipped}: {rel4}; needed {need.tolist()}, N = {n_all}: {rel_need}")
    assert shipped == 4
    assert np.all(np.abs(rel4[:3]) < TOL)
    assert 0.012 < rel4[3] < 0.0135  # the README's +1.27 %
    assert np.all(np.abs(rel_need) < TOL)
    errs = [np.abs(rig_frequencies_hz(case, n) / exact - 1.0) for n in (4, 8, 16)]
    assert np.all(np.diff(errs, axis=0) <= 1e-12)
    assert np.all(rig_frequencies_hz(case, 8) >= exact * (1 - 1e-9))


@pytest.mark.parametrize("height_m", [0.0, 84.0, 200.0, 236.0])
def test_highrise_sections_against_bessel(highrise_dict, height_m):
    case = parse_case(highrise_dict, "highrise")
    assert isinstance(case, LiftCase)
    need = modes_needed(case)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(height_m)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    f4 = FrequencyAnalyser(case).section_hz(height_m, n=4)[0]
    worst4 = np.zeros(4)
    for i in range(4):
        m = inst.suspension.mass_per_length_kg_m if i in (0, 3) else inst.compensating.mass_per_length_kg_m
        exact = bessel_string_frequencies_hz(lengths[i], m, ten.top_n[i], ten.bottom_n[i], 4)
        rel = f4[i] / exact - 1.0
        worst4 = np.maximum(worst4, np.abs(rel))
        assert np.all(rel >= -1e-9)  # upper bounds
        assert np.all(np.abs(rel[:3]) < TOL), f"section {i}: N = 4 modes 1-3 {rel}"
        n_i = int(need[i].max())
        fn = FrequencyAnalyser(case.with_options(n_modes=n_i)).section_hz(height_m, n=4)[0, i]
        assert np.all(np.abs(fn / exact - 1.0) < TOL), f"section {i}: N = {n_i} {fn / exact - 1.0}"
    print(f"{height_m} m: N = 4 worst |f/f_exact - 1| per mode {worst4}; N needed per section {need.tolist()}")


def test_fourth_mode_needs_more_than_four(highrise_dict):
    """The reason :func:`modes_needed` reports 5-6: at N = 4 the 4th mode is > 0.1 % off somewhere."""
    case = parse_case(highrise_dict, "highrise")
    assert isinstance(case, LiftCase)
    need = modes_needed(case)
    assert np.all(need[:, :3] == 4)
    assert need[:, 3].max() > 4
