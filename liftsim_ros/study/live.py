"""A study policy hosted live: observations from the contract topics, actions on the drive's inputs.

:class:`PolicyHost` is the middleware-free work of the ``policy`` node
(:mod:`liftsim_ros.nodes.policy`): the node hands it every message it receives (with its
clock's time) and publishes the actions it returns; tests and other hosts can drive it
directly.

**Observation** (:class:`~liftsim_ros.study.policies.Observation`, as the study builds it):

- sway frequency, amplitude and validity from ``/building/sway/estimate``;
- the sway RMS per plane (m) over the last ``window_s`` (60 s, the estimator's window) of
  ``/building/sway/state`` positions, mean removed (the estimate topic carries no RMS; this is
  :class:`~liftsim_ros.monitors.sway_estimate.SwayEstimator`'s ``rms_m``), so the threshold
  policy's sway level √2 × RMS is the study's;
- ``/twin/risk/resonance`` and ``/twin/risk/impact`` merged (levels, margins; the smallest
  impact margin is ``margin_m``, +inf without the impact monitor);
- car height and velocity from ``/drive/state``; the car is idle when it stands (|v|, |a| below
  ``IDLE_VEL_M_S`` / ``IDLE_ACC_M_S2``) and no trip the host commanded is still under way;
- ``waiting`` = 1 while a trip request is pending, ``onboard`` = 1 during a requested trip;
- optionally the twin's rope state from ``/twin/rope/modal_state`` (``twin_q``/``twin_v`` in the
  travelling model's layout, other DOFs zero), which the forecast policy starts its forecasts from.

**Decisions**: :meth:`decide` (about once a second) calls ``policy.update`` and acts on its
:class:`~liftsim_ros.study.policies.Command`; :meth:`on_trip_request` (``/lift/trip_request``, a
target height in m) asks ``policy.approve_trip`` at once and, while it says wait, again at each
decision. Actions, as the study's car applies them:

- the speed limit goes to ``/drive/speed_limit`` when it changes while the car stands, and when
  it drops during a trip (the drive replans the running leg); an approved trip first sends the
  approved speed (when it differs from the limit in force), then its target on ``/drive/command``;
- ``parked`` (out of service): a trip under way finishes (the passengers on board are delivered),
  then the car goes to the policy's parking floor; requests are held (not forwarded) meanwhile;
- a parking floor in any other mode (a policy moving the idle car off a resonant floor) is
  commanded when the car is idle and no request waits;
- one request is pending at a time: a newer one replaces it (counted ``replaced``).

A request outside the shaft ``[0, travel]`` or not finite is rejected (WARN, counted). A
commanded trip the drive has not started within ``start_timeout_s`` (it rejected the command,
or the drive is gone) is dropped with a WARN.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from liftsim_ros.errors import ConfigError
from liftsim_ros.levels import OK, STALE, WARN
from liftsim_ros.monitors.resonance import parse_sway_estimate
from liftsim_ros.monitors.sway_operation import RISK_PARSERS, RiskSummary
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.study.policies import Command, Observation, Policy, PolicyContext, make_policy

#: the car stands below these (m/s, m/s^2)
IDLE_VEL_M_S = 1e-3
IDLE_ACC_M_S2 = 1e-3
#: topics the host acts on
SPEED_LIMIT = "/drive/speed_limit"
COMMAND = "/drive/command"
TRIP_REQUEST = "/lift/trip_request"
NS_PER_S = 1_000_000_000

Action = tuple[str, float]  # (topic, Float64 value)


class RollingRms:
    """Per-plane RMS (m) of the positions of the last ``window_s`` seconds, mean removed."""

    def __init__(self, window_s: float = 60.0):
        if isinstance(window_s, bool) or not (math.isfinite(window_s) and window_s > 0):
            raise ConfigError("window_s", window_s, "must be a finite number of seconds > 0")
        self.window_ns = round(window_s * NS_PER_S)
        self._t: deque[int] = deque()
        self._x: deque[tuple[float, float]] = deque()

    def update(self, t_ns: int, x_m: float, y_m: float) -> None:
        if self._t and t_ns <= self._t[-1]:
            return  # a repeated or older stamp (a replay restarted): keep the window as it is
        self._t.append(int(t_ns))
        self._x.append((float(x_m), float(y_m)))
        while self._t and self._t[0] < t_ns - self.window_ns:
            self._t.popleft()
            self._x.popleft()

    def rms_m(self) -> tuple[float, float]:
        if len(self._x) < 2:
            return (0.0, 0.0)
        a = np.asarray(self._x, dtype=float)
        d = a - a.mean(axis=0)
        r = np.sqrt(np.mean(d * d, axis=0))
        return (float(r[0]), float(r[1]))

    def __len__(self) -> int:
        return len(self._t)


@dataclass
class HostCounts:
    requests: int = 0
    rejected_requests: int = 0
    replaced: int = 0
    approved: int = 0
    held: int = 0  # approve_trip said wait (each time it was asked)
    held_out_of_service: int = 0  # decisions that held a request because the car was parked
    reduced_trips: int = 0
    park_moves: int = 0
    decisions: int = 0
    dropped_trips: int = 0


class PolicyHost:
    """One policy on live observations (module docstring). ``policy`` is a :class:`Policy`
    or a name for :func:`~liftsim_ros.study.policies.make_policy` with ``params``."""

    def __init__(
        self,
        case: LiftCase,
        policy: Policy | str,
        params: Mapping[str, Any] | None = None,
        *,
        window_s: float = 60.0,
        at_floor_m: float = 0.05,
        start_timeout_s: float = 10.0,
        min_speed_limit_m_s: float = 0.1,
        n_points: int = 11,
    ):
        self.case = case
        self.policy = make_policy(policy, params) if isinstance(policy, str) else policy
        self.ctx = PolicyContext.of(case, n_points)
        self.policy.reset(self.ctx)
        for name, v in (("at_floor_m", at_floor_m), ("start_timeout_s", start_timeout_s),
                        ("min_speed_limit_m_s", min_speed_limit_m_s)):  # fmt: skip
            if isinstance(v, bool) or not (math.isfinite(v) and v > 0):
                raise ConfigError(name, v, "must be a finite number > 0")
        self.at_floor_m, self.start_timeout_s = float(at_floor_m), float(start_timeout_s)
        self.min_speed_limit_m_s = float(min_speed_limit_m_s)
        self.travel_m = case.installation.geometry.travel_m
        self.rated_m_s = self.ctx.limits.v_max_m_s
        self.rms = RollingRms(window_s)
        self.sway_freq_hz: tuple[float, float] = (0.0, 0.0)
        self.sway_amp_m: tuple[float, float] = (0.0, 0.0)
        self.sway_valid = False
        self.sway_ns: int | None = None
        self.risk = RiskSummary.clear()
        self.car: tuple[float, float, float] | None = None  # height m, velocity m/s, acceleration m/s^2
        self.car_ns: int | None = None
        self.twin_q: np.ndarray | None = None
        self.twin_v: np.ndarray | None = None
        self._layout: tuple[int, tuple[int, int], int, int] | None = None  # n_dof, lat_base, n_sec, n_modes
        self.cmd = Command("normal", self.rated_m_s)
        self.pending: float | None = None  # the requested target height (m)
        self.mode = "normal"  # the command's mode, or "held" while a request waits on the policy
        self.reason = ""
        self.last_decision = ""
        self.limit_sent: float | None = None  # the last speed limit sent (m/s)
        self.target: float | None = None  # a trip the host commanded, until the car stands there
        self.target_service = False  # that trip serves a request (else a parking move)
        self._target_sent_ns = 0
        self._target_started = False
        self.counts = HostCounts()
        self.last_reject = ""
        self._reject_mono = -1e18
        self.decide_wall_s = 0.0

    # -- inputs -------------------------------------------------------------------------
    def reject(self, message: str) -> None:
        self.last_reject = message
        self._reject_mono = time.monotonic()

    def on_sway_state(self, t_ns: int, sway23: np.ndarray) -> None:
        """``/building/sway/state`` as (t_ns, (2, 3) [[S, dS, ddS] per plane])."""
        x, y = float(sway23[0, 0]), float(sway23[1, 0])
        if math.isfinite(x) and math.isfinite(y):
            self.rms.update(t_ns, x, y)

    def on_sway_estimate(self, t_ns: int, names: Sequence[str], values: Sequence[float]) -> None:
        try:
            est = parse_sway_estimate(list(names), list(values))
        except ConfigError as exc:
            self.reject(f"/building/sway/estimate: {exc}")
            return
        self.sway_freq_hz, self.sway_amp_m, self.sway_valid = est.freq_hz, est.amplitude_m, est.valid
        self.sway_ns = t_ns

    def on_risk(self, topic: str, names: Sequence[str], values: Sequence[float]) -> None:
        try:
            self.risk = self.risk.merged(RISK_PARSERS[topic](list(names), list(values)))
        except ConfigError as exc:
            self.reject(f"{topic}: {exc}")

    def on_drive(self, t_ns: int, pos_m: float, vel_m_s: float, acc_m_s2: float) -> None:
        if not all(math.isfinite(x) for x in (pos_m, vel_m_s, acc_m_s2)):
            self.reject(f"/drive/state: non-finite state ({pos_m}, {vel_m_s}, {acc_m_s2}) ignored")
            return
        self.car, self.car_ns = (float(pos_m), float(vel_m_s), float(acc_m_s2)), t_ns
        if self.target is not None:
            if not self._standing():
                self._target_started = True
            elif abs(self.car[0] - self.target) <= self.at_floor_m:
                self.target = None  # arrived

    def on_modal_state(self, modal: np.ndarray, modal_rate: np.ndarray) -> None:
        """``/twin/rope/modal_state`` as (2, 4, N) amplitudes and rates (m, m/s): the lateral blocks
        of ``twin_q``/``twin_v`` in the travelling model's layout (other DOFs zero, as a fresh
        model starts). A message whose mode count is not the case's is ignored (WARN)."""
        n_dof, lat_base, n_sec, nm = self._model_layout()
        q = np.asarray(modal, dtype=float)
        if q.ndim != 3 or q.shape[0] != 2 or q.shape[1] < n_sec or q.shape[2] != nm or not np.all(np.isfinite(q)):
            self.reject(f"/twin/rope/modal_state: shape {q.shape} or values do not fit the case (2, {n_sec}, {nm})")
            return
        qv, vv = np.zeros(n_dof), np.zeros(n_dof)
        for p in range(2):
            qv[lat_base[p] : lat_base[p] + n_sec * nm] = q[p, :n_sec].reshape(-1)
            vv[lat_base[p] : lat_base[p] + n_sec * nm] = np.asarray(modal_rate, dtype=float)[p, :n_sec].reshape(-1)
        self.twin_q, self.twin_v = qv, vv

    def _model_layout(self) -> tuple[int, tuple[int, int], int, int]:
        if self._layout is None:
            from liftsim_ros.physics.kinematics import Stationary
            from liftsim_ros.physics.sway import HarmonicSway
            from liftsim_ros.physics.twin_core import TwinCore

            core = TwinCore(self.case, HarmonicSway(0.0, 0.2, 0.0, 0.2), Stationary(0.0, 0.0), 0.0, None, 3,
                            moving=True)  # fmt: skip
            md = core.model
            self._layout = (int(core.stepper.q.size), (int(md.lat_base[0]), int(md.lat_base[1])),
                            int(core.n_published), int(md.params.n_modes))  # fmt: skip
        return self._layout

    # -- state ---------------------------------------------------------------------------
    def _standing(self) -> bool:
        assert self.car is not None
        return abs(self.car[1]) < IDLE_VEL_M_S and abs(self.car[2]) < IDLE_ACC_M_S2

    def car_idle(self) -> bool:
        return self.car is not None and self.target is None and self._standing()

    def observation(self, t_ns: int) -> Observation:
        pos, vel = (self.car[0], self.car[1]) if self.car is not None else (0.0, 0.0)
        margins = [v for v in self.risk.impact_margin_m.values() if not math.isnan(v)]
        return Observation(
            t_ns / NS_PER_S, pos, vel, self.car_idle(), self.sway_freq_hz, self.sway_amp_m, self.rms.rms_m(),
            self.sway_valid, self.risk, min(margins, default=math.inf), 1 if self.pending is not None else 0,
            1 if self.target is not None and self.target_service else 0, self.twin_q, self.twin_v,
        )  # fmt: skip

    # -- decisions -----------------------------------------------------------------------
    def _limit(self, v: float) -> float:
        return min(max(float(v), self.min_speed_limit_m_s), self.rated_m_s)

    def _send_limit(self, v: float, out: list[Action]) -> None:
        v = self._limit(v)
        if self.limit_sent is None or abs(v - self.limit_sent) > 1e-9:
            out.append((SPEED_LIMIT, v))
            self.limit_sent = v

    def _go(self, t_ns: int, target_m: float, service: bool, out: list[Action]) -> None:
        out.append((COMMAND, float(target_m)))
        self.target, self.target_service = float(target_m), service
        self._target_sent_ns, self._target_started = t_ns, False

    def on_trip_request(self, t_ns: int, target_m: float) -> list[Action]:
        """A trip request (target height, m): validated, then approved, held or sent (module docstring)."""
        self.counts.requests += 1
        if not (math.isfinite(target_m) and 0.0 <= target_m <= self.travel_m):
            self.counts.rejected_requests += 1
            self.reject(f"{TRIP_REQUEST} = {target_m}: car outside the shaft: must be a finite height in "
                         f"[0, {self.travel_m}] m; request ignored")  # fmt: skip
            return []
        if self.pending is not None:
            self.counts.replaced += 1
        self.pending = float(target_m)
        out: list[Action] = []
        self._dispatch(t_ns, self.observation(t_ns), out)
        return out

    def _check_started(self, t_ns: int) -> None:
        if self.target is not None and not self._target_started:
            if (t_ns - self._target_sent_ns) / NS_PER_S > self.start_timeout_s:
                self.counts.dropped_trips += 1
                self.reject(f"the drive did not start the trip to {self.target:.2f} m within "
                             f"{self.start_timeout_s:g} s; dropped")  # fmt: skip
                self.target = None

    def _dispatch(self, t_ns: int, obs: Observation, out: list[Action]) -> None:
        """Serve the pending request if the car is free and the policy lets it run."""
        if self.pending is None or not obs.car_idle or self.car is None:
            return
        if self.cmd.mode == "parked":
            self.counts.held_out_of_service += 1
            self.mode = "parked"
            return
        target = self.pending
        if abs(target - self.car[0]) <= self.at_floor_m:  # already there: served without a trip
            self.pending = None
            self.counts.approved += 1
            self.last_decision = f"request {target:.2f} m: car already there"
            return
        want = self._limit(self.cmd.speed_limit_m_s)
        ok = self.policy.approve_trip(obs, self.car[0], target, want)
        if ok is None:
            self.counts.held += 1
            self.mode = "held"
            self.last_decision = f"request {target:.2f} m held (policy: wait)"
            return
        self.counts.approved += 1
        if ok < want - 1e-9:
            self.counts.reduced_trips += 1
        self._send_limit(ok, out)
        self._go(t_ns, target, True, out)
        self.pending = None
        self.mode = self.cmd.mode
        self.last_decision = f"request {target:.2f} m approved at {self._limit(ok):.2f} m/s"

    def decide(self, t_ns: int) -> list[Action]:
        """One decision (about once a second): ``policy.update`` and its actions."""
        out: list[Action] = []
        if self.car is None:
            return out  # nothing to act on before the drive's first state
        wall0 = time.perf_counter()
        self._check_started(t_ns)
        obs = self.observation(t_ns)
        cmd = self.policy.update(obs)
        self.counts.decisions += 1
        if cmd.reason:
            self.reason = cmd.reason
        self.cmd = cmd
        self.mode = cmd.mode
        v = self._limit(cmd.speed_limit_m_s)
        if obs.car_idle:
            self._send_limit(v, out)
        elif self.limit_sent is None or v < self.limit_sent - 1e-9:
            self._send_limit(v, out)  # slow the running trip (the drive replans it smoothly)
        park = cmd.park_floor_m
        if cmd.mode == "parked":
            if self.pending is not None:
                self.counts.held_out_of_service += 1
            if obs.car_idle and park is not None and abs(park - obs.car_pos_m) > self.at_floor_m:
                self.counts.park_moves += 1
                self._go(t_ns, park, False, out)
                self.last_decision = f"out of service: to the parking floor {park:.2f} m"
        else:
            self._dispatch(t_ns, obs, out)
            if (self.pending is None and self.car_idle() and park is not None
                    and abs(park - obs.car_pos_m) > self.at_floor_m):  # fmt: skip
                self.counts.park_moves += 1
                self._go(t_ns, park, False, out)
                self.last_decision = f"idle car moved to {park:.2f} m ({cmd.reason or cmd.mode})"
        self.decide_wall_s += time.perf_counter() - wall0
        return out

    # -- status --------------------------------------------------------------------------
    def status(self) -> tuple[int, str, dict[str, object]]:
        c = self.counts
        obs_level = self.observation(self.car_ns or 0).sway_level_m if self.car is not None else 0.0
        values: dict[str, object] = {
            "policy": self.policy.name, "mode": self.mode, "reason": self.reason or "-",
            "last_decision": self.last_decision or "-", "speed_limit_m_s": self.limit_sent or self.rated_m_s,
            "park_floor_m": self.cmd.park_floor_m if self.cmd.park_floor_m is not None else "-",
            "pending_request_m": self.pending if self.pending is not None else "-",
            "sway_level_m": obs_level, "sway_valid": self.sway_valid, "sway_samples": len(self.rms),
            "requests": c.requests, "approved": c.approved, "held": c.held,
            "held_out_of_service": c.held_out_of_service, "reduced_trips": c.reduced_trips,
            "rejected_requests": c.rejected_requests, "replaced_requests": c.replaced, "park_moves": c.park_moves,
            "dropped_trips": c.dropped_trips, "decisions": c.decisions, "decide_wall_s": self.decide_wall_s,
            "last_reject": self.last_reject or "-",
        }  # fmt: skip
        values.update({f"policy_{k}": v for k, v in self.policy.stats().items()})
        if self.car is None:
            return STALE, "no /drive/state yet: no decisions", values
        if time.monotonic() - self._reject_mono < 5.0:
            return WARN, self.last_reject, values
        if self.mode == "parked":
            return WARN, f"out of service ({self.policy.name}): {self.reason or 'parked'}", values
        if self.mode == "held":
            return OK, f"{self.policy.name}: {self.last_decision}", values
        return OK, f"{self.policy.name}: {self.mode}, speed limit {values['speed_limit_m_s']} m/s", values


def parse_policy_params(text: str) -> dict[str, Any]:
    """A policy's parameters from a YAML/JSON mapping text ("" = none); ConfigError names the rule."""
    import yaml

    if not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError("policy_params", text, f"must be a YAML mapping ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError("policy_params", text, "must be a YAML mapping, e.g. '{slow_m: 0.08, park_m: 0.15}'")
    return data


class RequestScript:
    """Scripted trip requests (a minimal dispatcher for ``liftsim run --policy``): each target
    height is requested once the previous request was served and the car has stood idle for
    ``dwell_s`` (s); the first after ``start_delay_s`` of the first call."""

    def __init__(self, targets_m: Sequence[float], dwell_s: float = 5.0, start_delay_s: float = 1.0):
        for name, v in (("request_dwell_s", dwell_s), ("request_start_delay_s", start_delay_s)):
            if isinstance(v, bool) or not (math.isfinite(v) and v >= 0):
                raise ConfigError(name, v, "must be a finite number of seconds >= 0")
        self.targets = [float(x) for x in targets_m]
        self.dwell_ns, self.start_delay_ns = round(dwell_s * NS_PER_S), round(start_delay_s * NS_PER_S)
        self.next = 0
        self._t0_ns: int | None = None
        self._idle_since_ns: int | None = None

    def due(self, t_ns: int, host: PolicyHost) -> float | None:
        """The next target if it is due now (then counted as requested), else None."""
        if self._t0_ns is None:
            self._t0_ns = t_ns
        if self.next >= len(self.targets) or t_ns - self._t0_ns < self.start_delay_ns:
            return None
        if host.pending is not None or not host.car_idle():
            self._idle_since_ns = None
            return None
        if self._idle_since_ns is None:
            self._idle_since_ns = t_ns
        if self.next > 0 and t_ns - self._idle_since_ns < self.dwell_ns:
            return None
        self._idle_since_ns = None
        self.next += 1
        return self.targets[self.next - 1]


__all__ = [
    "COMMAND",
    "IDLE_ACC_M_S2",
    "IDLE_VEL_M_S",
    "SPEED_LIMIT",
    "TRIP_REQUEST",
    "HostCounts",
    "PolicyHost",
    "RequestScript",
    "RollingRms",
    "parse_policy_params",
]
