"""Sway-operation policies behind one interface, usable in a study and live.

A policy sees an :class:`Observation` (what the live graph offers: the sway estimate of
``/building/sway/estimate``, the monitors' ``/twin/risk``, the drive state, optionally
the twin's modal state) and answers two questions:

- :meth:`Policy.update` (about once a second): the operating :class:`Command` — mode
  ``normal`` / ``reduced`` / ``parked`` (out of service), the speed limit, and optionally a
  floor to move the idle car to (a parking floor);
- :meth:`Policy.approve_trip` (before each trip the dispatcher wants to run): the speed
  to run it at, or ``None`` to wait (the car holds at its floor).

Policies (``make_policy(name, ...)``):

- ``none``: always normal service at the rated speed;
- ``threshold``: industry practice on a sway level (the larger plane's sway amplitude,
  √2 × the RMS over the estimator's window, m): at ``slow_m`` the car runs at
  ``reduced_speed_m_s``, at ``park_m`` it is taken out of service at ``park_floor_m`` (after
  delivering the passengers on board); each step back once the level has stayed below
  its threshold for ``calm_s``;
- ``sway_operation``: the controller prototype of
  :mod:`liftsim_ros.monitors.sway_operation` on the monitors' levels and the floors to avoid
  for the current sway frequency (reduced speed on risk, a parked car moved off resonant
  heights); it never takes the car out of service;
- ``forecast``: before each trip, :func:`~liftsim_ros.physics.twin_core.forecast_trip` runs
  the planned trip from the twin's current state under a harmonic sway at the estimate
  (frequency, ``amplitude_factor`` × amplitude) and the first speed of ``speeds_m_s`` whose
  smallest predicted margin (clearance − worst |V − ξ| over sections and planes) is at
  least ``required_margin_m`` is used; if none, it forecasts waiting at the floor for
  ``recheck_s``: the car waits (and asks again ``recheck_s`` later) if that keeps the
  margin or is no worse than the best trip, else it runs the trip at the speed with the
  largest predicted margin (leaving a resonant floor beats sitting on it). While the
  car is idle it forecasts staying put for ``parked_horizon_s`` every ``parked_check_s``;
  if that margin is short it forecasts moving to other floors not on a resonance crossing:
  with ``park_choice: nearest`` the ``max_park_candidates`` nearest, parking at the first
  that keeps the margin; with ``park_choice: detuned`` the ``max_park_candidates`` floors
  farthest (in frequency) from every primary and parametric rope condition, parking at the
  one with the largest forecast margin if that beats staying, even when none keeps it.

External controllers use :mod:`liftsim_ros.study.gym_api` instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.impact import Clearances
from liftsim_ros.monitors.sway_operation import RiskSummary, SwayOperation, SwayOperationSettings
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary
from liftsim_ros.physics.sway import HarmonicSway

MODES = ("normal", "reduced", "parked", "held")


@dataclass(frozen=True)
class Observation:
    """What a policy sees at ``t_s`` (SI). ``twin_q``/``twin_v``: the twin's state (or None)."""

    t_s: float
    car_pos_m: float
    car_vel_m_s: float
    car_idle: bool
    sway_freq_hz: tuple[float, float]
    sway_amp_m: tuple[float, float]
    sway_rms_m: tuple[float, float]
    sway_valid: bool
    risk: RiskSummary
    margin_m: float
    waiting: int = 0
    onboard: int = 0
    twin_q: np.ndarray | None = None
    twin_v: np.ndarray | None = None

    @property
    def sway_level_m(self) -> float:
        """√2 × the larger plane's RMS sway (m): the amplitude of the equivalent sinusoid."""
        return math.sqrt(2.0) * max(self.sway_rms_m) if all(math.isfinite(x) for x in self.sway_rms_m) else 0.0


@dataclass(frozen=True)
class Command:
    """Operating mode (``normal``/``reduced``/``parked``), speed limit (m/s), a floor to move the idle car to."""

    mode: str
    speed_limit_m_s: float
    park_floor_m: float | None = None
    reason: str = ""


@dataclass
class PolicyContext:
    """What a policy knows of the installation: the case, floors (m), rated drive limits, clearances."""

    case: LiftCase
    floors_m: tuple[float, ...]
    limits: DriveLimits
    clearances: Clearances
    n_points: int = 11

    @staticmethod
    def of(case: LiftCase, n_points: int = 11) -> PolicyContext:
        d = case.scenario.drive
        clr = case.installation.clearances
        if clr is None:
            raise ConfigError("installation.clearances", None, "a study needs the rope clearances")
        return PolicyContext(
            case, tuple(case.installation.floors_m), DriveLimits(d.v_max_m_s, d.a_max_m_s2, d.j_max_m_s3), clr, n_points
        )


class Policy:
    """The interface (and the ``none`` policy): normal service, every trip at the requested speed."""

    name = "none"

    def reset(self, ctx: PolicyContext) -> None:
        self.ctx = ctx
        self.forecasts = 0

    def update(self, obs: Observation) -> Command:
        return Command("normal", self.ctx.limits.v_max_m_s)

    def approve_trip(self, obs: Observation, start_m: float, target_m: float, speed_m_s: float) -> float | None:
        return speed_m_s

    def stats(self) -> dict[str, float]:
        return {}


class ThresholdPolicy(Policy):
    """Slow at ``slow_m``, park at ``park_m`` (sway level, m), restore after ``calm_s`` below (module docstring)."""

    name = "threshold"

    def __init__(self, slow_m: float, park_m: float, calm_s: float = 600.0, reduced_speed_m_s: float = 2.0,
                 park_floor_m: float | None = None):  # fmt: skip
        for n, v in (
            ("slow_m", slow_m),
            ("park_m", park_m),
            ("calm_s", calm_s),
            ("reduced_speed_m_s", reduced_speed_m_s),
        ):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"threshold.{n}", v, "must be a finite number >= 0")
        if park_m < slow_m:
            raise ConfigError("threshold.park_m", park_m, f"must be >= slow_m = {slow_m}")
        self.slow_m, self.park_m, self.calm_s = float(slow_m), float(park_m), float(calm_s)
        self.reduced_speed_m_s = float(reduced_speed_m_s)
        self.park_floor_m = park_floor_m

    def reset(self, ctx: PolicyContext) -> None:
        super().reset(ctx)
        self.mode = "normal"
        self._below_since: float | None = None
        if self.park_floor_m is not None and not any(abs(f - self.park_floor_m) < 1e-6 for f in ctx.floors_m):
            raise ConfigError("threshold.park_floor_m", self.park_floor_m, f"must be one of the floors {ctx.floors_m}")

    def update(self, obs: Observation) -> Command:
        level = obs.sway_level_m
        order = {"normal": 0, "reduced": 1, "parked": 2}
        want = "parked" if level >= self.park_m else ("reduced" if level >= self.slow_m else "normal")
        reason = ""
        if order[want] > order[self.mode]:
            self.mode, self._below_since = want, None
            reason = f"sway level {level:.3f} m: {want}"
        elif order[want] < order[self.mode]:
            if self._below_since is None:
                self._below_since = obs.t_s
            if obs.t_s - self._below_since >= self.calm_s:
                self.mode = "reduced" if self.mode == "parked" else "normal"
                self._below_since = obs.t_s if order[want] < order[self.mode] else None
                reason = f"calm for {self.calm_s:.0f} s: {self.mode}"
        else:
            self._below_since = None
        v = (
            self.ctx.limits.v_max_m_s
            if self.mode == "normal"
            else min(self.reduced_speed_m_s, self.ctx.limits.v_max_m_s)
        )
        park = None
        if self.mode == "parked":
            park = self.park_floor_m if self.park_floor_m is not None else _nearest(self.ctx.floors_m, obs.car_pos_m)
        return Command(self.mode, v, park, reason)


def _nearest(floors: Sequence[float], pos_m: float) -> float:
    return min(floors, key=lambda f: abs(f - pos_m))


class _AvoidFloors:
    """Floors to avoid for a sway frequency: within ``band_m`` of a primary or parametric crossing
    (as :func:`~liftsim_ros.physics.modes.floors_to_avoid`), from the rope frequencies tabulated
    once along the travel (``n_heights``), so a moving estimate costs no eigen-analysis."""

    def __init__(self, case: LiftCase, band_m: float, n_heights: int = 60):
        from liftsim_ros.physics.modes import FrequencyAnalyser

        an = FrequencyAnalyser(case)
        self.floors = tuple(float(f) for f in case.installation.floors_m)
        self.band_m = band_m
        self.heights = np.linspace(0.0, case.installation.geometry.travel_m, n_heights)
        self.table = np.array([an.section_hz(float(h), 0.0, an.n_modes) for h in self.heights])  # (n_h, 2, n_sec, N)

    def __call__(self, freq_hz: tuple[float, float]) -> list[float]:
        from liftsim_ros.physics.modes import _crossings_of

        risky: list[float] = []
        for p in range(2):
            f = float(freq_hz[p])
            if not (math.isfinite(f) and f > 0):
                continue
            for i in range(self.table.shape[2]):
                for k in range(self.table.shape[3]):
                    curve = self.table[:, p, i, k]
                    risky += [h for h, _ in _crossings_of(self.heights, curve, f)]
                    risky += [h for h, _ in _crossings_of(self.heights, 2.0 * curve, f)]
        return [fl for fl in self.floors if any(abs(fl - h) <= self.band_m for h in risky)]

    def detuning(self, freq_hz: tuple[float, float]) -> dict[float, float]:
        """Per floor, the smallest relative distance of a primary (f_n) or parametric (2 f_n)
        rope condition from the sway frequency, min over planes, sections and modes."""
        out = {}
        for fl in self.floors:
            at = np.array([[[np.interp(fl, self.heights, self.table[:, p, i, k]) for k in range(self.table.shape[3])]
                            for i in range(self.table.shape[2])] for p in range(2)])  # fmt: skip
            d = math.inf
            for p in range(2):
                f = float(freq_hz[p])
                if math.isfinite(f) and f > 0:
                    d = min(d, float(np.min(np.abs(at[p] - f))) / f, float(np.min(np.abs(2.0 * at[p] - f))) / f)
            out[fl] = d
        return out


class SwayOperationPolicy(Policy):
    """The prototype controller (:class:`~liftsim_ros.monitors.sway_operation.SwayOperation`) as a policy."""

    name = "sway_operation"

    def __init__(self, settings: SwayOperationSettings | None = None, min_sway_amplitude_m: float = 0.01):
        self.settings = settings or SwayOperationSettings()
        self.min_sway_amplitude_m = min_sway_amplitude_m

    def reset(self, ctx: PolicyContext) -> None:
        super().reset(ctx)
        s = self.settings
        if s.normal_speed_m_s != ctx.limits.v_max_m_s:
            from dataclasses import replace

            s = replace(s, normal_speed_m_s=ctx.limits.v_max_m_s,
                        reduced_speed_m_s=min(s.reduced_speed_m_s, ctx.limits.v_max_m_s))  # fmt: skip
        self.op = SwayOperation(ctx.floors_m, s)
        self._avoid = _AvoidFloors(ctx.case, self.op.s.floor_band_m)
        self._speed = ctx.limits.v_max_m_s
        self._park: float | None = None

    def update(self, obs: Observation) -> Command:
        if obs.sway_valid and max(obs.sway_amp_m) >= self.min_sway_amplitude_m:
            self.op.set_floors_to_avoid(self._avoid(obs.sway_freq_hz))
        else:
            self.op.set_floors_to_avoid([])
        d = self.op.update(obs.t_s, obs.car_pos_m, obs.car_vel_m_s, obs.risk)
        if d.speed_limit_m_s is not None:
            self._speed = d.speed_limit_m_s
        if d.park_target_m is not None:
            self._park = d.park_target_m
        if self._park is not None and abs(obs.car_pos_m - self._park) <= self.op.s.at_floor_m:
            self._park = None
        return Command(d.mode, self._speed, self._park, d.reason)


def smallest_margin_m(clearances: Clearances, worst_m: np.ndarray, radial_m: np.ndarray) -> float:
    """Smallest clearance − displacement (m) over sections and directions: in-plane and out-of-plane
    ``worst_m`` (shape (2, n_sections)) against the walls, ``radial_m`` (n_sections,) against the
    neighbouring rope and the travelling cable (the impact monitor's comparisons)."""
    from liftsim_ros.contract import SECTIONS

    best = math.inf
    for i, sec in enumerate(SECTIONS[: worst_m.shape[1]]):
        c = clearances.of(sec)
        if c is None:
            continue
        best = min(best, c.in_plane_m - float(worst_m[0, i]), c.out_of_plane_m - float(worst_m[1, i]))
        for gap in (c.neighbour_rope_m, c.travelling_cable_m):
            if gap is not None:
                best = min(best, gap - float(radial_m[i]))
    return best


def _margin(ctx: PolicyContext, worst_m: np.ndarray) -> float:
    """Forecast margin: per-plane worsts may come at different instants, so the radial
    displacement is bounded by hypot(worst in-plane, worst out-of-plane) (conservative)."""
    return smallest_margin_m(ctx.clearances, worst_m, np.hypot(worst_m[0], worst_m[1]))


@dataclass
class ForecastSettings:
    """Forecast policy parameters (m, m/s, s); see the module docstring."""

    required_margin_m: float = 0.05
    speeds_m_s: tuple[float, ...] = (4.0, 2.0)
    amplitude_factor: float = 1.5
    tail_s: float = 10.0
    parked_horizon_s: float = 60.0
    parked_check_s: float = 120.0
    recheck_s: float = 60.0
    max_park_candidates: int = 2
    floor_band_m: float = 5.0
    calm_amplitude_m: float = 0.005
    park_choice: str = "nearest"

    def validated(self) -> ForecastSettings:
        for n in ("required_margin_m", "amplitude_factor", "tail_s", "parked_horizon_s", "parked_check_s", "recheck_s",
                  "floor_band_m", "calm_amplitude_m"):  # fmt: skip
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"forecast.{n}", v, "must be a finite number >= 0")
        if not self.speeds_m_s or any(not (math.isfinite(v) and v > 0) for v in self.speeds_m_s):
            raise ConfigError("forecast.speeds_m_s", list(self.speeds_m_s), "must be a non-empty list of speeds > 0")
        if self.park_choice not in ("nearest", "detuned"):
            raise ConfigError("forecast.park_choice", self.park_choice, "must be nearest or detuned")
        if not isinstance(self.max_park_candidates, int) or self.max_park_candidates < 0:
            raise ConfigError("forecast.max_park_candidates", self.max_park_candidates, "must be an integer >= 0")
        return self


class ForecastPolicy(Policy):
    """Forecast every trip (and the parked car) with the twin's own model (module docstring)."""

    name = "forecast"

    def __init__(self, settings: ForecastSettings | None = None):
        self.s = (settings or ForecastSettings()).validated()

    def reset(self, ctx: PolicyContext) -> None:
        super().reset(ctx)
        self._avoid = _AvoidFloors(ctx.case, self.s.floor_band_m)
        self._last_f: tuple[float, float] | None = None
        self._refused: tuple[float, float, float] | None = None  # (t, start, target)
        self._last_parked_check = -math.inf
        self._park: float | None = None
        self.mode = "normal"
        self.forecast_wall_s = 0.0
        self.refusals = 0
        self.reduced_trips = 0
        self.moves = 0
        self.least_bad_trips = 0

    # -- the forecast ---------------------------------------------------------------------
    def _sway(self, obs: Observation) -> HarmonicSway | None:
        """The harmonic sway to forecast under; None when it is calm (nothing to forecast)."""
        if obs.sway_valid and all(math.isfinite(f) and f > 0 for f in obs.sway_freq_hz):
            self._last_f = obs.sway_freq_hz
            amp = obs.sway_amp_m
        else:
            amp = tuple(math.sqrt(2.0) * r if math.isfinite(r) else 0.0 for r in obs.sway_rms_m)  # type: ignore[assignment]
        if max(amp) < self.s.calm_amplitude_m:
            return None
        f = self._last_f
        if f is None:  # no valid frequency yet: the case's nominal sway frequencies
            sp = self.ctx.case.scenario.sway
            f = (sp.in_plane.freq_hz, sp.out_of_plane.freq_hz)
        k = self.s.amplitude_factor
        return HarmonicSway(k * amp[0], max(f[0], 1e-3), k * amp[1], max(f[1], 1e-3))

    def _forecast_margin(self, obs: Observation, profile: Any, t_end_s: float, sway: HarmonicSway) -> float:
        from liftsim_ros.physics.twin_core import forecast_trip

        r = forecast_trip(
            self.ctx.case, sway, profile, obs.t_s, t_end_s, obs.twin_q, obs.twin_v, self.ctx.n_points, True,
        )  # fmt: skip
        self.forecasts += 1
        self.forecast_wall_s += r.wall_s
        return _margin(self.ctx, r.worst_m)

    def approve_trip(self, obs: Observation, start_m: float, target_m: float, speed_m_s: float) -> float | None:
        sway = self._sway(obs)
        if sway is None:
            return speed_m_s
        if self._refused is not None:
            t, a, b = self._refused
            if (a, b) == (start_m, target_m) and obs.t_s - t < self.s.recheck_s:
                return None
        lim = self.ctx.limits
        margins: dict[float, float] = {}
        for v in sorted({min(x, speed_m_s) for x in self.s.speeds_m_s}, reverse=True):
            trip = SCurveTrip.plan(start_m, target_m, DriveLimits(v, lim.a_max_m_s2, lim.j_max_m_s3), obs.t_s)
            margins[v] = self._forecast_margin(obs, trip, trip.t_end_s + self.s.tail_s, sway)
            if margins[v] >= self.s.required_margin_m:
                self._refused = None
                if v < speed_m_s:
                    self.reduced_trips += 1
                return v
        # no speed keeps the margin: wait here only if waiting is the better of the two
        t_stay = obs.t_s + self.s.recheck_s + self.s.tail_s
        stay = self._forecast_margin(obs, Stationary(obs.car_pos_m, obs.t_s), t_stay, sway)
        best_v = max(margins, key=lambda v: margins[v])
        if stay >= self.s.required_margin_m or stay >= margins[best_v]:
            self._refused = (obs.t_s, start_m, target_m)
            self.refusals += 1
            return None
        self._refused = None
        self.least_bad_trips += 1
        if best_v < speed_m_s:
            self.reduced_trips += 1
        return best_v

    def update(self, obs: Observation) -> Command:
        v = self.ctx.limits.v_max_m_s
        if self._park is not None and abs(obs.car_pos_m - self._park) < 0.05:
            self._park = None
        if not obs.car_idle or obs.t_s - self._last_parked_check < self.s.parked_check_s:
            return Command("normal", v, self._park)
        self._last_parked_check = obs.t_s
        sway = self._sway(obs)
        if sway is None:
            return Command("normal", v, None)
        t1 = obs.t_s + self.s.parked_horizon_s
        here = self._forecast_margin(obs, Stationary(obs.car_pos_m, obs.t_s), t1, sway)
        if here >= self.s.required_margin_m:
            return Command("normal", v, self._park)
        avoid = self._avoid((sway.freq_v_hz, sway.freq_w_hz))
        cands = [
            f for f in self.ctx.floors_m if abs(f - obs.car_pos_m) > 0.05 and not any(abs(f - a) < 1e-6 for a in avoid)
        ]
        lim = self.ctx.limits
        if self.s.park_choice == "detuned":
            return self._park_detuned(obs, sway, cands, here, t1)
        cands.sort(key=lambda f: abs(f - obs.car_pos_m))
        for f in cands[: self.s.max_park_candidates]:
            trip = SCurveTrip.plan(obs.car_pos_m, f, lim, obs.t_s)
            if self._forecast_margin(obs, trip, t1 + trip.duration_s, sway) >= self.s.required_margin_m:
                self._park = f
                self.moves += 1
                return Command(
                    "normal", v, f, f"parked margin {here:.3f} m at {obs.car_pos_m:.0f} m: moving to {f:.0f} m"
                )
        return Command("normal", v, self._park, f"parked margin {here:.3f} m; no better floor found")

    def _park_detuned(self, obs: Observation, sway: HarmonicSway, cands: list[float], here: float,
                      t1: float) -> Command:  # fmt: skip
        """Rank the floors by their distance from every rope resonance (the frequency table),
        forecast moving to the best ``max_park_candidates`` and go to the one with the largest
        margin if it beats staying (even when no floor keeps ``required_margin_m``)."""
        v = self.ctx.limits.v_max_m_s
        det = self._avoid.detuning((sway.freq_v_hz, sway.freq_w_hz))
        ranked = sorted(cands, key=lambda f: (-det[f], abs(f - obs.car_pos_m)))
        best, best_m = None, here
        for f in ranked[: self.s.max_park_candidates]:
            trip = SCurveTrip.plan(obs.car_pos_m, f, self.ctx.limits, obs.t_s)
            m = self._forecast_margin(obs, trip, t1 + trip.duration_s, sway)
            if m > best_m:
                best, best_m = f, m
        if best is None:
            return Command("normal", v, self._park, f"parked margin {here:.3f} m; no better floor found")
        self._park = best
        self.moves += 1
        return Command("normal", v, best, f"parked margin {here:.3f} m: moving to {best:.0f} m ({best_m:.3f} m)")

    def stats(self) -> dict[str, float]:
        return {
            "forecasts": float(self.forecasts),
            "forecast_wall_s": self.forecast_wall_s,
            "refusals": float(self.refusals),
            "reduced_trips": float(self.reduced_trips),
            "park_moves": float(self.moves),
            "least_bad_trips": float(self.least_bad_trips),
        }


def make_policy(name: str, params: Mapping[str, Any] | None = None) -> Policy:
    """A policy by name with its parameters (the ``policies`` entries of a study file)."""
    p = dict(params or {})
    try:
        if name == "none":
            if p:
                raise ConfigError("policy.none", p, "takes no parameters")
            return Policy()
        if name == "threshold":
            return ThresholdPolicy(**p)
        if name == "sway_operation":
            amp = p.pop("min_sway_amplitude_m", 0.01)
            return SwayOperationPolicy(SwayOperationSettings(**p), amp)
        if name == "forecast":
            if "speeds_m_s" in p:
                p["speeds_m_s"] = tuple(float(x) for x in p["speeds_m_s"])
            return ForecastPolicy(ForecastSettings(**p))
    except TypeError as exc:
        raise ConfigError(f"policy.{name}", p, f"unknown parameter ({exc})") from None
    raise ConfigError("policy", name, "must be none, threshold, sway_operation or forecast")


__all__ = [
    "MODES",
    "Command",
    "ForecastPolicy",
    "ForecastSettings",
    "Observation",
    "Policy",
    "PolicyContext",
    "SwayOperationPolicy",
    "ThresholdPolicy",
    "make_policy",
    "smallest_margin_m",
]
