"""What the monitors found in a run, in words people can read (``liftsim demo``, the report, studies).

The input is the impact and resonance monitors' ``/diagnostics`` statuses (their
key-values: ``direction``, ``clearance_m``, ``displacement_m``, ``margin_m``,
``worst_z_m``, ``contacts`` for impact; ``rope_freq_hz``, ``sway_freq_hz`` for
resonance) and the car height from ``/drive/state``. :func:`findings_from_statuses`
is pure (no ROS, no bag); :func:`read_findings` reads a bag.

An *episode* is a run of WARN/ERROR statuses of one monitored item, from the first
non-OK status to the next OK (or the end of the run). For impact it carries the
worst moment: the rope's displacement toward the obstacle of the limiting direction,
that direction's clearance, and their difference: the *penetration*
(displacement − clearance, > 0 at contact; the model has no wall, so it is how far
the free rope would swing through the obstacle's position) or, before contact, the
*margin* (clearance − displacement).

:class:`Findings` groups the episodes per rope, longest first, and states a
one-line verdict; :class:`RunSummary` is the few numbers two runs are compared by
(contact events, ropes that touched, worst penetration, smallest margin, the time
the car's trips took).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

ROPES = {
    "susp_car": "suspension rope, car side",
    "comp_car": "compensating rope, car side",
    "comp_cw": "compensating rope, counterweight side",
    "susp_cw": "suspension rope, counterweight side",
    "car_side": "car-side ropes with the car (coupled)",
}
OBSTACLES = {
    "in_plane": "the in-plane wall",
    "out_of_plane": "the out-of-plane wall",
    "neighbour_rope": "the neighbouring rope",
    "travelling_cable": "the travelling cable",
}
PLANE_WORDS = {"in_plane": "in-plane", "out_of_plane": "out-of-plane"}
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
IMPACT_PREFIX, RESONANCE_PREFIX = "impact_monitor: ", "resonance_monitor: "


@dataclass(frozen=True)
class Status:
    """One monitor status: ``t_s`` (sim s), ``name`` (``<monitor>: <item>``), level 0..3, message, key-values."""

    t_s: float
    name: str
    level: int
    message: str
    values: Mapping[str, str]


def _num(values: Mapping[str, str], key: str) -> float:
    try:
        return float(values.get(key, "nan"))
    except ValueError:
        return math.nan


@dataclass(frozen=True)
class ImpactEpisode:
    """A WARN/ERROR stretch of one rope section against its clearances (m, s)."""

    section: str
    level: int  # worst level in the episode
    t0_s: float
    t1_s: float
    t_worst_s: float
    car_from_m: float
    car_to_m: float
    car_m: float  # car height at the worst moment
    direction: str  # limiting direction at the worst moment
    displacement_m: float
    clearance_m: float
    worst_z_m: float
    contacts: int  # contact events that began in this episode
    ongoing: bool  # still WARN/ERROR when the run ended

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s

    @property
    def penetration_m(self) -> float:
        """displacement − clearance: > 0 is how far past the obstacle the free rope swung."""
        return self.displacement_m - self.clearance_m

    @property
    def margin_m(self) -> float:
        return self.clearance_m - self.displacement_m

    @property
    def hit(self) -> bool:
        return self.contacts > 0 or self.penetration_m > 0.0

    def describe(self) -> str:
        obstacle = OBSTACLES.get(self.direction, self.direction)
        head = (
            f"{LEVELS.get(self.level, self.level):<5} {self.t0_s:6.1f} -> {self.t1_s:6.1f} s ({self.duration_s:5.1f} s"
            f"{', still on at the end' if self.ongoing else ''}), car {self.car_from_m:5.1f} -> {self.car_to_m:5.1f} m"
        )
        worst = (
            f"worst at {self.t_worst_s:.1f} s, car at {self.car_m:.1f} m: rope {self.displacement_m:.3f} m toward "
            f"{obstacle} (clearance {self.clearance_m:.3f} m) at z {self.worst_z_m:.1f} m, "
        )
        if self.penetration_m > 0.0:
            worst += f"{self.penetration_m:.3f} m past it"
        else:
            frac = self.margin_m / self.clearance_m if self.clearance_m > 0 else math.nan
            worst += f"margin {self.margin_m:.3f} m ({100 * frac:.0f} % of the clearance)"
            if self.level == 1 and frac > 0.3:
                worst += "; warned by the forecast or the growth rate, not by the margin"
        if self.contacts:
            worst += f"; {self.contacts} contact event{'s' if self.contacts != 1 else ''}"
        return f"{head}\n      {worst}"


@dataclass(frozen=True)
class ResonanceEpisode:
    """A WARN/ERROR stretch of one rope and plane near a resonance condition (s, m, Hz)."""

    rope: str  # section or car_side
    plane: str
    level: int
    t0_s: float
    t1_s: float
    t_worst_s: float
    car_from_m: float
    car_to_m: float
    car_m: float
    message: str
    rope_hz: float
    sway_hz: float
    ongoing: bool

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s

    def describe(self) -> str:
        hz = f" (rope {self.rope_hz:.4f} Hz, sway {self.sway_hz:.4f} Hz)" if math.isfinite(self.rope_hz) else ""
        level = LEVELS.get(self.level, str(self.level))
        return (
            f"{level:<5} {self.t0_s:6.1f} -> {self.t1_s:6.1f} s ({self.duration_s:5.1f} s), "
            f"car {self.car_from_m:5.1f} -> {self.car_to_m:5.1f} m: {self.message}{hz}"
        )


@dataclass(frozen=True)
class RunSummary:
    """The numbers two runs are compared by."""

    contacts: int  # contact events, all ropes
    ropes_hit: int
    ropes_monitored: int
    worst_penetration_m: float  # largest displacement − clearance over the run (<= 0: no contact)
    worst_penetration_rope: str
    smallest_margin_m: float  # smallest margin of a rope that never touched (nan: every rope touched)
    smallest_margin_rope: str
    time_in_contact_s: float  # summed over ropes: time in impact ERROR
    trip_time_s: float  # first departure to last arrival of the car (nan: it never moved)
    end_height_m: float  # where the car stood at the end


@dataclass
class Findings:
    impact: list[ImpactEpisode]
    resonance: list[ResonanceEpisode]
    monitored: list[str]  # sections the impact monitor reported on
    min_margin: dict[str, tuple[float, float, float, str]]  # section -> (margin m, t s, car m, direction)
    contacts: dict[str, int]  # section -> contact events over the run
    trip_time_s: float = math.nan
    end_height_m: float = math.nan
    t_end_s: float = math.nan
    first_contact: dict[str, tuple[float, float, str]] = field(default_factory=dict)  # section -> (t, car, dir)

    # -- grouping ------------------------------------------------------------------
    def ropes_hit(self) -> list[str]:
        """Sections that touched an obstacle, in the order of their first contact."""
        return sorted(self.first_contact, key=lambda s: self.first_contact[s][0])

    def impact_by_rope(self) -> list[tuple[str, list[ImpactEpisode]]]:
        """Per section, its episodes longest first; sections with the longest total time first."""
        groups: dict[str, list[ImpactEpisode]] = {}
        for ep in self.impact:
            groups.setdefault(ep.section, []).append(ep)
        out = [(s, sorted(g, key=lambda e: -e.duration_s)) for s, g in groups.items()]
        return sorted(out, key=lambda sg: -sum(e.duration_s for e in sg[1]))

    def resonance_by_rope(self) -> list[tuple[str, list[ResonanceEpisode]]]:
        groups: dict[str, list[ResonanceEpisode]] = {}
        for ep in self.resonance:
            groups.setdefault(f"{ep.rope}/{ep.plane}", []).append(ep)
        out = [(k, sorted(g, key=lambda e: -e.duration_s)) for k, g in groups.items()]
        return sorted(out, key=lambda kg: -sum(e.duration_s for e in kg[1]))

    # -- words -----------------------------------------------------------------------
    def verdict(self) -> str:
        """One line: how many ropes hit what, which first, when and where the car was."""
        n = len(self.monitored)
        hit = self.ropes_hit()
        if not n:
            return "no impact monitor status recorded: nothing can be said about the walls"
        if hit:
            first = hit[0]
            t, car, d = self.first_contact[first]
            total = sum(self.contacts.values())
            what = []
            for sec in hit:
                obstacle = OBSTACLES.get(self.first_contact[sec][2], "an obstacle")
                if obstacle not in what:
                    what.append(obstacle)
            return (
                f"{len(hit)} of {n} ropes hit {_and(what)} on this trip ({total} contact event"
                f"{'s' if total != 1 else ''}); first the {ROPES.get(first, first)}, at {t:.1f} s with the car "
                f"at {car:.0f} m, against {OBSTACLES.get(d, d)}"
            )
        s = self.summary()
        return (
            f"no rope reached an obstacle on this trip ({n} rope{'s' if n != 1 else ''} monitored); smallest margin "
            f"{s.smallest_margin_m:.3f} m ({s.smallest_margin_rope})"
        )

    def summary(self) -> RunSummary:
        hit = self.ropes_hit()
        pen, pen_rope = -math.inf, "-"
        for sec, (marg, _, _, d) in self.min_margin.items():
            if -marg > pen:
                pen, pen_rope = -marg, f"{ROPES.get(sec, sec)}, toward {OBSTACLES.get(d, d)}"
        clear = {s: v for s, v in self.min_margin.items() if s not in hit}
        if clear:
            sec = min(clear, key=lambda s: clear[s][0])
            marg, t, car, d = clear[sec]
            small, small_rope = marg, f"{ROPES.get(sec, sec)}, toward {OBSTACLES.get(d, d)}, {t:.1f} s, car {car:.0f} m"
        else:
            small, small_rope = math.nan, "every rope touched"
        in_contact = sum(e.duration_s for e in self.impact if e.level >= 2)
        return RunSummary(
            sum(self.contacts.values()), len(hit), len(self.monitored), pen, pen_rope, small, small_rope,
            in_contact, self.trip_time_s, self.end_height_m,
        )  # fmt: skip

    def text(self, per_rope: int = 3) -> str:
        """The findings as console text: verdict, impact per rope (longest first), resonance per rope."""
        lines = [f"verdict: {self.verdict()}"]
        if self.impact:
            lines += [
                "",
                "rope against walls and neighbours (impact monitor), per rope, longest episode first.",
                "  'rope X m toward' is the rope's displacement relative to the shaft; 'past it' = displacement -"
                " clearance",
                "  (the model has no wall: how far the free rope would swing through the obstacle's position):",
            ]
            for sec, eps in self.impact_by_rope():
                errors = sum(1 for e in eps if e.level >= 2)
                warns = len(eps) - errors
                lines.append(
                    f"  {ROPES.get(sec, sec)}: {len(eps)} episode{'s' if len(eps) != 1 else ''} ({errors} ERROR, "
                    f"{warns} WARN), {_n(self.contacts.get(sec, 0), 'contact event')}, "
                    f"{sum(e.duration_s for e in eps if e.level >= 2):.1f} s at ERROR (touching)"
                )
                for ep in eps[:per_rope]:
                    lines.append("    " + ep.describe())
                if len(eps) > per_rope:
                    lines.append(f"    ... and {len(eps) - per_rope} shorter episode(s)")
        elif self.monitored:
            lines.append("impact monitor: every rope stayed clear of the walls (all OK)")
        if self.resonance:
            lines += ["", "resonance (a rope's natural frequency meets the sway's), per rope and plane, longest first:"]
            for key, reps in self.resonance_by_rope():
                rope, plane = key.split("/", 1)
                lines.append(f"  {ROPES.get(rope, rope)}, {PLANE_WORDS.get(plane, plane)}: {len(reps)} episode(s)")
                for rep in reps[:per_rope]:
                    lines.append("    " + rep.describe())
                if len(reps) > per_rope:
                    lines.append(f"    ... and {len(reps) - per_rope} shorter episode(s)")
        else:
            lines.append("resonance monitor: no rope near a resonance condition (all OK)")
        return "\n".join(lines)


def _m(x: float, signed: bool = False) -> str:
    return "-" if not math.isfinite(x) else (f"{x:+.3f}" if signed else f"{x:.3f}")


def comparison_rows(runs: Sequence[tuple[str, RunSummary]]) -> list[list[str]]:
    """The comparison table of runs (first = the reference): a header row, then one row per figure.

    The console and the HTML report print these same strings.
    """
    ref = runs[0][1]
    rows = [["", *(label for label, _ in runs)]]

    def row(name: str, cell: Callable[[RunSummary], str]) -> None:
        rows.append([name, *(cell(r) for _, r in runs)])

    row("contact events (all ropes)", lambda r: str(r.contacts))
    row("ropes that touched", lambda r: f"{r.ropes_hit} of {r.ropes_monitored}")
    row("worst penetration, displacement - clearance (m)", lambda r: _m(r.worst_penetration_m) if
        r.worst_penetration_m > 0 else "none")  # fmt: skip
    row("smallest margin of a rope that stayed clear (m)", lambda r: _m(r.smallest_margin_m))
    row("time at ERROR, summed over ropes (s)", lambda r: f"{r.time_in_contact_s:.1f}")
    row("trip time, first departure to last arrival (s)", lambda r: f"{r.trip_time_s:.1f}")
    row("trip time lost against the first run (s)", lambda r: "-" if r is ref else
        f"{r.trip_time_s - ref.trip_time_s:+.1f}")  # fmt: skip
    row("car at the end (m)", lambda r: f"{r.end_height_m:.1f}")
    return rows


def format_table(rows: Sequence[Sequence[str]]) -> str:
    """Rows of strings as aligned console text (first column left, the others right)."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join(
        "  ".join(c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(r)) for r in rows
    )


def _n(n: int, what: str) -> str:
    return f"{n} {what}{'s' if n != 1 else ''}"


def _and(words: list[str]) -> str:
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


# ---------------------------------------------------------------------------------------
# building the findings
# ---------------------------------------------------------------------------------------


class _CarHeight:
    """Car height (m) at a time (s), linear between ``/drive/state`` samples; nan without any."""

    def __init__(self, t_s: np.ndarray, h_m: np.ndarray):
        self.t, self.h = t_s, h_m

    def __call__(self, t_s: float) -> float:
        return float(np.interp(t_s, self.t, self.h)) if self.t.size else math.nan


def trip_time(heights: tuple[ArrayLike, ArrayLike], v_moving_m_s: float = 0.01) -> tuple[float, float]:
    """(first departure to last arrival of the car in s, or nan if it never moved; final height m)."""
    t, h = np.asarray(heights[0], dtype=float), np.asarray(heights[1], dtype=float)
    if t.size < 2:
        return math.nan, float(h[-1]) if h.size else math.nan
    v = np.gradient(h, t)
    moving = np.flatnonzero(np.abs(v) > v_moving_m_s)
    if moving.size == 0:
        return math.nan, float(h[-1])
    return float(t[moving[-1]] - t[moving[0]]), float(h[-1])


@dataclass
class _Open:
    """An episode being collected."""

    item: str
    impact: bool
    t0: float
    level: int
    worst_status: Status
    contacts0: int
    t1: float = math.nan
    worst: float = math.inf
    contacts1: int = 0
    ongoing: bool = False


def _badness(st: Status, impact: bool) -> float:
    """Smaller is worse: the margin (m) for impact, |detuning| for resonance."""
    v = _num(st.values, "margin_m") if impact else abs(_num(st.values, "detuning"))
    return v if math.isfinite(v) else math.inf


def findings_from_statuses(
    statuses: Iterable[Status], heights: tuple[ArrayLike, ArrayLike] = ((), ())
) -> Findings:
    """Episodes from monitor statuses in time order; ``heights`` = (t_s, car height m) of ``/drive/state``."""
    ht = (np.asarray(heights[0], dtype=float), np.asarray(heights[1], dtype=float))
    car = _CarHeight(*ht)
    open_: dict[str, _Open] = {}
    done: list[_Open] = []
    monitored: list[str] = []
    min_margin: dict[str, tuple[float, float, float, str]] = {}
    contacts: dict[str, int] = {}
    first_contact: dict[str, tuple[float, float, str]] = {}
    t_last = math.nan
    for st in statuses:
        t_last = st.t_s if not math.isfinite(t_last) else max(t_last, st.t_s)
        is_impact = st.name.startswith(IMPACT_PREFIX)
        if not (is_impact or st.name.startswith(RESONANCE_PREFIX)):
            continue
        item = st.name.split(": ", 1)[1]
        before = contacts.get(item, 0)
        if is_impact:
            if "/" in item:
                continue
            if item not in monitored:
                monitored.append(item)
            direction = st.values.get("direction", "?")
            marg = _num(st.values, "margin_m")
            if math.isfinite(marg) and (item not in min_margin or marg < min_margin[item][0]):
                min_margin[item] = (marg, st.t_s, car(st.t_s), direction)
            n_c = _num(st.values, "contacts")
            n = int(n_c) if math.isfinite(n_c) else 0
            if n > before and item not in first_contact:
                first_contact[item] = (st.t_s, car(st.t_s), direction)
            contacts[item] = max(before, n)
        elif "/" not in item:  # the resonance monitor's parent status
            continue
        cur = open_.get(st.name)
        if st.level in (1, 2):
            if cur is None:
                cur = open_[st.name] = _Open(item, is_impact, st.t_s, st.level, st, before)
            cur.t1 = st.t_s
            cur.level = max(cur.level, st.level)
            bad = _badness(st, is_impact)
            if bad < cur.worst or (cur.worst == math.inf and cur.worst_status is st):
                cur.worst, cur.worst_status = bad, st
            cur.contacts1 = contacts.get(item, 0)
        elif cur is not None:
            cur.t1 = st.t_s
            done.append(open_.pop(st.name))
    for cur in open_.values():
        cur.ongoing = True
        done.append(cur)
    impact: list[ImpactEpisode] = []
    resonance: list[ResonanceEpisode] = []
    for ep in sorted(done, key=lambda e: e.t0):
        w = ep.worst_status
        t1 = ep.t1 if math.isfinite(ep.t1) else ep.t0
        if ep.impact:
            impact.append(ImpactEpisode(
                ep.item, ep.level, ep.t0, t1, w.t_s, car(ep.t0), car(t1), car(w.t_s),
                w.values.get("direction", "?"), _num(w.values, "displacement_m"), _num(w.values, "clearance_m"),
                _num(w.values, "worst_z_m"), ep.contacts1 - ep.contacts0, ep.ongoing,
            ))  # fmt: skip
        else:
            rope, plane = ep.item.split("/", 1)
            resonance.append(ResonanceEpisode(
                rope, plane, ep.level, ep.t0, t1, w.t_s, car(ep.t0), car(t1), car(w.t_s), w.message,
                _num(w.values, "rope_freq_hz"), _num(w.values, "sway_freq_hz"), ep.ongoing,
            ))  # fmt: skip
    trip_s, end_m = trip_time(ht)
    return Findings(impact, resonance, monitored, min_margin, contacts, trip_s, end_m, t_last, first_contact)


def _level(raw: object) -> int:
    if isinstance(raw, (bytes, bytearray)):
        return int.from_bytes(raw, "little")
    return int(raw)  # type: ignore[call-overload]


def read_findings(bag: str | Path) -> Findings:
    """The findings of a bag's ``/diagnostics`` (header stamps) and ``/drive/state``."""
    from liftsim_ros.io import BagReader
    from liftsim_ros.io.cdr import deserialize

    statuses: list[Status] = []
    t_h: list[float] = []
    h: list[float] = []
    with BagReader(bag) as reader:
        for msg in reader.messages(topics=["/diagnostics", "/drive/state"]):
            obj = deserialize(msg.data, msg.type_name)
            stamp = obj.header.stamp
            t = float(stamp.sec) + 1e-9 * float(stamp.nanosec)
            if msg.topic == "/drive/state":
                if obj.points:
                    t_h.append(t)
                    h.append(float(obj.points[0].positions[0]))
                continue
            for st in obj.status:
                if st.name.startswith((IMPACT_PREFIX, RESONANCE_PREFIX)):
                    kv = {k.key: k.value for k in st.values}
                    statuses.append(Status(t, st.name, _level(st.level), st.message, kv))
    statuses.sort(key=lambda s: s.t_s)
    order = np.argsort(np.asarray(t_h)) if t_h else np.zeros(0, dtype=int)
    return findings_from_statuses(statuses, (np.asarray(t_h)[order], np.asarray(h)[order]))


__all__ = [
    "OBSTACLES",
    "ROPES",
    "Findings",
    "ImpactEpisode",
    "ResonanceEpisode",
    "RunSummary",
    "Status",
    "comparison_rows",
    "findings_from_statuses",
    "format_table",
    "read_findings",
    "trip_time",
]
