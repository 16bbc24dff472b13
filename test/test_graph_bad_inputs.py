"""Bad inputs are rejected, counted and reported on /diagnostics while the twin keeps running.

building_sway in live mode on sim time: the test plays a 50 Hz accelerometer onto
/building/sway/accel in step with the lock-step clock and injects NaN, inf, an absurd
magnitude, a stamp going backwards, a repeated stamp, a stamp one hour ahead and one with
nanosec = 4e9; then the sensor goes silent (STALE: nothing invented). drive_profile gets
commands outside the shaft and bad speed limits. Finally the twin's integrator is made to
fail: ERROR and no more state while the sensor is silent; once valid input resumes the twin
re-initialises and is OK again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ros_fixtures import running_graph
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.errors import NonFiniteStateError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import LockstepClock
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip

F_HZ, AMP_M = 0.3, 0.05
BAD = {  # step index (10 ms steps) -> how the sample at that step is corrupted
    150: "nan",
    200: "inf",
    250: "magnitude",
    300: "backwards",
    350: "duplicate",
    380: "future",
    400: "nanosec",
}


def accel(t_s: float) -> float:
    w = 2 * math.pi * F_HZ
    return -w * w * AMP_M * math.sin(w * t_s)


TOPICS = ["/building/sway/displacement", "/building/sway/state", "/building/sway/estimate", "/drive/state",
          "/drive/plan", "/twin/car/imu", "/twin/rope/modal_state", "/diagnostics"]  # fmt: skip


@pytest.fixture(scope="module")
def graph():
    params = {"building_sway": {"source": "live"}, "twin": {"forecast": False}}  # forecasts: test_graph_forecast
    with running_graph(__name__, TOPICS, use_sim_time=True, params=params) as (g, probe):
        pub_acc = probe.create_publisher(Imu, "/building/sway/accel", ros_env.topic_qos("/building/sway/accel"))
        pub_cmd = probe.create_publisher(Float64, "/drive/command", ros_env.topic_qos("/drive/command"))
        pub_lim = probe.create_publisher(Float64, "/drive/speed_limit", ros_env.topic_qos("/drive/speed_limit"))
        assert g.wait_for(lambda: all(probe.count_publishers(t) > 0 for t in TOPICS), 10.0)
        assert g.wait_for(lambda: pub_acc.get_subscription_count() > 0 and pub_cmd.get_subscription_count() > 0, 10.0)
        clock = LockstepClock(g, dt_s=0.01)
        yield g, probe, clock, pub_acc, pub_cmd, pub_lim
        clock.close()


def play(clock, pub, steps: int, bad: dict[int, str] | None = None) -> None:
    """Step the clock; the accelerometer sample for every other step is published just before it
    (a sensor's sample is there when its time comes)."""
    last_ns = clock.t_ns
    for _ in range(steps):
        k = clock.stats.steps + 1
        if k % 2:
            clock.step()
            continue
        t_ns = clock.t_ns + clock.dt_ns
        a = accel(t_ns / 1e9)
        kind = (bad or {}).get(k)
        if kind == "nan":
            a = math.nan
        elif kind == "inf":
            a = math.inf
        elif kind == "magnitude":
            a = 1e3
        elif kind == "backwards":
            t_ns = last_ns - 500_000_000
        elif kind == "duplicate":
            t_ns = last_ns
        elif kind == "future":
            t_ns += 3600 * 10**9
        msg = m.building_accel_msg(t_ns, a, 0.5 * a)
        if kind == "nanosec":
            msg.header.stamp.nanosec = 4_000_000_000
        pub.publish(msg)
        if kind is None:
            last_ns = t_ns
        clock.step()


def test_bad_samples_rejected_and_reported(graph):
    g, probe, clock, pub_acc, _, _ = graph
    play(clock, pub_acc, 500, BAD)
    node = g["building_sway"]
    assert g.wait_for(lambda: node.validator.rejected == len(BAD), 5.0)
    play(clock, pub_acc, 300)  # valid samples for 3 s: the 1 Hz diagnostics go out, the WARN ends
    sts = probe.statuses("liftsim/building_sway")
    warn = [s for s in sts if m.level_of(s) == m.WARN and "rejected" in s.message]
    assert warn, [s.message for s in sts]
    vals = m.diagnostic_values(sts[-1])
    for code in ("nan", "inf", "magnitude", "backwards", "duplicate", "future", "nanosec_range"):
        assert vals[f"rejected_{code}"] == "1", (code, vals)
    accepted = 400 - len(BAD)
    assert node.validator.counts["ok"] == accepted
    assert accepted - 50 <= int(vals["accepted"]) <= accepted  # the last 1 Hz report
    # the future stamp never became the reference: every later valid sample was accepted
    assert node.validator.counts["backwards"] == 1
    # the stream was republished on the integrator's 50 Hz grid (the rejected samples' slots are
    # interpolated over), finite, stamped with grid times within the accepted samples' span
    disp = [m.sway_displacement_from_msg(x) for x in probe.get("/building/sway/displacement")]
    stamps = [t for t, _ in disp]
    assert accepted - 2 <= len(disp) <= 400, len(disp)
    assert all(t % 20_000_000 == 0 for t in stamps) and stamps == sorted(set(stamps))
    assert all(math.isfinite(x) and abs(x) < 1.0 for _, d in disp for x in d)
    # the twin kept running: no error, outputs all along
    tw = m.diagnostic_values(probe.statuses("liftsim/twin")[-1])
    assert tw["integrator"] == "ok" and m.level_of(probe.statuses("liftsim/twin")[-1]) == m.OK
    imu = [m.time_to_ns(x.header.stamp) for x in probe.get("/twin/car/imu")]
    assert max(imu) > 7.5e9 and all(np.isfinite(m.imu_from_msg(x)[1]).all() for x in probe.get("/twin/car/imu"))
    assert len(imu) == len(set(imu))  # never a stamp twice


def test_sensor_loss_goes_stale_and_invents_nothing(graph):
    g, probe, clock, _, _, _ = graph
    n_disp = probe.count("/building/sway/displacement")
    n_modal = probe.count("/twin/rope/modal_state")
    clock.run_until(clock.t_s + 4.0)  # silent sensor: 4 s > stale_after_s = 2 s
    assert g.wait_for(lambda: m.level_of(probe.statuses("liftsim/building_sway")[-1]) == m.STALE, 5.0)
    st = probe.statuses("liftsim/building_sway")[-1]
    assert m.diagnostic_values(st)["state"] == "STALE"
    assert probe.count("/building/sway/displacement") == n_disp
    assert probe.count("/building/sway/state") == n_disp
    est = m.sway_estimate_from_msg(probe.get("/building/sway/estimate")[-1])
    assert not est.valid and est.freq_hz == (0.0, 0.0)
    # the twin reports the stale input, holds it, and keeps integrating
    # (it waits sway_timeout_s = 1 s for a late sample, publishing nothing rather than a repeated stamp)
    assert probe.count("/twin/rope/modal_state") >= n_modal + 290
    tw = probe.statuses("liftsim/twin")[-1]
    assert m.level_of(tw) == m.WARN and "stale" in tw.message


def test_bad_drive_commands_rejected(graph):
    g, probe, clock, _, pub_cmd, pub_lim = graph
    drive = g["drive_profile"]
    clock.run_until(clock.t_s + 0.05)  # started (its first plan is out)
    plans = drive.plans
    for x in (math.nan, 1000.0, -5.0):
        pub_cmd.publish(Float64(data=x))
    for v in (-1.0, 1e-300, 1e-9, math.nan):  # 1e-300 raised OverflowError, 1e-9 made an int32-wrapping plan
        pub_lim.publish(Float64(data=v))
    assert g.wait_for(lambda: drive.rejected == 7, 5.0)
    clock.run_until(clock.t_s + 1.5)
    st = probe.statuses("liftsim/drive_profile")
    warn = [s for s in st if m.level_of(s) == m.WARN]
    assert warn and "car outside the shaft" in warn[0].message
    vals = m.diagnostic_values(st[-1])
    assert vals["rejected"] == "7"
    assert vals["rejected_out_of_range"] == "2" and vals["rejected_non_finite"] == "2"
    assert vals["rejected_below_min"] == "3", vals
    assert drive.plans == plans  # nothing was replanned
    assert drive.planner.limits == drive.planner.base_limits
    pub_cmd.publish(Float64(data=20.0))  # a good command still works
    assert g.wait_for(lambda: drive.plans == plans + 1, 5.0)
    pub_lim.publish(Float64(data=1e9))  # above the rated speed: capped, said so
    assert g.wait_for(lambda: drive.capped == 1 and drive.plans == plans + 2, 5.0)
    assert drive.planner.limits.v_max_m_s == drive.planner.base_limits.v_max_m_s
    clock.run_until(clock.t_s + 1.1)
    last = probe.statuses("liftsim/drive_profile")[-1]
    assert m.level_of(last) == m.WARN and "capped to" in last.message
    assert probe.count("/drive/plan") > 0 and all(msg_ok(p) for p in probe.get("/drive/plan"))
    assert all(g.nodes[n].status.current()[2]["callback_exceptions"] == 0 for n in ("drive_profile", "twin"))


def msg_ok(plan) -> bool:
    """Every time field of a plan message is inside its type's range."""
    return all(0 <= p.time_from_start.sec <= 2**31 - 1 for p in plan.points) and plan.header.stamp.sec >= 0


def test_plan_with_invalid_time_fields_dropped(graph):
    g, probe, clock, _, _, _ = graph
    twin = g["twin"]
    pub = probe.create_publisher(JointTrajectory, "/drive/plan", ros_env.topic_qos("/drive/plan"))
    assert g.wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
    plans = twin.health.plans
    t = clock.t_s
    good = m.plan_msg(m.PlanKnots.of(SCurveTrip.plan(20.0, 30.0, DriveLimits(1.0, 0.5, 0.5), t + 1.0)))
    bad_dur = m.plan_msg(m.PlanKnots.of(SCurveTrip.plan(20.0, 30.0, DriveLimits(1.0, 0.5, 0.5), t + 1.0)))
    bad_dur.points[-1].time_from_start.nanosec = 4_000_000_000
    bad_stamp = m.plan_msg(m.PlanKnots.of(SCurveTrip.plan(20.0, 30.0, DriveLimits(1.0, 0.5, 0.5), t + 1.0)))
    bad_stamp.header.stamp.sec = -5
    for msg in (bad_dur, bad_stamp):
        pub.publish(msg)
        clock.run_until(clock.t_s + 0.2)
    assert g.wait_for(lambda: twin.dropped.get("plan_nanosec_range") == 1 and twin.dropped.get("plan_sec_range") == 1,
                      5.0), twin.dropped  # fmt: skip
    assert twin.health.plans == plans  # neither was used
    pub.publish(good)  # a valid plan from the same publisher is taken
    assert g.wait_for(lambda: twin.health.plans == plans + 1, 5.0)
    clock.run_until(clock.t_s + 1.1)
    vals = m.diagnostic_values(probe.statuses("liftsim/twin")[-1])
    assert vals["dropped_plan_nanosec_range"] == "1" and vals["dropped_plan_sec_range"] == "1"
    probe.destroy_publisher(pub)


def test_integrator_failure_is_error_then_recovers(graph):
    g, probe, clock, pub_acc, _, _ = graph
    twin = g["twin"]

    def fail(t_s: float) -> None:
        raise NonFiniteStateError(f"state became non-finite at t = {t_s:.3f} s (injected)")

    twin.core.advance_to = fail
    clock.run_until(clock.t_s + 0.5)
    assert g.wait_for(lambda: bool(twin.error), 5.0)
    n = probe.count("/twin/rope/modal_state")
    clock.run_until(clock.t_s + 1.5)  # the sensor is silent: no fresh input, the twin stays in ERROR
    assert probe.count("/twin/rope/modal_state") <= n + 1  # at most one already in flight
    st = probe.statuses("liftsim/twin")[-1]
    assert m.level_of(st) == m.ERROR and "NonFiniteStateError" in st.message
    # valid input resumes: the twin re-initialises (saying from what) and is OK within 10 s
    t_valid = clock.t_s
    for _ in range(20):
        play(clock, pub_acc, 50)
        if m.level_of(probe.statuses("liftsim/twin")[-1]) == m.OK:
            break
    ok = [s for s in probe.statuses("liftsim/twin") if m.level_of(s) == m.OK]
    assert ok, [s.message for s in probe.statuses("liftsim/twin")[-3:]]
    assert clock.t_s - t_valid <= 10.0
    vals = m.diagnostic_values(ok[-1])
    assert vals["solver_failures"] == "1"
    assert int(vals["restarts_from_last_good_state"]) + int(vals["restarts_from_rest"]) == 1
    recovering = [s for s in probe.statuses("liftsim/twin") if "re-initialised from" in s.message]
    assert recovering and m.level_of(recovering[0]) == m.WARN
    imu = [m.time_to_ns(x.header.stamp) for x in probe.get("/twin/car/imu")]
    assert len(imu) == len(set(imu)) and imu[-1] > m.s_to_ns(t_valid)
