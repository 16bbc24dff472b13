"""One study case: a storm, a traffic period and a policy, simulated with the twin.

Every ``dt_s`` (0.1 s, the forecast's output step) the loop

1. releases the passengers who arrived, lets those out of patience go;
2. feeds the storm's machine-room displacement to the live
   :class:`~liftsim_ros.monitors.sway_estimate.SwayEstimator` (estimate every
   ``decision_period_s``, as ``building_sway`` publishes it);
3. runs the car: doors and dwell at stops, trips to the collective control's next stop,
   each planned by the drive planner (:meth:`SCurveTrip.plan
   <liftsim_ros.physics.kinematics.SCurveTrip.plan>`) at the policy's speed limit after the
   policy approved it, replanned (:meth:`~liftsim_ros.physics.kinematics.SCurveTrip.replan`)
   when the limit changes mid-trip; the policy's :class:`~.policies.Command` once per
   ``decision_period_s`` (``parked``: the car delivers the passengers on board, then goes to
   the parking floor and is out of service);
4. advances the twin (:class:`~liftsim_ros.physics.twin_core.TwinCore`, the modal stepper)
   with the car's profile and the storm, and judges the ropes with the live
   :class:`~liftsim_ros.monitors.impact.ImpactMonitor` (margins, contacts) and
   :class:`~liftsim_ros.monitors.resonance.ResonanceMonitor` (levels for the policies).

One model for the whole case: the travelling (guides-off) lateral model, also while the car
stands at a floor (the car follows its rails; the twin node switches to the guides-on model
when parked, which needs a new state vector — a case here is one continuous integration).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.impact import ImpactMonitor, SectionEnvelope
from liftsim_ros.monitors.resonance import ResonanceMonitor, RopeFrequencies, SwayEstimate
from liftsim_ros.monitors.sway_estimate import SwayEstimator
from liftsim_ros.monitors.sway_operation import RiskSummary
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary
from liftsim_ros.physics.twin_core import TwinCore
from liftsim_ros.study.policies import Command, Observation, Policy, PolicyContext, smallest_margin_m
from liftsim_ros.study.traffic import CollectiveControl, Passenger, TrafficSpec, generate_calls

MODE_CODE = {"normal": 0, "reduced": 1, "parked": 2, "held": 3}


@dataclass(frozen=True)
class CaseOptions:
    """Duration (s), loop step (s), decision period (s), twin sample points, estimator window (s),
    time-line period (s)."""

    duration_s: float = 1800.0
    dt_s: float = 0.1
    decision_period_s: float = 1.0
    n_points: int = 11
    estimate_window_s: float = 60.0
    timeline_period_s: float = 1.0
    start_floor: int | None = None

    def __post_init__(self) -> None:
        for n in ("duration_s", "dt_s", "decision_period_s", "estimate_window_s", "timeline_period_s"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"case.{n}", v, "must be a finite number > 0")
        if self.n_points < 2:
            raise ConfigError("case.n_points", self.n_points, "must be >= 2")


@dataclass
class CaseResult:
    """Everything a case produced: passengers, monitor figures, the 1 Hz time line, costs."""

    passengers: list[Passenger]
    duration_s: float
    out_of_service_s: float
    contacts: int
    min_margin_m: float
    max_amplitude_m: float
    max_amplitude_where: str
    car_trips: int
    wall_s: float
    timeline: dict[str, np.ndarray]
    policy_stats: dict[str, float] = field(default_factory=dict)
    mode_s: dict[str, float] = field(default_factory=dict)


class CaseSim:
    """A case you can run to the end (:meth:`run`) or step (:meth:`step_to`, used by the gym API).

    ``calls``: the passengers (default: :func:`~.traffic.generate_calls` from ``traffic``).
    """

    def __init__(
        self,
        case: LiftCase,
        storm: Any,
        traffic: TrafficSpec,
        policy: Policy,
        opts: CaseOptions | None = None,
        calls: list[Passenger] | None = None,
    ):
        self.case, self.storm, self.policy = case, storm, policy
        self.opts = opts or CaseOptions()
        self.floors = tuple(float(f) for f in case.installation.floors_m)
        n = len(self.floors)
        self.traffic = traffic.validated(n)
        self.ctx = PolicyContext.of(case, self.opts.n_points)
        policy.reset(self.ctx)
        self.calls = (
            sorted(calls, key=lambda p: p.t_arrive_s)
            if calls is not None
            else generate_calls(self.traffic, n, self.opts.duration_s)
        )
        self._next_call = 0
        self.ctrl = CollectiveControl(n, self.traffic)
        start = self.traffic.lobby if self.opts.start_floor is None else self.opts.start_floor
        self.floor = start  # index of the floor the car is at (or heading to while moving)
        self.pos_m = self.floors[start]
        self.core = TwinCore(case, storm, Stationary(self.pos_m, 0.0), 0.0, None, self.opts.n_points, moving=True)
        self.impact = ImpactMonitor(self.ctx.clearances)
        self.resonance = ResonanceMonitor()
        self.estimator = SwayEstimator(window_s=self.opts.estimate_window_s)
        self.t_s = 0.0
        self._k = 0
        self.state = "idle"  # idle | moving | doors
        self.trip: SCurveTrip | None = None
        self.trip_service = True  # a trip to a service stop (else a move to a parking floor)
        self.trip_speed = self.ctx.limits.v_max_m_s
        self.doors_until = 0.0
        self.cmd = Command("normal", self.ctx.limits.v_max_m_s)
        self.held = False
        self.est = SwayEstimate.off()
        self.est_rms = (0.0, 0.0)
        self.risk = RiskSummary.clear()
        self.margin_now = math.inf
        self.min_margin = math.inf
        self.max_amp = 0.0
        self.max_amp_where = ""
        self.car_trips = 0
        self.out_of_service_s = 0.0
        self.mode_s = dict.fromkeys(MODE_CODE, 0.0)
        self._tl: dict[str, list[float]] = {k: [] for k in (
            "t_s", "sway_in_plane_m", "sway_out_of_plane_m", "sway_level_m", "car_m", "mode",
            "margin_m", "amplitude_m", "waiting", "onboard",
        )}  # fmt: skip
        self._tl_every = max(1, round(self.opts.timeline_period_s / self.opts.dt_s))
        self._dec_every = max(1, round(self.opts.decision_period_s / self.opts.dt_s))
        self._wall0 = time.perf_counter()
        self._step_amp = 0.0
        self.delivered_total = 0
        self.decide()

    # -- observation -----------------------------------------------------------------------
    def observation(self) -> Observation:
        st = self.core.stepper
        vel = self.trip.sample(self.t_s)[1] if self.trip is not None and self.state == "moving" else 0.0
        return Observation(
            self.t_s, self.pos_m, vel, self.state != "moving", self.est.freq_hz, self.est.amplitude_m,
            self.est_rms, self.est.valid, self.risk, self.margin_now, self.ctrl.n_waiting(), len(self.ctrl.onboard),
            st.q.copy(), st.v.copy(),
        )  # fmt: skip

    def decide(self) -> None:
        self.cmd = self.policy.update(self.observation())

    # -- the car ---------------------------------------------------------------------------
    def _limits(self, v: float) -> DriveLimits:
        lim = self.ctx.limits
        return DriveLimits(min(v, lim.v_max_m_s), lim.a_max_m_s2, lim.j_max_m_s3)

    def _start_trip(self, target: int, speed: float, service: bool) -> None:
        trip = SCurveTrip.plan(self.pos_m, self.floors[target], self._limits(speed), self.t_s)
        self.trip, self.trip_service, self.trip_speed = trip, service, speed
        self.core.set_profile(trip)
        self.state = "moving"
        self.floor = target
        self.car_trips += 1

    def _car(self) -> None:
        t = self.t_s
        if self.state == "moving":
            assert self.trip is not None
            want = min(self.cmd.speed_limit_m_s, self.trip_speed) if self.cmd.mode != "normal" else self.trip_speed
            if want < self.trip_speed - 1e-9 and t < self.trip.t_end_s:
                self.trip = self.trip.replan(t, self.floors[self.floor], self._limits(want))
                self.trip_speed = want
                self.core.set_profile(self.trip)
            self.pos_m = self.trip.sample(t)[0]
            if t >= self.trip.t_end_s - 1e-9:
                self.pos_m = self.floors[self.floor]
                self.core.set_profile(Stationary(self.pos_m, t))
                self.trip = None
                self.state = "idle"
                if self.trip_service and self.ctrl.calls_at(self.floor):
                    self._stop(board=self.cmd.mode != "parked")
            return
        if self.state == "doors":
            if t >= self.doors_until:
                self.state = "idle"
            else:
                return
        self.held = False
        parked = self.cmd.mode == "parked"
        if parked:
            if self.ctrl.onboard:  # deliver the passengers on board first
                dest = min((p.dest for p in self.ctrl.onboard), key=lambda f: abs(f - self.floor))
                self._go(dest, service=True)
            elif self.cmd.park_floor_m is not None and abs(self.cmd.park_floor_m - self.pos_m) > 0.05:
                self._go(self._index(self.cmd.park_floor_m), service=False)
            return
        if self.ctrl.calls_at(self.floor) and self._wants_here():
            self._stop(board=True)
            return
        nxt = self.ctrl.next_stop(self.floor)
        if nxt is not None:
            self._go(nxt, service=True)
        held_or_free = nxt is None or (self.held and self.state == "idle")
        park = self.cmd.park_floor_m
        if held_or_free and park is not None and abs(park - self.pos_m) > 0.05:
            # no call to serve, or the policy holds the trip: go to the floor it chose
            self._go(self._index(park), service=False)

    def _wants_here(self) -> bool:
        """Someone on board for this floor, or waiting here to go the car's way (or the car is free)."""
        c = self.ctrl
        if any(p.dest == self.floor for p in c.onboard):
            return True
        here = c.waiting[self.floor]
        if not here:
            return False
        return c.direction == 0 or not c.onboard or any(p.direction == c.direction for p in here)

    def _index(self, height_m: float) -> int:
        return min(range(len(self.floors)), key=lambda i: abs(self.floors[i] - height_m))

    def _go(self, target: int, service: bool) -> None:
        if target == self.floor:
            if service:
                self._stop(board=self.cmd.mode != "parked")
            return
        v = self.cmd.speed_limit_m_s
        if not service:  # a move the policy itself ordered (its parking floor): no second approval
            self._start_trip(target, v, service)
            return
        ok = self.policy.approve_trip(self.observation(), self.pos_m, self.floors[target], v)
        if ok is None:
            self.held = True
            return
        self._start_trip(target, ok, service)

    def _stop(self, board: bool) -> None:
        if board:
            res = self.ctrl.serve_stop(self.floor, self.t_s)
        else:  # out of service: only let people out
            out = [p for p in self.ctrl.onboard if p.dest == self.floor]
            for p in out:
                p.t_alight_s = self.t_s
                self.ctrl.onboard.remove(p)
            s = self.traffic
            from liftsim_ros.study.traffic import StopResult

            res = StopResult(out, [], s.door_open_s + s.dwell_s + s.transfer_s * len(out) + s.door_close_s)
        self.delivered_total += len(res.alighted)
        self.state = "doors"
        self.doors_until = self.t_s + res.door_time_s

    # -- the loop --------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.t_s >= self.opts.duration_s - 1e-9

    def step(self) -> None:
        """One loop step of ``dt_s`` (see the module docstring)."""
        o = self.opts
        self._k += 1
        t = self._k * o.dt_s
        self.t_s = t
        while self._next_call < len(self.calls) and self.calls[self._next_call].t_arrive_s <= t:
            self.ctrl.arrive(self.calls[self._next_call])
            self._next_call += 1
        s = self.storm.sample(t)
        self.estimator.update(round(t * 1e9), float(s[0, 0]), float(s[1, 0]))
        if self._k % self._dec_every == 0:
            self.ctrl.abandon(t)
            e = self.estimator.estimate()
            self.est = SwayEstimate((e.x.freq_hz, e.y.freq_hz), (e.x.amplitude_m, e.y.amplitude_m), e.valid)
            self.est_rms = (e.x.rms_m, e.y.rms_m)
            self.decide()
        self._car()
        self.core.advance_to(t)
        snap = self.core.snapshot()
        self._judge(t, snap)
        mode = "held" if self.held and self.ctrl.has_calls() else self.cmd.mode
        self.mode_s[mode] += o.dt_s
        if mode in ("parked", "held"):
            self.out_of_service_s += o.dt_s
        if self._k % self._tl_every == 0:
            tl = self._tl
            tl["t_s"].append(t)
            tl["sway_in_plane_m"].append(float(s[0, 0]))
            tl["sway_out_of_plane_m"].append(float(s[1, 0]))
            tl["sway_level_m"].append(
                math.sqrt(2.0) * max(self.est_rms) if all(map(math.isfinite, self.est_rms)) else 0.0
            )
            tl["car_m"].append(self.pos_m)
            tl["mode"].append(MODE_CODE[mode])
            tl["margin_m"].append(self.margin_now)
            tl["amplitude_m"].append(self._step_amp)
            tl["waiting"].append(self.ctrl.n_waiting())
            tl["onboard"].append(len(self.ctrl.onboard))
            self._step_amp = 0.0

    def _judge(self, t: float, snap: Any) -> None:
        n = self.core.n_published
        env_max = self.core.envelope_m.max(axis=2)
        envelope = {
            SECTIONS[i]: SectionEnvelope(
                (float(snap.worst_m[0, i]), float(snap.worst_m[1, i])),
                (float(snap.worst_z_m[0, i]), float(snap.worst_z_m[1, i])),
                (float(env_max[0, i]), float(env_max[1, i])),
                float(snap.radial_m[i]),
            )
            for i in range(n)
        }
        statuses = self.impact.update(t, envelope)
        self.margin_now = smallest_margin_m(self.ctx.clearances, snap.worst_m, snap.radial_m)
        self.min_margin = min(self.min_margin, self.margin_now)
        amp = float(snap.worst_m.max())
        self._step_amp = max(self._step_amp, amp)
        if amp > self.max_amp:
            p, i = np.unravel_index(int(np.argmax(snap.worst_m)), snap.worst_m.shape)
            self.max_amp, self.max_amp_where = amp, f"{SECTIONS[i]}/{PLANES[p]} at car {snap.car[0]:.0f} m, t {t:.0f} s"
        if self._k % self._dec_every == 0:
            lat = {
                (SECTIONS[i], PLANES[p]): tuple(float(x) for x in snap.freq_hz[p, i])
                for p in range(2)
                for i in range(n)
            }
            res = self.resonance.update(t, RopeFrequencies(lat), self.est)
            imp = {st.section: st.level for st in statuses}
            mar = {st.section: st.margin_m for st in statuses}
            self.risk = RiskSummary({r.key: r.level for r in res}, imp, mar)

    def step_to(self, t_s: float) -> None:
        while not self.done and self.t_s < t_s - 1e-9:
            self.step()

    def run(self, progress: Callable[[float], None] | None = None) -> CaseResult:
        every = max(1, round(10.0 / self.opts.dt_s))
        while not self.done:
            self.step()
            if progress is not None and self._k % every == 0:
                progress(self.t_s)
        return self.result()

    def result(self) -> CaseResult:
        return CaseResult(
            self.calls[: self._next_call], self.t_s, self.out_of_service_s, self.impact.total_contacts,
            self.min_margin, self.max_amp, self.max_amp_where, self.car_trips, time.perf_counter() - self._wall0,
            {k: np.asarray(v, dtype=float) for k, v in self._tl.items()}, self.policy.stats(), dict(self.mode_s),
        )  # fmt: skip


__all__ = ["MODE_CODE", "CaseOptions", "CaseResult", "CaseSim"]
