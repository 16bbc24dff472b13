"""The twin's outputs without a middleware: what the twin publishes, computed from a :class:`TwinCore`.

One component serves the live twin node (:mod:`liftsim_ros.nodes.twin`, which only
subscribes, ticks and publishes) and the batch runner (:mod:`liftsim_ros.batch.runner`,
which hands the messages to a bag):

- :class:`TwinOutputs` turns the core's state at a tick into the contract's messages
  (modal state, car IMU and car vibration at every tick; envelope, frequencies and
  markers every ``slow_every`` ticks) and a finished forecast into ``/twin/forecast``;
- :class:`CoupledTable` is the default :class:`FrequencySource` of the coupled car-side and
  vertical frequencies in ``/twin/rope/frequencies`` (tabulated over the travel, interpolated);
- :class:`TwinHealth` holds the counters and decides the twin's ``/diagnostics`` status;
- :func:`forecast_job` builds the forecast request for a new plan (the latest valid sway
  estimate, else the case's harmonic sway, phased to the live sway) and :func:`run_forecast`
  runs it (in the node's worker process, or inline in batch);
- :class:`StateHold` (drive profile from ``/drive/state`` before any plan) and
  :class:`RampedSway` (the sway faded in at start-up) are the node's input adapters.

Every message is stamped ``epoch_ns + core time`` (the core's time is the instant the
state describes). Nothing here imports rclpy's executor.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from liftsim_ros.errors import ConfigError, NonFiniteStateError, SimulationError
from liftsim_ros.io import messages as m
from liftsim_ros.levels import ERROR, OK, STALE, WARN
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.sway import HarmonicSway
from liftsim_ros.physics.twin_core import ForecastResult, LiveSway, PlanProfile, TwinCore, TwinSnapshot, forecast_trip
from liftsim_ros.timeunits import NS_PER_S, s_to_ns

#: one outgoing message: (topic, t_ns, message); t_ns is the time it is published at
Out = tuple[str, int, Any]

#: the topics :class:`TwinOutputs` writes
TWIN_TOPICS = (
    "/twin/rope/modal_state",
    "/twin/car/imu",
    "/twin/car/vibration",
    "/twin/rope/envelope",
    "/twin/rope/frequencies",
    "/twin/rope/markers",
    "/twin/forecast",
)


# ---------------------------------------------------------------------------
# frequencies
# ---------------------------------------------------------------------------


class FrequencySource(Protocol):
    """Coupled frequencies at a car height: car side ``(2, K)`` (guides on) and vertical ``(M,)``, Hz."""

    def coupled_hz(self, height_m: float) -> tuple[np.ndarray, np.ndarray]: ...


class CoupledTable:
    """Car-side coupled (4 per plane) and vertical frequencies tabulated on a 1 m grid of car
    heights at start-up (:class:`~liftsim_ros.physics.modes.FrequencyAnalyser`), interpolated."""

    def __init__(self, analyser: FrequencyAnalyser, travel_m: float, n_car_side: int = 4):
        self.h = np.linspace(0.0, travel_m, int(travel_m) + 1)
        self.car_side = np.array([analyser.car_side_hz(float(h), n_car_side) for h in self.h])  # (n, 2, K)
        self.vertical = np.array([analyser.vertical_hz(float(h)) for h in self.h])  # (n, M)

    def coupled_hz(self, height_m: float) -> tuple[np.ndarray, np.ndarray]:
        h = float(np.clip(height_m, self.h[0], self.h[-1]))
        cs = np.array([[np.interp(h, self.h, self.car_side[:, p, k]) for k in range(self.car_side.shape[2])]
                       for p in range(2)])  # fmt: skip
        vz = np.array([np.interp(h, self.h, self.vertical[:, k]) for k in range(self.vertical.shape[1])])
        return cs, vz


# ---------------------------------------------------------------------------
# health
# ---------------------------------------------------------------------------


@dataclass
class TwinHealth:
    """Counters of a running twin and its ``/diagnostics`` status (``liftsim/twin``).

    :meth:`account` is called once per tick; :meth:`status` decides the level from the
    checks in :meth:`checks` (the worst wins), so a new health rule is one more entry there.
    """

    mode: str = "live"  # live | batch
    sway_timeout_s: float = 1.0
    ticks: int = 0
    missed: int = 0
    plans: int = 0
    forecasts: int = 0
    dropped_inputs: int = 0
    lag_s: float = 0.0
    lag_max_s: float = 0.0
    compute_max_s: float = 0.0
    compute_sum_s: float = 0.0
    error: str = ""
    forecast_error: str = ""
    forecast_wall_s: float | None = None
    forecast_source: str = ""
    #: more rules: callables returning (level, message) pairs, consulted by :meth:`checks`
    extra_checks: list[Callable[[], list[tuple[int, str]]]] = field(default_factory=list)
    #: more key-values: callables returning a mapping, merged by :meth:`values`
    extra_values: list[Callable[[], dict[str, object]]] = field(default_factory=list)
    #: per-tick timings of the last ``keep_ticks`` ticks, s: 'compute' (the whole tick, from :meth:`account`)
    #: and what the node books with :meth:`sample` (its phases, the tick's start lateness); for the
    #: realtime bench's distributions
    keep_ticks: int = 20000
    #: a flagged energy balance is WARN for this long (core time) after the last new flag, s
    energy_warn_hold_s: float = 10.0
    _flags_seen: int = field(default=0, repr=False)
    _flag_t_s: float = field(default=-math.inf, repr=False)
    timings: dict[str, deque[float]] = field(default_factory=dict)
    _prev_tick_ns: int | None = field(default=None, repr=False)

    def sample(self, name: str, seconds: float) -> None:
        """Book one tick's ``name`` timing (s) in :attr:`timings`."""
        q = self.timings.get(name)
        if q is None:
            q = self.timings[name] = deque(maxlen=self.keep_ticks)
        q.append(seconds)

    def account(self, t_ns: int, lag_s: float | None, compute_s: float, period_ns: int, wall_clock: bool) -> None:
        """One tick at clock time ``t_ns``: the core's lag behind its target (None: not started),
        the tick's compute time; on wall time an overrun or a skipped tick is a missed deadline."""
        period_s = period_ns / NS_PER_S
        if lag_s is not None:
            self.lag_s = max(0.0, lag_s)
            self.lag_max_s = max(self.lag_max_s, self.lag_s)
        self.compute_max_s = max(self.compute_max_s, compute_s)
        self.compute_sum_s += compute_s
        self.sample("compute", compute_s)
        missed = self.lag_s > period_s
        if wall_clock:
            missed = missed or compute_s > period_s
            if self._prev_tick_ns is not None and t_ns - self._prev_tick_ns > 1.5 * period_ns:
                missed = True
        self.missed += int(missed)
        self._prev_tick_ns = t_ns

    def values(self, core: TwinCore | None, sway_age_s: float) -> dict[str, object]:
        if core is not None:
            core.settle_checks()  # the midpoint stepper's last step is checked after its outputs went out
        st = core.stepper if core is not None else None
        values: dict[str, object] = {
            "t_s": core.t_s if core is not None else 0.0, "lag_s": self.lag_s, "lag_max_s": self.lag_max_s,
            "missed_deadlines": self.missed, "ticks": self.ticks, "compute_max_ms": 1e3 * self.compute_max_s,
            "steps": st.stats.steps if st else 0, "rejected_steps": st.stats.rejected if st else 0,
            "integrator": st.status if st else "not started", "sway_age_s": sway_age_s,
            "plans": self.plans, "forecasts": self.forecasts, "dropped_inputs": self.dropped_inputs,
            "mode": self.mode,
        }  # fmt: skip
        balance = getattr(st, "balance", None)  # the stepper's growth sentinel (physics/energy_balance.py)
        if balance is not None:
            values.update({f"energy_balance_{k}": v for k, v in balance.summary().items()})
        if self.forecast_error:
            values["forecast_error"] = self.forecast_error
        if self.forecast_wall_s is not None:
            values["forecast_wall_s"] = self.forecast_wall_s
            values["forecast_sway"] = self.forecast_source
        for more in self.extra_values:
            values.update(more())
        return values

    def checks(self, core: TwinCore | None, sway_age_s: float, delay_s: float) -> list[tuple[int, str]]:
        """(level, message) of every rule that applies; :meth:`status` takes the worst."""
        if self.error:
            return [(ERROR, f"integration stopped, no state published: {self.error}")]
        if core is None:
            return [(STALE, "waiting for the clock")]
        out: list[tuple[int, str]] = []
        if sway_age_s > self.sway_timeout_s + delay_s:
            out.append((WARN, "sway input stale: holding the last sample"))
        core.settle_checks()
        balance = getattr(core.stepper, "balance", None)
        if balance is not None and not balance.ok:
            if balance.flagged != self._flags_seen:  # a new flag (or a new core's first)
                self._flags_seen, self._flag_t_s = balance.flagged, core.t_s
            if core.t_s - self._flag_t_s <= self.energy_warn_hold_s:
                out.append((WARN, f"energy balance: {balance.flagged} steps grew more than the inputs explain "
                                  f"(worst {balance.worst_ratio:.3g}x the allowance, "
                                  f"last at t = {self._flag_t_s:.2f} s)"))  # fmt: skip
        for more in self.extra_checks:
            out += [c for c in more() if c[0] != OK]
        return out

    def status(
        self, core: TwinCore | None, sway_age_s: float, delay_s: float = 0.0
    ) -> tuple[int, str, dict[str, object]]:
        """(level, message, key-values) of the twin's status: the worst level of the checks, with the
        messages of every check at that level."""
        values = self.values(core, sway_age_s)
        found = self.checks(core, sway_age_s, delay_s)
        if not found:
            return OK, "running", values
        level = max(lv for lv, _ in found)
        return level, "; ".join(msg for lv, msg in found if lv == level), values

    def diagnostic(self, t_ns: int, core: TwinCore | None, sway_age_s: float, delay_s: float = 0.0) -> Out:
        level, message, values = self.status(core, sway_age_s, delay_s)
        st = m.diagnostic_status("liftsim/twin", level, message, values)
        return ("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [st]))


# ---------------------------------------------------------------------------
# outputs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TwinOutputSettings:
    """Output rates and display settings (the twin node's parameters of the same names)."""

    rate_hz: float = 100.0
    slow_rate_hz: float = 10.0
    marker_magnify: float = 10.0

    @property
    def period_ns(self) -> int:
        return max(1, round(NS_PER_S / self.rate_hz))

    @property
    def slow_every(self) -> int:
        return max(1, round(self.rate_hz / self.slow_rate_hz))


class TwinOutputs:
    """The contract's twin messages from a :class:`TwinCore` (see the module docstring).

    ``frequencies``: where the coupled frequencies come from (default :class:`CoupledTable`
    of the case); ``epoch_ns``: clock time of core time 0 (0 on sim time).
    """

    def __init__(
        self,
        case: LiftCase,
        settings: TwinOutputSettings | None = None,
        frequencies: FrequencySource | None = None,
        epoch_ns: int = 0,
        health: TwinHealth | None = None,
    ):
        self.case = case
        self.settings = settings or TwinOutputSettings()
        self.frequencies = frequencies or CoupledTable(FrequencyAnalyser(case), case.installation.geometry.travel_m)
        self.epoch_ns = int(epoch_ns)
        self.health = health or TwinHealth()
        self.gravity_m_s2 = case.installation.gravity_m_s2
        self.last_snapshot: TwinSnapshot | None = None
        self._outputs = 0

    def stamp_ns(self, t_s: float) -> int:
        """Clock stamp (ns) of a core time (s)."""
        return self.epoch_ns + s_to_ns(t_s)

    def tick(self, core: TwinCore) -> list[Out]:
        """The messages of one tick of the core at its current time; raises NonFiniteStateError
        (nothing is returned) if any output is not finite."""
        s = core.snapshot()
        self.last_snapshot = s
        vib_t, vib_acc = core.take_vibration()
        for arr in (s.modal, s.modal_rate, s.worst_m, s.car_acc_m_s2, s.abs_m, vib_acc):
            if not np.all(np.isfinite(arr)):
                raise NonFiniteStateError(f"non-finite twin output at t = {core.t_s:.3f} s")
        stamp = self.stamp_ns(core.t_s)
        g = self.gravity_m_s2
        out: list[Out] = [
            ("/twin/rope/modal_state", stamp, m.modal_state_msg(stamp, s.modal, s.modal_rate)),
            ("/twin/car/imu", stamp, m.car_imu_msg(stamp, s.car_acc_m_s2, g)),
        ]
        for t_k, a_k in zip(vib_t, vib_acc, strict=True):
            ts = self.stamp_ns(float(t_k))
            out.append(("/twin/car/vibration", ts, m.car_vibration_msg(ts, a_k, g)))
        self.health.ticks += 1
        self._outputs += 1
        if (self._outputs - 1) % self.settings.slow_every == 0:
            out += self.slow(core, s, stamp)
        return out

    def slow(self, core: TwinCore, s: TwinSnapshot, stamp: int) -> list[Out]:
        """Envelope, frequencies and markers of a snapshot."""
        h = float(np.clip(s.car[0], 0.0, self.case.installation.geometry.travel_m))
        cs, vz = self.frequencies.coupled_hz(h)
        env = core.envelope_m.max(axis=2)
        cw = core.shaft.cw_height_m(h)
        mag = self.settings.marker_magnify
        return [
            ("/twin/rope/envelope", stamp, m.envelope_msg(stamp, s.worst_m, s.worst_z_m, env, s.radial_m)),
            ("/twin/rope/frequencies", stamp, m.frequencies_msg(stamp, s.freq_hz, cs, vz)),
            ("/twin/rope/markers", stamp, m.rope_markers_msg(stamp, s.z_m, s.abs_m, h, cw, mag)),
        ]

    def forecast(self, t_ns: int, plan_ns: int, result: ForecastResult, source: str) -> Out:
        """``/twin/forecast`` of a finished forecast (published at ``t_ns``, stamped with its plan's stamp)."""
        at_time_s = result.at_time_s + self.epoch_ns / NS_PER_S  # absolute, on the stamp clock
        self.health.forecasts += 1
        self.health.forecast_wall_s = result.wall_s
        self.health.forecast_source = source
        return ("/twin/forecast", t_ns, m.forecast_msg(plan_ns, result.worst_m, at_time_s, result.at_car_height_m))


def advance_and_tick(core: TwinCore, outputs: TwinOutputs, target_s: float) -> list[Out]:
    """Advance the core to ``target_s`` and return the tick's messages; a SimulationError is
    recorded in ``outputs.health.error`` and re-raised."""
    try:
        if target_s > core.t_s:
            core.advance_to(target_s)
        return outputs.tick(core)
    except SimulationError as exc:
        outputs.health.error = f"{type(exc).__name__}: {exc}"
        raise


# ---------------------------------------------------------------------------
# forecast requests
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ForecastJob:
    """Everything a forecast needs, picklable for a worker process."""

    case: LiftCase
    knots: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    t0_s: float
    q: np.ndarray
    v: np.ndarray
    method: str
    n_points: int
    moving: bool
    sway_freq_hz: tuple[float, float]
    sway_amp_m: tuple[float, float]
    sway_now: np.ndarray  # (2, 3) the live sway at t0_s, to phase the harmonic estimate


def forecast_sway(
    case: LiftCase, estimate: m.SwayEstimateValues | None
) -> tuple[tuple[float, float], tuple[float, float], str]:
    """(freq_hz, amplitude_m, source) the forecast runs under: the latest valid estimate, else the case's sway."""
    if estimate is not None and estimate.valid:
        return estimate.freq_hz, estimate.amplitude_m, "estimate"
    sp = case.scenario.sway
    return (
        (sp.in_plane.freq_hz, sp.out_of_plane.freq_hz),
        (sp.in_plane.amplitude_m, sp.out_of_plane.amplitude_m),
        "case",
    )


def forecast_job(
    case: LiftCase,
    plan: PlanProfile,
    core: TwinCore,
    estimate: m.SwayEstimateValues | None,
    method: str = "modal",
    n_points: int = 21,
    moving: bool = True,
    sway: Any = None,
) -> tuple[ForecastJob, str]:
    """The forecast request for ``plan`` from the core's current state; returns (job, sway source).
    ``sway``: the source the harmonic estimate is phased to (default the core's own)."""
    f, a, src = forecast_sway(case, estimate)
    st = core.stepper
    src_sway = core.inputs.sway if sway is None else sway
    sway_now = np.asarray(src_sway.sample(st.t_s), dtype=float).reshape(2, 3)
    job = ForecastJob(case, (plan.t, plan.p, plan.v, plan.a), st.t_s, st.q.copy(), st.v.copy(), method,
                      n_points, moving, (float(f[0]), float(f[1])), (float(a[0]), float(a[1])), sway_now)  # fmt: skip
    return job, src


def estimate_moved(
    used: tuple[tuple[float, float], tuple[float, float]] | None,
    freq_hz: tuple[float, float],
    amp_m: tuple[float, float],
    rel: float = 0.1,
    abs_m: float = 0.02,
) -> bool:
    """True when a sway estimate differs from the one the last forecast used (or that used the case's sway)."""
    if used is None:
        return True
    (f0, a0) = used
    for i in range(2):
        if abs(freq_hz[i] - f0[i]) > rel * max(abs(f0[i]), 1e-3) or abs(amp_m[i] - a0[i]) > max(abs_m, rel * a0[i]):
            return True
    return False


def run_forecast(job: ForecastJob) -> ForecastResult:
    """The planned trip under the harmonic sway estimate, from the given state, phased to the live sway.

    :func:`~liftsim_ros.physics.twin_core.forecast_trip` (0.1 s output steps, worst |V − ξ|
    with when and where) with the sway's phases set so that S(t0), dS/dt(t0) match the live
    sway. If the modal stepper refuses a step (it does near a slack rope) the forecast is
    redone with the midpoint stepper, which then either gets through or raises the
    SlackRopeError that is the forecast's answer.
    """
    try:
        return _forecast(job, job.method)
    except SimulationError:
        if job.method == "midpoint":
            raise
        return _forecast(job, "midpoint")  # the modal stepper refuses steps near slack: retry


def _forecast(job: ForecastJob, method: str) -> ForecastResult:
    plan = PlanProfile(*job.knots)
    f = [max(float(x), 1e-3) for x in job.sway_freq_hz]
    w = [2.0 * np.pi * x for x in f]
    ph = [float(np.arctan2(w[p] * job.sway_now[p, 0], job.sway_now[p, 1])) - w[p] * job.t0_s for p in range(2)]
    sway = HarmonicSway(job.sway_amp_m[0], f[0], job.sway_amp_m[1], f[1], ph[0] % (2 * np.pi), ph[1] % (2 * np.pi))
    return forecast_trip(
        job.case, sway, plan, job.t0_s, plan.t_end_s + 5.0, job.q.copy(), job.v.copy(), job.n_points, job.moving,
        method=method, sway_freq_hz=(f[0], f[1]), sway_amp_m=(job.sway_amp_m[0], job.sway_amp_m[1]),
    )  # fmt: skip


# ---------------------------------------------------------------------------
# input adapters
# ---------------------------------------------------------------------------


def plan_profile(case: LiftCase, knots: m.PlanKnots) -> PlanProfile:
    """The drive profile of a /drive/plan; ConfigError (a ValueError) if it takes the car outside the shaft."""
    travel = case.installation.geometry.travel_m
    if np.any(knots.pos_m < -1e-6) or np.any(knots.pos_m > travel + 1e-6):
        worst = float(knots.pos_m[np.argmax(np.abs(knots.pos_m - 0.5 * travel))])
        raise ConfigError("/drive/plan.positions", worst, f"car outside the shaft: heights must be in [0, {travel}] m")
    return PlanProfile(knots.t_s, knots.pos_m, knots.vel_m_s, knots.acc_m_s2)


class StateHold:
    """Fallback drive profile from /drive/state: the last state, extrapolated ≤ 0.1 s at constant acceleration."""

    def __init__(self, t_s: float, state: tuple[float, float, float, float]):
        self.t, self.st = t_s, state

    @property
    def t_end_s(self) -> float:
        return self.t

    @property
    def phases(self) -> list[tuple[float, float, float]]:
        return []

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        p, v, a, _ = self.st
        tau = min(max(t_s - self.t, 0.0), 0.1)
        return (p + v * tau + 0.5 * a * tau * tau, v + a * tau, a, 0.0)


class RampedSway:
    """A sway source faded in over ramp_s from t0_s (C² quintic), so a twin started on a building
    already swaying does not see a step: S·r, (S·r)', (S·r)'' with r(0) = 0, r(1) = 1."""

    def __init__(self, inner: LiveSway, t0_s: float, ramp_s: float):
        self.inner, self.t0_s, self.ramp_s = inner, t0_s, ramp_s

    @property
    def dominant_freq_hz(self) -> tuple[float, float]:
        return (math.nan, math.nan)

    def sample(self, t_s: float) -> np.ndarray:
        s = self.inner.sample(t_s)
        x = (t_s - self.t0_s) / self.ramp_s if self.ramp_s > 0 else 1.0
        if x >= 1.0:
            return s
        x = max(x, 0.0)
        r = x**3 * (10.0 - 15.0 * x + 6.0 * x * x)
        r1 = 30.0 * x * x * (1.0 - x) ** 2 / self.ramp_s
        r2 = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x * x) / self.ramp_s**2
        out = np.empty_like(s)
        out[:, 0] = r * s[:, 0]
        out[:, 1] = r1 * s[:, 0] + r * s[:, 1]
        out[:, 2] = r2 * s[:, 0] + 2.0 * r1 * s[:, 1] + r * s[:, 2]
        return out


__all__ = [
    "TWIN_TOPICS",
    "CoupledTable",
    "ForecastJob",
    "FrequencySource",
    "Out",
    "RampedSway",
    "StateHold",
    "TwinHealth",
    "TwinOutputSettings",
    "TwinOutputs",
    "advance_and_tick",
    "estimate_moved",
    "forecast_job",
    "forecast_sway",
    "plan_profile",
    "run_forecast",
]
