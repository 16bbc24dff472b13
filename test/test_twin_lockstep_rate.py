"""The twin's output rate in the lock-step graph: a distinct state on every 100 Hz tick.

building_sway publishes /building/sway/state at 50 Hz; the in-process lock-step clock (as in
``liftsim demo``) hands a sample to the twin one clock step after it was published. The twin's
core runs input_delay_s + one sway-input period behind the clock, so on every tick the sample
at or after its target has arrived: each tick publishes a new state (stamps 10 ms apart), the
output rate is the nominal 100 Hz and the twin reports OK, and no state is integrated past the
newest sway sample. (With the delay one input period only, every second tick found no sample
for its target and was skipped: 50 Hz output and WARN "output rate below 95 %".)
"""

from __future__ import annotations

import itertools

import pytest
from ros_fixtures import Probe, domain_id

from liftsim_ros.io import messages as m
from liftsim_ros.nodes.graph import Graph, LockstepClock

SIM_S = 6.5  # > the 5 s rate window of the twin's output health
RATE_HZ = 100.0  # config default rate_hz: /twin/rope/modal_state


@pytest.fixture(scope="module")
def run():
    g = Graph(("building_sway", "drive_profile", "twin"), use_sim_time=True,
              params={"twin": {"forecast": False}, "drive_profile": {"trips": [60.0], "start_delay_s": 0.5}},
              domain_id=domain_id(__name__), parameter_services=False, background=False)  # fmt: skip
    g.start()
    try:
        probe = Probe(g.context, ["/twin/rope/modal_state"])
        g.add_node(probe)
        twin = g["twin"]
        ahead: list[tuple[float, float]] = []  # (core time, newest sway sample) at every publication
        send = twin.out.send

        def checked_send(msgs):  # type: ignore[no-untyped-def]
            ahead.append((twin.core.t_s, twin.sway.newest_s))
            return send(msgs)

        twin.out.send = checked_send
        clock = LockstepClock(g, dt_s=0.01)
        clock.run_until(SIM_S)
        yield twin, probe, clock, ahead
        clock.close()
    finally:
        g.shutdown()


def test_every_tick_publishes_a_new_state_at_the_nominal_rate(run):
    twin, probe, clock, _ = run
    stamps = [m.time_to_ns(msg.header.stamp) for msg in probe.get("/twin/rope/modal_state")]
    assert len(stamps) == len(set(stamps))  # never a stamp twice
    span_s = (stamps[-1] - stamps[0]) / m.NS_PER_S
    assert span_s > SIM_S - 1.0
    # the probe's last deliveries may still be pending when the run stops: count over the span received
    assert len(stamps) >= 0.95 * RATE_HZ * span_s, (len(stamps), span_s)
    gaps = {b - a for a, b in itertools.pairwise(stamps)}
    assert gaps == {round(m.NS_PER_S / RATE_HZ)}, sorted(gaps)  # a distinct state on every tick
    assert twin.output_health.skipped_stamps == 0
    assert twin.output_health.rate_hz(clock.t_ns) >= 0.95 * RATE_HZ


def test_the_twin_reports_ok(run):
    twin, _, _, _ = run
    level, message, values = twin.report()
    assert level == m.OK, message
    assert float(values["output_rate_hz"]) >= 0.95 * RATE_HZ


def test_no_state_is_integrated_past_the_sway_input(run):
    twin, _, _, ahead = run
    assert ahead and all(core_s <= newest_s + 1e-9 for core_s, newest_s in ahead)
    # the delay the core runs behind the clock: the delivery allowance + the measured 50 Hz input period
    assert twin.sway.period_s == pytest.approx(0.02)
    assert twin.delay_s == pytest.approx(twin.input_delay_s + 0.02)
