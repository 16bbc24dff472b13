"""Sway operation: a simple controller prototype acting on the monitors' risk summary.

Building-sway operation as lifts in tall buildings do it: while the ropes are
at risk the car runs at a reduced speed, and a parked car is not left at a
height where its ropes resonate with the building — it is sent to the nearest
safe parking floor.

Policy (all thresholds in :class:`SwayOperationSettings`):

- **speed**: when an impact level reaches ``reduce_on_impact_level`` (default
  WARN: a contact is near or forecast) or a resonance level reaches
  ``reduce_on_resonance_level`` (default ERROR), the speed limit drops to
  ``reduced_speed_m_s``; it returns to ``normal_speed_m_s`` once every level has
  stayed below those thresholds for ``restore_after_s``. A speed limit is
  only emitted when it changes.
- **parking**: with the car at rest (|v| ≤ ``parked_speed_m_s``), if it stands
  within ``floor_band_m`` of a floor to avoid (the floors near a primary or
  parametric crossing for the current sway, from
  :func:`liftsim_ros.physics.modes.floors_to_avoid`), or — when it is not
  already standing at a safe floor — an impact level reaches
  ``park_on_impact_level`` or a resonance level ``park_on_resonance_level``,
  it is sent to the nearest floor that is not to be avoided (and is not where
  it stands). After a command it waits for the
  car to arrive or ``command_hold_s`` before deciding again (no ping-pong).

Pure logic, time injected; the node turns :class:`Decision` into
``/drive/speed_limit`` and ``/drive/command`` messages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

from liftsim_ros.contract import CAR_SIDE
from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.levels import ERROR, OK, WARN
from liftsim_ros.monitors.named_inputs import known_names


@dataclass(frozen=True)
class RiskSummary:
    """``/twin/risk/resonance`` and ``/twin/risk/impact`` grouped: resonance levels per ``section/plane``,
    impact levels and margins (m) per section."""

    resonance: dict[str, int]
    impact: dict[str, int]
    impact_margin_m: dict[str, float]

    @staticmethod
    def clear() -> RiskSummary:
        return RiskSummary({}, {}, {})

    def max_resonance(self) -> int:
        return max(self.resonance.values(), default=OK)

    def max_impact(self) -> int:
        return max(self.impact.values(), default=OK)

    def merged(self, other: RiskSummary) -> RiskSummary:
        """This summary updated by ``other`` (``/twin/risk/resonance`` and ``/twin/risk/impact`` arrive separately)."""
        return RiskSummary(
            {**self.resonance, **other.resonance},
            {**self.impact, **other.impact},
            {**self.impact_margin_m, **other.impact_margin_m},
        )


def _level(name: str, v: float) -> int:
    if v not in (OK, WARN, ERROR):
        raise ConfigError(f"risk[{name}]", v, "a level must be 0, 1 or 2")
    return int(v)


def parse_resonance_risk(names: Sequence[str], values: Sequence[float]) -> RiskSummary:
    """Validate ``/twin/risk/resonance`` (through the contract's name schema): levels 0/1/2 per
    ``<section>/<plane>`` and ``car_side/<plane>``; other well-formed names are skipped."""
    res: dict[str, int] = {}
    for parsed, name, v in known_names("/twin/risk/resonance", names, values, "risk"):
        sec = CAR_SIDE if parsed.key == "car_side_level" else parsed.section
        res[f"{sec}/{parsed.plane}"] = _level(name, v)
    return RiskSummary(res, {}, {})


def parse_impact_risk(names: Sequence[str], values: Sequence[float]) -> RiskSummary:
    """Validate ``/twin/risk/impact`` (through the contract's name schema): ``<section>/level`` 0/1/2,
    ``<section>/margin_m`` not NaN; other well-formed names are skipped."""
    imp: dict[str, int] = {}
    mar: dict[str, float] = {}
    for parsed, name, v in known_names("/twin/risk/impact", names, values, "risk"):
        if parsed.key == "margin_m":
            if math.isnan(v):
                raise ConfigError(f"risk[{name}]", v, "must not be NaN")
            mar[parsed.section] = v
        else:
            imp[parsed.section] = _level(name, v)
    return RiskSummary({}, imp, mar)


#: the risk topics and their readers
RISK_PARSERS = {"/twin/risk/resonance": parse_resonance_risk, "/twin/risk/impact": parse_impact_risk}


@dataclass(frozen=True)
class SwayOperationSettings:
    """Speeds (m/s), level thresholds (0/1/2), times (s) and distances (m) of the policy."""

    normal_speed_m_s: float = 4.0
    reduced_speed_m_s: float = 2.0
    reduce_on_impact_level: int = WARN
    reduce_on_resonance_level: int = ERROR
    park_on_impact_level: int = ERROR
    park_on_resonance_level: int = ERROR
    restore_after_s: float = 60.0
    floor_band_m: float = 5.0
    at_floor_m: float = 0.5
    parked_speed_m_s: float = 0.01
    command_hold_s: float = 30.0

    def validated(self) -> SwayOperationSettings:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name.endswith("_level"):
                if v not in (WARN, ERROR):
                    raise ConfigError(f.name, v, "must be 1 (WARN) or 2 (ERROR)")
            elif isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0.0:
                raise ConfigError(f.name, v, "must be a finite number >= 0")
        if not 0.0 < self.reduced_speed_m_s <= self.normal_speed_m_s:
            rule = f"must be in (0, normal_speed_m_s = {self.normal_speed_m_s}]"
            raise ConfigError("reduced_speed_m_s", self.reduced_speed_m_s, rule)
        return self


@dataclass(frozen=True)
class Decision:
    """What to send now: a new speed limit (m/s) and/or a parking target (m); ``None`` = nothing."""

    speed_limit_m_s: float | None
    park_target_m: float | None
    mode: str  # normal | reduced
    reason: str


class SwayOperation:
    """The policy's state: current speed mode, the last park command, floors to avoid."""

    def __init__(self, floors_m: Sequence[float], settings: SwayOperationSettings | None = None):
        self.s = (settings or SwayOperationSettings()).validated()
        if not floors_m or not all(math.isfinite(f) for f in floors_m):
            raise ConfigError("floors_m", list(floors_m), "must be a non-empty list of finite heights")
        self.floors_m = tuple(float(f) for f in floors_m)
        self.avoid_m: tuple[float, ...] = ()
        self.mode = "normal"
        self._clear_since: float | None = None
        self._speed_sent: float | None = None
        self._park_target: float | None = None
        self._park_sent_s = -math.inf
        self.commands = 0

    def set_floors_to_avoid(self, floors_m: Sequence[float]) -> None:
        self.avoid_m = tuple(float(f) for f in floors_m)

    def safe_floor(self, pos_m: float, exclude_current: bool) -> float | None:
        """Nearest floor not to be avoided (optionally not the one the car stands at)."""
        best = None
        for f in self.floors_m:
            if any(abs(f - a) < 1e-6 for a in self.avoid_m):
                continue
            if exclude_current and abs(f - pos_m) <= self.s.at_floor_m:
                continue
            if best is None or abs(f - pos_m) < abs(best - pos_m):
                best = f
        return best

    def _at_safe_floor(self, pos_m: float) -> bool:
        return any(
            abs(pos_m - f) <= self.s.at_floor_m and not any(abs(f - a) < 1e-6 for a in self.avoid_m)
            for f in self.floors_m
        )

    def _at_risky_height(self, pos_m: float) -> bool:
        return any(abs(pos_m - a) <= self.s.floor_band_m for a in self.avoid_m)

    def update(self, t_s: float, pos_m: float, vel_m_s: float, risk: RiskSummary) -> Decision:
        s = self.s
        imp, res = risk.max_impact(), risk.max_resonance()
        reasons = []
        # -- speed -----------------------------------------------------------
        hazard = imp >= s.reduce_on_impact_level or res >= s.reduce_on_resonance_level
        if hazard:
            self._clear_since = None
            if self.mode != "reduced":
                reasons.append(f"rope risk (impact {imp}, resonance {res}): reduced speed")
            self.mode = "reduced"
        elif self.mode == "reduced":
            if self._clear_since is None:
                self._clear_since = t_s
            if t_s - self._clear_since >= s.restore_after_s:
                self.mode = "normal"
                reasons.append(f"risk clear for {s.restore_after_s} s: normal speed")
        want = s.reduced_speed_m_s if self.mode == "reduced" else s.normal_speed_m_s
        speed = None
        if self._speed_sent is None or want != self._speed_sent:
            speed = self._speed_sent = want
        # -- parking ---------------------------------------------------------
        park = None
        parked = abs(vel_m_s) <= s.parked_speed_m_s
        if self._park_target is not None and parked and abs(pos_m - self._park_target) <= s.at_floor_m:
            self._park_target = None  # arrived
        waiting = self._park_target is not None and t_s - self._park_sent_s < s.command_hold_s
        if parked and not waiting:
            why = []
            if self._at_risky_height(pos_m):
                why.append("parked near a resonant height")
            elif not self._at_safe_floor(pos_m):
                if imp >= s.park_on_impact_level:
                    why.append(f"impact level {imp}")
                if res >= s.park_on_resonance_level:
                    why.append(f"resonance level {res}")
            if why:
                target = self.safe_floor(pos_m, exclude_current=True)
                if target is None:
                    reasons.append("no safe parking floor: " + ", ".join(why))
                else:
                    park = self._park_target = target
                    self._park_sent_s = t_s
                    self.commands += 1
                    reasons.append(f"{', '.join(why)}: parking at {target:.1f} m")
        return Decision(speed, park, self.mode, "; ".join(reasons))


__all__ = [
    "RISK_PARSERS",
    "Decision",
    "RiskSummary",
    "SwayOperation",
    "SwayOperationSettings",
    "parse_impact_risk",
    "parse_resonance_risk",
]
