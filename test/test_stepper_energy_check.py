"""The midpoint stepper's growth sentinel (issue 14.5, live half): the energy balance of every step,
judged over a window, reported on the twin's status.

- a normal trip of the shipped case (the live twin's model, midpoint at the twin's 10 ms ticks)
  gives no flag, on both kernels' check, and the check never changes the steps;
- a force the model does not hold (negative damping +γ M v injected into every step, γ chosen
  so the energy gains ~0.1-0.3 %/s) is flagged in 'flag' mode, refused in 'reject' mode, and
  shows as WARN on the twin's ``liftsim/twin`` status; with γ = 0 the same wrapper flags nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.errors import SolverFailedError
from liftsim_ros.levels import OK, WARN
from liftsim_ros.outputs.twin import TwinHealth
from liftsim_ros.physics.builders import build_lift
from liftsim_ros.physics.config import default_case_path, load_lift_case
from liftsim_ros.physics.energy_balance import BalanceMonitor, StepBalance
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.model import Array, InputFrame
from liftsim_ros.physics.stepper import MidpointStepper
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway
from liftsim_ros.physics.twin_core import PlanProfile, TwinCore

TICK_S = 0.01  # the live twin's 100 Hz tick: one midpoint step per tick


def _case_sway_trip():
    case = load_lift_case(default_case_path())
    sw = case.scenario.sway
    sway = HarmonicSway(sw.in_plane.amplitude_m, sw.in_plane.freq_hz, sw.out_of_plane.amplitude_m,
                        sw.out_of_plane.freq_hz)  # fmt: skip
    trip = SCurveTrip.plan(0.0, case.installation.geometry.travel_m, DriveLimits(4.0, 1.0, 1.0), t0_s=2.0)
    return case, sway, trip


class NegativeDamping(MidpointStepper):
    """A midpoint stepper with a force +γ M v on top of the model's, not in its energy balance:
    each step's end velocity is scaled by (1 + γ h) (kinetic energy gains ~2γ per second)."""

    gamma_per_s = 0.0

    def _kick(self, result, h):
        if result is None:
            return None
        q, v, totals = result
        return q, v * (1.0 + self.gamma_per_s * h), totals

    def _step_numba(self, fr: InputFrame, h: float):
        return self._kick(super()._step_numba(fr, h), h)

    def _step_numpy(self, fr: InputFrame, h: float):
        return self._kick(super()._step_numpy(fr, h), h)


def _run(st: MidpointStepper, t_end_s: float) -> list[Array]:
    qs = []
    n = round((t_end_s - st.t_s) / TICK_S)
    t0 = st.t_s
    for k in range(1, n + 1):
        st.advance_to(t0 + k * TICK_S)
        qs.append(st.q.copy())
    st.settle_balance()
    return qs


def test_normal_trip_through_the_twin_core_is_not_flagged_and_reported_ok():
    """The whole up-trip of the shipped case and 5 s parked, as the live twin integrates it."""
    case, sway, trip = _case_sway_trip()
    core = TwinCore(case, sway, PlanProfile.from_profile(trip), 0.0, 0.02, method="midpoint", moving=True)
    assert isinstance(core.stepper, MidpointStepper) and core.stepper.balance.mode == "flag"
    n = round((trip.t_end_s + 5.0) / TICK_S)
    for k in range(1, n + 1):
        core.advance_to(k * TICK_S)
        core.snapshot()  # the twin's outputs at every tick (shares the end frame with the check)
    level, message, values = TwinHealth().status(core, 0.0)
    st = core.stepper
    print(st.balance.summary())
    assert values["energy_balance_steps_checked"] == st.stats.steps  # every step checked (settled by status)
    assert values["energy_balance_steps_flagged"] == 0
    assert 0.0 < float(values["energy_balance_worst_ratio"]) < 1.0
    assert level == OK, message


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_the_check_never_changes_the_steps(kernel):
    case, sway, trip = _case_sway_trip()
    model, inputs = build_lift(case, trip, sway, CubicModeShape(), moving=True)
    runs = {}
    for mode in ("off", "flag", "reject"):
        st = MidpointStepper(model, inputs, dt_s=0.02, kernel=kernel, energy_check=mode)
        runs[mode] = (np.array(_run(st, 4.0)), st.balance.summary())
    assert runs["off"][1]["steps_checked"] == 0
    for mode in ("flag", "reject"):
        assert runs[mode][1]["steps_checked"] == 400 and runs[mode][1]["steps_flagged"] == 0
        assert np.array_equal(runs[mode][0], runs["off"][0])


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_an_injected_non_physical_force_is_flagged(kernel):
    case, sway, trip = _case_sway_trip()
    model, inputs = build_lift(case, trip, sway, CubicModeShape(), moving=True)
    t_end = 12.0
    found = {}
    for gamma in (0.0, 0.002):
        st = NegativeDamping(model, inputs, dt_s=0.02, kernel=kernel)
        st.gamma_per_s = gamma
        _run(st, t_end)
        found[gamma] = st.balance.summary()
    print(found)
    assert found[0.0]["steps_flagged"] == 0  # the wrapper itself changes nothing
    assert found[0.002]["steps_flagged"] > 0
    assert float(found[0.002]["worst_ratio"]) > 1.0
    # the unexplained gain the sentinel booked is of the order of the injected work (2 γ × kinetic energy)
    assert float(found[0.002]["unexplained_growth_j"]) > 10.0 * float(found[0.0]["unexplained_growth_j"])


def test_reject_mode_refuses_the_injected_growth():
    """Halving the step does not remove a force the model does not hold: the stepper fails, named."""
    case, sway, trip = _case_sway_trip()
    model, inputs = build_lift(case, trip, sway, CubicModeShape(), moving=True)
    st = NegativeDamping(model, inputs, dt_s=0.02, energy_check="reject", min_dt_s=1e-3)
    st.gamma_per_s = 0.05
    with pytest.raises(SolverFailedError):
        _run(st, 20.0)
    assert st.status == "failed" and st.stats.rejected > 0


def test_injected_growth_is_warn_on_the_twin_status():
    case, sway, trip = _case_sway_trip()
    core = TwinCore(case, sway, PlanProfile.from_profile(trip), 0.0, 0.02, method="midpoint", moving=True)
    st = NegativeDamping(core.model, core.inputs, dt_s=0.02)
    st.gamma_per_s = 0.002
    core.stepper = st
    for k in range(1, 1201):
        core.advance_to(k * TICK_S)
    level, message, values = TwinHealth().status(core, 0.0)
    assert level == WARN
    assert "energy balance" in message and "grew more than the inputs explain" in message
    assert int(values["energy_balance_steps_flagged"]) > 0  # type: ignore[call-overload]


def test_window_sums_residuals_and_counts_gains_only():
    """BalanceMonitor's window: alternating residuals cancel, a steady gain adds up; losses do not count;
    a window not yet full is allowed what a full one is (a start-up step is not a whole window)."""
    h, energy = 0.01, 100.0
    allowed = 1e-3 * h * energy  # rtol 1e-3/s: one step's allowance
    full = 1e-3 * 1.0 * energy  # a full 1 s window's

    def feed(mon: BalanceMonitor, residuals: list[float]) -> list[float]:
        out = []
        for r in residuals:
            mon.record(StepBalance(r, energy, 1.0), h)
            out.append(mon._ratio)
            mon.accept()
        return out

    alt = feed(BalanceMonitor("flag", window_s=1.0, growth_only=True), [3 * allowed, -3 * allowed] * 200)
    assert max(alt) == pytest.approx(3 * allowed / full) and alt[-1] == 0.0  # the window sums to ~0
    per_step = feed(BalanceMonitor("flag"), [3 * allowed, -3 * allowed] * 200)
    assert min(per_step) == pytest.approx(3.0)  # the modal stepper's per-step rule (both signs)
    steady = BalanceMonitor("flag", window_s=1.0, growth_only=True)
    assert feed(steady, [0.5 * allowed] * 400)[-1] == pytest.approx(0.5) and steady.flagged == 0
    growing = BalanceMonitor("flag", window_s=1.0, growth_only=True)
    assert feed(growing, [2.0 * allowed] * 400)[-1] == pytest.approx(2.0) and growing.flagged > 0
    start = BalanceMonitor("flag", window_s=1.0, growth_only=True)
    assert feed(start, [50 * allowed])[0] == pytest.approx(0.5) and start.flagged == 0
    loss = BalanceMonitor("flag", window_s=1.0, growth_only=True)
    assert max(feed(loss, [-5 * allowed] * 50)) == 0.0 and loss.flagged == 0
    with pytest.raises(ValueError, match="energy_window_s"):
        BalanceMonitor("flag", window_s=-1.0)


def test_a_flag_is_warn_for_a_hold_time_then_ok_with_the_count():
    case, sway, trip = _case_sway_trip()
    core = TwinCore(case, sway, PlanProfile.from_profile(trip), 0.0, 0.02, method="midpoint", moving=True)
    health = TwinHealth()
    core.advance_to(0.5)
    core.stepper.balance.flagged = 2  # what 'flag' mode books for steps above the allowance
    level, message, _ = health.status(core, 0.0)
    assert level == WARN and "energy balance: 2 steps" in message and "last at t = 0.50 s" in message
    core.advance_to(0.5 + health.energy_warn_hold_s + 0.1)
    level, message, values = health.status(core, 0.0)
    assert level == OK and values["energy_balance_steps_flagged"] == 2


def test_a_new_plan_mid_run_is_not_flagged():
    """A plan that arrives while the core runs (the live twin's /drive/plan) changes the inputs from now on:
    the pending check is settled under the old inputs and the next one starts from the new ones."""
    from liftsim_ros.physics.kinematics import Stationary

    case, sway, _ = _case_sway_trip()
    core = TwinCore(case, sway, Stationary(0.0), 0.0, 0.02, method="midpoint", moving=True)
    for k in range(1, 301):
        core.advance_to(k * TICK_S)
        core.snapshot()
    trip = SCurveTrip.plan(0.0, 60.0, DriveLimits(4.0, 1.0, 1.0), t0_s=core.t_s + 0.5)
    core.set_profile(PlanProfile.from_profile(trip))
    for k in range(301, round((trip.t_end_s + 2.0) / TICK_S)):
        core.advance_to(k * TICK_S)
        core.snapshot()
    level, message, values = TwinHealth().status(core, 0.0)
    assert values["energy_balance_steps_checked"] == core.stepper.stats.steps
    assert values["energy_balance_steps_flagged"] == 0 and level == OK, message
