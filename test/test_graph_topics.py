"""The running graph core publishes every topic of the contract it owns, with sane content.

building_sway (harmonic, the case's 0.90 m / 0.30 Hz and 0.35 m / 0.25 Hz), drive_profile
(a scripted trip bottom -> 60 m) and twin on sim time, driven by the lock-step clock.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ros_fixtures import core_topics, running_graph
from visualization_msgs.msg import Marker

from liftsim_ros import contract
from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import LockstepClock

SIM_S = 8.0
TRAVEL_M = 236.0


@pytest.fixture(scope="module")
def run():
    params = {"drive_profile": {"trips": [60.0], "start_delay_s": 0.5}}
    with running_graph(__name__, use_sim_time=True, params=params) as (g, probe):
        assert g.wait_for(lambda: all(probe.count_publishers(t) > 0 for t in core_topics()), 10.0)
        clock = LockstepClock(g, dt_s=0.01)
        stats = clock.run_until(SIM_S)
        g.wait_for(lambda: probe.count("/twin/forecast") >= 1, 5.0)
        late = {}
        # a late subscriber still gets the latched topics (transient_local)
        for name in ("/drive/plan", "/twin/forecast"):
            late[name] = []
            probe.create_subscription(ros_env.msg_type(name), name, late[name].append, ros_env.topic_qos(name))
        g.wait_for(lambda: all(late.values()), 10.0)
        yield g, probe, stats, late
        clock.close()


def test_every_owned_topic_is_seen(run):
    _, probe, stats, _ = run
    assert stats.steps == round(SIM_S / 0.01)
    missing = [t for t in core_topics() if probe.count(t) == 0]
    assert missing == []
    # rates: 100 Hz topics ~ 100/s, 50 Hz ~ 50/s, 10 Hz ~ 10/s (first messages before matching may be lost)
    for name, per_s in (("/twin/rope/modal_state", 100), ("/twin/car/imu", 100), ("/drive/state", 100),
                        ("/building/sway/state", 50), ("/twin/rope/envelope", 10), ("/twin/rope/markers", 10)):
        n = probe.count(name)
        assert 0.8 * per_s * SIM_S <= n <= per_s * SIM_S + 1, (name, n)


def test_frames_and_stamps(run):
    _, probe, _, _ = run
    for name in core_topics():
        if name == "/diagnostics":
            continue
        want = m.frame_of(name)
        for msg in probe.get(name)[:50]:
            hdr = msg.markers[0].header if name == "/twin/rope/markers" else msg.header
            assert hdr.frame_id == want, name
            assert 0 <= m.time_to_ns(hdr.stamp) <= m.s_to_ns(SIM_S), name


def test_sway_values(run):
    _, probe, _, _ = run
    states = [m.sway_state_from_msg(x)[1] for x in probe.get("/building/sway/state")]
    s = np.array(states)
    assert np.all(np.isfinite(s))
    assert np.max(np.abs(s[:, 0, 0])) <= 0.90 + 1e-9 and np.max(np.abs(s[:, 1, 0])) <= 0.35 + 1e-9
    assert np.max(np.abs(s[:, 0, 0])) > 0.8  # 8 s covers a full 0.3 Hz period
    d = [m.sway_displacement_from_msg(x) for x in probe.get("/building/sway/displacement")]
    assert all(math.isfinite(v[1][0]) and math.isfinite(v[1][1]) for v in d)
    est = m.sway_estimate_from_msg(probe.get("/building/sway/estimate")[-1])
    assert est.valid and est.freq_hz == (0.30, 0.25) and est.amplitude_m == (0.90, 0.35)


def test_drive_values(run):
    _, probe, _, late = run
    st = np.array([m.drive_state_from_msg(x)[1] for x in probe.get("/drive/state")])
    assert np.all(np.isfinite(st))
    assert np.all((st[:, 0] >= -1e-9) & (st[:, 0] <= 60.0 + 1e-9))
    assert np.max(np.abs(st[:, 1])) <= 4.0 + 1e-9 and np.max(np.abs(st[:, 2])) <= 1.8 + 1e-9
    assert st[-1, 0] > 1.0  # the car is on its way
    plan = m.plan_from_msg(late["/drive/plan"][-1])
    assert plan.pos_m[0] == 0.0 and plan.pos_m[-1] == pytest.approx(60.0, abs=1e-9)
    assert np.all(np.diff(plan.t_s) >= 0) and plan.t_s.size >= 4


def test_twin_values(run):
    _, probe, _, late = run
    n = 4  # the case's n_modes
    for msg in probe.get("/twin/rope/modal_state")[::25]:
        _, q, v = m.modal_state_from_msg(msg, n)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.max(np.abs(q)) < 10.0
    imu = np.array([m.imu_from_msg(x)[1] for x in probe.get("/twin/car/imu")])
    assert np.all(np.isfinite(imu))
    assert np.all(np.abs(imu[:, 2] - 9.81) < 3.0)  # specific force: g plus the drive's acceleration
    assert np.max(np.abs(imu[:, :2])) < 5.0
    env = [m.envelope_from_msg(x) for x in probe.get("/twin/rope/envelope")]
    for e in env:
        assert np.all(np.isfinite(e.worst_m)) and np.all(e.worst_m >= 0) and np.all(e.worst_m < 10.0)
        assert np.all((e.worst_z_m >= -9.0) & (e.worst_z_m <= 248.0 + 1e-9))
        assert np.all(e.envelope_m >= e.worst_m - 1e-12) and np.all(np.isfinite(e.radial_m))
    assert np.all(np.diff([e.envelope_m for e in env], axis=0) >= -1e-12)  # running max
    f = m.frequencies_from_msg(probe.get("/twin/rope/frequencies")[-1])
    assert f.rope_hz.shape == (2, 4, n) and f.car_side_hz.shape == (2, 4) and f.vertical_hz.shape == (3,)
    for arr in (f.rope_hz, f.car_side_hz, f.vertical_hz):
        assert np.all(np.isfinite(arr)) and np.all(arr > 0.0) and np.all(arr < 60.0)
    assert f.vertical_hz[0] == pytest.approx(1.074, rel=0.05)  # thesis: 1.074 Hz, car near the bottom
    marr = probe.get("/twin/rope/markers")[-1]
    strips = [mk for mk in marr.markers if mk.type == Marker.LINE_STRIP]
    assert len(strips) == len(contract.SECTIONS)
    for mk in strips:
        pts = np.array([(p.x, p.y, p.z) for p in mk.points])
        assert mk.header.frame_id == "hoistway" and len(pts) == 21 and np.all(np.isfinite(pts))
    fc = m.forecast_from_msg(late["/twin/forecast"][-1])
    for arr in (fc.worst_m, fc.at_time_s, fc.at_car_height_m):
        assert np.all(np.isfinite(arr))
    assert np.all(fc.worst_m >= 0) and np.all((fc.at_car_height_m >= 0) & (fc.at_car_height_m <= TRAVEL_M))


def test_diagnostics_of_each_node(run):
    _, probe, _, _ = run
    for name in ("liftsim/building_sway", "liftsim/drive_profile", "liftsim/twin"):
        sts = probe.statuses(name)
        assert len(sts) >= SIM_S - 2, name  # 1 Hz
        assert m.level_of(sts[-1]) == m.OK, (name, sts[-1].message)
    tw = m.diagnostic_values(probe.statuses("liftsim/twin")[-1])
    assert tw["integrator"] == "ok" and int(tw["missed_deadlines"]) == 0 and float(tw["lag_s"]) < 0.011
