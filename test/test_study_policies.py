"""Policies: the threshold state machine, the prototype on monitor levels, the forecast's choices."""

from __future__ import annotations

import math

import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.sway_operation import RiskSummary
from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.kinematics import SCurveTrip, Stationary
from liftsim_ros.physics.sway import HarmonicSway
from liftsim_ros.physics.twin_core import forecast_trip
from liftsim_ros.study.policies import (
    ForecastPolicy,
    ForecastSettings,
    Observation,
    PolicyContext,
    ThresholdPolicy,
    _margin,
    make_policy,
)

CASE = load_lift_case("config/highrise.yaml")
CTX = PolicyContext.of(CASE)


def obs(t: float, level_m: float = 0.0, amp: float = 0.0, freq: float = 0.2, risk: RiskSummary | None = None):
    rms = level_m / math.sqrt(2.0)
    return Observation(
        t, 0.0, 0.0, True, (freq, freq), (amp, amp), (rms, rms), amp > 0, risk or RiskSummary.clear(), 1.0
    )


def test_threshold_slows_parks_and_restores_after_calm():
    p = ThresholdPolicy(slow_m=0.1, park_m=0.2, calm_s=100.0, reduced_speed_m_s=2.0, park_floor_m=100.0)
    p.reset(CTX)
    assert p.update(obs(0.0, 0.05)).mode == "normal"
    c = p.update(obs(1.0, 0.12))
    assert (c.mode, c.speed_limit_m_s) == ("reduced", 2.0)
    c = p.update(obs(2.0, 0.25))
    assert (c.mode, c.park_floor_m) == ("parked", 100.0)
    assert p.update(obs(50.0, 0.05)).mode == "parked"  # calm starts at 50 s
    assert p.update(obs(149.0, 0.05)).mode == "parked"
    assert p.update(obs(150.0, 0.05)).mode == "reduced"  # one step back after calm_s
    assert p.update(obs(249.0, 0.05)).mode == "reduced"
    c = p.update(obs(250.0, 0.05))
    assert (c.mode, c.speed_limit_m_s) == ("normal", 4.0)


def test_threshold_rejects_bad_parameters():
    with pytest.raises(ConfigError, match=r"threshold\.park_m"):
        ThresholdPolicy(slow_m=0.2, park_m=0.1)
    with pytest.raises(ConfigError, match=r"threshold\.park_floor_m"):
        ThresholdPolicy(0.1, 0.2, park_floor_m=13.0).reset(CTX)
    with pytest.raises(ConfigError, match=r"policy"):
        make_policy("magic")
    with pytest.raises(ConfigError, match=r"policy\.forecast"):
        make_policy("forecast", {"horizon": 3})


def test_sway_operation_reduces_speed_on_an_impact_warning():
    p = make_policy("sway_operation")
    p.reset(CTX)
    assert p.update(obs(0.0)).speed_limit_m_s == 4.0
    warn = RiskSummary({}, {"susp_car": 1}, {"susp_car": 0.1})
    c = p.update(obs(1.0, risk=warn))
    assert (c.mode, c.speed_limit_m_s) == ("reduced", 2.0)


def test_forecast_runs_in_calm_without_forecasting():
    p = ForecastPolicy()
    p.reset(CTX)
    assert p.approve_trip(obs(0.0, amp=0.0), 0.0, 20.0, 4.0) == 4.0
    assert p.forecasts == 0


def test_forecast_decides_on_its_own_forecast_margin():
    sway = HarmonicSway(0.02, 0.2, 0.02, 0.2)
    o = obs(0.0, amp=0.02)
    trip = SCurveTrip.plan(0.0, 20.0, CTX.limits, 0.0)
    r = forecast_trip(CASE, sway, trip, 0.0, trip.t_end_s + 5.0, None, None, CTX.n_points, True)
    m = _margin(CTX, r.worst_m)
    assert 0.02 < m < 0.25  # the ropes move: the margin is below the tightest clearance
    ok = ForecastPolicy(
        ForecastSettings(required_margin_m=m - 0.02, speeds_m_s=(4.0,), amplitude_factor=1.0, tail_s=5.0)
    )
    ok.reset(CTX)
    assert ok.approve_trip(o, 0.0, 20.0, 4.0) == 4.0
    # a margin no trip can keep: it compares waiting here with the best trip
    settings = ForecastSettings(
        required_margin_m=m + 0.02, speeds_m_s=(4.0,), amplitude_factor=1.0, tail_s=5.0, recheck_s=10.0
    )
    no = ForecastPolicy(settings)
    no.reset(CTX)
    decision = no.approve_trip(o, 0.0, 20.0, 4.0)
    stay = forecast_trip(CASE, sway, Stationary(0.0, 0.0), 0.0, 15.0, None, None, CTX.n_points, True)
    m_stay = _margin(CTX, stay.worst_m)
    assert decision == (None if m_stay >= m else 4.0)
    assert no.forecasts == 2


def test_floors_to_avoid_from_the_table_match_the_resonance_map():
    from liftsim_ros.physics.modes import floors_to_avoid, resonance_map
    from liftsim_ros.study.policies import _AvoidFloors

    avoid = _AvoidFloors(CASE, 5.0, n_heights=60)
    for f in ((0.2, 0.18), (0.3, 0.25)):
        ref = floors_to_avoid(resonance_map(CASE, n_heights=60, sway_hz=f), tuple(CASE.installation.floors_m), 5.0)
        assert avoid(f) == ref
