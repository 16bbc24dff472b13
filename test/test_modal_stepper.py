"""The modal stepper's exact mode propagators for any damping, and a stiffly damped case.

A PI speed loop on the sheave periphery (coupled seed-001 structure) puts a damper
kp / R on a light DOF: modes beyond critical damping, propagated exactly (hyperbolic
pair). Its off-diagonal modal damping stays in the collocated remainder, which costs
rejected steps but not accuracy; the run must get through (it once stalled on a
round-off sliver of a step) and agree with the A-stable implicit midpoint rule.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from liftsim_ros.physics.builders import build_lift
from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.modal_stepper import ModalStepper, _propagators
from liftsim_ros.physics.stepper import MidpointStepper
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("ratio", [0.0, 0.3, 1.0 - 1e-10, 1.0, 1.0 + 1e-10, 1.0 + 1e-6, 3.0, 1e4])
def test_propagators_equal_the_matrix_exponential(ratio):
    """y(τ) = ec y0 + es (ẏ0 + d y0), ẏ(τ) = ec ẏ0 − es (ω² y0 + d ẏ0) against expm of the
    first-order system, under-, critically and over-damped (d/ω = ``ratio``)."""
    om = 2.0 * np.pi * 3.0
    d = ratio * om
    tau = np.array([[0.01], [0.1]])
    ec, es = _propagators(np.array([om * om]), np.array([d]), tau)
    y0, dy0 = 0.7, -1.3
    for k, t in enumerate(tau[:, 0]):
        ref = sla.expm(np.array([[0.0, 1.0], [-om * om, -2.0 * d]]) * t) @ np.array([y0, dy0])
        y = ec[k, 0] * y0 + es[k, 0] * (dy0 + d * y0)
        dy = ec[k, 0] * dy0 - es[k, 0] * (om * om * y0 + d * dy0)
        np.testing.assert_allclose([y, dy], ref, rtol=1e-7, atol=1e-9 * (1 + abs(ref).max()))


@pytest.mark.slow
def test_stiff_speed_loop_gets_through_and_agrees_with_midpoint():
    """2:1 on the thesis shaft, PI speed loop (default gains), thesis sway, car leaving the bottom
    landing: the modal stepper (0.1 s steps) against the midpoint rule at 5 ms over 25 s
    (measured: 4e-5 m apart on a 0.23 m elastic car-body deviation)."""
    case = load_lift_case(ROOT / "config" / "highrise.yaml").with_options(
        n_modes=2, vertical_model="seed001", vertical_config=str(ROOT / "config" / "vertical_2to1.yaml"),
        vertical_drive="speed_controller",
    )  # fmt: skip
    trip = SCurveTrip.plan(0.0, 236.0, DriveLimits(4.0, 1.8, 1.8), t0_s=1.0)
    sway = HarmonicSway(0.9, 0.30, 0.35, 0.25)
    model, inputs = build_lift(case, trip, sway, CubicModeShape(), moving=True)
    mc = model.params.vertical_names.index("y_ca_m")
    modal = ModalStepper(model, inputs)
    mid = MidpointStepper(model, inputs, dt_s=0.005)
    worst, scale = 0.0, 0.0
    for t in np.arange(0.5, 25.0 + 1e-9, 0.5):
        modal.advance_to(float(t))
        mid.advance_to(float(t))
        a, b = modal.q[model.vert_base + mc], mid.q[model.vert_base + mc]
        worst, scale = max(worst, abs(a - b)), max(scale, abs(b))
    print(f"modal stepper {modal.stats}; car body |modal - midpoint| {worst:.3e} m of {scale:.3e} m")
    assert scale > 1e-3
    assert worst < 0.02 * scale


@pytest.mark.parametrize(
    ("modes", "max_steps", "max_rejected", "max_forces"), [("block", 950, 70, 9_500), ("full", 1000, 45, 10_500)]
)
def test_cost_budget_of_a_trip(modes, max_steps, max_rejected, max_forces):
    """Cost budget (counts, never time) of the speed bench's trip at N = 2 on the compiled kernel:
    236 m at 4 m/s, thesis sway, nonlinear, vertical masses, 62.2 s. Measured with the block basis
    (the default): 887 steps, 57 rejected, 8898 force evaluations; with the full basis: 906 steps,
    22 rejected, 9461. One eigen-decomposition (of every block, or of the whole) per attempted step."""
    from liftsim_ros.bench.speed import _build

    model, inputs, t_end = _build(load_lift_case(ROOT / "config" / "highrise.yaml"), 2)
    st = ModalStepper(model, inputs, kernel="numba", modes=modes)
    st.advance_to(t_end)
    s = st.stats
    print(f"trip cost ({modes}): {s}")
    assert s.steps <= max_steps
    assert s.rejected <= max_rejected
    assert s.force_evaluations <= max_forces
    assert s.eigen_full + s.eigen_updates == s.steps + s.rejected  # one decomposition per attempted step


def test_midpoint_cost_budget():
    """Cost budget of the live twin's stepper (implicit midpoint, 20 ms, compiled) over the first 20 s of
    the speed trip at N = 2: one step per 20 ms, no halvings, 2-3 Newton iterations per step (measured:
    1000 steps, 0 rejected, 2000 iterations)."""
    from liftsim_ros.bench.speed import _build

    model, inputs, _ = _build(load_lift_case(ROOT / "config" / "highrise.yaml"), 2)
    st = MidpointStepper(model, inputs, kernel="numba")
    st.advance_to(20.0)
    s = st.stats
    print(f"midpoint cost: {s}")
    assert s.steps == 1000 and s.rejected == 0
    assert s.iterations <= 3 * s.steps and s.force_evaluations == s.iterations


def test_a_given_initial_acceleration_is_the_stepper_s_own():
    """``a0`` (what the warm-up gives to build a stepper without the physics) is used as given: the computed
    one, given back, steps the same trajectory bit for bit."""
    from liftsim_ros.physics.warm_up import warm_model

    model, inputs = warm_model()
    q0 = np.full(model.n_dof, 1e-3)  # (displaced, so the acceleration at the start is not zero)
    computed = ModalStepper(model, inputs, q0=q0, kernel="numba")
    assert np.any(computed.last_acc != 0.0)
    given = ModalStepper(model, inputs, q0=q0, kernel="numba", a0=computed.last_acc.copy())
    shifted = ModalStepper(model, inputs, q0=q0, kernel="numba", a0=computed.last_acc + 1e-3)
    np.testing.assert_array_equal(shifted.last_acc, computed.last_acc + 1e-3)
    for s in (computed, given, shifted):
        s.advance_to(1.0)
    np.testing.assert_array_equal(given.q, computed.q)
    assert not np.array_equal(shifted.q, computed.q)
