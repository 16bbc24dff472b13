"""The Galerkin model against the independent finite-difference oracle (test/fd_oracle.py).

Frequencies of every rope section and of the car-side junction (car on its
guides between the suspension and compensating ropes), the rig rope with its
end mass, and a time history of the car-side suspension rope while the car
travels through the rope's resonance with the sway.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from fd_oracle import junction_frequencies_fd, simulate_moving_string_fd, string_frequencies_fd

from liftsim_ros.physics.builders import build_lift, build_rig, lift_params
from liftsim_ros.physics.config import LiftCase, RigCase, parse_case
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.model import RopeCarModel
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.stepper import simulate
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway
from liftsim_ros.physics.tension import quasi_static_tensions

HEIGHTS_M = (10.0, 84.0, 200.0)


def _lift(d: dict, **options) -> LiftCase:
    case = parse_case(d, "test")
    assert isinstance(case, LiftCase)
    return case.with_options(**options) if options else case


@pytest.mark.parametrize("n_modes", [4, 8])
@pytest.mark.parametrize("ht", HEIGHTS_M)
def test_section_frequencies_match_fd(highrise_dict, ht, n_modes):
    """Every section, ends held, tensions from quasi_static_tensions: within 1 % of the FD chain (400 points).

    With N = 4 the first three modes are compared (the highest retained sine
    mode is the least converged: up to 1.8 % off for the 234 m compensating
    rope, whose tension varies by ±25 %); with N = 8 all four.
    """
    case = _lift(highrise_dict, n_modes=n_modes)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    f = FrequencyAnalyser(case).section_hz(ht, n=4)
    k = 3 if n_modes == 4 else 4
    worst = 0.0
    for i in range(4):
        m = inst.suspension.mass_per_length_kg_m if i in (0, 3) else inst.compensating.mass_per_length_kg_m
        fd = string_frequencies_fd(lengths[i], m, ten.top_n[i], ten.bottom_n[i], n_points=400, n_freqs=4)
        rel = np.abs(f[0, i, :k] / fd[:k] - 1.0)
        worst = max(worst, float(rel.max()))
        assert rel.max() < 0.01, f"section {i} at {ht} m: {f[0, i]} vs FD {fd}"
    print(f"N = {n_modes}, ht = {ht} m: worst section |f/f_FD - 1| = {worst:.2e}")


@pytest.mark.parametrize("k_guide", [80e3, 30e3])
@pytest.mark.parametrize("ht", HEIGHTS_M)
def test_car_side_junction_matches_fd(highrise_dict, ht, k_guide):
    """Coupled car side (suspension rope, car on guides, compensating rope): 4 lowest within 1 %."""
    highrise_dict["installation"]["guides"]["in_plane_stiffness_n_m"] = k_guide
    highrise_dict["installation"]["guides"]["out_of_plane_stiffness_n_m"] = k_guide
    case = _lift(highrise_dict, n_modes=4)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    f = FrequencyAnalyser(case).car_side_hz(ht, 4)
    fd = junction_frequencies_fd(
        lengths[0], inst.suspension.mass_per_length_kg_m, ten.top_n[0], ten.bottom_n[0], inst.suspension.count,
        lengths[1], inst.compensating.mass_per_length_kg_m, ten.top_n[1], ten.bottom_n[1], inst.compensating.count,
        inst.car_kg, k_guide, n_points=300, n_freqs=4,
    )  # fmt: skip
    rel = np.abs(f[0] / fd - 1.0)
    print(f"k = {k_guide:.0f} N/m, ht = {ht} m: model {np.round(f[0], 5)} FD {np.round(fd, 5)} max rel {rel.max():.1e}")
    assert rel.max() < 0.01
    np.testing.assert_allclose(f[1], f[0], rtol=1e-10)  # k1 = k2: both planes alike


def test_rig_frequencies_match_fd(rig_dict):
    """Rig rope: in plane on the end mass + frame spring, out of plane fixed at the bottom."""
    case = parse_case(rig_dict, "rig")
    assert isinstance(case, RigCase)
    inst = case.installation
    model, inputs = build_rig(case, HarmonicSway(0.0, 0.4, 0.0, 0.4))
    mats, _ = model.matrices(inputs.frame(0.0))
    nm = case.scenario.model.n_modes
    g = inst.gravity_m_s2
    t_bot = inst.end_mass_kg * g
    t_top = t_bot + inst.mass_per_length_kg_m * g * inst.length_m
    for plane, idx, kwargs in (
        (0, np.arange(nm + 1), {"end_mass_kg": inst.end_mass_kg, "end_spring_n_m": inst.frame_stiffness_in_plane_n_m}),
        (1, model.lat_base[1] + np.arange(nm), {}),
    ):
        ix = np.ix_(idx, idx)
        f = np.sqrt(sla.eigh(mats.K[ix], mats.M[ix], eigvals_only=True)[:3]) / (2 * np.pi)
        fd = string_frequencies_fd(inst.length_m, inst.mass_per_length_kg_m, t_top, t_bot, 400, 3, **kwargs)
        rel = np.abs(f / fd - 1.0)
        print(f"rig plane {plane}: model {np.round(f, 5)} FD {np.round(fd, 5)}")
        assert rel.max() < 0.01


@pytest.mark.slow
@pytest.mark.parametrize(("roping", "section"), [(1, 0), (2, 0), (2, 4)])
def test_moving_car_history_matches_fd(highrise_dict, roping, section):
    """Car-side suspension rope while the car travels 20 → 150 m at 4 m/s through its 0.30 Hz resonance.

    ``roping`` 2: the same shaft with 2:1 roping. Section 1 is then the fall
    over the traction sheave: its rope runs at w = 2 v (while its length still
    changes at −v) and carries half the 1:1 tension (Table 1, 1/n), so the
    resonance is met at another car height; the oracle gets w = 2 v and the
    2:1 tensions, the model the 2:1 shaft geometry. ``section`` 4 is the 2:1 sling's other fall
    (car pulley to the dead-end hitch, ``susp_car_fall2``): same length and tension, but its rope
    stands still (w = 0) while the fall shortens; the oracle gets w = 0.

    Model: lift with nonlinear and vertical off, guides off (the car end
    follows the building, ξ(ht)), undamped, N = 4, dt = 10 ms. Oracle:
    ``simulate_moving_string_fd`` with the same z_top = h0, z_bot = ht(t),
    w = v_car, tension T(s, t) from quasi_static_tensions with the current
    acceleration, ends V_top = S(t) (ψ(h0/H) = 1), V_bot = ψ(ht/H) S(t) with
    its exact total derivatives. Both start from the straight chord at rest
    (5 s sway ramp, car leaves at t = 5 s).

    Error norm: max_t |V_model − V_FD| / max_t |V_FD| at s = 0.25 and 0.5.
    Bound 1 %: the midpoint phase error (ωh)²/24 ≈ 6e-6 per cycle accumulated
    over ~12 resonant cycles, the FD O(h²) error with 100 points (~1e-4) and the
    sine truncation (forced response, N = 4: < 1e-3, see the closed-form
    convergence test) add up to a few 1e-3; measured ≈ 0.1–0.2 %.
    """
    for key in ("suspension_ropes", "compensating_ropes"):
        highrise_dict["installation"][key]["lateral_damping_ratio"] = 0.0
    case = _lift(highrise_dict, n_modes=4, nonlinear=False, vertical=False, guides="off")
    inst = case.installation
    shaft = ShaftGeometry(inst.geometry, roping, falls=section >= 4)
    w_factor = float(shaft.motion(0.0, 1.0, 0.0).w_m_s[section])  # rope speed per unit car speed
    shape = CubicModeShape()
    sway = HarmonicSway(0.9, 0.30, 0.35, 0.25, ramp_s=5.0)
    trip = SCurveTrip.plan(20.0, 150.0, DriveLimits(4.0, 1.8, 1.8), t0_s=5.0)
    t_end = trip.t_end_s
    h0, height = inst.geometry.sheave_height_m, inst.building.height_m
    m = inst.suspension.mass_per_length_kg_m

    def tension(s: np.ndarray, t: float) -> np.ndarray:
        ht, _, a, _ = trip.sample(t)
        ten = quasi_static_tensions(inst, shaft.lengths_m(ht)[:4], a, roping_ratio=roping)
        return ten.top_n[0] + (ten.bottom_n[0] - ten.top_n[0]) * np.asarray(s)  # every car-side fall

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

    times = np.arange(0.0, t_end, 0.1)
    s_out = np.array([0.25, 0.5])
    fd = simulate_moving_string_fd(
        lambda t: h0, lambda t: trip.sample(t)[0],
        lambda t: w_factor * trip.sample(t)[1], lambda t: w_factor * trip.sample(t)[2],
        tension, m, 0.0, lambda t: v_top(t)[0], lambda t: v_bot(t)[0], t_end, times, s_out,
        n_points=100, rtol=1e-8, atol=1e-10,
        z_top_derivs_fn=lambda t: (h0, 0.0, 0.0), z_bot_derivs_fn=lambda t: trip.sample(t)[:3],
        v_top_derivs_fn=v_top, v_bot_derivs_fn=v_bot,
    )  # fmt: skip
    model, inputs = build_lift(case, trip, sway, shape, moving=True)
    # the 2:1 lateral geometry (build_lift takes it from a seed-001 vertical config)
    model = RopeCarModel(lift_params(case, False, shaft))
    inputs.shaft = shaft
    assert model.n_junctions == (0, 0) and model.params.n_sections == (6 if section >= 4 else 4)
    res = simulate(model, inputs, t_end, out_dt_s=0.1, dt_s=0.01)
    n = min(len(times), len(res.t_s))
    np.testing.assert_allclose(res.t_s[:n], times[:n], atol=1e-9)
    v = np.array(
        [
            model.displacement_field(inputs.frame(t), q, s_out, None)[0][0, section]
            for t, q in zip(res.t_s[:n], res.q[:n], strict=True)
        ]
    )
    err = np.abs(v - fd[:n]).max(axis=0) / np.abs(fd[:n]).max(axis=0)
    print(
        f"{roping}:1 {model.params.section_names[section]} (w = {w_factor:g} v), moving car 20->150 m at 4 m/s: "
        f"max|V_FD| = {np.abs(fd).max(axis=0)} m, "
        f"max|dV|/max|V| at s = 0.25, 0.5: {err}"
    )
    assert np.abs(fd[:n, 1]).max() > 1.0  # the passage through resonance is really in the history
    assert err.max() < 0.01
