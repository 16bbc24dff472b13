"""A study case end to end: door and trip times from the drive planner, metrics, a policy's out-of-service time."""

from __future__ import annotations

import math

import pytest

from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.study.case import CaseOptions, CaseSim
from liftsim_ros.study.metrics import REQUIRED_COLUMNS, case_row
from liftsim_ros.study.policies import Policy, ThresholdPolicy
from liftsim_ros.study.storms import ResponseLaw, StormSway, WindHistory
from liftsim_ros.study.traffic import Passenger, TrafficSpec

CASE = load_lift_case("config/highrise.yaml")


def _storm(rms_m: float) -> StormSway:
    wind = WindHistory(calm_m_s=30.0, peak_m_s=30.0, ramp_s=0.0, peak_s=600.0, decay_s=0.0, gust_intensity=0.0)
    return StormSway((0.2, 0.18), 0.015, wind, ResponseLaw(30.0, (rms_m, rms_m), 2.0), seed=1, duration_s=600.0)


def test_one_passenger_door_and_trip_times_in_calm():
    p = Passenger(0, 1.0, 0, 1)  # lobby -> 20 m
    sim = CaseSim(CASE, _storm(0.0), TrafficSpec(), Policy(), CaseOptions(duration_s=25.0), calls=[p])
    res = sim.run()
    # boards at once (car at the lobby); doors 2 + dwell 2 + 1 transfer + close 3 = 8 s; then the
    # planner's rest-to-rest trip over 20 m at V = 4, A = J = 1.8: T = d/V + V/A + A/J
    t_trip = 20.0 / 4.0 + 4.0 / 1.8 + 1.8 / 1.8
    assert p.t_board_s == pytest.approx(1.0)
    assert 9.0 + t_trip <= p.t_alight_s <= 9.0 + t_trip + 0.1 + 1e-9
    row = case_row("calm", "none", res)
    assert list(row)[: len(REQUIRED_COLUMNS)] == list(REQUIRED_COLUMNS)
    assert (row["trips_requested"], row["trips_served"], row["contacts"]) == (1, 1, 0)
    assert row["mean_wait_s"] == pytest.approx(0.0)
    assert row["out_of_service_s"] == 0.0
    # no sway, no rope motion: the margin is the tightest clearance (susp_cw to its neighbour rope)
    assert row["max_amplitude_m"] < 1e-9
    assert row["min_margin_m"] == pytest.approx(0.25)


def test_threshold_parks_and_the_waiting_time_is_censored():
    p = Passenger(0, 2.0, 0, 3)  # calls after the policy parked the car (first decision at 1 s)
    policy = ThresholdPolicy(slow_m=0.0, park_m=0.001, calm_s=600.0, park_floor_m=20.0)
    opts = CaseOptions(duration_s=30.0, estimate_window_s=10.0)
    res = CaseSim(CASE, _storm(0.03), TrafficSpec(), policy, opts, calls=[p]).run()
    row = case_row("s", "threshold", res)
    assert row["trips_served"] == 0 and math.isnan(p.t_board_s)
    assert row["mean_wait_s"] == pytest.approx(30.0 - 2.0)  # never boarded: waited to the end
    # the estimator needs 16 samples (1.6 s at 10 Hz), decisions come every 1 s: parked from the
    # decision at 2.0 s, i.e. the steps at 2.0, 2.1, ..., 30.0 s
    assert row["out_of_service_s"] == pytest.approx(28.1, abs=1e-6)
    assert res.timeline["car_m"][-1] == pytest.approx(20.0)  # went to the parking floor
