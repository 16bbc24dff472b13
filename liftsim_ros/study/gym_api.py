"""A gym-style environment for external sway-operation controllers (no gym dependency).

    from liftsim_ros.study.gym_api import LiftSwayEnv
    env = LiftSwayEnv.from_files("config/highrise.yaml", storm_spec, {"period": "up_peak"}, duration_s=600)
    obs, info = env.reset()
    while True:
        action = {"speed_limit_m_s": 4.0, "park_floor_m": None, "hold": False}
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break

The environment is one study case (:class:`~liftsim_ros.study.case.CaseSim`: a storm, the
passenger traffic, one car under collective control, every trip planned by the drive
planner and judged by the twin); the controller replaces the policy. Each
:meth:`LiftSwayEnv.step` applies the action and advances ``control_period_s`` of sim time.

**Actions** (the drive's inputs of the topic contract):

- ``speed_limit_m_s`` (float > 0, ``/drive/speed_limit``): the speed of every trip from now
  on, also applied to a running trip (replanned smoothly);
- ``park_floor_m`` (float or None, ``/drive/command``): a floor height to take the car out of
  service at (it delivers the passengers on board, then goes there); None = in service;
- ``hold`` (bool): do not start a new trip (the car waits at its floor; doors still open there
  for passengers arriving or alighting).

**Observations** (numpy arrays; the contract's observations):

- ``t_s`` (1,): sim time; ``car`` (2,): height m, velocity m/s (``/drive/state``);
- ``sway_estimate`` (5,): in-plane freq Hz, amplitude m, out-of-plane freq Hz, amplitude m,
  valid 0/1 (``/building/sway/estimate``); ``sway_rms_m`` (2,);
- ``rope_worst_m`` (2, 4): |V − ξ| now per plane and section (``/twin/rope/envelope`` worst_m);
- ``impact_margin_m`` (4,), ``impact_level`` (4,), ``resonance_level`` (2, 4) (``/twin/risk``;
  sections in contract order, a section without clearance has margin +inf, level 0);
- ``waiting`` (1,), ``onboard`` (1,): passengers waiting and riding.

**Reward**: passengers delivered during the step − ``contact_penalty`` × new rope-contact
events (both counts are in ``info``). ``terminated`` when the case's duration is reached.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.study.case import CaseOptions, CaseSim
from liftsim_ros.study.policies import Command, Observation, Policy
from liftsim_ros.study.traffic import TrafficSpec


class ExternalPolicy(Policy):
    """A policy whose decisions are set from outside (the environment's actions)."""

    name = "external"

    def __init__(self) -> None:
        self.action: dict[str, Any] = {}

    def set_action(self, action: Mapping[str, Any]) -> None:
        allowed = {"speed_limit_m_s", "park_floor_m", "hold"}
        for k in action:
            if k not in allowed:
                raise ConfigError(f"action.{k}", action[k], f"unknown action; allowed {sorted(allowed)}")
        v = action.get("speed_limit_m_s", self.ctx.limits.v_max_m_s)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ConfigError("action.speed_limit_m_s", v, "must be a finite speed > 0 m/s")
        park = action.get("park_floor_m")
        if park is not None and not any(abs(float(park) - f) < 0.05 for f in self.ctx.floors_m):
            raise ConfigError("action.park_floor_m", park, f"must be None or one of the floors {self.ctx.floors_m}")
        self.action = {"speed_limit_m_s": float(v), "park_floor_m": park, "hold": bool(action.get("hold", False))}

    def update(self, obs: Observation) -> Command:
        v = min(self.action.get("speed_limit_m_s", self.ctx.limits.v_max_m_s), self.ctx.limits.v_max_m_s)
        park = self.action.get("park_floor_m")
        if park is not None:
            return Command("parked", v, float(park))
        return Command("normal" if v >= self.ctx.limits.v_max_m_s else "reduced", v)

    def approve_trip(self, obs: Observation, start_m: float, target_m: float, speed_m_s: float) -> float | None:
        if self.action.get("hold", False):
            return None
        return min(speed_m_s, self.action.get("speed_limit_m_s", speed_m_s))


class LiftSwayEnv:
    """See the module docstring. ``storm`` is a sway source (e.g. :class:`~.storms.StormSway`)."""

    def __init__(
        self,
        case: LiftCase,
        storm: Any,
        traffic: TrafficSpec,
        opts: CaseOptions | None = None,
        control_period_s: float = 1.0,
        contact_penalty: float = 10.0,
    ):
        if not (math.isfinite(control_period_s) and control_period_s > 0):
            raise ConfigError("control_period_s", control_period_s, "must be a finite number of seconds > 0")
        self.case, self.storm, self.traffic = case, storm, traffic
        self.opts = opts or CaseOptions(duration_s=600.0)
        self.control_period_s = float(control_period_s)
        self.contact_penalty = float(contact_penalty)
        self.sim: CaseSim | None = None
        self.policy = ExternalPolicy()

    @classmethod
    def from_files(cls, case_path: str | Path, storm_spec: Mapping[str, Any], traffic: Mapping[str, Any],
                   duration_s: float = 600.0, **kw: Any) -> LiftSwayEnv:  # fmt: skip
        from liftsim_ros.physics.config import load_lift_case
        from liftsim_ros.study.storms import storm_from_spec

        spec = dict(storm_spec)
        if spec.get("kind", "synthetic") == "synthetic":
            spec.setdefault("duration_s", duration_s)
        return cls(load_lift_case(case_path), storm_from_spec(spec), TrafficSpec.from_mapping(traffic),
                   CaseOptions(duration_s=duration_s), **kw)  # fmt: skip

    def reset(self, seed: int | None = None) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """A fresh case (``seed`` replaces the traffic seed); returns (observation, info)."""
        traffic = self.traffic if seed is None else TrafficSpec(**{**self.traffic.__dict__, "seed": int(seed)})
        self.policy = ExternalPolicy()
        self.sim = CaseSim(self.case, self.storm, traffic, self.policy, self.opts)
        self._contacts = 0
        return self._obs(), {"t_s": 0.0}

    def step(self, action: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply ``action``, advance one control period; returns (obs, reward, terminated, truncated, info)."""
        if self.sim is None:
            raise ConfigError("env", "not reset", "call reset() before step()")
        sim = self.sim
        if sim.done:
            raise ConfigError("env", "terminated", "the case has ended; call reset()")
        self.policy.set_action(action)
        sim.decide()
        before = sim.delivered_total
        sim.step_to(sim.t_s + self.control_period_s)
        delivered = sim.delivered_total - before
        contacts = sim.impact.total_contacts - self._contacts
        self._contacts = sim.impact.total_contacts
        reward = float(delivered) - self.contact_penalty * contacts
        info = {"t_s": sim.t_s, "delivered": delivered, "new_contacts": contacts, "mode": sim.cmd.mode}
        return self._obs(), reward, sim.done, False, info

    def result(self) -> Any:
        """The case's :class:`~.case.CaseResult` so far (for :func:`~.metrics.case_row`)."""
        if self.sim is None:
            raise ConfigError("env", "not reset", "call reset() first")
        return self.sim.result()

    def _obs(self) -> dict[str, np.ndarray]:
        assert self.sim is not None
        o = self.sim.observation()
        snap = self.sim.core.snapshot()
        n = self.sim.core.n_published
        worst = np.zeros((2, 4))
        worst[:, :n] = snap.worst_m
        margin = np.array([o.risk.impact_margin_m.get(s, math.inf) for s in SECTIONS])
        imp = np.array([o.risk.impact.get(s, 0) for s in SECTIONS], dtype=float)
        res = np.array([[o.risk.resonance.get(f"{s}/{p}", 0) for s in SECTIONS] for p in PLANES], dtype=float)
        return {
            "t_s": np.array([o.t_s]),
            "car": np.array([o.car_pos_m, o.car_vel_m_s]),
            "sway_estimate": np.array(
                [o.sway_freq_hz[0], o.sway_amp_m[0], o.sway_freq_hz[1], o.sway_amp_m[1], float(o.sway_valid)]
            ),
            "sway_rms_m": np.array(o.sway_rms_m, dtype=float),
            "rope_worst_m": worst,
            "impact_margin_m": margin,
            "impact_level": imp,
            "resonance_level": res,
            "waiting": np.array([float(o.waiting)]),
            "onboard": np.array([float(o.onboard)]),
        }


__all__ = ["ExternalPolicy", "LiftSwayEnv"]
