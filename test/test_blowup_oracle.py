"""The modal stepper's answer against independent solutions, nonlinear, through arrival and 10 s beyond.

Issue 14.5: in one regime the default modal stepper returned a wrong answer without a word. These
tests hold the default stepper (its error control and the energy-balance sentinel,
physics/energy_balance.py) to

- the finite-difference oracle (test/fd_oracle.py, a Kirchhoff-Carrier moving string written
  without the Galerkin code) for the stretched suspension rope, 1:1 and the 2:1 sheave fall,
  undamped: a trip through the rope's resonance, then parked for 10 s;
- the same model integrated by DOP853 at rtol 1e-10 (damped and undamped), where the oracle's
  viscous damping law is not the model's modal one;
- the energy balance on the regime of the issue (suspension rope alone, linear sway shape,
  up-run 0 -> 236 m, parked 10 s on a 12 m rope): the sentinel must see the growth the
  default tolerances produce with the check off and remove it with the check on.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fd_oracle import simulate_moving_string_fd
from scipy.integrate import solve_ivp

from liftsim_ros.physics.builders import LiftInputs, build_lift, lift_params
from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.energy_balance import energy_j
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.modal_stepper import ModalStepper
from liftsim_ros.physics.model import InputFrame, RopeCarModel
from liftsim_ros.physics.stepper import simulate
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway
from liftsim_ros.physics.tension import quasi_static_tensions

PARKED_S = 10.0
#: in-plane sway at the machine room (m): the rope swings to ~2.4 m and stretches (the linear model
#: is 170 % off); with the thesis's 0.9 m it reaches 6 m, where the oracle needs a finer grid still
SWAY_M = 0.3


def _lift(d: dict, zeta: float, **options) -> LiftCase:
    for key in ("suspension_ropes", "compensating_ropes"):
        d["installation"][key]["lateral_damping_ratio"] = zeta
    case = parse_case(d, "test")
    assert isinstance(case, LiftCase)
    return case.with_options(**options)


@pytest.mark.slow
@pytest.mark.parametrize("roping", [1, 2])
def test_nonlinear_trip_and_parked_matches_fd_oracle(highrise_dict, roping):
    """Car 20 -> 150 m at 4 m/s through the suspension rope's resonance with 0.3 m / 0.3 Hz in-plane
    sway, then parked 10 s; nonlinear stretching, undamped, guides and vertical DOFs off, default
    modal stepper (dt 0.1 s, atol 1e-3 m, rtol 1e-2, energy check on). Oracle: 200 points, DOP853
    at rtol 1e-8, the rope's EA (one rope, as the model's dynamic tension EA e per rope).

    Bound 1 % of max |V| at s = 0.25 and 0.5. The oracle's grid error is second order and
    dominates: measured model-vs-oracle 5.1 %, 1.4 %, 0.45 % with 50, 100, 200 points (1:1), so
    the model agrees with the converged oracle to ~0.1 %. The stepper against DOP853 (rtol 1e-10)
    on the same model: bound 0.2 % (measured ~0.06 %). The stretching matters here: the linear
    model is further off than three times the bound.
    """
    case = _lift(highrise_dict, 0.0, n_modes=8, nonlinear=True, vertical=False, guides="off")
    inst = case.installation
    shaft = ShaftGeometry(inst.geometry, roping)
    section = 0
    w_factor = float(shaft.motion(0.0, 1.0, 0.0).w_m_s[section])
    shape = CubicModeShape()
    sway = HarmonicSway(SWAY_M, 0.30, 0.0, 0.25, ramp_s=5.0)  # in-plane only: the oracle is one plane
    trip = SCurveTrip.plan(20.0, 150.0, DriveLimits(4.0, 1.8, 1.8), t0_s=5.0)
    t_end = trip.t_end_s + PARKED_S
    h0, height = inst.geometry.sheave_height_m, inst.building.height_m
    m = inst.suspension.mass_per_length_kg_m

    def tension(s: np.ndarray, t: float) -> np.ndarray:
        ht, _, a, _ = trip.sample(t)
        ten = quasi_static_tensions(inst, shaft.lengths_m(ht)[:4], a, roping_ratio=roping)
        return ten.top_n[0] + (ten.bottom_n[0] - ten.top_n[0]) * np.asarray(s)

    def v_top(t: float) -> tuple[float, float, float]:
        sv = sway.sample(t)[0]
        return float(sv[0]), float(sv[1]), float(sv[2])

    def v_bot(t: float) -> tuple[float, float, float]:
        ht, v, a, _ = trip.sample(t)
        sv = sway.sample(t)[0]
        x = np.array([ht / height])
        p, p1, p2 = float(shape.value(x)[0]), float(shape.d1(x)[0]), float(shape.d2(x)[0])
        return (
            p * sv[0],
            p * sv[1] + p1 * v / height * sv[0],
            p * sv[2] + 2 * p1 * v / height * sv[1] + (p2 * v * v / height**2 + p1 * a / height) * sv[0],
        )

    model = RopeCarModel(lift_params(case, False, shaft))
    _, inputs = build_lift(case, trip, sway, shape, moving=True)
    inputs.shaft = shaft
    times = np.arange(0.0, t_end, 0.1)
    s_out = np.array([0.25, 0.5])
    fd = simulate_moving_string_fd(
        lambda t: h0, lambda t: trip.sample(t)[0],
        lambda t: w_factor * trip.sample(t)[1], lambda t: w_factor * trip.sample(t)[2],
        tension, m, 0.0, lambda t: v_top(t)[0], lambda t: v_bot(t)[0], t_end, times, s_out,
        n_points=200, rtol=1e-8, atol=1e-10,
        z_top_derivs_fn=lambda t: (h0, 0.0, 0.0), z_bot_derivs_fn=lambda t: trip.sample(t)[:3],
        v_top_derivs_fn=v_top, v_bot_derivs_fn=v_bot,
        stretch_ea_n=float(model.params.ea_one_rope_n[section]),
    )  # fmt: skip

    def history(mdl: RopeCarModel) -> np.ndarray:
        res = simulate(mdl, inputs, t_end, out_dt_s=0.1)
        n = min(len(times), len(res.t_s))
        return np.array(
            [
                mdl.displacement_field(inputs.frame(t), q, s_out, None)[0][0, section]
                for t, q in zip(res.t_s[:n], res.q[:n], strict=True)
            ]
        )

    v = history(model)
    nd = model.n_dof
    sol = solve_ivp(lambda t, x: model.rhs(t, x, inputs), (0.0, times[len(v) - 1]), np.zeros(2 * nd),
                    method="DOP853", t_eval=times[: len(v)], rtol=1e-10, atol=1e-12)  # fmt: skip
    v_ivp = np.array(
        [
            model.displacement_field(inputs.frame(t), sol.y[:nd, k], s_out, None)[0][0, section]
            for k, t in enumerate(sol.t)
        ]
    )
    n = len(v)
    scale = np.abs(fd[:n]).max(axis=0)
    err = np.abs(v - fd[:n]).max(axis=0) / scale
    after = times[:n] >= trip.t_end_s
    err_after = np.abs(v[after] - fd[:n][after]).max(axis=0) / scale
    v_lin = history(RopeCarModel(lift_params(case.with_options(nonlinear=False), False, shaft)))
    err_lin = np.abs(v_lin - fd[:n]).max(axis=0) / scale
    err_step = np.abs(v - v_ivp).max(axis=0) / scale
    err_model = np.abs(v_ivp - fd[:n]).max(axis=0) / scale
    print(
        f"stepper vs DOP853 on the same model {err_step}, that model vs the oracle {err_model}; "
        f"{roping}:1 nonlinear, trip + {PARKED_S:g} s parked: max|V_FD| = {scale} m, max|dV|/max|V| "
        f"whole run {err}, parked {err_after}; linear model against the nonlinear oracle {err_lin}"
    )
    assert scale.max() > 1.0
    assert err.max() < 0.01
    assert err_step.max() < 2e-3
    assert err_lin.max() > 0.03


def _modal_vs_dop853(case: LiftCase, trip: SCurveTrip, sway: HarmonicSway, t_end: float) -> tuple[float, float]:
    """max |V_modal − V_DOP853| / max |V| at s = 0.25, 0.5 of the car-side suspension rope, and max |V|."""
    model, inputs = build_lift(case, trip, sway, CubicModeShape(), moving=True)
    times = np.arange(0.0, t_end, 0.1)
    s_out = np.array([0.25, 0.5])
    res = simulate(model, inputs, float(times[-1]), out_dt_s=0.1)
    nd = model.n_dof
    sol = solve_ivp(lambda t, x: model.rhs(t, x, inputs), (0.0, float(times[-1])), np.zeros(2 * nd),
                    method="DOP853", t_eval=res.t_s, rtol=1e-10, atol=1e-12)  # fmt: skip

    def field(t: float, q: np.ndarray) -> np.ndarray:
        return model.displacement_field(inputs.frame(t), q, s_out, None)[0][0, 0]

    a = np.array([field(t, q) for t, q in zip(res.t_s, res.q, strict=True)])
    b = np.array([field(t, sol.y[:nd, k]) for k, t in enumerate(sol.t)])
    scale = float(np.abs(b).max())
    return float(np.abs(a - b).max() / scale), scale


@pytest.mark.slow
@pytest.mark.parametrize("zeta", [0.0, 0.01])
def test_nonlinear_damped_and_undamped_stepper_matches_dop853(highrise_dict, zeta):
    """The whole car side and counterweight side (four sections, both planes, thesis sway), nonlinear,
    vertical off, damped (ζ = 1 %, the model's modal law, which the oracle does not have) and
    undamped: the default modal stepper against DOP853 at rtol 1e-10 on the same right-hand side,
    through arrival and 10 s parked. Bound 1 % of max |V|."""
    case = _lift(highrise_dict, zeta, n_modes=4, nonlinear=True, vertical=False, guides="off")
    trip = SCurveTrip.plan(20.0, 150.0, DriveLimits(4.0, 1.8, 1.8), t0_s=5.0)
    err, scale = _modal_vs_dop853(case, trip, HarmonicSway(0.3, 0.30, 0.12, 0.25, ramp_s=5.0), trip.t_end_s + PARKED_S)
    print(f"zeta = {zeta}: modal vs DOP853 max|dV|/max|V| = {err:.2e} (max|V| = {scale:.3f} m)")
    assert scale > 0.5
    assert err < 0.01


class LinearShape:
    """ψ(s) = s: the car end follows S · h / H (issue 14.5's case)."""

    def value(self, s):
        return np.asarray(s, dtype=float) * 1.0

    def d1(self, s):
        return np.ones_like(np.asarray(s, dtype=float))

    def d2(self, s):
        return np.zeros_like(np.asarray(s, dtype=float))


class _SectionInputs:
    """The inputs of one section of a lift (the frame's per-section arrays cut to it)."""

    def __init__(self, inner: LiftInputs, section: int):
        self.inner, self.sl = inner, slice(section, section + 1)

    def frame(self, t_s: float) -> InputFrame:
        fr, sl = self.inner.frame(t_s), self.sl
        return InputFrame(
            fr.t_s, fr.length_m[sl], fr.length_rate_m_s[sl], fr.length_acc_m_s2[sl], fr.z_top_m[sl],
            fr.z_top_rate_m_s[sl], fr.z_top_acc_m_s2[sl], fr.w_m_s[sl], fr.w_rate_m_s2[sl], fr.tension_top_n[sl],
            fr.tension_bot_n[sl], fr.end_xi[:, sl], fr.car, fr.sway,
        )  # fmt: skip


def _suspension_rope_alone(highrise_dict: dict) -> tuple[RopeCarModel, _SectionInputs, SCurveTrip]:
    """Issue 14.5's case: the car-side suspension rope on its own (guides off, vertical off),
    nonlinear, undamped, up-run 0 -> 236 m (v 6, a 1, j 1.5) from t = 2 s, in-plane sway 0.10 m at
    0.20 Hz ramped over 5 s, linear sway shape: a one-section model of section 0."""
    case = _lift(highrise_dict, 0.0, n_modes=4, nonlinear=True, vertical=False, guides="off")
    trip = SCurveTrip.plan(0.0, 236.0, DriveLimits(6.0, 1.0, 1.5), t0_s=2.0)
    full, inputs = build_lift(case, trip, HarmonicSway(0.10, 0.20, 0.0, 0.20, ramp_s=5.0), LinearShape(), moving=True)
    p, sl = full.params, slice(0, 1)
    params = dataclasses.replace(
        p, section_names=p.section_names[sl], n_ropes=p.n_ropes[sl], mass_per_length_kg_m=p.mass_per_length_kg_m[sl],
        ea_one_rope_n=p.ea_one_rope_n[sl], lateral_damping_ratio=p.lateral_damping_ratio[:, sl],
        end_kind=p.end_kind[:, sl], vertical_top=p.vertical_top[sl], vertical_bot=p.vertical_bot[sl],
        strain_group=None,
    )  # fmt: skip
    return RopeCarModel(params), _SectionInputs(inputs, 0), trip


def _parked_energy(
    model: RopeCarModel, inputs: _SectionInputs, t_s: np.ndarray, q: np.ndarray, v: np.ndarray
) -> np.ndarray:
    out = []
    for t, qq, vv in zip(t_s, q, v, strict=True):
        fr = inputs.frame(float(t))
        mats, bnd = model.matrices(fr)
        out.append(energy_j(model, fr, mats, bnd[:, 0], qq, vv))
    return np.array(out)


@pytest.mark.slow
def test_energy_sentinel_catches_growth_after_arrival(highrise_dict):
    """Parked on a 12 m rope after the up-run, the energy is constant (the 0.2 Hz sway does almost no
    work on a 4.4 Hz rope): DOP853 at rtol 1e-9 keeps it to 0.2 % over the 10 s. The default modal
    stepper with the energy check off pumps energy into the unresolved rope (measured +9 %, issue
    14.5's growth); with the check in 'flag' mode the sentinel counts those steps; with it on
    (default, 'reject') the drift stays below 0.5 % and no accepted step is flagged."""
    model, inputs, trip = _suspension_rope_alone(highrise_dict)
    t_out = np.arange(trip.t_end_s, trip.t_end_s + PARKED_S + 1e-9, 0.5)
    drift = {}
    for mode in ("off", "flag", "reject"):
        st = ModalStepper(model, inputs, energy_check=mode)
        qs, vs = [], []
        for t in t_out:
            st.advance_to(float(t))
            qs.append(st.q.copy())
            vs.append(st.v.copy())
        e = _parked_energy(model, inputs, t_out, np.array(qs), np.array(vs))
        drift[mode] = (float(e.max() / e[0] - 1.0), float(e.min() / e[0] - 1.0), st.balance.summary())
    nd = model.n_dof
    sol = solve_ivp(lambda t, x: model.rhs(t, x, inputs), (0.0, float(t_out[-1])), np.zeros(2 * nd),
                    method="DOP853", t_eval=t_out, rtol=1e-9, atol=1e-11)  # fmt: skip
    e_ref = _parked_energy(model, inputs, t_out, sol.y[:nd].T, sol.y[nd:].T)
    ref = float(np.abs(e_ref / e_ref[0] - 1.0).max())
    print(f"parked energy drift: DOP853 {ref:.2e}; modal " + "; ".join(f"{k}: {v}" for k, v in drift.items()))
    assert ref < 2e-3
    assert drift["off"][0] > 0.03  # the growth of issue 14.5 (without the sentinel)
    assert drift["flag"][2]["steps_flagged"] > 0  # seen and reported
    assert max(abs(drift["reject"][0]), abs(drift["reject"][1])) < 5e-3
    assert drift["reject"][2]["steps_flagged"] == 0
