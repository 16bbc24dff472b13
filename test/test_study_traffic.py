"""Traffic: seeded Poisson calls of a period, the one-car full collective control."""

from __future__ import annotations

import math

import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.study.traffic import CollectiveControl, Passenger, TrafficSpec, generate_calls


def test_calls_rate_mix_and_seed():
    spec = TrafficSpec(period="up_peak", arrival_rate_per_h=360.0, seed=4, mix=(1.0, 0.0, 0.0))
    calls = generate_calls(spec, 10, 36000.0)  # expected 3600 calls
    assert abs(len(calls) - 3600) < 4 * math.sqrt(3600)
    assert all(c.origin == 0 and c.dest > 0 for c in calls)
    again = generate_calls(spec, 10, 36000.0)
    assert [(c.t_arrive_s, c.origin, c.dest) for c in calls] == [(c.t_arrive_s, c.origin, c.dest) for c in again]
    down = generate_calls(TrafficSpec(period="down_peak", arrival_rate_per_h=360.0, mix=(0, 1.0, 0)), 10, 3600.0)
    assert all(c.dest == 0 and c.origin > 0 for c in down)


def test_populations_weight_the_destinations():
    pops = (0.0, 1.0, 0.0, 3.0)
    calls = generate_calls(TrafficSpec(arrival_rate_per_h=3600.0, populations=pops, mix=(1, 0, 0)), 4, 3600.0)
    n1 = sum(c.dest == 1 for c in calls)
    n3 = sum(c.dest == 3 for c in calls)
    assert sum(c.dest == 2 for c in calls) == 0
    assert n3 / len(calls) == pytest.approx(0.75, abs=0.05)
    assert n1 + n3 == len(calls)


def test_traffic_spec_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"traffic\.period"):
        TrafficSpec(period="lunch").validated(5)
    with pytest.raises(ConfigError, match=r"traffic\.populations"):
        TrafficSpec(populations=(1.0, 2.0)).validated(5)
    with pytest.raises(ConfigError, match=r"traffic\.mix"):
        TrafficSpec(mix=(0.5, 0.5, 0.5)).validated(5)
    with pytest.raises(ConfigError, match=r"traffic\.colour"):
        TrafficSpec.from_mapping({"colour": "red"})


def test_collective_serves_in_direction_then_reverses():
    c = CollectiveControl(8, TrafficSpec(capacity=10).validated(8))
    a, b, d = Passenger(0, 0.0, 0, 5), Passenger(1, 0.0, 3, 1), Passenger(2, 0.0, 2, 6)
    for p in (a, b, d):
        c.arrive(p)
    res = c.serve_stop(0, 1.0)  # the car at the lobby: A boards, going up
    assert res.boarded == [a] and c.direction == 1
    assert res.door_time_s == pytest.approx(2.0 + 2.0 + 1.0 + 3.0)
    stops = []
    floor = 0
    for _ in range(6):
        nxt = c.next_stop(floor)
        if nxt is None:
            break
        stops.append(nxt)
        c.serve_stop(nxt, 2.0)
        floor = nxt
    # up: pick up D at 2 (up call), drop A at 5, D at 6; then down: B at 3, drop at 1
    assert stops == [2, 5, 6, 3, 1]
    assert all(math.isfinite(p.t_alight_s) for p in (a, b, d))
    assert c.direction == 0 or not c.has_calls()


def test_capacity_and_patience():
    c = CollectiveControl(4, TrafficSpec(capacity=1, patience_s=60.0).validated(4))
    p1, p2 = Passenger(0, 0.0, 0, 2), Passenger(1, 5.0, 0, 3)
    c.arrive(p1)
    c.arrive(p2)
    assert c.serve_stop(0, 10.0).boarded == [p1]
    assert c.abandon(64.9) == []
    assert c.abandon(65.0) == [p2] and p2.t_abandon_s == 65.0


def test_an_empty_car_takes_the_waiting_passengers_direction():
    c = CollectiveControl(6, TrafficSpec().validated(6))
    up, down = Passenger(0, 0.0, 4, 5), Passenger(1, 0.0, 2, 0)
    c.arrive(up)
    c.arrive(down)
    c.direction = 1  # heading up with a call above, stopped for the down call at floor 2
    assert c.serve_stop(2, 1.0).boarded == [down] and c.direction == -1
