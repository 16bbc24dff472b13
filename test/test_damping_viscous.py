"""Constant-c rope damping on the absolute lateral velocity (docs/model.md §10), a config option.

``installation.<suspension|compensating>_ropes.viscous_damping_n_s_m2`` = c (per rope, per metre)
adds the force −c V_t|z (building-fixed frame, chord included). Checked:

- a bad value is an error naming the field, the value and the rule;
- parked, ends held: the damping matrix is (c/m) M on each section's sine block, so every mode's
  damping ratio is exactly c / (2 m ω_k) (damped eigenproblem, three car heights, three modes);
- a parked car's rope under sway against the FD oracle's viscous damping c (V_t + w V_z) (w = 0
  parked: the same force), a damped time history through resonance.
"""

from __future__ import annotations

import numpy as np
import pytest
from fd_oracle import simulate_moving_string_fd

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.builders import build_lift
from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.stepper import simulate
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway
from liftsim_ros.physics.tension import quasi_static_tensions

C_VISC = 0.8  # N·s/m², one rope of 2.15 kg/m: ζ_1 ≈ 0.8 / (2 · 2.15 · 2π · 0.3) ≈ 10 %


def _case(d: dict, c: float, zeta: float = 0.0, **options) -> LiftCase:
    for key in ("suspension_ropes", "compensating_ropes"):
        d["installation"][key]["lateral_damping_ratio"] = zeta
        d["installation"][key]["viscous_damping_n_s_m2"] = c
    case = parse_case(d, "test")
    assert isinstance(case, LiftCase)
    return case.with_options(**options) if options else case


@pytest.mark.parametrize("bad", [-0.1, float("nan"), "0.5 Ns/m2", 2e4])
def test_bad_viscous_damping_is_a_named_error(highrise_dict, bad):
    highrise_dict["installation"]["suspension_ropes"]["viscous_damping_n_s_m2"] = bad
    with pytest.raises(ConfigError, match="viscous_damping_n_s_m2"):
        parse_case(highrise_dict, "test")


@pytest.mark.parametrize("height_m", [10.0, 84.0, 200.0])
def test_every_mode_has_ratio_c_over_2_m_omega(highrise_dict, height_m):
    case = _case(highrise_dict, C_VISC)
    an = FrequencyAnalyser(case)
    fr = an._frame(height_m, 0.0)
    mats, _ = an.free.matrices(fr)
    nm = an.n_modes
    for i in range(4):
        idx = an.free.lat_base[0] + i * nm + np.arange(nm)
        ix = np.ix_(idx, idx)
        m, c, k = mats.M[ix], mats.C[ix], mats.K[ix]
        a = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
        ev = np.linalg.eigvals(a)
        ev = np.sort_complex(ev[ev.imag > 0.0])[:3]
        ev = ev[np.argsort(np.abs(ev))]
        zeta = -ev.real / np.abs(ev)
        omega = np.abs(ev)  # undamped ω of each mode (|λ| = ω for viscous, mass-proportional damping)
        mass = an.free.params.mass_per_length_kg_m[i]
        np.testing.assert_allclose(zeta, C_VISC / (2.0 * mass * omega), rtol=1e-9)


def _history(model, inputs, res, s_out: np.ndarray) -> np.ndarray:
    """V of the car-side suspension rope at ``s_out`` along a run."""
    pairs = zip(res.t_s, res.q, strict=True)
    return np.array([model.displacement_field(inputs.frame(t), q, s_out, None)[0][0, 0] for t, q in pairs])


@pytest.mark.slow
def test_parked_damped_history_matches_fd_oracle(highrise_dict):
    """Car parked at 84 m (guides off: the car end follows the building), in-plane sway 0.3 m at
    the suspension rope's first frequency, 40 s, linear, c = 0.2 N·s/m² only. Oracle: 200 points,
    its viscous c (V_t + w V_z) with w = 0. Bound 1 % of max |V| at s = 0.25 and 0.5."""
    c = 0.2
    case = _case(highrise_dict, c, n_modes=8, nonlinear=False, vertical=False, guides="off")
    inst = case.installation
    ht = 84.0
    an = FrequencyAnalyser(case)
    f1 = float(an.section_hz(ht)[0, 0, 0])
    sway = HarmonicSway(0.3, f1, 0.0, 0.25, ramp_s=5.0)
    shape = CubicModeShape()
    model, inputs = build_lift(case, Stationary(ht), sway, shape, moving=True)
    t_end = 40.0
    res = simulate(model, inputs, t_end, out_dt_s=0.1)
    s_out = np.array([0.25, 0.5])
    v = _history(model, inputs, res, s_out)
    h0, height = inst.geometry.sheave_height_m, inst.building.height_m
    lengths = an.shaft.lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths[:4], 0.0)
    psi = float(shape.value(np.array([ht / height]))[0])

    def top(t: float) -> tuple[float, float, float]:
        sv = sway.sample(t)[0]
        return float(sv[0]), float(sv[1]), float(sv[2])

    def bot(t: float) -> tuple[float, float, float]:
        sv = sway.sample(t)[0]
        return psi * float(sv[0]), psi * float(sv[1]), psi * float(sv[2])

    fd = simulate_moving_string_fd(
        lambda t: h0, lambda t: ht, lambda t: 0.0, lambda t: 0.0,
        lambda s, t: ten.top_n[0] + (ten.bottom_n[0] - ten.top_n[0]) * np.asarray(s),
        inst.suspension.mass_per_length_kg_m, c, lambda t: top(t)[0], lambda t: bot(t)[0], t_end, res.t_s, s_out,
        n_points=200, rtol=1e-8, atol=1e-10,
        z_top_derivs_fn=lambda t: (h0, 0.0, 0.0), z_bot_derivs_fn=lambda t: (ht, 0.0, 0.0),
        v_top_derivs_fn=top, v_bot_derivs_fn=bot,
    )  # fmt: skip
    scale = np.abs(fd).max(axis=0)
    err = np.abs(v - fd).max(axis=0) / scale
    undamped = _case(highrise_dict, 0.0, n_modes=8, nonlinear=False, vertical=False, guides="off")
    m0, i0 = build_lift(undamped, Stationary(ht), sway, shape, moving=True)
    r0 = simulate(m0, i0, t_end, out_dt_s=0.1)
    v0 = _history(m0, i0, r0, s_out)
    print(f"viscous c = {c}: max|V_FD| {scale} m, model vs oracle {err}; undamped max|V| {np.abs(v0).max(axis=0)} m")
    assert err.max() < 0.01
    assert np.abs(v0).max() > 1.5 * scale.max()  # the damping matters
