"""Bad inputs are rejected, counted and reported on /diagnostics while the twin keeps running.

building_sway in live mode on sim time: the test plays a 50 Hz accelerometer onto
/building/sway/accel in step with the lock-step clock and injects NaN, inf, an absurd
magnitude, a stamp going backwards and a repeated stamp; then the sensor goes silent
(STALE: nothing invented). drive_profile gets commands outside the shaft and a bad speed
limit. Finally the twin's integrator is made to fail: ERROR, and no more state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ros_fixtures import core_topics, running_graph
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from liftsim_ros.errors import NonFiniteStateError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import LockstepClock

F_HZ, AMP_M = 0.3, 0.05
BAD = {  # step index (10 ms steps) -> how the sample at that step is corrupted
    150: "nan",
    200: "inf",
    250: "magnitude",
    300: "backwards",
    350: "duplicate",
}


def accel(t_s: float) -> float:
    w = 2 * math.pi * F_HZ
    return -w * w * AMP_M * math.sin(w * t_s)


@pytest.fixture(scope="module")
def graph():
    params = {"building_sway": {"source": "live"}}
    with running_graph(__name__, use_sim_time=True, params=params) as (g, probe):
        pub_acc = probe.create_publisher(Imu, "/building/sway/accel", ros_env.topic_qos("/building/sway/accel"))
        pub_cmd = probe.create_publisher(Float64, "/drive/command", ros_env.topic_qos("/drive/command"))
        pub_lim = probe.create_publisher(Float64, "/drive/speed_limit", ros_env.topic_qos("/drive/speed_limit"))
        assert g.wait_for(lambda: all(probe.count_publishers(t) > 0 for t in core_topics()), 10.0)
        assert g.wait_for(lambda: pub_acc.get_subscription_count() > 0 and pub_cmd.get_subscription_count() > 0, 10.0)
        clock = LockstepClock(g, dt_s=0.01)
        yield g, probe, clock, pub_acc, pub_cmd, pub_lim
        clock.close()


def play(clock, pub, steps: int, bad: dict[int, str] | None = None) -> None:
    """Step the clock; on every other step publish the accelerometer sample for that time."""
    last_ns = None
    for _ in range(steps):
        clock.step()
        k = clock.stats.steps
        if k % 2:
            continue
        t_ns = clock.t_ns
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
        pub.publish(m.building_accel_msg(t_ns, a, 0.5 * a))
        if kind is None:
            last_ns = t_ns


def test_bad_samples_rejected_and_reported(graph):
    g, probe, clock, pub_acc, _, _ = graph
    play(clock, pub_acc, 500, BAD)
    node = g["building_sway"]
    assert g.wait_for(lambda: node.validator.rejected == len(BAD), 5.0)
    clock.run_until(clock.t_s + 1.5)  # let the 1 Hz diagnostics go out (the sensor is silent < 2 s)
    sts = probe.statuses("liftsim/building_sway")
    warn = [s for s in sts if m.level_of(s) == m.WARN and "rejected" in s.message]
    assert warn, [s.message for s in sts]
    vals = m.diagnostic_values(sts[-1])
    for code in ("nan", "inf", "magnitude", "backwards", "duplicate"):
        assert vals[f"rejected_{code}"] == "1", (code, vals)
    assert int(vals["accepted"]) == 250 - len(BAD)
    # every accepted sample was republished, finite, stamped with the sensor's stamp
    disp = [m.sway_displacement_from_msg(x) for x in probe.get("/building/sway/displacement")]
    assert len(disp) == 250 - len(BAD)
    assert all(math.isfinite(x) and abs(x) < 1.0 for _, d in disp for x in d)
    # the twin kept running: no error, outputs all along
    tw = m.diagnostic_values(probe.statuses("liftsim/twin")[-1])
    assert tw["integrator"] == "ok" and m.level_of(probe.statuses("liftsim/twin")[-1]) == m.OK
    imu = [m.time_to_ns(x.header.stamp) for x in probe.get("/twin/car/imu")]
    assert max(imu) > 4.5e9 and all(np.isfinite(m.imu_from_msg(x)[1]).all() for x in probe.get("/twin/car/imu"))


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
    assert probe.count("/twin/rope/modal_state") >= n_modal + 390
    tw = probe.statuses("liftsim/twin")[-1]
    assert m.level_of(tw) == m.WARN and "stale" in tw.message


def test_bad_drive_commands_rejected(graph):
    g, probe, clock, _, pub_cmd, pub_lim = graph
    drive = g["drive_profile"]
    plans = drive.plans
    for x in (math.nan, 1000.0, -5.0):
        pub_cmd.publish(Float64(data=x))
    pub_lim.publish(Float64(data=-1.0))
    assert g.wait_for(lambda: drive.rejected == 4, 5.0)
    clock.run_until(clock.t_s + 1.5)
    st = probe.statuses("liftsim/drive_profile")
    warn = [s for s in st if m.level_of(s) == m.WARN]
    assert warn and "car outside the shaft" in warn[0].message
    assert m.diagnostic_values(st[-1])["rejected"] == "4"
    assert drive.plans == plans  # nothing was replanned
    pub_cmd.publish(Float64(data=20.0))  # a good command still works
    assert g.wait_for(lambda: drive.plans == plans + 1, 5.0)


def test_integrator_failure_is_error_and_stops_state(graph):
    g, probe, clock, _, _, _ = graph
    twin = g["twin"]

    def fail(t_s: float) -> None:
        raise NonFiniteStateError(f"state became non-finite at t = {t_s:.3f} s (injected)")

    twin.core.advance_to = fail
    clock.run_until(clock.t_s + 0.5)
    assert g.wait_for(lambda: bool(twin.error), 5.0)
    n = probe.count("/twin/rope/modal_state")
    clock.run_until(clock.t_s + 1.5)
    assert probe.count("/twin/rope/modal_state") <= n + 1  # at most one already in flight
    st = probe.statuses("liftsim/twin")[-1]
    assert m.level_of(st) == m.ERROR and "NonFiniteStateError" in st.message
