"""A /drive/command leads to /drive/plan, the twin's /twin/forecast, and a live run that agrees.

Sim time, lock-step clock, harmonic sway (the case's 0.90 m / 0.30 Hz, 0.35 m / 0.25 Hz;
the building_sway estimate of a harmonic source is exact, so the forecast runs under the
same sway, in phase, since both sample it at absolute clock time). The car travels
bottom -> top (236 m). The forecast must arrive before the car reaches the predicted
worst, and its worst |V - xi| per plane and section must match the maximum of the live
twin's /twin/rope/envelope worst_m over the forecast window.

Tolerance: 5 % of the value (or 2 cm, whichever is larger) for every plane and section.
Measured (this machine): largest relative difference 0.27 % (printed with -s, and in the
assertion message); the differences come from the integrators (live: implicit midpoint,
10 ms steps; forecast: the modal stepper, 0.1 s steps) and the 50 Hz linearly
interpolated sway samples the live twin sees.
"""

from __future__ import annotations

import numpy as np
import pytest
from ros_fixtures import core_topics, running_graph
from std_msgs.msg import Float64

from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import LockstepClock

pytestmark = pytest.mark.slow  # a 236 m trip on the lock-step graph (about a minute and a half)

REL_TOL, ABS_TOL_M = 0.05, 0.02
TARGET_M = 236.0


@pytest.fixture(scope="module")
def trip():
    with running_graph(__name__, use_sim_time=True) as (g, probe):
        pub = probe.create_publisher(Float64, "/drive/command", ros_env.topic_qos("/drive/command"))
        assert g.wait_for(lambda: all(probe.count_publishers(t) > 0 for t in core_topics()), 10.0)
        assert g.wait_for(lambda: pub.get_subscription_count() > 0, 10.0)
        clock = LockstepClock(g, dt_s=0.01)
        clock.run_until(2.0)
        n_plans = probe.count("/drive/plan")
        pub.publish(Float64(data=TARGET_M))
        assert g.wait_for(lambda: probe.count("/drive/plan") > n_plans, 10.0)
        plan_msg = probe.get("/drive/plan")[-1]
        plan = m.plan_from_msg(plan_msg)
        plan_ns = m.time_to_ns(plan_msg.header.stamp)

        def forecasts():
            return [f for f in probe.get("/twin/forecast") if m.time_to_ns(f.header.stamp) == plan_ns]

        t_cmd = clock.t_s
        while not forecasts():  # the lock-step clock waits for the forecast worker
            clock.step()
            assert clock.t_s < t_cmd + 5.0, "no forecast for the new plan"
        t_forecast = clock.t_s
        fc = m.forecast_from_msg(forecasts()[-1])
        t_end = float(plan.t_s[-1]) + 5.0  # the forecast's window: to 5 s after the plan ends
        clock.run_until(t_end + 0.2)
        yield g, probe, plan, fc, t_forecast, t_end
        clock.close()


def test_plan_reaches_target(trip):
    _, _, plan, _, _, _ = trip
    assert plan.pos_m[0] == pytest.approx(0.0, abs=1e-9) and plan.pos_m[-1] == pytest.approx(TARGET_M, abs=1e-9)
    assert 55.0 < plan.t_s[-1] - plan.t_s[0] < 80.0  # 236 m at 4 m/s plus the S-curve ramps


def test_forecast_before_the_worst(trip):
    _, _, plan, fc, t_forecast, _ = trip
    assert t_forecast < float(plan.t_s[0]) + 1.0  # published within a second (sim) of the plan
    assert np.all(fc.at_time_s >= t_forecast)  # every predicted worst still lies ahead
    assert np.all(fc.at_time_s <= float(plan.t_s[-1]) + 5.0 + 1e-6)


def test_live_worst_agrees_with_forecast(trip):
    _, probe, plan, fc, _, t_end = trip
    t0 = float(plan.t_s[0])
    env = [m.envelope_from_msg(x) for x in probe.get("/twin/rope/envelope")]
    window = [e.worst_m for e in env if t0 <= e.t_ns / 1e9 <= t_end]
    assert len(window) > 9 * (t_end - t0)  # 10 Hz over the whole window
    live = np.max(window, axis=0)
    diff = np.abs(live - fc.worst_m)
    rel = diff / np.maximum(fc.worst_m, 1e-9)
    msg = f"forecast\n{fc.worst_m}\nlive\n{live}\nmax relative difference {rel.max():.4f}"
    print(msg)
    assert np.all(diff <= np.maximum(REL_TOL * fc.worst_m, ABS_TOL_M)), msg
    assert fc.worst_m.max() > 0.5  # the trip does excite the ropes (the comparison is not trivial)
