"""Resonance risk of every rope section and plane (docs/model.md §7).

For each section, plane and rope mode n, with the sway frequency f_s of that
plane (from the live sway estimate) and the instantaneous rope frequency f_n
(from the twin), three conditions are checked, each as a relative detuning
(0 = exactly met):

- primary, f_s ≈ f_n:            d = |f_n − f_s| / f_s
- parametric, f_s ≈ 2 f_n:       d = |2 f_n − f_s| / f_s
- 2:1 autoparametric, f_v ≈ 2 f_n with f_s ≈ f_v (f_v a vertical frequency):
  d = max(|2 f_n − f_v| / f_v, |f_v − f_s| / f_s) — both must hold.

The worst (smallest) detuning over modes, kinds and vertical modes is the
section/plane's figure; a :class:`~liftsim_ros.monitors.levels.HysteresisLevel`
turns it into OK/WARN/ERROR with relative bands (default WARN within 10 %,
ERROR within 3 %, exits at 12 % / 4 %). No sway (estimate invalid or amplitude
below ``min_sway_amplitude_m``) means no excitation: d = ∞.

Along the planned trip, :func:`~liftsim_ros.physics.twin_core.plan_crossings`
gives the times and car heights where primary/parametric conditions are met;
:class:`ResonanceMonitor` keeps them on the monitor's clock and reports the
next one per section and plane.

Input names follow the topic contract (``/twin/rope/frequencies``,
``/building/sway/estimate``); :func:`parse_frequencies` and
:func:`parse_sway_estimate` validate a message's names and values and raise
:class:`~liftsim_ros.errors.ConfigError` naming the field, the value and the rule.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from liftsim_ros.contract import CAR_SIDE, PLANES, SECTIONS
from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.levels import OK, HysteresisLevel, LevelThresholds
from liftsim_ros.monitors.named_inputs import known_names

KINDS = ("primary", "parametric", "autoparametric")

_SWAY_NAMES = ("in_plane/freq_hz", "in_plane/amplitude_m", "out_of_plane/freq_hz", "out_of_plane/amplitude_m", "valid")


# ---------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RopeFrequencies:
    """Instantaneous frequencies (Hz): ``lateral[(section, plane)]`` by mode (f1 first), ``vertical`` by mode.

    ``section`` is one of the contract's sections or ``car_side`` (the coupled
    suspension + car + compensating system).
    """

    lateral: dict[tuple[str, str], tuple[float, ...]]
    vertical: tuple[float, ...] = ()


@dataclass(frozen=True)
class SwayEstimate:
    """Dominant sway per plane (Hz, m) in contract plane order, and whether the estimate is valid."""

    freq_hz: tuple[float, float]
    amplitude_m: tuple[float, float]
    valid: bool

    @staticmethod
    def off() -> SwayEstimate:
        return SwayEstimate((0.0, 0.0), (0.0, 0.0), False)


def parse_frequencies(names: Sequence[str], values: Sequence[float]) -> RopeFrequencies:
    """Validate ``/twin/rope/frequencies`` (JointState name/position) and group it.

    Names are read through the contract's name schema: ``<section>/<plane>/f<n>_hz``,
    ``car_side/<plane>/f<n>_hz`` and ``vertical/f<n>_hz`` are used, other well-formed names
    are skipped (a newer twin's extra fields), malformed names rejected. Rules: one value per
    name; no duplicates; modes of every group numbered 1..N without gaps; every used value
    finite and > 0.
    """
    lat: dict[tuple[str, str], dict[int, float]] = {}
    vert: dict[int, float] = {}
    for parsed, name, v in known_names("/twin/rope/frequencies", names, values, "frequencies"):
        if not (math.isfinite(v) and v > 0.0):
            raise ConfigError(f"frequencies[{name}]", v, "must be a finite frequency > 0 Hz")
        if parsed.key == "vertical_hz":
            group = vert
        else:
            sec = CAR_SIDE if parsed.key == "car_side_hz" else parsed.section
            group = lat.setdefault((sec, parsed.plane), {})
        if parsed.n in group:
            raise ConfigError("frequencies.name", name, "appears twice")
        group[parsed.n] = v

    def ordered(key: str, g: dict[int, float]) -> tuple[float, ...]:
        if sorted(g) != list(range(1, len(g) + 1)):
            raise ConfigError("frequencies.name", f"{key}/f{sorted(g)}_hz", "modes must be numbered 1..N without gaps")
        return tuple(g[k] for k in range(1, len(g) + 1))

    if not lat and not vert:
        raise ConfigError("frequencies.name", list(names), "no known frequency names")
    return RopeFrequencies(
        {k: ordered(f"{k[0]}/{k[1]}", g) for k, g in lat.items()},
        ordered("vertical", vert) if vert else (),
    )


def parse_sway_estimate(names: Sequence[str], values: Sequence[float]) -> SwayEstimate:
    """Validate ``/building/sway/estimate`` (the one rule every reader uses): the contract's five
    names in any order (other well-formed names skipped), ``valid`` 0 or 1; when valid, finite
    frequencies and amplitudes >= 0 (an invalid estimate's values are ignored)."""
    got: dict[str, float] = {}
    for _parsed, name, v in known_names("/building/sway/estimate", names, values, "sway_estimate"):
        if name in got:
            raise ConfigError("sway_estimate.name", name, "appears twice")
        got[name] = v
    missing = [n for n in _SWAY_NAMES if n not in got]
    if missing:
        raise ConfigError("sway_estimate.name", missing, "are missing")
    if got["valid"] not in (0.0, 1.0):
        raise ConfigError("sway_estimate[valid]", got["valid"], "must be 0 or 1")
    if got["valid"] == 0.0:  # an invalid estimate may carry NaN or zeros: no sway known
        return SwayEstimate.off()
    for n in _SWAY_NAMES[:4]:
        if not math.isfinite(got[n]):
            raise ConfigError(f"sway_estimate[{n}]", got[n], "must be finite when valid = 1")
    for n in _SWAY_NAMES[:4]:
        if got[n] < 0.0:
            raise ConfigError(f"sway_estimate[{n}]", got[n], "must be >= 0")
    return SwayEstimate(
        (got["in_plane/freq_hz"], got["out_of_plane/freq_hz"]),
        (got["in_plane/amplitude_m"], got["out_of_plane/amplitude_m"]),
        got["valid"] == 1.0,
    )


# ---------------------------------------------------------------------------
# conditions
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Condition:
    """The closest resonance condition of one section/plane: kind, rope mode and the frequencies involved.

    ``detuning`` is the relative distance from the condition (0 = met, ∞ = no
    sway); ``ratio`` is f_s / f_n; ``vertical_hz`` is the vertical frequency of
    an autoparametric condition (NaN otherwise).
    """

    kind: str
    mode: int
    rope_hz: float
    sway_hz: float
    detuning: float
    ratio: float
    vertical_hz: float = math.nan


NO_CONDITION = Condition("none", 0, math.nan, math.nan, math.inf, math.nan)


def closest_condition(
    rope_hz: Sequence[float], sway_hz: float, vertical_hz: Sequence[float] = (), kinds: Iterable[str] = KINDS
) -> Condition:
    """The condition with the smallest detuning over modes, kinds and vertical modes (see module docstring)."""
    if not (math.isfinite(sway_hz) and sway_hz > 0.0):
        return NO_CONDITION
    kinds = tuple(kinds)
    best = NO_CONDITION
    for k, fn in enumerate(rope_hz, start=1):
        cands: list[Condition] = []
        ratio = sway_hz / fn
        if "primary" in kinds:
            cands.append(Condition("primary", k, fn, sway_hz, abs(fn - sway_hz) / sway_hz, ratio))
        if "parametric" in kinds:
            cands.append(Condition("parametric", k, fn, sway_hz, abs(2.0 * fn - sway_hz) / sway_hz, ratio))
        if "autoparametric" in kinds:
            for fv in vertical_hz:
                d = max(abs(2.0 * fn - fv) / fv, abs(fv - sway_hz) / sway_hz)
                cands.append(Condition("autoparametric", k, fn, sway_hz, d, ratio, fv))
        for c in cands:
            if c.detuning < best.detuning:
                best = c
    return best


# ---------------------------------------------------------------------------
# monitor
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ResonanceSettings:
    """Relative bands (fractions of the sway frequency), dwell, and what counts as sway.

    WARN within ``warn_band``, ERROR within ``error_band``; the levels are left
    beyond ``warn_exit_band`` / ``error_exit_band`` after ``min_dwell_s``.
    """

    warn_band: float = 0.10
    error_band: float = 0.03
    warn_exit_band: float = 0.12
    error_exit_band: float = 0.04
    min_dwell_s: float = 2.0
    min_sway_amplitude_m: float = 0.01
    kinds: tuple[str, ...] = KINDS
    include_car_side: bool = True

    def thresholds(self) -> LevelThresholds:
        for name in ("warn_band", "error_band", "warn_exit_band", "error_exit_band", "min_sway_amplitude_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ConfigError(name, v, "must be a finite number >= 0")
        for k in self.kinds:
            if k not in KINDS:
                raise ConfigError("kinds", k, f"must be among {KINDS}")
        return LevelThresholds(
            warn_enter=self.warn_band,
            warn_exit=self.warn_exit_band,
            error_enter=self.error_band,
            error_exit=self.error_exit_band,
            min_dwell_s=self.min_dwell_s,
            higher_is_worse=False,
        ).validated("resonance")


@dataclass(frozen=True)
class PlannedCrossing:
    """A resonance condition the planned trip passes: absolute time on the monitor's clock (s), car height (m)."""

    t_s: float
    car_height_m: float
    section: str
    plane: str
    mode: int
    kind: str


@dataclass(frozen=True)
class ResonanceStatus:
    """One section/plane's verdict at time ``t_s``."""

    section: str
    plane: str
    level: int
    changed: bool
    condition: Condition
    sway_amplitude_m: float
    next_crossing: PlannedCrossing | None
    t_s: float

    @property
    def key(self) -> str:
        return f"{self.section}/{self.plane}"


@dataclass
class ResonanceMonitor:
    """Feeds frequencies and the sway estimate through per-section/plane hysteresis."""

    settings: ResonanceSettings = field(default_factory=ResonanceSettings)

    def __post_init__(self) -> None:
        th = self.settings.thresholds()
        secs = (*SECTIONS, CAR_SIDE) if self.settings.include_car_side else SECTIONS
        self.keys: tuple[tuple[str, str], ...] = tuple((s, p) for s in secs for p in PLANES)
        self._levels = {k: HysteresisLevel(th) for k in self.keys}
        self._crossings: list[PlannedCrossing] = []

    def set_plan_crossings(
        self, plan_start_s: float, crossings: Iterable[tuple[float, float, str, str, int, str]]
    ) -> None:
        """Store :func:`plan_crossings` output (times relative to the plan's start ``plan_start_s``)."""
        items = (PlannedCrossing(plan_start_s + t, h, s, p, int(n), kind) for t, h, s, p, n, kind in crossings)
        self._crossings = sorted(items, key=lambda c: c.t_s)

    def clear_plan(self) -> None:
        self._crossings = []

    def next_crossing(self, section: str, plane: str, t_s: float) -> PlannedCrossing | None:
        for c in self._crossings:
            if c.t_s >= t_s and c.section == section and c.plane == plane:
                return c
        return None

    def update(self, t_s: float, freqs: RopeFrequencies, sway: SwayEstimate) -> list[ResonanceStatus]:
        """One verdict per section/plane. Groups missing from ``freqs`` count as no condition."""
        out = []
        for (sec, plane), lvl in self._levels.items():
            p = PLANES.index(plane)
            amp = sway.amplitude_m[p]
            active = sway.valid and amp >= self.settings.min_sway_amplitude_m
            cond = NO_CONDITION
            rope = freqs.lateral.get((sec, plane))
            if active and rope:
                cond = closest_condition(rope, sway.freq_hz[p], freqs.vertical, self.settings.kinds)
            level = lvl.update(t_s, cond.detuning)
            out.append(
                ResonanceStatus(
                    sec, plane, level, lvl.changed, cond, amp if sway.valid else 0.0,
                    self.next_crossing(sec, plane, t_s), t_s,
                )
            )  # fmt: skip
        return out

    def levels(self) -> dict[str, int]:
        return {f"{s}/{p}": lv.level for (s, p), lv in self._levels.items()}


def status_values(st: ResonanceStatus) -> list[tuple[str, str]]:
    """Diagnostic key-values of one verdict (strings, units in the keys)."""
    c = st.condition
    kv = [
        ("kind", c.kind),
        ("mode", str(c.mode)),
        ("rope_freq_hz", f"{c.rope_hz:.4f}"),
        ("sway_freq_hz", f"{c.sway_hz:.4f}"),
        ("ratio_sway_to_rope", f"{c.ratio:.4f}"),
        ("detuning", f"{c.detuning:.4f}"),
        ("sway_amplitude_m", f"{st.sway_amplitude_m:.4f}"),
    ]
    if c.kind == "autoparametric":
        kv.append(("vertical_freq_hz", f"{c.vertical_hz:.4f}"))
    nc = st.next_crossing
    if nc is not None:
        kv += [
            ("next_crossing_in_s", f"{nc.t_s - st.t_s:.2f}"),
            ("next_crossing_car_height_m", f"{nc.car_height_m:.2f}"),
            ("next_crossing_kind", nc.kind),
            ("next_crossing_mode", str(nc.mode)),
        ]
    return kv


def status_message(st: ResonanceStatus) -> str:
    c = st.condition
    if not math.isfinite(c.detuning):
        return "no sway excitation"
    if st.level == OK:
        return f"clear of resonance (closest {c.kind} mode {c.mode}, {100 * c.detuning:.1f} % off)"
    return f"{c.kind} resonance of mode {c.mode}: {100 * c.detuning:.1f} % off"


__all__ = [
    "CAR_SIDE",
    "KINDS",
    "NO_CONDITION",
    "Condition",
    "PlannedCrossing",
    "ResonanceMonitor",
    "ResonanceSettings",
    "ResonanceStatus",
    "RopeFrequencies",
    "SwayEstimate",
    "closest_condition",
    "parse_frequencies",
    "parse_sway_estimate",
    "status_message",
    "status_values",
]
