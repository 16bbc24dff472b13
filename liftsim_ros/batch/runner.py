"""Run the twin faster than real time and emit exactly the messages the live graph publishes.

The live graph is ``building_sway`` (sway at 50 Hz, estimate at 1 Hz), ``drive_profile``
(``/drive/state`` at 100 Hz, ``/drive/plan`` latched on each plan) and ``twin`` (modal
state and car IMU at 100 Hz; envelope, frequencies and markers at 10 Hz; the forecast on
each plan), each with a 1 Hz ``/diagnostics`` status, on a ``/clock`` at 100 Hz. Here the
same components run in one loop on integer-nanosecond sim time and every message is built
by :mod:`liftsim_ros.io.messages`, the layer the nodes use, and handed to an ``emit``
callback ``emit(topic, t_ns, msg)`` (the bag writer, a test probe).

- :class:`BatchTwin` is the twin on sim time: a :class:`TwinCore` advanced to each tick
  whose messages come from :class:`~liftsim_ros.outputs.twin.TwinOutputs`, the component
  the twin node publishes from, and the forecast request of the node
  (:func:`~liftsim_ros.outputs.twin.forecast_job`) run inline on every plan.
- :class:`~liftsim_ros.batch.bus.MonitorBus` hands the messages to the resonance, impact and
  ride-quality stations (:mod:`liftsim_ros.outputs.monitors`, what the monitor nodes run) on
  sim time, so the bag holds ``/twin/risk/*``, ``/twin/ride_quality`` and their ``/diagnostics``.
- :func:`simulate` synthesises the inputs from the case (harmonic / stochastic / no sway;
  trip, round trip or parked car) as the input nodes would.
- :func:`resimulate` drives a twin built from another case with a bag's recorded inputs:
  :class:`~liftsim_ros.physics.sway.SampledSway` from the recorded sway samples,
  :class:`~liftsim_ros.physics.twin_core.PlanProfile` from each recorded plan (switched at
  the plan's log time), and hands every recorded input message to ``copy`` unchanged.

Differences from the live graph, on purpose: no input delay (the sway is known at every
instant), the forecast is computed at once instead of in a worker thread (so it is
published at the tick the plan arrives), and the lateral model (guides on/off) follows the
plan: a plan that moves the car gets the travelling (guides-off) model.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from liftsim_ros.batch.bus import MonitorBus, MonitorOptions
from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.errors import ConfigError, SimulationError
from liftsim_ros.io import messages as m
from liftsim_ros.levels import ERROR, LEVEL_NAMES, WARN
from liftsim_ros.monitors.ride_quality_live import TripResult
from liftsim_ros.monitors.sway_estimate import SwayEstimator
from liftsim_ros.outputs.twin import (
    TwinHealth,
    TwinOutputs,
    TwinOutputSettings,
    advance_and_tick,
    forecast_job,
    plan_profile,
    run_forecast,
)
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.drive_planner import DrivePlanner
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence
from liftsim_ros.physics.ride_quality import format_table
from liftsim_ros.physics.sway import HarmonicSway, SampledSway, StochasticSway, SwaySource
from liftsim_ros.physics.twin_core import ForecastResult, PlanProfile, Profile, TwinCore, plan_crossings

#: emit(topic, t_ns, rclpy message)
Emit = Callable[[str, int, Any], None]
Crossing = tuple[float, float, str, str, int, str]
Plan = SCurveTrip | TripSequence | Stationary


@dataclass(frozen=True)
class BatchOptions:
    """Rates (Hz), integrator and output settings of a batch run (the live nodes' defaults).

    ``duration_s`` None: the case's ``scenario.duration_s``, else the plan's end plus
    ``settle_s`` (``stationary_s`` for a parked car). ``moving_model`` None: from the plan.
    """

    duration_s: float | None = None
    rate_hz: float = 100.0
    sway_rate_hz: float = 50.0
    slow_rate_hz: float = 10.0
    estimate_rate_hz: float = 1.0
    diagnostics_rate_hz: float = 1.0
    dt_s: float = 0.02
    n_points: int = 21
    marker_magnify: float = 10.0
    forecast: bool = True
    start_delay_s: float = 1.0
    settle_s: float = 10.0
    stationary_s: float = 60.0
    stochastic_record_s: float = 600.0
    moving_model: bool | None = None
    vibration_rate_hz: float = 256.0
    monitors: MonitorOptions = field(default_factory=MonitorOptions)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.vibration_rate_hz) and self.vibration_rate_hz >= 0):
            raise ConfigError("vibration_rate_hz", self.vibration_rate_hz, "must be a finite rate >= 0 Hz")
        for name in ("rate_hz", "sway_rate_hz", "slow_rate_hz", "estimate_rate_hz", "diagnostics_rate_hz", "dt_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(name, v, "must be a finite number > 0")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ConfigError("duration_s", self.duration_s, "must be a finite number of seconds > 0")
        if self.n_points < 2:
            raise ConfigError("n_points", self.n_points, "must be >= 2")

    def period_ns(self, rate_hz: float) -> int:
        return max(1, round(m.NS_PER_S / rate_hz))


# ---------------------------------------------------------------------------
# summary
# ---------------------------------------------------------------------------


@dataclass
class RunStats:
    """Running worst values, per plane and section (arrays ``(2, 4)``)."""

    worst_m: np.ndarray = field(default_factory=lambda: np.zeros((2, 4)))
    worst_t_s: np.ndarray = field(default_factory=lambda: np.full((2, 4), math.nan))
    worst_z_m: np.ndarray = field(default_factory=lambda: np.full((2, 4), math.nan))
    worst_car_m: np.ndarray = field(default_factory=lambda: np.full((2, 4), math.nan))
    radial_m: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def update(
        self, t_s: float, car_m: float, worst_m: np.ndarray, worst_z_m: np.ndarray, radial_m: np.ndarray
    ) -> None:
        better = worst_m > self.worst_m
        if np.any(better):
            self.worst_m = np.where(better, worst_m, self.worst_m)
            self.worst_t_s = np.where(better, t_s, self.worst_t_s)
            self.worst_z_m = np.where(better, worst_z_m, self.worst_z_m)
            self.worst_car_m = np.where(better, car_m, self.worst_car_m)
        np.maximum(self.radial_m, radial_m, out=self.radial_m)


@dataclass
class BatchSummary:
    """What a batch run prints at the end."""

    label: str
    t_start_s: float
    t_end_s: float
    wall_s: float
    stats: RunStats
    envelope_max_m: np.ndarray  # (2, 4)
    crossings: list[Crossing]
    forecast: ForecastResult | None
    counts: dict[str, int]
    sway_hz: tuple[float, float]
    out: str = ""
    #: the monitors' worst level per /diagnostics status name over the run
    monitor_levels: dict[str, int] = field(default_factory=dict)
    #: ISO 18738-1 results of the trips the ride-quality monitor closed
    trips: list[TripResult] = field(default_factory=list)

    @property
    def rtf(self) -> float:
        return (self.t_end_s - self.t_start_s) / max(self.wall_s, 1e-9)

    @property
    def crossings_passed(self) -> list[Crossing]:
        return [c for c in self.crossings if c[0] <= self.t_end_s]

    def format(self) -> str:
        s = self.stats
        lines = [
            f"{self.label}: {self.t_end_s - self.t_start_s:.1f} s simulated in {self.wall_s:.1f} s wall "
            f"({self.rtf:.1f}x real time)",
            f"sway {self.sway_hz[0]:.3f} Hz in-plane, {self.sway_hz[1]:.3f} Hz out-of-plane",
            "",
            "worst rope displacement relative to the walls |V - xi| (m), per section and plane:",
            f"{'section':<9} {'plane':<13} {'worst m':>8} {'at z m':>7} {'at t s':>7} {'car m':>7} "
            f"{'envelope m':>10} {'forecast m':>10}",
        ]
        for i, sec in enumerate(SECTIONS):
            for p, plane in enumerate(PLANES):
                fc = f"{self.forecast.worst_m[p, i]:10.3f}" if self.forecast is not None else f"{'-':>10}"
                lines.append(
                    f"{sec:<9} {plane:<13} {s.worst_m[p, i]:8.3f} {s.worst_z_m[p, i]:7.1f} {s.worst_t_s[p, i]:7.2f} "
                    f"{s.worst_car_m[p, i]:7.1f} {self.envelope_max_m[p, i]:10.3f} {fc}"
                )
        lines.append(
            "radial (both planes) worst m: " + ", ".join(f"{sec} {s.radial_m[i]:.3f}" for i, sec in enumerate(SECTIONS))
        )
        passed = self.crossings_passed
        lines += ["", f"resonance crossings passed: {len(passed)} (of {len(self.crossings)} on the plan)"]
        for t, h, sec, plane, mode, kind in passed[:24]:
            lines.append(f"  t {t:7.2f} s  car {h:6.1f} m  {sec:<9} {plane:<13} mode {mode}  {kind}")
        if len(passed) > 24:
            lines.append(f"  ... {len(passed) - 24} more")
        bad = {n: lv for n, lv in self.monitor_levels.items() if lv in (WARN, ERROR)}
        lines += ["", f"monitors: {len(self.monitor_levels)} statuses, {len(bad)} reached WARN or ERROR"]
        for name, lv in sorted(bad.items()):
            lines.append(f"  {name:<44} {LEVEL_NAMES[lv]}")
        for k, trip in enumerate(self.trips):
            lines += ["", f"trip {k + 1}: {trip.start_m:.1f} -> {trip.end_m:.1f} m, t {trip.t_start_s:.2f} .. "
                      f"{trip.t_end_s:.2f} s, car vibration at {trip.input_rate_hz:.0f} Hz"]  # fmt: skip
            if trip.figures is not None:
                lines.append(format_table(trip.figures))
            if trip.note:
                lines.append(f"  ({trip.note})")
        lines += ["", "messages: " + ", ".join(f"{t} {n}" for t, n in sorted(self.counts.items()))]
        if self.out:
            lines.append(f"bag: {self.out}")
        return "\n".join(lines)


# ---------------------------------------------------------------------------
# the twin node, without a middleware
# ---------------------------------------------------------------------------


def _plan_moves(profile: Profile) -> bool:
    return bool(getattr(profile, "moving", None) or any(j != 0.0 for _, _, j in profile.phases))


class BatchTwin:
    """The twin on sim time: a :class:`TwinCore` ticked by the runner, its messages from the same
    :class:`~liftsim_ros.outputs.twin.TwinOutputs` the twin node uses, forecasts run inline."""

    def __init__(self, case: LiftCase, sway: SwaySource, profile: Profile, opts: BatchOptions, t0_s: float = 0.0):
        self.case, self.opts = case, opts
        moving = opts.moving_model if opts.moving_model is not None else _plan_moves(profile)
        self.moving = moving
        self.core = TwinCore(case, sway, profile, t0_s, opts.dt_s, opts.n_points, moving=moving,
                             vibration_rate_hz=opts.vibration_rate_hz)  # fmt: skip
        settings = TwinOutputSettings(opts.rate_hz, opts.slow_rate_hz, opts.marker_magnify)
        self.outputs = TwinOutputs(case, settings, health=TwinHealth(mode="batch"))
        self.health = self.outputs.health
        self.estimate: m.SwayEstimateValues | None = None
        self.stats = RunStats()
        self.last_forecast: ForecastResult | None = None
        self._pending_forecast: tuple[int, ForecastResult, str] | None = None

    @property
    def error(self) -> str:
        return self.health.error

    def on_estimate(self, est: m.SwayEstimateValues) -> None:
        self.estimate = est if est.valid else None

    def on_plan(self, knots: m.PlanKnots) -> PlanProfile:
        """A new /drive/plan: drive the core with its exact profile; forecast it (if enabled)."""
        plan = plan_profile(self.case, knots)
        self.core.set_profile(plan)
        self.health.plans += 1
        if self.opts.forecast and not self.error:
            job, src = forecast_job(self.case, plan, self.core, self.estimate, "modal", self.opts.n_points, self.moving)
            result = run_forecast(job)
            self._pending_forecast = (m.s_to_ns(float(knots.t_s[0])), result, src)
            self.last_forecast = result
        return plan

    def tick(self, t_ns: int, emit: Emit) -> None:
        """Advance the core to t_ns and emit what the twin node publishes at this tick."""
        if self.error:
            return
        outs = advance_and_tick(self.core, self.outputs, t_ns / m.NS_PER_S)
        s = self.outputs.last_snapshot
        assert s is not None
        h = float(np.clip(s.car[0], 0.0, self.case.installation.geometry.travel_m))
        self.stats.update(s.t_s, h, s.worst_m, s.worst_z_m, s.radial_m)
        for out in outs:
            emit(*out)
        if self._pending_forecast is not None:
            plan_ns, r, src = self._pending_forecast
            self._pending_forecast = None
            emit(*self.outputs.forecast(outs[0][1], plan_ns, r, src))

    def status(self, t_ns: int, sway_newest_s: float) -> Any:
        """The twin's /diagnostics status (the node's :class:`~liftsim_ros.outputs.twin.TwinHealth`)."""
        level, message, values = self.health.status(self.core, t_ns / m.NS_PER_S - sway_newest_s)
        return m.diagnostic_status("liftsim/twin", level, message, values)


# ---------------------------------------------------------------------------
# inputs from the case
# ---------------------------------------------------------------------------


def case_sway(case: LiftCase, opts: BatchOptions, duration_s: float) -> HarmonicSway | StochasticSway:
    """The building_sway node's synthetic source for the case ('none' is a zero harmonic)."""
    spec = case.scenario.sway
    if spec.kind == "stochastic":
        return StochasticSway.of_spec(spec, max(opts.stochastic_record_s, duration_s))
    return HarmonicSway(
        spec.in_plane.amplitude_m, spec.in_plane.freq_hz, spec.out_of_plane.amplitude_m, spec.out_of_plane.freq_hz
    )


def case_plan(case: LiftCase, t0_s: float) -> Plan:
    """The scenario's trip starting at t0_s (what drive_profile scripts)."""
    d, trip = case.scenario.drive, case.scenario.trip
    lim = DriveLimits(d.v_max_m_s, d.a_max_m_s2, d.j_max_m_s3)
    if trip.kind == "stationary":
        return Stationary(trip.car_height_m, t0_s)
    if trip.kind == "round_trip":
        return TripSequence.round_trip(trip.start_m, trip.target_m, lim, trip.dwell_s, t0_s)
    return SCurveTrip.plan(trip.start_m, trip.target_m, lim, t0_s)


def run_duration_s(case: LiftCase, opts: BatchOptions, plan: Profile) -> float:
    if opts.duration_s is not None:
        return opts.duration_s
    if case.scenario.duration_s is not None:
        return case.scenario.duration_s
    if not plan.phases:
        return opts.stationary_s
    return plan.t_end_s + opts.settle_s


def _events(end_ns: int, periods: Sequence[int]) -> list[int]:
    times: set[int] = set()
    for p in periods:
        times.update(range(p, end_ns + 1, p))
    return sorted(times)


def _input_status(name: str, values: dict[str, object]) -> Any:
    return m.diagnostic_status(name, m.OK, "running", values)


class _BatchDrive:
    """The drive_profile node's planning in a batch run: the case's plan, replanned (and re-sent on
    /drive/plan, forecast by the twin) on a speed limit or a target from the sway operation prototype."""

    def __init__(self, case: LiftCase, plan: Plan, twin: BatchTwin):
        d = case.scenario.drive
        self.planner = DrivePlanner.of_plan(plan, DriveLimits(d.v_max_m_s, d.a_max_m_s2, d.j_max_m_s3),
                                            case.scenario.trip.dwell_s)  # fmt: skip
        self.plan: Plan = plan
        self.twin = twin
        self.plans = 1

    def replan(self, t_ns: int, speed_limit_m_s: float | None = None, target_m: float | None = None) -> list[Any]:
        t_s = t_ns / m.NS_PER_S
        if speed_limit_m_s is not None:
            self.plan = self.planner.speed_limit(t_s, float(speed_limit_m_s))
        if target_m is not None:
            self.plan = self.planner.go(t_s, float(target_m))
        self.plans += 1
        msg = m.plan_msg(m.PlanKnots.of(self.plan))
        self.twin.on_plan(m.plan_from_msg(msg))
        return [("/drive/plan", t_ns, msg)]


def simulate(
    case: LiftCase,
    opts: BatchOptions,
    emit: Emit,
    progress: Callable[[float], None] | None = None,
    label: str = "simulate",
) -> BatchSummary:
    """Run the case from sim time 0 to the run's duration; every message goes to ``emit``."""
    wall0 = time.perf_counter()
    plan = case_plan(case, opts.start_delay_s)
    duration = run_duration_s(case, opts, plan)
    end_ns = m.s_to_ns(duration)
    sway = case_sway(case, opts, duration)
    knots = m.PlanKnots.of(plan)
    twin = BatchTwin(case, sway, PlanProfile(knots.t_s, knots.pos_m, knots.vel_m_s, knots.acc_m_s2), opts)
    bus = MonitorBus(case, emit, opts.monitors)
    emit = bus.publish
    drive = _BatchDrive(case, plan, twin)
    if opts.monitors.sway_operation:  # its speed limits and park commands replan the drive, as drive_profile does
        bus.subscribe("/drive/speed_limit", lambda t_ns, msg: drive.replan(t_ns, speed_limit_m_s=msg.data))
        bus.subscribe("/drive/command", lambda t_ns, msg: drive.replan(t_ns, target_m=msg.data))
    estimator = SwayEstimator(window_s=60.0) if isinstance(sway, StochasticSway) else None
    p_fast, p_sway = opts.period_ns(opts.rate_hz), opts.period_ns(opts.sway_rate_hz)
    p_est, p_diag = opts.period_ns(opts.estimate_rate_hz), opts.period_ns(opts.diagnostics_rate_hz)
    published_sway = 0
    newest_sway_s = -math.inf
    plan_sent = False
    try:
        for t_ns in _events(end_ns, (p_fast, p_sway, p_est, p_diag, *bus.periods_ns)):
            t = t_ns / m.NS_PER_S
            if t_ns % p_fast == 0:
                emit("/clock", t_ns, m.clock_msg(t_ns))
            if t_ns % p_sway == 0:
                s = sway.sample(t)
                emit("/building/sway/displacement", t_ns, m.sway_displacement_msg(t_ns, s[:, 0]))
                emit("/building/sway/state", t_ns, m.sway_state_msg(t_ns, s))
                published_sway += 1
                newest_sway_s = t
                if estimator is not None:
                    estimator.update(t_ns, float(s[0, 0]), float(s[1, 0]))
            if t_ns % p_est == 0:
                if isinstance(sway, HarmonicSway):
                    est_msg = m.sway_estimate_msg(t_ns, sway.dominant_freq_hz, (sway.amp_v_m, sway.amp_w_m), True)
                else:
                    assert estimator is not None
                    e = estimator.estimate()
                    est_msg = m.sway_estimate_msg(
                        t_ns, (e.x.freq_hz, e.y.freq_hz), (e.x.amplitude_m, e.y.amplitude_m), e.valid
                    )
                emit("/building/sway/estimate", t_ns, est_msg)
                twin.on_estimate(m.sway_estimate_from_msg(est_msg))
            if t_ns % p_fast == 0:
                if not plan_sent:
                    plan_msg = m.plan_msg(knots)
                    emit("/drive/plan", t_ns, plan_msg)
                    twin.on_plan(m.plan_from_msg(plan_msg))
                    plan_sent = True
                emit("/drive/state", t_ns, m.drive_state_msg(t_ns, drive.plan.sample(t)))
                twin.tick(t_ns, emit)
            if t_ns % p_diag == 0:
                emit("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [twin.status(t_ns, newest_sway_s)]))
                sway_values = {"source": case.scenario.sway.kind, "published": published_sway, "accepted": 0,
                               "rejected": 0, "last_reject": "-", "state": "RUNNING"}  # fmt: skip
                pos, vel, _, _ = drive.plan.sample(t)
                drive_values = {"mode": "plan", "plans": drive.plans, "rejected": 0, "last_reject": "-",
                                "height_m": pos, "velocity_m_s": vel,
                                "v_limit_m_s": drive.planner.limits.v_max_m_s}  # fmt: skip
                for name, values in (("liftsim/building_sway", sway_values), ("liftsim/drive_profile", drive_values)):
                    emit("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [_input_status(name, values)]))
            bus.tick(t_ns)
            if progress is not None:
                progress(t)
    except SimulationError:
        t_ns = m.s_to_ns(twin.core.t_s)
        emit("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [twin.status(t_ns, newest_sway_s)]))
        raise
    crossings = plan_crossings(drive.plan, twin.core.analyser, sway.dominant_freq_hz) if drive.plan.phases else []
    return BatchSummary(
        label,
        0.0,
        duration,
        time.perf_counter() - wall0,
        twin.stats,
        twin.core.envelope_m.max(axis=2),
        crossings,
        twin.last_forecast,
        {},
        sway.dominant_freq_hz,
        monitor_levels=bus.worst_levels,
        trips=bus.trips,
    )


# ---------------------------------------------------------------------------
# re-simulation from recorded inputs
# ---------------------------------------------------------------------------


class SampledDrive:
    """A drive profile from recorded /drive/state samples (t_s, (p, v, a, j)): between two
    samples, constant jerk from the earlier one to the later acceleration; held after the last."""

    def __init__(self, samples: Sequence[tuple[float, tuple[float, float, float, float]]]):
        self.t = np.array([s[0] for s in samples], dtype=float)
        self.st = np.array([s[1] for s in samples], dtype=float)
        self._tl = self.t.tolist()

    @property
    def t_end_s(self) -> float:
        return float(self.t[-1])

    @property
    def phases(self) -> list[tuple[float, float, float]]:
        return []

    @property
    def moving(self) -> bool:
        return bool(np.ptp(self.st[:, 0]) > 0.0)

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        import bisect

        if t_s <= self._tl[0]:
            p, v, a, _ = self.st[0]
            return (float(p), float(v), float(a), 0.0)
        k = bisect.bisect_right(self._tl, t_s) - 1
        if k >= len(self._tl) - 1:
            p, v, a, _ = self.st[-1]
            return (float(p), float(v), float(a), 0.0)
        p, v, a, _ = (float(x) for x in self.st[k])
        dt = self._tl[k + 1] - self._tl[k]
        j = (float(self.st[k + 1, 2]) - a) / dt
        tau = t_s - self._tl[k]
        return (p + v * tau + 0.5 * a * tau * tau + j * tau**3 / 6.0, v + a * tau + 0.5 * j * tau * tau, a + j * tau, j)


def resimulate(
    case: LiftCase,
    rec: Any,
    opts: BatchOptions,
    emit: Emit,
    copy: Callable[[Any], None],
    progress: Callable[[float], None] | None = None,
) -> BatchSummary:
    """Drive a twin of ``case`` with the inputs of a :class:`~liftsim_ros.batch.bagio.RecordedInputs`.

    Every recorded input message is handed to ``copy`` (in log order, before the twin's
    outputs at the same time); the twin's outputs go to ``emit``. Ticks are at multiples of
    the fast period up to the bag's last message (or ``opts.duration_s``).
    """
    wall0 = time.perf_counter()
    f_dom: tuple[float, float] | None = None
    valid = [e for _, e in rec.estimates if e.valid]
    if valid:
        f_dom = (valid[-1].freq_hz[0], valid[-1].freq_hz[1])
    sway = SampledSway(rec.sway_t_s, rec.sway[:, 0, 0], rec.sway[:, 1, 0], f_dom)
    first: Profile
    if rec.plans:
        k0 = rec.plans[0][1]
        first = PlanProfile(k0.t_s, k0.pos_m, k0.vel_m_s, k0.acc_m_s2)
        moving = any(np.ptp(k.pos_m) > 0.0 for _, k in rec.plans)
    else:
        first = SampledDrive(rec.drive)
        moving = first.moving
    if opts.moving_model is None:
        from dataclasses import replace

        opts = replace(opts, moving_model=moving)
    twin = BatchTwin(case, sway, first, opts)
    bus = MonitorBus(case, emit, opts.monitors)
    emit = bus.publish
    end_ns = rec.end_ns if opts.duration_s is None else min(rec.end_ns, m.s_to_ns(opts.duration_s))
    p_fast, p_diag = opts.period_ns(opts.rate_hz), opts.period_ns(opts.diagnostics_rate_hz)
    raw = [msg for msg in rec.raw if msg.log_time_ns <= end_ns]
    plan_at = {
        id(msg): knots for msg, (_, knots) in zip([r for r in raw if r.topic == "/drive/plan"], rec.plans, strict=False)
    }
    est_at = {
        id(msg): est
        for msg, (_, est) in zip([r for r in raw if r.topic == "/building/sway/estimate"], rec.estimates, strict=False)
    }
    i = 0
    plans: list[PlanProfile] = []
    try:
        for t_ns in _events(end_ns, (p_fast, p_diag, *bus.periods_ns)):
            while i < len(raw) and raw[i].log_time_ns <= t_ns:
                msg = raw[i]
                copy(msg)
                bus.route_raw(msg)
                if id(msg) in plan_at:
                    plans.append(twin.on_plan(plan_at[id(msg)]))
                elif id(msg) in est_at:
                    twin.on_estimate(est_at[id(msg)])
                i += 1
            if t_ns % p_fast == 0:
                twin.tick(t_ns, emit)
            if t_ns % p_diag == 0:
                newest = (
                    float(rec.sway_t_s[np.searchsorted(rec.sway_t_s, t_ns / m.NS_PER_S, side="right") - 1])
                    if t_ns / m.NS_PER_S >= rec.sway_t_s[0]
                    else -math.inf
                )
                emit("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [twin.status(t_ns, newest)]))
            bus.tick(t_ns)
            if progress is not None:
                progress(t_ns / m.NS_PER_S)
        for msg in raw[i:]:
            copy(msg)
    except SimulationError:
        t_ns = m.s_to_ns(twin.core.t_s)
        emit("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [twin.status(t_ns, -math.inf)]))
        raise
    crossings: list[Crossing] = []
    for p in plans:
        if p.phases:
            crossings += plan_crossings(p, twin.core.analyser, sway.dominant_freq_hz)
    return BatchSummary(
        "resim",
        0.0,
        end_ns / m.NS_PER_S,
        time.perf_counter() - wall0,
        twin.stats,
        twin.core.envelope_m.max(axis=2),
        sorted(crossings),
        twin.last_forecast,
        {},
        sway.dominant_freq_hz,
        monitor_levels=bus.worst_levels,
        trips=bus.trips,
    )


__all__ = [
    "BatchOptions",
    "BatchSummary",
    "BatchTwin",
    "Emit",
    "MonitorOptions",
    "RunStats",
    "SampledDrive",
    "case_plan",
    "case_sway",
    "resimulate",
    "run_duration_s",
    "simulate",
]
