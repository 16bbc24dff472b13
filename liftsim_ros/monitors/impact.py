"""Rope impact risk: the rope's displacement against the installation's clearances (docs/model.md §7).

Clearances are configured per section and direction (:class:`Clearances`,
YAML under ``installation.clearances``, see :func:`parse_clearances`):

- ``in_plane_m`` / ``out_of_plane_m``: from the rope at rest to the nearest
  wall or fixture in that plane, compared with the in-plane / out-of-plane
  worst |V − ξ| of the section (the displacement relative to the shaft walls);
- ``neighbour_rope_m`` (optional): rope-to-rope gap to the neighbouring rope,
  compared with the section's radial displacement ``radial_m`` (direction
  unknown, so the orbit radius is the conservative measure; configure half the
  gap if both ropes may swing towards each other);
- ``travelling_cable_m`` (optional): gap to the travelling cable, also
  compared with ``radial_m``.

A clearance is one number for the whole section (the worst point of the rope
against the tightest spot of the shaft). Per section the monitor reports:

- the margin ``clearance − displacement`` of the limiting direction (the
  smallest margin as a fraction of its clearance), the height of the worst
  point, and the smallest margin so far from the running envelopes;
- a level with hysteresis on the margin fraction: WARN below
  ``warn_fraction`` of the clearance, ERROR at contact (margin ≤ 0);
  optionally WARN when the forecast predicts contact on the planned trip;
- the predicted time to first contact: the running envelope's growth rate
  (least squares over ``growth_window_s``) extrapolated to the clearance, and
  separately the forecast's predicted worst amplitude and its time;
- the number of distinct contact events (a contact ends when the margin
  recovers above ``contact_release_fraction`` of the clearance).

Time is injected (``t_s``, the monitor's clock in seconds); ``/twin/forecast``
times ``at_time_s`` are taken on the same clock.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from liftsim_ros.contract import PLANES
from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.levels import WARN, HysteresisLevel, LevelThresholds
from liftsim_ros.monitors.named_inputs import known_names
from liftsim_ros.physics.clearances import Clearances, SectionClearance, parse_clearances

# ---------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SectionEnvelope:
    """One section of ``/twin/rope/envelope`` (m), planes in contract order."""

    worst_m: tuple[float, float]
    worst_z_m: tuple[float, float]
    envelope_m: tuple[float, float]
    radial_m: float


def parse_envelope(names: Sequence[str], values: Sequence[float]) -> dict[str, SectionEnvelope]:
    """Validate ``/twin/rope/envelope`` and group it per section.

    Names are read through the contract's name schema (other well-formed names are skipped,
    malformed ones rejected). Rules: one value per name; no duplicates; every section present
    has all seven entries; displacements finite and >= 0, heights finite.
    """
    got: dict[str, dict[str, float]] = {}
    for parsed, name, v in known_names("/twin/rope/envelope", names, values, "envelope"):
        key = f"{parsed.plane}/{parsed.key}" if parsed.plane else "radial_m"
        if not math.isfinite(v):
            raise ConfigError(f"envelope[{name}]", v, "must be finite")
        if not key.endswith("worst_z_m") and v < 0.0:
            raise ConfigError(f"envelope[{name}]", v, "must be >= 0 m")
        group = got.setdefault(parsed.section, {})
        if key in group:
            raise ConfigError("envelope.name", name, "appears twice")
        group[key] = v
    if not got:
        raise ConfigError("envelope.name", list(names), "no known envelope names")
    out = {}
    for sec, g in got.items():
        need = [f"{p}/{q}" for p in PLANES for q in ("worst_m", "worst_z_m", "envelope_m")] + ["radial_m"]
        missing = [k for k in need if k not in g]
        if missing:
            raise ConfigError("envelope.name", [f"{sec}/{k}" for k in missing], "are missing")
        out[sec] = SectionEnvelope(
            (g["in_plane/worst_m"], g["out_of_plane/worst_m"]),
            (g["in_plane/worst_z_m"], g["out_of_plane/worst_z_m"]),
            (g["in_plane/envelope_m"], g["out_of_plane/envelope_m"]),
            g["radial_m"],
        )
    return out


@dataclass(frozen=True)
class PlaneForecast:
    worst_m: float
    at_time_s: float
    at_car_height_m: float


def parse_forecast(names: Sequence[str], values: Sequence[float]) -> dict[tuple[str, str], PlaneForecast]:
    """Validate ``/twin/forecast`` (``<section>/<plane>/worst_m|at_time_s|at_car_height_m`` through the
    contract's name schema, other well-formed names skipped), finite values."""
    got: dict[tuple[str, str], dict[str, float]] = {}
    for parsed, name, v in known_names("/twin/forecast", names, values, "forecast"):
        if not math.isfinite(v):
            raise ConfigError(f"forecast[{name}]", v, "must be finite")
        g = got.setdefault((parsed.section, parsed.plane), {})
        if parsed.key in g:
            raise ConfigError("forecast.name", name, "appears twice")
        g[parsed.key] = v
    out = {}
    for key, g in got.items():
        if len(g) != 3:
            raise ConfigError("forecast.name", f"{key[0]}/{key[1]}", "needs worst_m, at_time_s and at_car_height_m")
        out[key] = PlaneForecast(g["worst_m"], g["at_time_s"], g["at_car_height_m"])
    return out


# ---------------------------------------------------------------------------
# time to contact
# ---------------------------------------------------------------------------


class GrowthTracker:
    """Growth rate (m/s) of a running envelope: least-squares slope over the last ``window_s``.

    The envelope is a running maximum, so it never shrinks; a drop means it was
    reset and the history restarts.
    """

    def __init__(self, window_s: float = 10.0, min_span_s: float = 1.0):
        self.window_s, self.min_span_s = window_s, min_span_s
        self._t: deque[float] = deque()
        self._v: deque[float] = deque()

    def push(self, t_s: float, value_m: float) -> None:
        if self._t and (value_m < self._v[-1] - 1e-12 or t_s < self._t[-1]):
            self._t.clear()
            self._v.clear()
        if self._t and t_s == self._t[-1]:
            self._v[-1] = value_m
            return
        self._t.append(t_s)
        self._v.append(value_m)
        while self._t and self._t[0] < t_s - self.window_s:
            self._t.popleft()
            self._v.popleft()

    def rate_m_s(self) -> float:
        if len(self._t) < 2 or self._t[-1] - self._t[0] < self.min_span_s:
            return 0.0
        t = np.asarray(self._t)
        v = np.asarray(self._v)
        tc = t - t.mean()
        return float(np.dot(tc, v - v.mean()) / np.dot(tc, tc))

    def time_to_reach_s(self, limit_m: float) -> float:
        """Seconds until the envelope reaches ``limit_m`` at the current rate (0 if there, ∞ if not growing)."""
        if not self._v:
            return math.inf
        now = self._v[-1]
        if now >= limit_m:
            return 0.0
        rate = self.rate_m_s()
        return (limit_m - now) / rate if rate > 1e-9 else math.inf


# ---------------------------------------------------------------------------
# monitor
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ImpactSettings:
    """Level fractions of the clearance, dwell, growth window and forecast use."""

    warn_fraction: float = 0.30
    warn_exit_fraction: float = 0.35
    error_exit_fraction: float = 0.05
    min_dwell_s: float = 2.0
    contact_release_fraction: float = 0.02
    growth_window_s: float = 10.0
    growth_min_span_s: float = 1.0
    forecast_warns: bool = True

    def thresholds(self) -> LevelThresholds:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name != "forecast_warns" and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ConfigError(f.name, v, "must be a finite number >= 0")
        if not self.warn_fraction < 1.0:
            raise ConfigError("warn_fraction", self.warn_fraction, "must be < 1 (a fraction of the clearance)")
        if self.growth_window_s <= self.growth_min_span_s:
            raise ConfigError("growth_window_s", self.growth_window_s, "must exceed growth_min_span_s")
        return LevelThresholds(
            warn_enter=self.warn_fraction,
            warn_exit=self.warn_exit_fraction,
            error_enter=0.0,
            error_exit=self.error_exit_fraction,
            min_dwell_s=self.min_dwell_s,
            higher_is_worse=False,
        ).validated("impact")


@dataclass(frozen=True)
class ImpactStatus:
    """One section's verdict at ``t_s`` (lengths in m, times in s from ``t_s``; ∞ = no contact predicted)."""

    section: str
    level: int
    changed: bool
    direction: str
    clearance_m: float
    displacement_m: float
    margin_m: float
    margin_fraction: float
    worst_z_m: float
    min_margin_since_start_m: float
    time_to_contact_s: float
    forecast_margin_m: float
    forecast_contact_in_s: float
    forecast_contact_car_height_m: float
    in_contact: bool
    contacts: int
    t_s: float


@dataclass
class _SectionState:
    clearance: SectionClearance
    level: HysteresisLevel
    growth: dict[str, GrowthTracker]
    radial_max_m: float = 0.0
    in_contact: bool = False
    contacts: int = 0
    published_level: int = 0


@dataclass
class ImpactMonitor:
    """Margins, levels, time to contact and contact counts of every section with a clearance."""

    clearances: Clearances
    settings: ImpactSettings = field(default_factory=ImpactSettings)

    def __post_init__(self) -> None:
        th = self.settings.thresholds()
        s = self.settings
        self._state = {
            sec: _SectionState(
                c,
                HysteresisLevel(th),
                {d: GrowthTracker(s.growth_window_s, s.growth_min_span_s) for d, _ in c.directions()},
            )
            for sec, c in self.clearances.items()
        }
        self._forecast: dict[tuple[str, str], PlaneForecast] = {}

    @property
    def sections(self) -> tuple[str, ...]:
        return tuple(self._state)

    @property
    def total_contacts(self) -> int:
        return sum(st.contacts for st in self._state.values())

    def set_forecast(self, forecast: Mapping[tuple[str, str], PlaneForecast]) -> None:
        self._forecast = dict(forecast)

    def _forecast_of(self, sec: str, c: SectionClearance, t_s: float) -> tuple[float, float, float]:
        """(smallest forecast margin, seconds to the predicted contact, car height there) of a section."""
        margin, when, height = math.inf, math.inf, math.nan
        for p, plane in enumerate(PLANES):
            fc = self._forecast.get((sec, plane))
            if fc is None or fc.at_time_s < t_s:
                continue
            m = (c.in_plane_m, c.out_of_plane_m)[p] - fc.worst_m
            margin = min(margin, m)
            if m <= 0.0 and fc.at_time_s - t_s < when:
                when, height = fc.at_time_s - t_s, fc.at_car_height_m
        return margin, when, height

    def update(self, t_s: float, envelope: Mapping[str, SectionEnvelope]) -> list[ImpactStatus]:
        """Verdicts of the monitored sections present in ``envelope``."""
        out = []
        for sec, st in self._state.items():
            env = envelope.get(sec)
            if env is None:
                continue
            st.radial_max_m = max(st.radial_max_m, env.radial_m)
            k_big = 0 if env.worst_m[0] >= env.worst_m[1] else 1
            now = {
                "in_plane": (env.worst_m[0], env.envelope_m[0], env.worst_z_m[0]),
                "out_of_plane": (env.worst_m[1], env.envelope_m[1], env.worst_z_m[1]),
                "neighbour_rope": (env.radial_m, st.radial_max_m, env.worst_z_m[k_big]),
                "travelling_cable": (env.radial_m, st.radial_max_m, env.worst_z_m[k_big]),
            }
            best: tuple[float, str, float, float, float] | None = None
            min_since, ttc = math.inf, math.inf
            for d, clr in st.clearance.directions():
                disp, env_max, z = now[d]
                frac = (clr - disp) / clr
                if best is None or frac < best[0]:
                    best = (frac, d, clr, disp, z)
                min_since = min(min_since, clr - env_max)
                g = st.growth[d]
                g.push(t_s, env_max)
                ttc = min(ttc, g.time_to_reach_s(clr))
            assert best is not None
            frac, d, clr, disp, z = best
            margin = clr - disp
            f_margin, f_when, f_height = self._forecast_of(sec, st.clearance, t_s)
            ttc = min(ttc, f_when)
            level = st.level.update(t_s, frac)
            if self.settings.forecast_warns and math.isfinite(f_when):
                level = max(level, WARN)
            if margin <= 0.0 and not st.in_contact:
                st.in_contact = True
                st.contacts += 1
            elif st.in_contact and frac > self.settings.contact_release_fraction:
                st.in_contact = False
            changed = level != st.published_level
            st.published_level = level
            out.append(
                ImpactStatus(
                    sec, level, changed, d, clr, disp, margin, frac, z, min_since, ttc,
                    f_margin, f_when, f_height, st.in_contact, st.contacts, t_s,
                )
            )  # fmt: skip
        return out


def status_values(st: ImpactStatus) -> list[tuple[str, str]]:
    """Diagnostic key-values of one verdict (strings, units in the keys)."""

    def num(x: float, nd: int = 4) -> str:
        return f"{x:.{nd}f}" if math.isfinite(x) else ("inf" if x > 0 else ("-inf" if x < 0 else "nan"))

    return [
        ("direction", st.direction),
        ("clearance_m", num(st.clearance_m)),
        ("displacement_m", num(st.displacement_m)),
        ("margin_m", num(st.margin_m)),
        ("margin_fraction", num(st.margin_fraction)),
        ("worst_z_m", num(st.worst_z_m, 2)),
        ("min_margin_since_start_m", num(st.min_margin_since_start_m)),
        ("time_to_contact_s", num(st.time_to_contact_s, 2)),
        ("forecast_margin_m", num(st.forecast_margin_m)),
        ("forecast_contact_in_s", num(st.forecast_contact_in_s, 2)),
        ("forecast_contact_car_height_m", num(st.forecast_contact_car_height_m, 2)),
        ("in_contact", str(st.in_contact).lower()),
        ("contacts", str(st.contacts)),
    ]


def status_message(st: ImpactStatus) -> str:
    if st.in_contact or st.margin_m <= 0.0:
        return f"contact ({st.direction}) at z = {st.worst_z_m:.1f} m; {st.contacts} contact event(s)"
    msg = f"margin {st.margin_m:.3f} m ({100 * st.margin_fraction:.0f} % of {st.direction} clearance)"
    if math.isfinite(st.forecast_contact_in_s):
        msg += f"; forecast contact in {st.forecast_contact_in_s:.1f} s"
    elif math.isfinite(st.time_to_contact_s):
        msg += f"; contact in {st.time_to_contact_s:.1f} s at the current growth"
    return msg


__all__ = [
    "Clearances",
    "GrowthTracker",
    "ImpactMonitor",
    "ImpactSettings",
    "ImpactStatus",
    "PlaneForecast",
    "SectionClearance",
    "SectionEnvelope",
    "parse_clearances",
    "parse_envelope",
    "parse_forecast",
    "status_message",
    "status_values",
]
