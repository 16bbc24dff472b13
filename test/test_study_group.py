"""Group collective control (study/traffic.GroupControl): the allotment rule, and two cars against one
on the same calls with a kinematic car (constant speed between floors, the traffic's door times)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.study.traffic import CollectiveControl, GroupControl, Passenger, TrafficSpec, generate_calls

N = 13
SPEC = TrafficSpec(period="interfloor", arrival_rate_per_h=240.0, seed=5).validated(N)


def p(pid: int, origin: int, dest: int, t: float = 0.0) -> Passenger:
    return Passenger(pid, t, origin, dest)


def test_an_idle_group_sends_the_nearest_car() -> None:
    g = GroupControl(N, SPEC, 2)
    assert g.arrive(p(0, 9, 2), [0, 10]) == 1
    assert g.arrive(p(1, 1, 5), [0, 10]) == 0
    assert g.arrive(p(2, 9, 0), [0, 10]) == 1  # the same hall call (9, down): the same car
    assert g.arrive(p(3, 9, 12), [0, 10]) == 1  # (9, up) is a new call; car 1 at 10 is still nearest (1 floor)
    assert g.allotted == [1, 0, 1, 1]
    assert g.n_waiting() == 4 and g.has_calls()


def test_a_car_sweeping_away_costs_its_sweep_and_back() -> None:
    g = GroupControl(N, SPEC, 2)
    car0 = g.cars[0]
    car0.onboard.append(p(0, 0, 12))  # car 0 at floor 4 going up to 12
    car0.direction = 1
    # a down call at 2: car 0 goes on to 12 and back (8 + 10 floors, 1 stop), car 1 idle at 9 (7 floors)
    assert g.cost(0, 4, 2, -1) == pytest.approx(8 + 10 + 1)
    assert g.arrive(p(1, 2, 0), [4, 9]) == 1
    # an up call at 8, ahead of car 0 in its direction: 4 floors, no stop between; car 1 at 12 idle: 4 floors
    assert g.cost(0, 4, 8, 1) == pytest.approx(4)
    assert g.arrive(p(2, 8, 11), [4, 12]) == 0  # a tie goes to the lower index


def test_bad_group_settings_name_the_field() -> None:
    with pytest.raises(ConfigError, match=r"traffic\.cars"):
        GroupControl(N, SPEC, 0)
    with pytest.raises(ConfigError, match="stop_penalty_floors"):
        GroupControl(N, SPEC, 2, stop_penalty_floors=-1.0)
    with pytest.raises(ConfigError, match="positions"):
        GroupControl(N, SPEC, 2).arrive(p(0, 1, 2), [0])


def wants_here(car: CollectiveControl, floor: int) -> bool:
    """The case's rule (study/case.CaseSim._wants_here): someone on board for this floor, or waiting
    here to go the car's way (or the car is empty or free)."""
    onboard, waiting, direction = car.onboard, car.waiting[floor], car.direction
    if any(q.dest == floor for q in onboard):
        return True
    return bool(waiting) and (direction == 0 or not onboard or any(q.direction == direction for q in waiting))


def run_kinematic(n_cars: int, calls: list[Passenger], duration_s: float, floor_s: float = 5.0,
                  dt_s: float = 0.5) -> tuple[list[Passenger], GroupControl]:  # fmt: skip
    """Cars moving one floor per ``floor_s`` between stops, the traffic's door times at stops."""
    g = GroupControl(N, SPEC, n_cars)
    pos = [SPEC.lobby] * n_cars
    state = ["idle"] * n_cars
    busy_until = [0.0] * n_cars
    target: list[int | None] = [None] * n_cars
    nxt = 0
    t = 0.0
    while t < duration_s:
        t += dt_s
        while nxt < len(calls) and calls[nxt].t_arrive_s <= t:
            g.arrive(calls[nxt], pos)
            nxt += 1
        g.abandon(t)
        for k, car in enumerate(g.cars):
            if t < busy_until[k]:
                continue
            arrived = state[k] == "moving"
            if arrived:
                pos[k] = target[k]  # type: ignore[assignment]
                state[k] = "idle"
            if (arrived and car.calls_at(pos[k])) or wants_here(car, pos[k]):
                res = car.serve_stop(pos[k], t)
                busy_until[k] = t + res.door_time_s
                continue
            f = car.next_stop(pos[k])
            if f is not None:
                target[k], state[k] = f, "moving"
                busy_until[k] = t + floor_s * abs(f - pos[k])
    return calls[:nxt], g


def test_two_cars_wait_less_than_one_on_the_same_calls() -> None:
    duration = 1800.0
    calls1 = generate_calls(SPEC, N, duration)
    calls2 = generate_calls(SPEC, N, duration)  # the same seeded calls, fresh objects
    assert [(c.t_arrive_s, c.origin, c.dest) for c in calls1] == [(c.t_arrive_s, c.origin, c.dest) for c in calls2]
    one, _ = run_kinematic(1, calls1, duration)
    two, group = run_kinematic(2, calls2, duration)

    def served(ps: list[Passenger]) -> int:
        return sum(1 for q in ps if math.isfinite(q.t_alight_s))

    def mean_wait(ps: list[Passenger]) -> float:
        # call to boarding; who never boarded counts with the time waited (as the study's metric)
        return float(np.mean([(q.t_board_s if math.isfinite(q.t_board_s) else
                               (q.t_abandon_s if math.isfinite(q.t_abandon_s) else duration)) - q.t_arrive_s
                              for q in ps]))  # fmt: skip

    assert len(one) == len(two) > 50
    assert served(two) >= served(one)
    assert mean_wait(two) < mean_wait(one), (mean_wait(one), mean_wait(two))
    assert set(group.allotted) == {0, 1}  # both cars answered calls
    print(f"1 car: served {served(one)}/{len(one)}, mean wait {mean_wait(one):.1f} s; "
          f"2 cars: served {served(two)}/{len(two)}, mean wait {mean_wait(two):.1f} s")
