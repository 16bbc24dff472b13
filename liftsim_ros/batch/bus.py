"""An in-process bus: the batch runner's messages reach the monitor stations as they would on DDS.

:class:`MonitorBus` wraps the runner's ``emit(topic, t_ns, msg)``: every message goes out
(to the bag) and, if a station listens to its topic, into that station at the same sim time;
the stations' own messages (``/twin/risk/*``, ``/twin/ride_quality``, ``/diagnostics``, the
sway operation's drive commands) go out the same way. :meth:`MonitorBus.tick` runs the
stations' publish timers at their periods on sim time. The stations are those of
:mod:`liftsim_ros.outputs.monitors`, the code the monitor nodes run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from liftsim_ros.io import messages as m
from liftsim_ros.levels import STALE
from liftsim_ros.monitors.ride_quality_live import TripResult
from liftsim_ros.outputs.monitors import (
    ImpactStation,
    ResonanceStation,
    RideQualityStation,
    Station,
    SwayOperationStation,
)
from liftsim_ros.outputs.twin import Out
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.modes import FrequencyAnalyser

Emit = Callable[[str, int, Any], None]
Handler = Callable[[int, Any], list[Out]]


@dataclass(frozen=True)
class MonitorOptions:
    """Which monitors run in a batch run, and their parameters (a node's ROS parameter names).

    ``sway_operation`` runs the controller prototype; in :func:`~liftsim_ros.batch.runner.simulate` its
    speed limits and park commands replan the drive (resim replays the recorded drive: there they are
    only recorded).
    """

    resonance: bool = True
    impact: bool = True
    ride_quality: bool = True
    sway_operation: bool = False
    params: Mapping[str, Mapping[str, Any]] | None = None

    def of(self, name: str) -> Mapping[str, Any]:
        return (self.params or {}).get(name, {})


class MonitorBus:
    """Routes messages to the monitor stations (see the module docstring)."""

    def __init__(self, case: LiftCase, emit: Emit, options: MonitorOptions | None = None):
        self.emit = emit
        #: worst level per monitor status name (``/diagnostics`` of the stations) so far
        self.worst_levels: dict[str, int] = {}
        #: the ride-quality results of the trips closed so far
        self.trips: list[TripResult] = []
        opts = options or MonitorOptions()
        self.stations: list[Station] = []
        self._handlers: dict[str, list[Handler]] = {}
        if opts.resonance:
            rs = ResonanceStation(FrequencyAnalyser(case), opts.of(ResonanceStation.NAME))
            self._add(rs)
            self._on("/twin/rope/frequencies", lambda t, msg: rs.on_frequencies(t, list(msg.name), list(msg.position)))
            self._on("/building/sway/estimate", lambda t, msg: rs.on_sway_estimate(t, *_nv(msg)))
            self._on("/drive/plan", lambda t, msg: rs.on_plan(t, _plan_or_error(msg)))
        if opts.impact and case.installation.clearances is not None:
            ims = ImpactStation(case.installation.clearances, opts.of(ImpactStation.NAME))
            self._add(ims)
            self._on("/twin/rope/envelope", lambda t, msg: ims.on_envelope(t, list(msg.name), list(msg.position)))
            self._on("/twin/forecast", lambda t, msg: ims.on_forecast(t, list(msg.name), list(msg.position)))
        if opts.ride_quality:
            rq = RideQualityStation(opts.of(RideQualityStation.NAME))
            self._add(rq)
            self._on(rq.imu_topic, lambda t, msg: rq.on_imu(*m.imu_from_msg(msg)))  # stamped by the twin
            self._on("/drive/state", lambda t, msg: _ride_drive(rq, t, msg))
        if opts.sway_operation:
            so = SwayOperationStation(case, opts.of(SwayOperationStation.NAME))
            self._add(so)
            for risk in ("/twin/risk/resonance", "/twin/risk/impact"):
                self._on(risk, _risk_handler(so, risk))
            self._on("/building/sway/estimate", lambda t, msg: so.on_sway_estimate(t, *_nv(msg)))
            self._on("/drive/state", lambda t, msg: so.on_drive(t, m.drive_state_from_msg(msg)[1]))

    def _add(self, station: Station) -> None:
        self.stations.append(station)

    def _on(self, topic: str, handler: Handler) -> None:
        self._handlers.setdefault(topic, []).append(handler)

    def subscribe(self, topic: str, handler: Handler) -> None:
        """Another listener (the runner's drive): ``handler(t_ns, msg)`` returns the messages to publish."""
        self._on(topic, handler)

    @property
    def periods_ns(self) -> list[int]:
        return sorted({s.period_ns for s in self.stations})

    def _note(self, topic: str, msg: Any) -> None:
        if topic == "/diagnostics":
            for st in msg.status:  # STALE (no input yet) counts only while nothing else was seen
                lv, old = m.level_of(st), self.worst_levels.get(st.name)
                if old is None or old == STALE or (lv != STALE and lv > old):
                    self.worst_levels[st.name] = lv
        elif topic == "/twin/ride_quality":
            for st in self.stations:
                if isinstance(st, RideQualityStation) and st.last is not None and st.last not in self.trips:
                    self.trips.append(st.last)

    def publish(self, topic: str, t_ns: int, msg: Any) -> None:
        """Emit a message and hand it to every station listening to its topic (their outputs likewise)."""
        self.emit(topic, t_ns, msg)
        for handler in self._handlers.get(topic, ()):
            for out in handler(t_ns, msg):
                self._note(out[0], out[2])
                self.publish(*out)

    def route_raw(self, msg: Any) -> None:
        """A copied recorded message (:class:`~liftsim_ros.io.BagMessage`, already written): into the
        stations listening to its topic at its log time (their outputs are published)."""
        handlers = self._handlers.get(msg.topic)
        if not handlers:
            return
        from liftsim_ros.io.cdr import deserialize

        obj = deserialize(msg.data, msg.type_name)
        for handler in handlers:
            for out in handler(msg.log_time_ns, obj):
                self._note(out[0], out[2])
                self.publish(*out)

    def tick(self, t_ns: int) -> None:
        """The stations' publish timers due at ``t_ns``."""
        for st in self.stations:
            if t_ns % st.period_ns == 0:
                for out in st.publish(t_ns):
                    self._note(out[0], out[2])
                    self.publish(*out)


def _risk_handler(so: SwayOperationStation, topic: str) -> Handler:
    return lambda t, msg: so.on_risk(t, topic, *_nv(msg))


def _nv(msg: Any) -> tuple[list[str], list[float]]:
    return list(msg.name), list(msg.position)


def _ride_drive(rq: RideQualityStation, t_ns: int, msg: Any) -> list[Out]:
    try:
        stamp, state = m.drive_state_from_msg(msg)
    except (ValueError, IndexError) as exc:
        return rq.on_drive(0, t_ns, exc)
    return rq.on_drive(stamp, t_ns, state)


def _plan_or_error(msg: Any) -> m.PlanKnots | Exception:
    try:
        return m.plan_from_msg(msg)
    except (ValueError, IndexError) as exc:
        return exc


__all__ = ["MonitorBus", "MonitorOptions"]
