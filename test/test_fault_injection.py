"""Fault injection on the live graph: every fault of issue 11, scripted in sequence, and recovery.

building_sway (live accelerometer), drive_profile, twin, impact_monitor and
resonance_monitor run on sim time driven by a lock-step clock; a 0.3 Hz sway is played
onto /building/sway/accel at 50 Hz between the faults:

1. speed limits 1e-300 and 1e-9 (an OverflowError once took the executor down; a plan
   that wrapped int32): rejected, counted, the drive keeps its plan;
2. the accelerometer at 1.5 kHz, then 7 kHz (the 50 Hz integrator once blew up to
   2.5e5): the displacement stays the sway's, the car IMU bounded, the twin not in ERROR;
3. a sample stamped an hour ahead and one with nanosec = 4e9: rejected, never adopted as
   the reference (every later valid sample is accepted);
4. a callback raising (building_sway's estimate timer): caught at the node boundary,
   ERROR with the exception on /diagnostics, the node keeps publishing, OK again after;
5. overload-like lost ticks (the twin's timer drops every other tick): output rate
   below 95 % -> WARN, back to OK once the ticks run again;
6. a solver failure: ERROR, re-initialised from the last good state or from rest, OK
   within 10 s of sim time with valid input.

After each fault the twin is OK again; at the end no node died or went silent, every
output stayed finite and physically bounded and every fault was counted.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from ros_fixtures import running_graph
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from liftsim_ros.errors import SolverFailedError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import LockstepClock
from liftsim_ros.physics.config import default_case_path

F_HZ, AMP_M = 0.3, 0.05  # the sway played (m): |S| <= 0.05 m, |S''| = 0.18 m/s^2
NODES = ("building_sway", "drive_profile", "twin", "impact_monitor", "resonance_monitor")
TOPICS = ["/building/sway/displacement", "/building/sway/state", "/drive/state", "/drive/plan",
          "/twin/car/imu", "/twin/rope/modal_state", "/twin/rope/envelope", "/diagnostics"]  # fmt: skip
OK_WITHIN_S = 10.0  # sim seconds of valid input after a fault

pytestmark = pytest.mark.slow  # about 80 s on a loaded 2-core machine (graph start-up, 7 kHz input)


def accel(t_s: float) -> float:
    w = 2 * math.pi * F_HZ
    return -w * w * AMP_M * math.sin(w * t_s)


@pytest.fixture(scope="module")
def rig():
    params = {"building_sway": {"source": "live"}, "twin": {"forecast": False},
              "impact_monitor": {"clearances_file": str(default_case_path())}}  # fmt: skip
    with running_graph(__name__, TOPICS, nodes=NODES, use_sim_time=True, params=params) as (g, probe):
        pubs = {
            t: probe.create_publisher(msg, t, ros_env.topic_qos(t))
            for t, msg in (("/building/sway/accel", Imu), ("/drive/speed_limit", Float64), ("/drive/command", Float64))
        }
        assert g.wait_for(lambda: all(probe.count_publishers(t) > 0 for t in TOPICS), 15.0)
        assert g.wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 15.0)
        clock = LockstepClock(g, dt_s=0.01)
        r = Rig(g, probe, clock, pubs)
        r.play(6.0)  # warm-up: the twin runs on live sway
        yield r
        clock.close()


class Rig:
    def __init__(self, g, probe, clock, pubs):
        self.g, self.probe, self.clock, self.pubs = g, probe, clock, pubs

    def play(self, seconds: float, rate_hz: float = 50.0, until=None) -> bool:
        """Advance sim time, publishing the sway's acceleration at rate_hz just ahead of each step;
        stop early (True) once until() holds, checked every 0.1 s."""
        pub = self.pubs["/building/sway/accel"]
        steps = round(seconds / 0.01)
        for k in range(steps):
            t0, t1 = self.clock.t_ns, self.clock.t_ns + self.clock.dt_ns
            n0, n1 = math.floor(t0 * rate_hz / 1e9), math.floor(t1 * rate_hz / 1e9)
            for i in range(n0 + 1, n1 + 1):
                t_ns = round(i * 1e9 / rate_hz)
                a = accel(t_ns / 1e9)
                pub.publish(m.building_accel_msg(t_ns, a, 0.5 * a))
            self.clock.step()
            if until is not None and k % 10 == 9 and until():
                return True
        return until() if until is not None else False

    def status(self, name: str):
        return self.probe.statuses(name)[-1]

    def level(self, name: str) -> int:
        return m.level_of(self.status(name))

    def values(self, name: str) -> dict[str, str]:
        return m.diagnostic_values(self.status(name))

    def twin_ok_again(self) -> float:
        """Sim seconds of valid input until the twin reports OK (asserting it does within OK_WITHIN_S)."""
        t0 = self.clock.t_s
        assert self.play(OK_WITHIN_S, until=lambda: self.level("liftsim/twin") == m.OK), self.status("liftsim/twin")
        return self.clock.t_s - t0


def test_1_tiny_speed_limits_rejected(rig):
    drive = rig.g["drive_profile"]
    legs = list(drive.planner.legs)
    for v in (1e-300, 1e-9):
        rig.pubs["/drive/speed_limit"].publish(Float64(data=v))
    rig.play(1.5)
    assert drive.rejected == 2 and drive.planner.legs == legs
    vals = rig.values("liftsim/drive_profile")
    assert vals["rejected_below_min"] == "2" and vals["callback_exceptions"] == "0"
    st = rig.status("liftsim/drive_profile")
    assert m.level_of(st) == m.WARN and "below the minimum" in st.message
    assert all(0 <= p.time_from_start.sec < 2**31 for pl in rig.probe.get("/drive/plan") for p in pl.points)
    rig.twin_ok_again()


@pytest.mark.parametrize("rate_hz", [1500.0, 7000.0])
def test_2_fast_accelerometer_gives_the_same_sway(rig, rate_hz):
    n_state = rig.probe.count("/building/sway/state")
    n_imu = rig.probe.count("/twin/car/imu")
    sway = rig.g["building_sway"]
    ok0, rejected0 = sway.validator.counts["ok"], sway.validator.rejected
    dur = 2.0 if rate_hz < 5000 else 1.0
    rig.play(dur, rate_hz=rate_hz)
    rig.play(1.0)
    got = sway.validator.counts["ok"] - ok0
    # the fast stream really arrived faster than the 50 Hz grid; DDS keeps the last 50 samples per
    # reader (the contract's depth), so bursts published between clock steps are partly dropped
    assert got > 4 * 50 * dur, got
    assert sway.validator.rejected == rejected0  # valid samples at any rate are accepted
    states = [m.sway_state_from_msg(x)[1] for x in rig.probe.get("/building/sway/state")[n_state:]]
    # the 50 Hz grid went on: one state per 20 ms of the (dur + 1) s played, less the grid's two edge
    # windows (a grid time is published once its whole 20 ms box lies inside the samples' span)
    assert len(states) >= round(50 * (dur + 1.0)) - 2, len(states)
    s = np.array(states)  # (n, 2, 3): S, dS, ddS per plane
    assert np.all(np.isfinite(s))
    assert np.max(np.abs(s[:, :, 0])) < 4 * AMP_M  # the sway's displacement (the filter's settling transient aside)
    assert np.max(np.abs(s[:, :, 2])) < 1.0  # |S''| of the sway is 0.18 m/s^2; it reached 2.5e5 before
    imu = np.array([m.imu_from_msg(x)[1] for x in rig.probe.get("/twin/car/imu")[n_imu:]])
    assert len(imu) > 100 and np.all(np.isfinite(imu))
    assert np.max(np.abs(imu[:, :2])) < 5.0  # horizontal car acceleration (m/s^2); it reached 1.9e5 before
    assert all(m.level_of(st) != m.ERROR for st in rig.probe.statuses("liftsim/twin"))
    rig.twin_ok_again()


def _one_sample(rig, t_ns: int, nanosec: int | None = None) -> None:
    msg = m.building_accel_msg(t_ns, 0.0, 0.0)
    if nanosec is not None:
        msg.header.stamp.nanosec = nanosec
    rig.pubs["/building/sway/accel"].publish(msg)


def test_3_future_and_invalid_stamps_rejected_not_adopted(rig):
    sway = rig.g["building_sway"]
    backwards = sway.validator.counts["backwards"]
    ok0 = sway.validator.counts["ok"]
    _one_sample(rig, rig.clock.t_ns + 3600 * 10**9)
    _one_sample(rig, rig.clock.t_ns, nanosec=4_000_000_000)
    rig.play(2.0)
    c = sway.validator.counts
    assert c["future"] == 1 and c["nanosec_range"] == 1 and c["backwards"] == backwards
    assert c["ok"] >= ok0 + 95  # every later valid sample (50 Hz) was accepted
    vals = rig.values("liftsim/building_sway")
    assert vals["rejected_future"] == "1" and vals["rejected_nanosec_range"] == "1"
    assert rig.level("liftsim/building_sway") != m.STALE
    rig.twin_ok_again()


def test_4_callback_exception_caught_node_keeps_serving(rig):
    sway = rig.g["building_sway"]
    real = sway.estimator.estimate

    def broken():
        raise RuntimeError("injected fault in the estimate timer")

    sway.estimator.estimate = broken
    n_disp = rig.probe.count("/building/sway/displacement")
    rig.play(2.5)
    assert ros_env.faults(sway).count >= 2  # the 1 Hz timer raised every time, and was caught
    st = rig.status("liftsim/building_sway")
    assert m.level_of(st) == m.ERROR and "RuntimeError: injected fault" in st.message
    cb = rig.probe.statuses("liftsim/building_sway/callbacks")
    assert cb and m.level_of(cb[-1]) == m.ERROR
    assert rig.probe.count("/building/sway/displacement") >= n_disp + 100  # still serving at 50 Hz
    assert rig.g.spinning and not rig.g.problems()
    sway.estimator.estimate = real
    wall0 = time.monotonic()  # the ERROR holds FAULT_HOLD_S (wall) after the last exception
    assert rig.play(60.0, until=lambda: time.monotonic() - wall0 > ros_env.FAULT_HOLD_S + 1.5
                    and rig.level("liftsim/building_sway") != m.ERROR)  # fmt: skip
    assert m.diagnostic_values(rig.status("liftsim/building_sway"))["callback_exceptions"] == str(
        ros_env.faults(sway).count
    )
    rig.twin_ok_again()


def test_5_lost_ticks_warn_then_ok(rig):
    twin = rig.g["twin"]
    real = twin.ticker._callback
    calls = {"n": 0}

    def overloaded():  # an executor too slow to run every tick: every other one is lost
        calls["n"] += 1
        if calls["n"] % 2:
            real()

    twin.ticker._callback = overloaded
    try:
        assert rig.play(8.0, until=lambda: "output rate" in rig.status("liftsim/twin").message)
        st = rig.status("liftsim/twin")
        assert m.level_of(st) == m.WARN and "below 95 %" in st.message
    finally:
        twin.ticker._callback = real
    rig.twin_ok_again()


def test_6_solver_failure_reinitialises_and_recovers(rig):
    twin = rig.g["twin"]

    def fail(t_s: float) -> None:
        raise SolverFailedError(f"step size underflow at t = {t_s:.3f} s (injected)")

    twin.core.advance_to = fail
    assert rig.play(2.0, until=lambda: rig.level("liftsim/twin") == m.ERROR)
    assert "SolverFailedError" in rig.status("liftsim/twin").message
    took = rig.twin_ok_again()
    assert took <= OK_WITHIN_S
    vals = rig.values("liftsim/twin")
    assert vals["solver_failures"] == "1"
    assert int(vals["restarts_from_last_good_state"]) + int(vals["restarts_from_rest"]) == 1
    said = [s.message for s in rig.probe.statuses("liftsim/twin") if "re-initialised from" in s.message]
    assert said and ("last good state" in said[0] or "rest" in said[0])


def test_7_nothing_died_everything_bounded_and_counted(rig):
    g, probe = rig.g, rig.probe
    rig.play(1.0)
    assert g.spinning and g.problems() == [], g.problems()
    for name in ("building_sway", "drive_profile", "twin"):  # each still reporting
        assert probe.statuses(f"liftsim/{name}")
    assert probe.statuses("impact_monitor") and probe.statuses("resonance_monitor")
    # caught exceptions: only the injected ones
    assert {n: ros_env.faults(node).count for n, node in g.nodes.items() if n in NODES} == {
        "building_sway": ros_env.faults(g["building_sway"]).count, "drive_profile": 0, "twin": 0,
        "impact_monitor": 0, "resonance_monitor": 0,
    }  # fmt: skip
    imu = np.array([m.imu_from_msg(x)[1] for x in probe.get("/twin/car/imu")])
    assert np.all(np.isfinite(imu)) and np.max(np.abs(imu[:, :2])) < 5.0
    assert np.all(np.abs(imu[:, 2] - 9.81) < 5.0)  # vertical specific force around g
    stamps = [m.time_to_ns(x.header.stamp) for x in probe.get("/twin/car/imu")]
    assert len(stamps) == len(set(stamps))  # no stamp ever published twice
    env = [m.envelope_from_msg(x) for x in probe.get("/twin/rope/envelope")]
    assert env and all(np.all(np.isfinite(e.worst_m)) and np.max(np.abs(e.worst_m)) < 1.0 for e in env)
    sway = np.array([m.sway_state_from_msg(x)[1] for x in probe.get("/building/sway/state")])
    assert np.all(np.isfinite(sway)) and np.max(np.abs(sway[:, :, 0])) < 4 * AMP_M
    tw = rig.values("liftsim/twin")
    # whether the faults above made a tick repeat a stamp (then skipped and counted) depends on the host's timing: on
    # a fast host none does (the round-6 code failed `> 0` here 4 times in 5); the skipping and its count are held by
    # test_fault_injection_units, and no stamp went out twice (above)
    assert tw["solver_failures"] == "1" and int(tw["skipped_stamps"]) >= 0
    assert rig.level("liftsim/twin") == m.OK
