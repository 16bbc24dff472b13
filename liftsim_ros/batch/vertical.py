"""The seed-001 vertical n:1 model (:mod:`liftsim_ros.physics.vertical_nroping`) over one trip.

A vertical-model file (top-level key ``vertical_model``, e.g. ``config/vertical_2to1.yaml``)
describes the installation only, so the trip comes from :class:`VerticalRunOptions`: an
S-curve from the bottom to the top landing (``SCurveTrip.plan``) whose sheave-periphery
setpoints (``n ×`` the car's) a PI speed controller follows, with acceleration and static
torque feedforward. The controller is tuned from the rigid travel mode: periphery-referred
mass ``m_eq = rᵀ M r / n²`` (``r`` the rigid mode per metre of car travel), closed-loop
natural frequency ``bandwidth_hz``, critically damped: ``kp = 2 ω R m_eq``, ``ki = ω² R m_eq``.

The state is integrated with ``solve_ivp`` (lengths follow the car) and sampled at
``analysis_rate_hz`` (> 200 Hz, as ISO 18738-1's weighting filters need). The car
(``y_ca_m``) acceleration and velocity give the ride quality; ``/twin/car/imu`` (z = car
acceleration + g, x = y = 0) and ``/drive/state`` (the setpoint) go to ``emit`` at
``rate_hz``, with ``/clock`` and the latched ``/drive/plan``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from liftsim_ros.errors import ConfigError, SolverFailedError
from liftsim_ros.io import messages as m
from liftsim_ros.physics import vertical_nroping as vn
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.ride_quality import RideQuality, format_table, ride_quality

Emit = Callable[[str, int, object], None]


def is_vertical_config(path: str | Path) -> bool:
    """True if the YAML file's top level is a mapping with the key ``vertical_model``."""
    from liftsim_ros.physics.config import read_yaml

    try:
        doc = read_yaml(path)
    except ConfigError:
        return False  # the lift-case loader reports the error with its own message
    return isinstance(doc, Mapping) and "vertical_model" in doc


@dataclass(frozen=True)
class VerticalRunOptions:
    """Trip, controller and sampling of a vertical-model run (SI units)."""

    v_max_m_s: float = 1.0
    a_max_m_s2: float = 0.8
    j_max_m_s3: float = 1.0
    start_delay_s: float = 1.0
    settle_s: float = 3.0
    duration_s: float | None = None
    rate_hz: float = 500.0
    analysis_rate_hz: float = 1000.0
    bandwidth_hz: float = 1.5
    rtol: float = 1e-7

    def __post_init__(self) -> None:
        for name in ("v_max_m_s", "a_max_m_s2", "j_max_m_s3", "rate_hz", "analysis_rate_hz", "bandwidth_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(name, v, "must be a finite number > 0")
        if self.analysis_rate_hz <= 200.0:
            raise ConfigError("analysis_rate_hz", self.analysis_rate_hz, "must exceed 200 Hz (ISO 18738-1 weighting)")


@dataclass
class VerticalSummary:
    label: str
    t_end_s: float
    wall_s: float
    ride: RideQuality
    trip: SCurveTrip
    kp: float
    ki: float
    freq_bottom_hz: np.ndarray
    freq_top_hz: np.ndarray
    out: str = ""

    def format(self) -> str:
        lines = [
            f"{self.label}: vertical n:1 model, trip {self.trip.start_m:g} -> {self.trip.target_m:g} m, "
            f"{self.t_end_s:.1f} s simulated in {self.wall_s:.1f} s wall ({self.t_end_s / max(self.wall_s, 1e-9):.1f}x "
            "real time)",
            f"speed controller: kp {self.kp:.4g} N m s/m, ki {self.ki:.4g} N m/m (sheave periphery)",
            "natural frequencies, sheave held (Hz): bottom "
            + " ".join(f"{f:.2f}" for f in self.freq_bottom_hz[:4])
            + "; top "
            + " ".join(f"{f:.2f}" for f in self.freq_top_hz[:4]),
            "",
            format_table(self.ride),
        ]
        if self.out:
            lines += ["", f"bag: {self.out}"]
        return "\n".join(lines)


def simulate_vertical(
    params: vn.VerticalParams,
    opts: VerticalRunOptions,
    emit: Emit | None = None,
    progress: Callable[[float], None] | None = None,
    label: str = "simulate",
) -> VerticalSummary:
    from scipy.integrate import solve_ivp

    wall0 = time.perf_counter()
    n = params.roping.ratio
    travel = params.installation.travel_m
    r_m = params.installation.sheave_radius_m
    trip = SCurveTrip.plan(
        0.0, travel, DriveLimits(opts.v_max_m_s, opts.a_max_m_s2, opts.j_max_m_s3), opts.start_delay_s
    )
    t_end = opts.duration_s if opts.duration_s is not None else trip.t_end_s + opts.settle_s
    kp, ki, m_eq = vn.speed_controller_gains(params, opts.bandwidth_hz)
    ctl = vn.SpeedController(
        position_setpoint_m=lambda t: n * trip.sample(t)[0],
        velocity_setpoint_m_s=lambda t: n * trip.sample(t)[1],
        kp_nm_s_per_m=kp,
        ki_nm_per_m=ki,
        feedforward_torque_nm=lambda t: m_eq * r_m * n * trip.sample(t)[2],
    )
    inputs = vn.VerticalInputs(controller=ctl)
    eq = vn.static_equilibrium(params, 0.0)
    x0 = np.concatenate([eq.q_m, np.zeros_like(eq.q_m)])
    fs = opts.analysis_rate_hz
    t_eval = np.arange(0.0, t_end + 0.5 / fs, 1.0 / fs)
    t_eval = t_eval[t_eval <= t_end]

    def f(t: float, x: np.ndarray) -> np.ndarray:
        if progress is not None:
            progress(t)
        return vn.rhs(t, x, inputs, params)

    sol = solve_ivp(
        f, (0.0, float(t_eval[-1])), x0, method="LSODA", t_eval=t_eval, rtol=opts.rtol, atol=1e-9, max_step=0.02
    )
    if not sol.success:
        raise SolverFailedError(f"vertical model: solve_ivp failed at t = {sol.t[-1]:.3f} s: {sol.message}")
    names = vn.dof_names(params)
    nd = len(names)
    i_ca = names.index("y_ca_m")
    x = sol.y
    acc = np.array([vn.rhs(float(t), x[:, k], inputs, params)[nd + i_ca] for k, t in enumerate(sol.t)])
    vel = x[nd + i_ca]
    zero = np.zeros_like(acc)
    rq = ride_quality(sol.t, acc, zero, zero, vel)
    if emit is not None:
        every = max(1, round(fs / opts.rate_hz))
        g = params.gravity_m_s2
        emit("/clock", 0, m.clock_msg(0))
        plan_msg = m.plan_msg(m.PlanKnots.of(trip))
        emit("/drive/plan", 0, plan_msg)
        for k in range(0, sol.t.size, every):
            t_ns = m.s_to_ns(float(sol.t[k]))
            if t_ns == 0:
                continue
            emit("/clock", t_ns, m.clock_msg(t_ns))
            emit("/drive/state", t_ns, m.drive_state_msg(t_ns, trip.sample(float(sol.t[k]))))
            emit("/twin/car/imu", t_ns, m.car_imu_msg(t_ns, (0.0, 0.0, float(acc[k])), g))
    return VerticalSummary(
        label,
        float(sol.t[-1]),
        time.perf_counter() - wall0,
        rq,
        trip,
        kp,
        ki,
        vn.natural_frequencies_hz(params, 0.0),
        vn.natural_frequencies_hz(params, travel),
    )


__all__ = ["VerticalRunOptions", "VerticalSummary", "is_vertical_config", "simulate_vertical"]
