"""Message layouts (plain values <-> ROS messages) and the drive planner, without a middleware graph."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros import contract
from liftsim_ros.io import messages as m
from liftsim_ros.physics.drive_planner import DrivePlanner
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, TripSequence
from liftsim_ros.physics.twin_core import PlanProfile

LIM = DriveLimits(4.0, 1.8, 1.8)


@pytest.mark.parametrize(
    "profile",
    [
        SCurveTrip.plan(0.0, 236.0, LIM, t0_s=12.3),
        SCurveTrip.plan(100.0, 20.0, LIM, t0_s=1797213136.25, v0_m_s=-2.0, a0_m_s2=0.5),
        TripSequence.round_trip(0.0, 236.0, LIM, dwell_s=5.0, t0_s=2.0),
    ],
)
def test_plan_round_trip_is_exact(profile):
    """A plan travels as its knots: PlanProfile rebuilt from the message matches the trip."""
    epoch = int(profile.t0_s) // 1 * m.NS_PER_S
    msg = m.plan_msg(m.PlanKnots.of(profile))
    assert m.time_to_ns(msg.header.stamp) == m.s_to_ns(profile.t0_s)
    assert msg.header.frame_id == m.frame_of("/drive/plan") == "hoistway" and msg.joint_names == ["car"]
    k = m.plan_from_msg(msg, epoch_ns=epoch)
    pp = PlanProfile(k.t_s, k.pos_m, k.vel_m_s, k.acc_m_s2)
    ts = np.linspace(profile.t0_s + 1e-6, profile.t_end_s, 400)
    err = max(abs(pp.sample(t - epoch / 1e9)[0] - profile.sample(t)[0]) for t in ts)
    assert err < 1e-5  # ns stamps; on wall time the float resolution of the absolute time dominates


def test_named_vectors_round_trip():
    s = np.arange(6.0).reshape(2, 3)
    t, s2 = m.sway_state_from_msg(m.sway_state_msg(5, s))
    assert t == 5 and np.array_equal(s, s2)
    q = np.random.default_rng(1).normal(size=(2, 4, 4))
    msg = m.modal_state_msg(7, q, 2 * q)
    assert msg.name[0] == "susp_car/in_plane/q1_m" and len(msg.name) == 32
    _, q2, v2 = m.modal_state_from_msg(msg, 4)
    assert np.allclose(q, q2) and np.allclose(2 * q, v2)
    w = np.full((2, 4), 0.3)
    e = m.envelope_from_msg(m.envelope_msg(1, w, 2 * w, 3 * w, np.ones(4)))
    assert np.allclose(e.envelope_m, 0.9) and np.allclose(e.radial_m, 1.0)
    f = m.frequencies_from_msg(m.frequencies_msg(1, np.ones((2, 4, 4)), np.ones((2, 4)), np.ones(3)))
    assert f.rope_hz.shape == (2, 4, 4) and f.car_side_hz.shape == (2, 4) and f.vertical_hz.shape == (3,)
    fc = m.forecast_from_msg(m.forecast_msg(9, w, 10 + w, 100 * w))
    assert fc.t_ns == 9 and np.allclose(fc.at_car_height_m, 30.0)


def test_sway_estimate_never_nan():
    msg = m.sway_estimate_msg(3, (math.nan, math.nan), (math.nan, math.nan), False)
    assert all(math.isfinite(x) for x in msg.position) and list(msg.name) == list(m.ESTIMATE_NAMES)
    est = m.sway_estimate_from_msg(m.sway_estimate_msg(3, (0.3, 0.25), (0.9, 0.35), True))
    assert est.valid and est.freq_hz == (0.3, 0.25)


def test_imu_and_diagnostics():
    imu = m.car_imu_msg(1, (0.1, -0.2, 0.5))
    assert imu.header.frame_id == "car" and imu.linear_acceleration.z == pytest.approx(0.5 + m.GRAVITY_M_S2)
    assert imu.orientation_covariance[0] == -1.0
    st = m.diagnostic_status("liftsim/x", m.STALE, "silent", {"a": 1.5, "b": 2})
    assert m.level_of(st) == m.STALE and m.diagnostic_values(st) == {"a": "1.5", "b": "2"}
    assert all(m.frame_of(t.name) in ("", "hoistway", "building", "car") for t in contract.TOPICS)


def test_planner_replans_smoothly_on_speed_limit_and_command():
    pl = DrivePlanner(0.0, LIM)
    pl.script(1.0, [236.0, 0.0], dwell_s=5.0)
    before = pl.sample(20.0)
    pl.speed_limit(20.0, 2.0)
    after = pl.sample(20.0)
    assert np.allclose(before[:3], after[:3], atol=1e-9)  # continuous in position, velocity, acceleration
    assert max(abs(pl.sample(t)[1]) for t in np.arange(40.0, 60.0, 0.5)) <= 2.0 + 1e-9
    assert pl.plan.sample(pl.plan.t_end_s)[0] == pytest.approx(0.0, abs=1e-9)  # the return leg is kept
    p0 = pl.sample(50.0)
    pl.go(50.0, 120.0)
    assert np.allclose(p0[:3], pl.sample(50.0)[:3], atol=1e-9)
    assert pl.plan.sample(pl.plan.t_end_s)[0] == pytest.approx(120.0, abs=1e-9)
