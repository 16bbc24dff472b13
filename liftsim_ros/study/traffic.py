"""Passenger traffic for a period of the day and a one-car collective control.

Calls (:func:`generate_calls`): Poisson arrivals (seeded) at ``arrival_rate_per_h``
passengers per hour over ``duration_s``, each one an up-peak, down-peak or interfloor
journey with the probabilities ``mix`` (``up_peak``, ``down_peak``, ``interfloor``):

- up-peak: from the lobby (``lobby`` floor index) to a floor drawn in proportion to
  ``populations`` (one number per floor; the lobby's is ignored as a destination);
- down-peak: from a floor drawn in proportion to the populations to the lobby;
- interfloor: origin and destination drawn in proportion to the populations, distinct.

Named periods set the mix: ``up_peak`` (0.85/0.05/0.10), ``down_peak`` (0.05/0.85/0.10),
``interfloor`` (0.10/0.10/0.80), the usual proportions of the morning, evening and
midday peaks; ``mix`` overrides them.

Control (:class:`CollectiveControl`): full collective for one car. Hall calls are the
waiting passengers' (floor, direction); car calls the destinations on board. Moving in a
direction, the car stops at the nearest floor ahead with a car call or a hall call in its
direction; with none, at the farthest call ahead in the other direction; with nothing
ahead it reverses; with no calls it stays. At a stop passengers for the floor alight, then
those waiting to travel in the car's (new) direction board up to ``capacity`` (an empty car
takes the direction of the first passenger waiting there). Door and
dwell times: ``door_open_s`` + ``dwell_s`` + ``transfer_s`` per passenger + ``door_close_s``.
A waiting passenger abandons the call after ``patience_s`` (takes the stairs): that trip is
lost. The control is pure logic; the case (:mod:`.case`) moves the car with the drive
planner and the twin judges every trip.

Group (:class:`GroupControl`): several cars in one shaft bank, each under the one-car
collective control on the hall calls allotted to it; each new hall call goes to the car that
reaches it soonest by a floors-travelled cost (see the class). The study's case still runs one
car: the group is tested with a kinematic car model (``test/test_study_group.py``), not yet
with the twin.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from liftsim_ros.errors import ConfigError

PERIOD_MIX: dict[str, tuple[float, float, float]] = {
    "up_peak": (0.85, 0.05, 0.10),
    "down_peak": (0.05, 0.85, 0.10),
    "interfloor": (0.10, 0.10, 0.80),
}


@dataclass(frozen=True)
class TrafficSpec:
    """Traffic of one period (see the module docstring); times in s, rates per hour."""

    period: str = "interfloor"
    arrival_rate_per_h: float = 120.0
    populations: tuple[float, ...] = ()
    lobby: int = 0
    mix: tuple[float, float, float] | None = None
    seed: int = 0
    capacity: int = 16
    door_open_s: float = 2.0
    door_close_s: float = 3.0
    dwell_s: float = 2.0
    transfer_s: float = 1.0
    patience_s: float = 300.0

    def validated(self, n_floors: int) -> TrafficSpec:
        if self.period not in PERIOD_MIX:
            raise ConfigError("traffic.period", self.period, f"must be one of {sorted(PERIOD_MIX)}")
        for name in ("arrival_rate_per_h", "door_open_s", "door_close_s", "dwell_s", "transfer_s", "patience_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"traffic.{name}", v, "must be a finite number >= 0")
        if not isinstance(self.capacity, int) or self.capacity < 1:
            raise ConfigError("traffic.capacity", self.capacity, "must be an integer >= 1")
        if not isinstance(self.lobby, int) or not 0 <= self.lobby < n_floors:
            raise ConfigError("traffic.lobby", self.lobby, f"must be a floor index in [0, {n_floors - 1}]")
        pops = self.populations or tuple(0.0 if i == self.lobby else 1.0 for i in range(n_floors))
        if len(pops) != n_floors:
            raise ConfigError("traffic.populations", list(pops), f"needs one value per floor ({n_floors})")
        if (
            any((not math.isfinite(p)) or p < 0 for p in pops)
            or sum(p for i, p in enumerate(pops) if i != self.lobby) <= 0
        ):
            raise ConfigError("traffic.populations", list(pops), "must be >= 0 with people above the lobby")
        mix = self.mix if self.mix is not None else PERIOD_MIX[self.period]
        if len(mix) != 3 or any(x < 0 for x in mix) or not math.isclose(sum(mix), 1.0, abs_tol=1e-6):
            raise ConfigError("traffic.mix", list(mix), "must be [up_peak, down_peak, interfloor] >= 0 summing to 1")
        mix3 = (float(mix[0]), float(mix[1]), float(mix[2]))
        return TrafficSpec(
            self.period, float(self.arrival_rate_per_h), tuple(float(p) for p in pops), self.lobby,
            mix3, int(self.seed), self.capacity, self.door_open_s, self.door_close_s,
            self.dwell_s, self.transfer_s, self.patience_s,
        )  # fmt: skip

    @staticmethod
    def from_mapping(data: Mapping[str, Any], where: str = "traffic") -> TrafficSpec:
        allowed = set(TrafficSpec.__dataclass_fields__)
        for k in data:
            if k not in allowed:
                raise ConfigError(f"{where}.{k}", data[k], f"unknown key; allowed {sorted(allowed)}")
        d = dict(data)
        for k in ("populations", "mix"):
            if k in d and d[k] is not None:
                if not isinstance(d[k], (list, tuple)):
                    raise ConfigError(f"{where}.{k}", d[k], "must be a list of numbers")
                d[k] = tuple(float(x) for x in d[k])
        return TrafficSpec(**d)


@dataclass
class Passenger:
    """One call: arrival time (s), origin and destination floor indices; times filled as it travels."""

    pid: int
    t_arrive_s: float
    origin: int
    dest: int
    t_board_s: float = math.nan
    t_alight_s: float = math.nan
    t_abandon_s: float = math.nan

    @property
    def direction(self) -> int:
        return 1 if self.dest > self.origin else -1


def generate_calls(spec: TrafficSpec, n_floors: int, duration_s: float) -> list[Passenger]:
    """Seeded Poisson calls over [0, duration_s) (see the module docstring)."""
    s = spec.validated(n_floors)
    rng = np.random.default_rng(s.seed)
    rate = s.arrival_rate_per_h / 3600.0
    out: list[Passenger] = []
    if rate <= 0.0:
        return out
    pops = np.asarray(s.populations, dtype=float)
    upper = pops.copy()
    upper[s.lobby] = 0.0
    p_upper = upper / upper.sum()
    p_all = pops / pops.sum() if pops.sum() > 0 else p_upper
    mix = np.asarray(s.mix, dtype=float)
    t = 0.0
    while True:
        t += float(rng.exponential(1.0 / rate))
        if t >= duration_s:
            break
        kind = int(rng.choice(3, p=mix))
        if kind == 0:
            o, d = s.lobby, int(rng.choice(n_floors, p=p_upper))
        elif kind == 1:
            o, d = int(rng.choice(n_floors, p=p_upper)), s.lobby
        else:
            o = int(rng.choice(n_floors, p=p_all))
            w = p_all.copy()
            w[o] = 0.0
            if w.sum() <= 0:
                continue
            d = int(rng.choice(n_floors, p=w / w.sum()))
        if o == d:
            continue
        out.append(Passenger(len(out), t, o, d))
    return out


@dataclass
class StopResult:
    """What happened at a stop: passengers alighting and boarding, and the door time it takes (s)."""

    alighted: list[Passenger] = field(default_factory=list)
    boarded: list[Passenger] = field(default_factory=list)
    door_time_s: float = 0.0


class CollectiveControl:
    """Full collective control of one car (see the module docstring). Floor indices throughout."""

    def __init__(self, n_floors: int, spec: TrafficSpec):
        self.n = n_floors
        self.spec = spec
        self.waiting: list[list[Passenger]] = [[] for _ in range(n_floors)]
        self.onboard: list[Passenger] = []
        self.direction = 0  # +1 up, -1 down, 0 idle

    # -- calls ---------------------------------------------------------------
    def arrive(self, p: Passenger) -> None:
        self.waiting[p.origin].append(p)

    def abandon(self, t_s: float) -> list[Passenger]:
        """Passengers whose patience ran out at t_s leave (lost trips)."""
        gone = []
        for q in self.waiting:
            keep = []
            for p in q:
                if t_s - p.t_arrive_s >= self.spec.patience_s:
                    p.t_abandon_s = t_s
                    gone.append(p)
                else:
                    keep.append(p)
            q[:] = keep
        return gone

    def n_waiting(self) -> int:
        return sum(len(q) for q in self.waiting)

    def has_calls(self) -> bool:
        return bool(self.onboard) or self.n_waiting() > 0

    def _hall(self, floor: int, direction: int) -> bool:
        return any(p.direction == direction for p in self.waiting[floor])

    def _car(self, floor: int) -> bool:
        return any(p.dest == floor for p in self.onboard)

    def _any_ahead(self, floor: int, direction: int) -> bool:
        rng = range(floor + 1, self.n) if direction > 0 else range(floor - 1, -1, -1)
        return any(self._car(f) or self.waiting[f] for f in rng)

    def next_stop(self, floor: int) -> int | None:
        """The next floor to stop at from ``floor`` (updates the direction), None with no calls."""
        if not self.has_calls():
            self.direction = 0
            return None
        dirs = [self.direction] if self.direction else []
        if not dirs:
            # idle: head for the nearest call
            cands = [f for f in range(self.n) if (self.waiting[f] or self._car(f)) and f != floor]
            if not cands:
                return None
            target = min(cands, key=lambda f: (abs(f - floor), f))
            self.direction = 1 if target > floor else -1
            dirs = [self.direction]
        for d in (dirs[0], -dirs[0]):
            rng = list(range(floor + 1, self.n)) if d > 0 else list(range(floor - 1, -1, -1))
            for f in rng:
                if self._car(f) or self._hall(f, d):
                    self.direction = d
                    return f
            far = [f for f in rng if self.waiting[f]]
            if far:
                self.direction = d
                return far[-1]
        self.direction = 0
        return None

    def serve_stop(self, floor: int, t_s: float) -> StopResult:
        """Alight, choose the direction, board (capacity) at ``floor`` when the doors open at t_s."""
        res = StopResult()
        stay = []
        for p in self.onboard:
            if p.dest == floor:
                p.t_alight_s = t_s
                res.alighted.append(p)
            else:
                stay.append(p)
        self.onboard = stay
        # direction leaving this floor: keep it while calls lie ahead, else reverse, else any waiting
        if self.direction == 0 or not (self._any_ahead(floor, self.direction) or self._hall(floor, self.direction)):
            if self.direction != 0 and (self._any_ahead(floor, -self.direction) or self._hall(floor, -self.direction)):
                self.direction = -self.direction
            elif self.direction == 0 and self.waiting[floor]:
                self.direction = self.waiting[floor][0].direction
            elif not self.onboard and not self.waiting[floor]:
                self.direction = 0
        q = self.waiting[floor]
        if not self.onboard and q and not any(p.direction == self.direction for p in q):
            self.direction = q[0].direction  # an empty car answers the call it stopped for
        board = [p for p in q if p.direction == self.direction][: max(0, self.spec.capacity - len(self.onboard))]
        for p in board:
            p.t_board_s = t_s
            q.remove(p)
            self.onboard.append(p)
        res.boarded = board
        s = self.spec
        res.door_time_s = s.door_open_s + s.dwell_s + s.transfer_s * (len(res.alighted) + len(board)) + s.door_close_s
        return res

    def calls_at(self, floor: int) -> bool:
        """Someone to pick up or drop at ``floor``."""
        return self._car(floor) or bool(self.waiting[floor])


class GroupControl:
    """Collective control of a group of cars in one shaft bank (floor indices throughout).

    Each car runs the one-car :class:`CollectiveControl` on the calls allotted to it; the group
    allots every new hall call (floor, direction) once, when it is made, to the car with the
    smallest cost: the floors the car travels before it can stop there in that direction (an
    idle car: the distance; a car sweeping towards the call in its direction: the distance; else
    the distance on to the end of its sweep, the farthest stop it has in its direction, and back)
    plus ``stop_penalty_floors`` for every stop the car has to make first (car and hall calls on
    that way). A passenger whose call (floor, direction) is already allotted joins that car.
    Ties go to the lower car index. Allotments are not revised later (a simple group control,
    not a destination-control optimiser). ``positions`` are the cars' current floor indices (the
    floor a moving car is at or heading to), passed in at each allotment.
    """

    def __init__(self, n_floors: int, spec: TrafficSpec, n_cars: int = 2, stop_penalty_floors: float = 1.0):
        if isinstance(n_cars, bool) or not isinstance(n_cars, int) or n_cars < 1:
            raise ConfigError("traffic.cars", n_cars, "must be an integer >= 1")
        if not (math.isfinite(stop_penalty_floors) and stop_penalty_floors >= 0):
            raise ConfigError("traffic.stop_penalty_floors", stop_penalty_floors, "must be a finite number >= 0")
        self.n = n_floors
        self.spec = spec
        self.cars = [CollectiveControl(n_floors, spec) for _ in range(n_cars)]
        self.stop_penalty_floors = float(stop_penalty_floors)
        self.allotted: list[int] = []  # car index of every passenger, by arrival order

    def _stops_before(self, car: CollectiveControl, pos: int, floor: int, direction: int) -> int:
        """Stops the car makes on its way from ``pos`` to ``floor`` (floors strictly between, any call)."""
        lo, hi = sorted((pos, floor))
        return sum(1 for f in range(lo + 1, hi) if car._car(f) or car.waiting[f])

    def cost(self, k: int, pos: int, floor: int, direction: int) -> float:
        """Cost (floors) of car ``k`` at floor ``pos`` answering a call at ``floor`` going ``direction``."""
        car = self.cars[k]
        d = car.direction
        if d == 0 or not car.has_calls():
            return float(abs(floor - pos))
        ahead = (floor - pos) * d > 0 or (floor == pos and direction == d)
        if ahead and direction == d:
            return abs(floor - pos) + self.stop_penalty_floors * self._stops_before(car, pos, floor, direction)
        # on to the end of this sweep, then back to the call
        stops = [f for f in range(self.n) if (car._car(f) or car.waiting[f]) and (f - pos) * d > 0]
        end = max(stops, key=lambda f: abs(f - pos)) if stops else pos
        n_stops = len(stops) + self._stops_before(car, end, floor, -d)
        return abs(end - pos) + abs(end - floor) + self.stop_penalty_floors * n_stops

    def arrive(self, p: Passenger, positions: Sequence[int]) -> int:
        """Allot ``p``'s call (see the class docstring); returns the car index."""
        if len(positions) != len(self.cars):
            raise ConfigError("positions", list(positions), f"needs one floor index per car ({len(self.cars)})")
        for k, car in enumerate(self.cars):  # the call is already allotted: the same car answers it
            if any(q.direction == p.direction for q in car.waiting[p.origin]):
                car.arrive(p)
                self.allotted.append(k)
                return k
        k = min(range(len(self.cars)), key=lambda i: (self.cost(i, int(positions[i]), p.origin, p.direction), i))
        self.cars[k].arrive(p)
        self.allotted.append(k)
        return k

    def abandon(self, t_s: float) -> list[Passenger]:
        return [p for car in self.cars for p in car.abandon(t_s)]

    def n_waiting(self) -> int:
        return sum(car.n_waiting() for car in self.cars)

    def has_calls(self) -> bool:
        return any(car.has_calls() for car in self.cars)


def floor_index(floors_m: Sequence[float], height_m: float, tol_m: float = 0.05) -> int | None:
    for i, f in enumerate(floors_m):
        if abs(f - height_m) <= tol_m:
            return i
    return None


__all__ = [
    "PERIOD_MIX",
    "CollectiveControl",
    "GroupControl",
    "Passenger",
    "StopResult",
    "TrafficSpec",
    "floor_index",
    "generate_calls",
]
