"""The compiled step loop (physics/kernel_loop.py) against the modal stepper's per-step path.

``ModalStepper.advance_to`` runs many steps per compiled call where the inputs allow it; the
per-step path (``use_compiled_loop = False``) is the reference. Held bit-identical: the dense
output at every output time, the counters, the energy-balance monitor's figures, the smallest
tension and the slack log, for S-curve trips, trip sequences and a parked car, ramped harmonic
sway, each energy-check mode, the warm-started eigen update, and the typed slack error. The
drive and sway samplers equal their Python ``sample``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from liftsim_ros.errors import SlackRopeError
from liftsim_ros.physics import kernel_loop as kl
from liftsim_ros.physics.builders import build_lift
from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence
from liftsim_ros.physics.modal_stepper import ModalStepper
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway, SampledSway
from liftsim_ros.physics.twin_core import PlanProfile, TwinCore, forecast_trip

ROOT = Path(__file__).resolve().parent.parent


def _case(n_modes: int = 2, **opts):
    return load_lift_case(ROOT / "config" / "highrise.yaml").with_options(n_modes=n_modes, **opts)


def _run(model, inputs, times, loop: bool, **kw):
    st = ModalStepper(model, inputs, kernel="numba", **kw)
    st.use_compiled_loop = loop
    out = np.empty((len(times), 3, model.n_dof))
    for k, t in enumerate(times):
        st.advance_to(float(t))
        out[k] = st.q, st.v, st.last_acc
    return st, out


def _same(model, inputs, times, **kw):
    ref, a = _run(model, inputs, times, False, **kw)
    got, b = _run(model, inputs, times, True, **kw)
    assert got._loop_data() is not None, "the compiled loop did not apply"
    np.testing.assert_array_equal(b, a)
    fields = ("steps", "rejected", "assemblies", "iterations", "force_evaluations", "eigen_updates", "eigen_full")
    assert [getattr(got.stats, f) for f in fields] == [getattr(ref.stats, f) for f in fields]
    assert got.balance.summary() == ref.balance.summary()
    assert got.min_tension_n == ref.min_tension_n
    assert got.slack.episodes == ref.slack.episodes
    assert got._h == ref._h and got._t == ref._t
    return ref


@pytest.mark.parametrize("energy_check", ["reject", "flag", "off"])
def test_loop_equals_per_step_on_a_trip(energy_check):
    case = _case()
    trip = SCurveTrip.plan(0.0, case.installation.geometry.travel_m, DriveLimits(4.0, 1.0, 1.2), t0_s=0.5)
    sway = HarmonicSway(0.9, 0.3, 0.35, 0.25, ramp_s=4.0)
    model, inputs = build_lift(case, trip, sway, CubicModeShape(), moving=True)
    # output times finer and coarser than the step, and one far ahead (many steps in one call)
    times = np.concatenate([np.arange(0.0, 10.0, 0.03), np.arange(10.0, 40.0, 0.7), [trip.t_end_s + 2.0]])
    ref = _same(model, inputs, times, energy_check=energy_check)
    assert ref.stats.steps > 300
    # all outputs in one call: the same values and output state
    st = ModalStepper(model, inputs, kernel="numba", energy_check=energy_check)
    _, one_by_one = _run(model, inputs, times, True, energy_check=energy_check)
    t_out = np.empty(times.size)
    np.testing.assert_array_equal(st.advance_through(times, t_out), one_by_one)
    assert np.all(np.abs(t_out - times) <= 1e-12) and t_out[-1] == ref.t_s
    assert st.t_s == ref.t_s and np.array_equal(st.q, ref.q) and st.stats.steps == ref.stats.steps
    with pytest.raises(ValueError, match="ascending"):
        st.advance_through(np.array([3.0, 2.0]))


def test_loop_equals_per_step_trip_sequence_and_warm_modes():
    case = _case()
    travel = case.installation.geometry.travel_m
    seq = TripSequence.through([0.0, 0.5 * travel, 0.1 * travel], DriveLimits(3.0, 1.0, 1.2), 1.5, 0.2)
    model, inputs = build_lift(case, seq, HarmonicSway(0.5, 0.28, 0.3, 0.22), CubicModeShape(), moving=True)
    times = np.arange(0.0, seq.t_end_s + 1.0, 0.25)
    _same(model, inputs, times)  # the default block basis
    _same(model, inputs, times, warm_modes=True, modes="full")


def test_loop_slack_log_and_slack_error_parked():
    """The parked thesis case whose compensating rope goes slack after ~13 s (test_physics_published):
    the same slack episodes with slack 'clip', the same SlackRopeError with slack 'error'."""
    sway = HarmonicSway.thesis(ramp_s=10.0)
    model, inputs = build_lift(_case(4, guides="on"), Stationary(84.0), sway, CubicModeShape(), False)
    times = np.arange(0.0, 20.0, 0.5)
    ref = _same(model, inputs, times)
    assert ref.slack.episodes, "the case should slacken a rope"
    model, inputs = build_lift(_case(4, guides="on", slack="error"), Stationary(84.0), sway, CubicModeShape(), False)
    messages = []
    for loop in (False, True):
        st = ModalStepper(model, inputs, kernel="numba")
        st.use_compiled_loop = loop
        with pytest.raises(SlackRopeError, match="went slack") as exc:
            st.advance_to(20.0)
        assert st.status == "failed"
        messages.append(str(exc.value))
    assert messages[0] == messages[1]


def test_samplers_equal_python_and_uncovered_inputs_fall_back():
    trip = SCurveTrip.plan(3.0, 180.0, DriveLimits(4.0, 1.0, 1.5), t0_s=1.0)
    seq = TripSequence.through([0.0, 50.0, 20.0], DriveLimits(2.0, 0.8, 1.0), 2.0, 0.0)
    out = np.empty(4)
    plan = PlanProfile.from_profile(trip)
    for prof in (trip, seq, Stationary(42.0, 1.0), plan, PlanProfile.from_profile(Stationary(7.0))):
        dd = kl.drive_data(prof)
        assert dd is not None
        for t in np.linspace(-1.0, 80.0, 400):
            kl.drive_sample(dd, float(t), out)
            assert tuple(out) == tuple(float(x) for x in prof.sample(float(t)))
    res = np.empty((2, 3))
    for sway in (HarmonicSway(0.9, 0.3, 0.35, 0.25), HarmonicSway(0.4, 0.2, 0.1, 0.5, 0.3, -1.0, ramp_s=7.0)):
        sw = kl.sway_data(sway)
        assert sw is not None
        for t in np.linspace(-1.0, 30.0, 300):
            kl.sway_sample(sw, float(t), res)
            np.testing.assert_array_equal(res, sway.sample(float(t)))
    t = np.linspace(0.0, 30.0, 301)
    sampled = SampledSway(t, 0.3 * np.sin(2.0 * t), 0.1 * np.cos(1.3 * t))
    assert kl.sway_data(sampled) is None
    case = _case()
    model, inputs = build_lift(case, trip, sampled, CubicModeShape(), moving=True)
    st = ModalStepper(model, inputs, kernel="numba")
    assert st._loop_data() is None
    st.advance_to(5.0)
    assert st.stats.steps > 0


def test_forecast_on_the_loop_equals_per_step(monkeypatch):
    """forecast_trip on a /drive/plan profile (PlanProfile) with a phased harmonic sway: the same worst
    |V - xi|, when and where, on the compiled loop with all outputs in one call (TwinCore.worst_along),
    and per step with advance_to + worst_now at every output."""
    case = _case()
    trip = SCurveTrip.plan(0.0, case.installation.geometry.travel_m, DriveLimits(4.0, 1.0, 1.2), t0_s=0.5)
    plan = PlanProfile.from_profile(trip)
    sway = HarmonicSway(0.5, 0.3, 0.2, 0.25, 0.7, 1.9)
    fast = forecast_trip(case, sway, plan, 0.0, plan.t_end_s + 5.0, None, None, 11, True)
    monkeypatch.setattr(ModalStepper, "use_compiled_loop", False)
    monkeypatch.setattr(TwinCore, "worst_along", lambda self, times: None)
    ref = forecast_trip(case, sway, plan, 0.0, plan.t_end_s + 5.0, None, None, 11, True)
    for name in ("worst_m", "at_time_s", "at_car_height_m"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name))
