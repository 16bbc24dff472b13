"""The drive's plan as plain values: a chain of jerk-limited legs, replanned on commands.

What the ``drive_profile`` node runs, and what the batch runner replans with when the sway
operation prototype sends a speed limit or a park command.
"""

from __future__ import annotations

from dataclasses import replace

from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence

Plan = SCurveTrip | TripSequence | Stationary


class DrivePlanner:
    """Plain-value drive logic: the current plan as a chain of legs, replanned on demand."""

    def __init__(self, start_m: float, limits: DriveLimits, t0_s: float = 0.0):
        self.base_limits = self.limits = limits
        self.legs: list[SCurveTrip] = []
        self.parked = Stationary(start_m, t0_s)
        self.dwell_s = 0.0

    @property
    def plan(self) -> Plan:
        return TripSequence(self.legs) if len(self.legs) > 1 else (self.legs[0] if self.legs else self.parked)

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        return self.plan.sample(t_s)

    def script(self, t0_s: float, stops_m: list[float], dwell_s: float) -> Plan:
        start = self.sample(t0_s)[0]
        self.dwell_s = dwell_s
        self.legs = TripSequence.through([start, *stops_m], self.limits, dwell_s, t0_s).trips
        return self.plan

    def go(self, t_s: float, target_m: float) -> Plan:
        """Operator/controller command: drop the scripted rest, go to target from the state at t_s."""
        p, v, a, _ = self.sample(t_s)
        self.legs = [SCurveTrip.plan(p, target_m, self.limits, t_s, v, a)]
        return self.plan

    def speed_limit(self, t_s: float, v_max_m_s: float) -> Plan:
        """New speed limit (capped at the drive's own): replan the running leg and the ones after it.

        The limit persists: it stays in self.limits for later legs and :meth:`go` commands."""
        self.limits = replace(self.base_limits, v_max_m_s=min(v_max_m_s, self.base_limits.v_max_m_s))
        keep = [leg for leg in self.legs if leg.t_end_s <= t_s]
        todo = [leg for leg in self.legs if leg.t_end_s > t_s]
        new: list[SCurveTrip] = []
        for leg in todo:
            if leg.t0_s <= t_s:
                p, v, a, _ = leg.sample(t_s)
                new.append(SCurveTrip.plan(p, leg.target_m, self.limits, t_s, v, a))
            else:
                prev_end = new[-1].t_end_s + self.dwell_s if new else t_s
                new.append(SCurveTrip.plan(leg.start_m, leg.target_m, self.limits, max(leg.t0_s, prev_end)))
        self.legs = keep[-1:] + new if new else self.legs
        return self.plan

    @classmethod
    def of_plan(cls, plan: Plan, limits: DriveLimits, dwell_s: float = 0.0) -> DrivePlanner:
        """A planner whose current plan is ``plan`` (a trip, a sequence of trips or a parked car)."""
        planner = cls(plan.start_m, limits)
        planner.dwell_s = dwell_s
        if isinstance(plan, TripSequence):
            planner.legs = list(plan.trips)
        elif isinstance(plan, SCurveTrip):
            planner.legs = [plan]
        return planner


__all__ = ["DrivePlanner", "Plan"]
