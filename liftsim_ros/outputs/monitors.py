"""The monitors as message-in, message-out components, without a middleware.

Each station wraps a monitor of :mod:`liftsim_ros.monitors` with what its node did around
it: reading the input messages (rejecting and counting bad ones), the publish timer's work
(statuses on ``/diagnostics``, the risk topic, STALE without input) and the immediate publish
on a level change. Inputs and the time are given (``t_ns``, the node's clock or sim time);
every method returns the messages to publish as :data:`~liftsim_ros.outputs.twin.Out`
tuples. The monitor nodes (:mod:`liftsim_ros.nodes`) subscribe and publish them; the batch
runner routes the twin's messages to them on sim time and writes theirs into the bag.

``DEFAULTS`` of each station are its node's ROS parameters (names and defaults); a station
is built from such a mapping (``params``), missing keys taking the default.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import fields
from typing import Any, ClassVar

from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.levels import ERROR, LEVEL_NAMES, OK, STALE, WARN
from liftsim_ros.monitors import impact as im
from liftsim_ros.monitors import resonance as rz
from liftsim_ros.monitors import sway_operation as so
from liftsim_ros.monitors.ride_quality_live import RideQualitySettings, TripResult, TripRideQuality
from liftsim_ros.outputs.twin import Out
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.modes import FrequencyAnalyser, floors_to_avoid, resonance_map
from liftsim_ros.physics.twin_core import PlanProfile, plan_crossings
from liftsim_ros.timeunits import NS_PER_S


def _params(defaults: Mapping[str, Any], params: Mapping[str, Any] | None) -> dict[str, Any]:
    p = dict(defaults)
    for k, v in (params or {}).items():
        if k not in defaults:
            raise ConfigError(k, v, f"unknown parameter; known: {sorted(defaults)}")
        p[k] = v
    return p


def _parent(own_level: int, own_msg: str, children: list[tuple[str, int]]) -> tuple[int, str]:
    """A monitor's own status raised to the worst of its children's (diagnostic_aggregator's parent
    rule, :func:`liftsim_ros.monitors.twin_health.worst_level`), naming the children at that level."""
    from liftsim_ros.monitors.twin_health import worst_level

    level = worst_level([own_level, *(lv for _, lv in children)])
    if level == own_level:
        return own_level, own_msg
    worst = [name for name, lv in children if lv == level] or [name for name, _ in children]
    names = ", ".join(worst[:4]) + (f" and {len(worst) - 4} more" if len(worst) > 4 else "")
    return level, f"{LEVEL_NAMES[level]} in {names}" + ("" if own_msg == "ok" else f"; {own_msg}")


class Station:
    """Common parts: the parameters, the rejection counters, the publish period."""

    NAME = ""
    DEFAULTS: ClassVar[dict[str, Any]] = {}

    def __init__(self, params: Mapping[str, Any] | None = None):
        self.p = _params(self.DEFAULTS, params)
        self.rejected = 0
        self.last_rejection = ""

    @property
    def period_ns(self) -> int:
        rate = float(self.p.get("publish_rate_hz", self.p.get("decision_rate_hz", 1.0)))
        return max(1, round(NS_PER_S / rate))

    def reject(self, topic: str, exc: Exception) -> None:
        self.rejected += 1
        self.last_rejection = f"{topic}: {exc}"

    def publish(self, t_ns: int) -> list[Out]:
        """The publish timer's output at ``t_ns``."""
        raise NotImplementedError


# ---------------------------------------------------------------------------
# resonance
# ---------------------------------------------------------------------------


class ResonanceStation(Station):
    """Resonance risk per section and plane (:mod:`liftsim_ros.monitors.resonance`).

    Inputs ``/twin/rope/frequencies``, ``/building/sway/estimate``, ``/drive/plan``; outputs
    ``/diagnostics`` (``resonance_monitor: <section>/<plane>`` and ``resonance_monitor``) and
    ``/twin/risk/resonance`` (every key, in the monitor's order).
    """

    NAME = "resonance_monitor"
    DEFAULTS: ClassVar[dict[str, Any]] = {
        "warn_band": 0.10, "error_band": 0.03, "warn_exit_band": 0.12, "error_exit_band": 0.04,
        "min_dwell_s": 2.0, "min_sway_amplitude_m": 0.01, "kinds": list(rz.KINDS), "include_car_side": True,
        "publish_rate_hz": 1.0, "stale_after_s": 3.0, "sway_stale_after_s": 5.0, "replan_tolerance": 0.02,
        "publish_on_input": False,
    }  # fmt: skip

    def __init__(self, analyser: FrequencyAnalyser, params: Mapping[str, Any] | None = None):
        super().__init__(params)
        p = self.p
        self.analyser = analyser
        self.monitor = rz.ResonanceMonitor(rz.ResonanceSettings(
            float(p["warn_band"]), float(p["error_band"]), float(p["warn_exit_band"]), float(p["error_exit_band"]),
            float(p["min_dwell_s"]), float(p["min_sway_amplitude_m"]), tuple(p["kinds"]),
            bool(p["include_car_side"]),
        ))  # fmt: skip
        self.freqs: rz.RopeFrequencies | None = None
        self.freqs_ns = 0
        self.sway, self.sway_ns = rz.SwayEstimate.off(), 0
        self.plan: PlanProfile | None = None
        self.plan_sway: tuple[float, float] | None = None
        self.statuses: list[rz.ResonanceStatus] = []
        self.received = 0
        self.crossings = 0
        self.last_rejected = False
        self.crossings_wall_s = 0.0

    def on_frequencies(self, t_ns: int, names: list[str], values: list[float]) -> list[Out]:
        try:
            self.freqs = rz.parse_frequencies(names, values)
        except ConfigError as exc:
            self.last_rejected = True
            self.reject("/twin/rope/frequencies", exc)
            return self.publish(t_ns)
        self.last_rejected = False
        self.freqs_ns = t_ns
        self.received += 1
        self.statuses = self.monitor.update(t_ns / NS_PER_S, self.freqs, self._sway_now(t_ns))
        if bool(self.p["publish_on_input"]) or any(st.changed for st in self.statuses):
            return self.publish(t_ns)
        return []

    def on_sway_estimate(self, t_ns: int, names: list[str], values: list[float]) -> list[Out]:
        try:
            self.sway = rz.parse_sway_estimate(names, values)
            self.sway_ns = t_ns
        except ConfigError as exc:
            self.reject("/building/sway/estimate", exc)
            return []
        self._update_crossings()
        return []

    def on_plan(self, t_ns: int, knots: m.PlanKnots | Exception) -> list[Out]:
        if isinstance(knots, Exception):
            self.reject("/drive/plan", knots)
            return []
        self.plan = PlanProfile(knots.t_s, knots.pos_m, knots.vel_m_s, knots.acc_m_s2)
        self.plan_sway = None
        self._update_crossings()
        return []

    def _update_crossings(self) -> None:
        """Planned crossings for the current sway (recomputed when it moves by > replan_tolerance)."""
        s = self.sway
        if self.plan is None or not self.plan.moving or not s.valid or min(s.freq_hz) <= 0.0:
            self.monitor.clear_plan()
            self.plan_sway = None
            return
        tol = float(self.p["replan_tolerance"])
        old = self.plan_sway
        if old is not None and all(abs(a - b) <= tol * b for a, b in zip(s.freq_hz, old, strict=True)):
            return
        wall0 = time.perf_counter()
        cr = plan_crossings(self.plan, self.analyser, s.freq_hz)  # absolute times (the plan's clock)
        self.crossings_wall_s = time.perf_counter() - wall0
        self.monitor.set_plan_crossings(0.0, cr)
        self.crossings = len(cr)
        self.plan_sway = s.freq_hz

    def _sway_now(self, t_ns: int) -> rz.SwayEstimate:
        fresh = self.sway_ns and (t_ns - self.sway_ns) / NS_PER_S <= float(self.p["sway_stale_after_s"])
        return self.sway if fresh else rz.SwayEstimate.off()

    def publish(self, t_ns: int) -> list[Out]:
        """The periodic output: statuses, the monitor's own status and the risk levels."""
        name = self.NAME
        stale = not self.freqs_ns or (t_ns - self.freqs_ns) / NS_PER_S > float(self.p["stale_after_s"])
        statuses = []
        outs: list[Out] = []
        if stale or not self.statuses:
            for sec, plane in self.monitor.keys:
                statuses.append(m.diagnostic_status(f"{name}: {sec}/{plane}", STALE, "no rope frequencies"))
        else:
            for st in self.statuses:
                statuses.append(m.diagnostic_status(
                    f"{name}: {st.key}", st.level, rz.status_message(st), dict(rz.status_values(st))
                ))  # fmt: skip
            levels = [(st.section, st.plane, st.level) for st in self.statuses]
            outs.append(("/twin/risk/resonance", t_ns, m.resonance_risk_msg(t_ns, levels)))
        sway = self._sway_now(t_ns)
        level, msg = (STALE, "no rope frequencies") if stale else (OK, "ok")
        if self.last_rejected:
            level, msg = WARN, "last frequencies message rejected"
        if not stale and self.statuses:  # the parent is the worst of its children (diagnostic_aggregator)
            level, msg = _parent(level, msg, [(f"{sec}/{pl}", lv) for sec, pl, lv in levels])
        statuses.append(m.diagnostic_status(name, level, msg, {
            "frequencies_received": self.received, "messages_rejected": self.rejected,
            "last_rejection": self.last_rejection, "sway_valid": str(sway.valid).lower(),
            "sway_freq_in_plane_hz": sway.freq_hz[0], "sway_freq_out_of_plane_hz": sway.freq_hz[1],
            "sway_amplitude_in_plane_m": sway.amplitude_m[0], "sway_amplitude_out_of_plane_m": sway.amplitude_m[1],
            "planned_crossings": self.crossings, "crossings_compute_s": self.crossings_wall_s,
        }))  # fmt: skip
        return [("/diagnostics", t_ns, m.diagnostics_msg(t_ns, statuses)), *outs]


# ---------------------------------------------------------------------------
# impact
# ---------------------------------------------------------------------------


class ImpactStation(Station):
    """Rope displacement against the clearances (:mod:`liftsim_ros.monitors.impact`).

    Inputs ``/twin/rope/envelope`` and ``/twin/forecast``; outputs ``/diagnostics``
    (``impact_monitor: <section>`` and ``impact_monitor``) and ``/twin/risk/impact``.
    """

    NAME = "impact_monitor"
    DEFAULTS: ClassVar[dict[str, Any]] = {
        "warn_fraction": 0.30, "warn_exit_fraction": 0.35, "error_exit_fraction": 0.05, "min_dwell_s": 2.0,
        "contact_release_fraction": 0.02, "growth_window_s": 10.0, "growth_min_span_s": 1.0,
        "forecast_warns": True, "publish_rate_hz": 1.0, "stale_after_s": 3.0, "publish_on_input": False,
    }  # fmt: skip

    def __init__(self, clearances: im.Clearances, params: Mapping[str, Any] | None = None):
        super().__init__(params)
        settings = im.ImpactSettings(**{k: self.p[k] for k in im.ImpactSettings.__dataclass_fields__})
        self.monitor = im.ImpactMonitor(clearances, settings)
        self.statuses: list[im.ImpactStatus] = []
        self.env_ns = 0
        self.envelopes = 0
        self.forecasts = 0
        self.last_rejected = False

    def on_envelope(self, t_ns: int, names: list[str], values: list[float]) -> list[Out]:
        try:
            env = im.parse_envelope(names, values)
        except ConfigError as exc:
            self.last_rejected = True
            self.reject("/twin/rope/envelope", exc)
            return self.publish(t_ns)
        self.last_rejected = False
        self.envelopes += 1
        self.env_ns = t_ns
        self.statuses = self.monitor.update(t_ns / NS_PER_S, env)
        if bool(self.p["publish_on_input"]) or any(st.changed for st in self.statuses):
            return self.publish(t_ns)
        return []

    def on_forecast(self, t_ns: int, names: list[str], values: list[float]) -> list[Out]:
        try:
            self.monitor.set_forecast(im.parse_forecast(names, values))
            self.forecasts += 1
        except ConfigError as exc:
            self.reject("/twin/forecast", exc)
        return []

    def publish(self, t_ns: int) -> list[Out]:
        name = self.NAME
        stale = not self.env_ns or (t_ns - self.env_ns) / NS_PER_S > float(self.p["stale_after_s"])
        statuses = []
        outs: list[Out] = []
        if stale or not self.statuses:
            statuses += [m.diagnostic_status(f"{name}: {s}", STALE, "no rope envelope") for s in self.monitor.sections]
        else:
            for st in self.statuses:
                statuses.append(m.diagnostic_status(
                    f"{name}: {st.section}", st.level, im.status_message(st), dict(im.status_values(st))
                ))  # fmt: skip
            rows = [(st.section, st.margin_m, st.level) for st in self.statuses]
            outs.append(("/twin/risk/impact", t_ns, m.impact_risk_msg(t_ns, rows)))
        level, msg = (STALE, "no rope envelope") if stale else (OK, "ok")
        if self.last_rejected:
            level, msg = WARN, "last envelope message rejected"
        if not stale and self.statuses:  # the parent is the worst of its children (diagnostic_aggregator)
            level, msg = _parent(level, msg, [(st.section, st.level) for st in self.statuses])
        statuses.append(m.diagnostic_status(name, level, msg, {
            "sections": ",".join(self.monitor.sections), "contacts": self.monitor.total_contacts,
            "envelopes_received": self.envelopes, "forecasts_received": self.forecasts,
            "messages_rejected": self.rejected, "last_rejection": self.last_rejection,
        }))  # fmt: skip
        return [("/diagnostics", t_ns, m.diagnostics_msg(t_ns, statuses)), *outs]


# ---------------------------------------------------------------------------
# ride quality
# ---------------------------------------------------------------------------


class RideQualityStation(Station):
    """ISO 18738-1 figures of every trip (:mod:`liftsim_ros.monitors.ride_quality_live`).

    Inputs: the car accelerometer (``/twin/car/vibration`` by default, the twin's >= 256 Hz
    record; ``/twin/car/imu`` works too, up-sampled) and ``/drive/state``; outputs
    ``/twin/ride_quality`` at each trip end and ``/diagnostics`` (``ride_quality_monitor``).
    The diagnostic limits are project choices, not ISO values.
    """

    NAME = "ride_quality_monitor"
    DEFAULTS: ClassVar[dict[str, Any]] = {
        **{f.name: getattr(RideQualitySettings(), f.name) for f in fields(RideQualitySettings)},
        "warn_lateral_pk_pk_m_s2": 0.15, "error_lateral_pk_pk_m_s2": 0.30,
        "warn_vertical_pk_pk_m_s2": 0.20, "error_vertical_pk_pk_m_s2": 0.40, "publish_rate_hz": 1.0,
        "imu_topic": "/twin/car/vibration",
    }  # fmt: skip

    def __init__(self, params: Mapping[str, Any] | None = None):
        super().__init__(params)
        settings = {f.name: self.p[f.name] for f in fields(RideQualitySettings)}
        self.tracker = TripRideQuality(RideQualitySettings(**settings))
        self.last: TripResult | None = None

    @property
    def imu_topic(self) -> str:
        return str(self.p["imu_topic"])

    def on_imu(self, t_ns: int, acc_m_s2: tuple[float, float, float]) -> list[Out]:
        self.tracker.add_imu(t_ns / NS_PER_S, *acc_m_s2)
        return []

    def on_drive(self, t_ns: int, now_ns: int, state: tuple[float, float, float, float] | Exception) -> list[Out]:
        """A /drive/state sample stamped ``t_ns`` arriving at ``now_ns``."""
        if isinstance(state, Exception):
            self.tracker.rejected += 1
            self.tracker.last_rejection = f"/drive/state: {state}"
            return []
        result = self.tracker.add_drive(t_ns / NS_PER_S, state[0], state[1])
        if result is None:
            return []
        self.last = result
        return [("/twin/ride_quality", now_ns, m.ride_quality_msg(now_ns, result.values())), *self.publish(now_ns)]

    def level(self) -> tuple[int, str]:
        r = self.last
        if r is None:
            return OK, "no trip yet" if not self.tracker.active else "trip in progress"
        if r.figures is None:
            return WARN, f"last trip not evaluated: {r.error}"
        f, lim = r.figures, self.p
        lat = max((x for x in (f.max_pk_pk_x_m_s2, f.max_pk_pk_y_m_s2) if not math.isnan(x)), default=math.nan)
        vert = f.max_pk_pk_z_m_s2
        level = OK
        for value, key in ((lat, "lateral"), (vert, "vertical")):
            if math.isnan(value):
                continue
            if value > float(lim[f"error_{key}_pk_pk_m_s2"]):
                level = max(level, ERROR)
            elif value > float(lim[f"warn_{key}_pk_pk_m_s2"]):
                level = max(level, WARN)
        return level, f"last trip: lateral {lat:.3f} m/s², vertical {vert:.3f} m/s² max pk-pk" + (
            f" ({r.note})" if r.note else ""
        )

    def publish(self, t_ns: int) -> list[Out]:
        level, msg = self.level()
        values: dict[str, object] = {
            "trips": self.tracker.trips, "trip_active": str(self.tracker.active).lower(),
            "samples_rejected": self.tracker.rejected, "last_rejection": self.tracker.last_rejection,
            "imu_topic": self.imu_topic,
        }  # fmt: skip
        if self.last is not None:
            values.update(dict(self.last.values()))
        st = m.diagnostic_status(self.NAME, level, msg, values)
        return [("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [st]))]


# ---------------------------------------------------------------------------
# sway operation
# ---------------------------------------------------------------------------


class SwayOperationStation(Station):
    """The controller prototype (:mod:`liftsim_ros.monitors.sway_operation`).

    Inputs ``/twin/risk/resonance``, ``/twin/risk/impact``, ``/building/sway/estimate`` and
    ``/drive/state``; at ``decision_rate_hz`` it decides and returns ``/drive/speed_limit`` and
    ``/drive/command`` (when ``enabled``) and its ``/diagnostics`` status (``sway_operation``).
    """

    NAME = "sway_operation"
    DEFAULTS: ClassVar[dict[str, Any]] = {
        **{f.name: getattr(so.SwayOperationSettings(), f.name) for f in fields(so.SwayOperationSettings)},
        "enabled": True, "min_sway_amplitude_m": 0.01, "map_heights": 60, "sway_change_tolerance": 0.02,
        "decision_rate_hz": 2.0, "risk_stale_after_s": 5.0,
    }  # fmt: skip

    def __init__(self, case: LiftCase, params: Mapping[str, Any] | None = None):
        super().__init__(params)
        self.case = case
        p = self.p
        if float(p["normal_speed_m_s"]) <= 0.0:
            p["normal_speed_m_s"] = case.scenario.drive.v_max_m_s
        settings = {f.name: p[f.name] for f in fields(so.SwayOperationSettings)}
        self.op = so.SwayOperation(case.installation.floors_m, so.SwayOperationSettings(**settings))
        self.risk, self.risk_ns = so.RiskSummary.clear(), 0
        self.car: tuple[float, float] | None = None
        self.map_sway: tuple[float, float] | None = None
        self.map_wall_s = 0.0
        self.last_reason = ""

    def on_risk(self, t_ns: int, topic: str, names: list[str], values: list[float]) -> list[Out]:
        try:
            self.risk = self.risk.merged(so.RISK_PARSERS[topic](names, values))
            self.risk_ns = t_ns
        except ConfigError as exc:
            self.reject(topic, exc)
        return []

    def on_drive(self, t_ns: int, state: tuple[float, float, float, float] | Exception) -> list[Out]:
        if isinstance(state, Exception):
            self.reject("/drive/state", state)
        else:
            self.car = (state[0], state[1])
        return []

    def on_sway_estimate(self, t_ns: int, names: list[str], values: list[float]) -> list[Out]:
        try:
            s = rz.parse_sway_estimate(names, values)
        except ConfigError as exc:
            self.reject("/building/sway/estimate", exc)
            return []
        if not s.valid or max(s.amplitude_m) < float(self.p["min_sway_amplitude_m"]):
            self.op.set_floors_to_avoid([])
            self.map_sway = None
            return []
        tol, old = float(self.p["sway_change_tolerance"]), self.map_sway
        if old is not None and all(abs(a - b) <= tol * b for a, b in zip(s.freq_hz, old, strict=True)):
            return []
        wall0 = time.perf_counter()
        rmap = resonance_map(self.case, n_heights=int(self.p["map_heights"]), sway_hz=s.freq_hz)
        self.op.set_floors_to_avoid(floors_to_avoid(rmap, self.case.installation.floors_m, self.op.s.floor_band_m))
        self.map_wall_s, self.map_sway = time.perf_counter() - wall0, s.freq_hz
        return []

    def publish(self, t_ns: int) -> list[Out]:
        """Decide (the decision timer) and report."""
        outs: list[Out] = []
        stale = not self.risk_ns or (t_ns - self.risk_ns) / NS_PER_S > float(self.p["risk_stale_after_s"])
        if self.car is not None:
            d = self.op.update(t_ns / NS_PER_S, self.car[0], self.car[1], self.risk)
            if d.reason:
                self.last_reason = d.reason
            if bool(self.p["enabled"]):
                if d.speed_limit_m_s is not None:
                    outs.append(("/drive/speed_limit", t_ns, m.float64_msg(d.speed_limit_m_s)))
                if d.park_target_m is not None:
                    outs.append(("/drive/command", t_ns, m.float64_msg(d.park_target_m)))
        level, msg = OK, f"{self.op.mode} operation"
        if self.car is None:
            level, msg = STALE, "no drive state"
        elif stale:
            level, msg = WARN, f"{self.op.mode} operation; risk summary stale (monitors silent)"
        st = m.diagnostic_status(self.NAME, level, msg, {
            "mode": self.op.mode, "enabled": str(bool(self.p["enabled"])).lower(),
            "floors_to_avoid_m": ",".join(f"{f:g}" for f in self.op.avoid_m), "park_commands": self.op.commands,
            "max_impact_level": self.risk.max_impact(), "max_resonance_level": self.risk.max_resonance(),
            "last_decision": self.last_reason, "messages_rejected": self.rejected,
            "last_rejection": self.last_rejection, "map_compute_s": self.map_wall_s,
        })  # fmt: skip
        return [*outs, ("/diagnostics", t_ns, m.diagnostics_msg(t_ns, [st]))]


__all__ = ["ImpactStation", "ResonanceStation", "RideQualityStation", "Station", "SwayOperationStation"]
