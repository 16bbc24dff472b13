"""The drive's contract for /drive/speed_limit and /drive/command (drive_profile's docstring,
the contract table): bounds, capping, persistence, interaction with a scripted trip.

drive_profile runs alone on sim time driven in process (no DDS traffic needed); the
messages are handed to its subscription callbacks as they arrive on the graph, and the
node's plans and its /diagnostics status (the StatusReporter's current()) are checked.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ros_fixtures import domain_id
from std_msgs.msg import Float64

from liftsim_ros.contract import topic
from liftsim_ros.io import messages as m
from liftsim_ros.nodes.graph import Graph, LockstepClock

RATED_M_S = 4.0  # the case's drive (thesis high-rise)
TRAVEL_M = 236.0


@pytest.fixture()
def drive():
    params = {"drive_profile": {"trips": [TRAVEL_M, 0.0], "start_delay_s": 0.5, "dwell_s": 2.0}}
    g = Graph(("drive_profile",), use_sim_time=True, params=params, domain_id=domain_id(__name__),
              parameter_services=False, background=False)  # fmt: skip
    g.start()
    clock = LockstepClock(g, dt_s=0.01)
    clock.run_until(0.1)
    node = g["drive_profile"]
    assert node.planner.base_limits.v_max_m_s == RATED_M_S
    yield node, clock
    clock.close()
    g.shutdown()


def peak_speed(plan, t0: float, t1: float) -> float:
    return max(abs(plan.sample(float(t))[1]) for t in np.linspace(t0, t1, 2000))


def status(node) -> tuple[int, str, dict]:
    return node.status.current()


def test_limit_below_minimum_or_non_finite_is_rejected_unchanged(drive):
    node, clock = drive
    clock.run_until(5.0)  # mid-trip
    before = list(node.planner.legs)
    plans = node.plans
    for v in (1e-300, 1e-9, 0.05, 0.0, -2.0, math.nan, math.inf):
        node.on_speed_limit(Float64(data=v))
    assert node.rejected == 7 and node.plans == plans and node.planner.legs == before
    assert node.planner.limits.v_max_m_s == RATED_M_S
    level, msg, values = status(node)
    assert level == m.WARN and "ignored, limit unchanged" in msg
    assert values["rejected_below_min"] == 5 and values["rejected_non_finite"] == 2
    assert values["v_limit_min_m_s"] == 0.1


def test_limit_above_rated_is_capped_with_a_warn(drive):
    node, clock = drive
    clock.run_until(5.0)
    node.on_speed_limit(Float64(data=25.0))
    assert node.capped == 1 and node.rejected == 0
    assert node.planner.limits.v_max_m_s == RATED_M_S
    level, msg, values = status(node)
    assert level == m.WARN and "capped to 4 m/s" in msg and values["capped"] == 1
    plan = node.planner.plan
    assert peak_speed(plan, 5.0, plan.t_end_s) <= RATED_M_S + 1e-9
    clock.run_until(10.5)  # the WARN lasts 5 s
    assert status(node)[0] == m.OK


def test_limit_persists_over_the_scripted_trip_and_later_commands(drive):
    node, clock = drive
    clock.run_until(20.0)  # on the way up at the rated speed
    assert abs(node.planner.sample(20.0)[1]) == pytest.approx(RATED_M_S, rel=1e-6)
    node.on_speed_limit(Float64(data=1.5))
    plan = node.planner.plan
    # the running leg slows down smoothly and keeps its stop; the scripted return leg follows under the limit
    assert plan.target_m == 0.0 and len(node.planner.legs) == 2
    assert node.planner.legs[0].target_m == TRAVEL_M
    assert peak_speed(plan, 30.0, plan.t_end_s) <= 1.5 + 1e-9
    assert status(node)[0] == m.OK  # an accepted limit is no warning
    # a later command still runs under it
    clock.run_until(25.0)
    node.on_command(Float64(data=50.0))
    cmd_plan = node.planner.plan
    assert peak_speed(cmd_plan, 25.0, cmd_plan.t_end_s) <= 1.5 + 1e-9
    # the rated speed lifts the limit: the next command runs at the rated speed again
    node.on_speed_limit(Float64(data=RATED_M_S))
    clock.run_until(clock.t_s + 0.5)
    t = clock.t_s
    node.on_command(Float64(data=TRAVEL_M))
    assert peak_speed(node.planner.plan, t, node.planner.plan.t_end_s) == pytest.approx(RATED_M_S, rel=1e-3)


def test_command_drops_the_rest_of_the_scripted_trip(drive):
    node, clock = drive
    clock.run_until(10.0)
    assert len(node.planner.legs) == 2  # up, then back down after the dwell
    plans = node.plans
    p0, v0, a0, _ = node.planner.sample(10.0)  # the scripted plan's state now
    node.on_command(Float64(data=100.0))
    assert node.plans == plans + 1 and len(node.planner.legs) == 1
    plan = node.planner.plan
    assert plan.target_m == 100.0 and plan.sample(plan.t_end_s + 60.0)[0] == 100.0
    p1, v1, a1, _ = plan.sample(10.0)
    assert v0 > 0  # replanned from the moving state: continuous in position, velocity, acceleration
    assert (p1, v1, a1) == pytest.approx((p0, v0, a0), abs=1e-9)


def test_command_outside_the_shaft_is_rejected_and_nothing_replanned(drive):
    node, clock = drive
    clock.run_until(3.0)
    legs, plans = list(node.planner.legs), node.plans
    for x in (TRAVEL_M + 0.5, -0.1, math.nan):
        node.on_command(Float64(data=x))
    assert node.rejected == 3 and node.plans == plans and node.planner.legs == legs
    level, msg, values = status(node)
    assert level == m.WARN and "car outside the shaft" in msg and "ignored" in msg
    assert values["rejected_out_of_range"] == 2 and values["rejected_non_finite"] == 1


def test_contract_table_states_these_rules():
    cmd, lim = topic("/drive/command").description, topic("/drive/speed_limit").description
    assert "[0, travel]" in cmd and "drops the rest of a scripted trip" in cmd and "WARN" in cmd
    for words in ("capped", "below the minimum ignored", "stays in force", "rated speed lifts it", "WARN"):
        assert words in lim
