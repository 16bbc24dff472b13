"""Seed 001's vertical n:1 model: inputs, masses and lengths, the assembly of M, C, K, the
dynamics (right-hand side, drive torque, energy), statics and modes.

See :mod:`liftsim_ros.physics.vertical_nroping` for the model; parameters in
:mod:`.vertical_parameters`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics import roping
from liftsim_ros.physics.vertical_parameters import (
    _N_FULL,
    CAR,
    COMP_SHEAVE,
    COUNTERWEIGHT,
    DOF_NAMES,
    FRAME,
    MACHINE,
    PASSENGERS,
    SHEAVE,
    CompensationParams,
    FloatArray,
    VerticalParams,
    _finite,
    _non_negative,
    _positive,
)

# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class SpeedController:
    """PI(D) speed controller of the sheave periphery.

    ``T = T_ff + kp (v_ref − α̇R) + ki (s_ref − αR) + kd (a_ref − α̈R)``  [N m].

    The integral of the speed error is the position error ``s_ref − αR`` (setpoints
    aligned at the start), so the controller needs no state of its own.  The
    ``kd α̈R`` term is moved to the left-hand side (it adds ``kd / R`` to
    ``M(1,1)``).  Setpoints are for the sheave periphery (``n ×`` the car profile).
    With ``static_feedforward`` the model's static torque at the current car
    position is added to ``T_ff``.
    """

    position_setpoint_m: Callable[[float], float]
    velocity_setpoint_m_s: Callable[[float], float]
    kp_nm_s_per_m: float
    ki_nm_per_m: float = 0.0
    kd_nm_s2_per_m: float = 0.0
    acceleration_setpoint_m_s2: Callable[[float], float] | None = None
    feedforward_torque_nm: Callable[[float], float] | None = None
    static_feedforward: bool = True

    def __post_init__(self) -> None:
        _non_negative("controller.kp_nm_s_per_m", self.kp_nm_s_per_m)
        _non_negative("controller.ki_nm_per_m", self.ki_nm_per_m)
        _non_negative("controller.kd_nm_s2_per_m", self.kd_nm_s2_per_m)
        if self.kp_nm_s_per_m == 0.0 and self.ki_nm_per_m == 0.0:
            raise ConfigError("controller.kp_nm_s_per_m", self.kp_nm_s_per_m, "kp and ki cannot both be 0")
        for name in ("position_setpoint_m", "velocity_setpoint_m_s"):
            if not callable(getattr(self, name)):
                raise ConfigError(f"controller.{name}", getattr(self, name), "must be a callable of t")


@dataclass(frozen=True)
class VerticalInputs:
    """Exactly one of ``torque_nm`` (a callable ``T(t)`` [N m]) and ``controller``;
    brake and buffer/safety-gear switches with their anchor positions [m]; and an
    optional car position [m] at which the lengths are frozen."""

    torque_nm: Callable[[float], float] | None = None
    controller: SpeedController | None = None
    brake_engaged: bool = False
    brake_anchor_m: float = 0.0
    emergency_engaged: bool = False
    emergency_anchor_m: float = 0.0
    frozen_car_position_m: float | None = None

    def __post_init__(self) -> None:
        if (self.torque_nm is None) == (self.controller is None):
            raise ConfigError("inputs.torque_nm", self.torque_nm, "give exactly one of torque_nm and controller")
        if self.torque_nm is not None and not callable(self.torque_nm):
            raise ConfigError("inputs.torque_nm", self.torque_nm, "must be a callable of t")
        _finite("inputs.brake_anchor_m", self.brake_anchor_m)
        _finite("inputs.emergency_anchor_m", self.emergency_anchor_m)
        if self.frozen_car_position_m is not None:
            _finite("inputs.frozen_car_position_m", self.frozen_car_position_m)


# --------------------------------------------------------------------------- geometry, masses


def _active(params: VerticalParams) -> tuple[int, ...]:
    idx = [SHEAVE, MACHINE, FRAME, CAR]
    if params.passengers.count > 0:
        idx.append(PASSENGERS)
    idx.append(COUNTERWEIGHT)
    if params.compensation is not None:
        idx.append(COMP_SHEAVE)
    return tuple(idx)


def dof_names(params: VerticalParams) -> tuple[str, ...]:
    """Names of the active DOFs, in state order (``x = [q, q̇]``)."""
    return tuple(DOF_NAMES[i] for i in _active(params))


def sling_lengths_m(params: VerticalParams, car_position_m: float) -> tuple[float, float]:
    """``(l_f, l_c)`` [m]: total rope length (all ``n`` falls) of the car and
    counterweight slings, ``l_f = s0f + n (h − y)``, ``l_c = s0c + n y`` (eq. 9)."""
    y = _finite("car_position_m", car_position_m)
    n = params.roping.ratio
    inst = params.installation
    l_f = inst.s0_car_m + n * (inst.travel_m - y)
    l_c = inst.s0_cw_m + n * y
    if l_f <= 0.0 or l_c <= 0.0:
        raise ConfigError("car_position_m", car_position_m, f"gives sling lengths {l_f:.3f}, {l_c:.3f} m; must be > 0")
    return l_f, l_c


def _comp_lengths_m(comp: CompensationParams, travel_m: float, y: float) -> tuple[float, float]:
    l_kf = comp.s0_car_m + y
    l_kc = comp.s0_cw_m + travel_m - y
    if l_kf <= 0.0 or l_kc <= 0.0:
        raise ConfigError("car_position_m", y, "gives a compensating-rope fall length <= 0")
    return l_kf, l_kc


def rope_masses_kg(params: VerticalParams, car_position_m: float) -> dict[str, float]:
    """Rope masses [kg]: slings ``m_mf``, ``m_mc`` (eq. 4) and compensating falls
    ``m_kf`` (car side), ``m_kc`` (counterweight side)."""
    l_f, l_c = sling_lengths_m(params, car_position_m)
    r = params.roping
    out = {
        "car_sling_kg": r.n_ropes * r.rope_mass_per_length_kg_m * l_f,
        "cw_sling_kg": r.n_ropes * r.rope_mass_per_length_kg_m * l_c,
        "comp_car_kg": 0.0,
        "comp_cw_kg": 0.0,
    }
    comp = params.compensation
    if comp is not None:
        l_kf, l_kc = _comp_lengths_m(comp, params.installation.travel_m, car_position_m)
        out["comp_car_kg"] = comp.n_ropes * comp.rope_mass_per_length_kg_m * l_kf
        out["comp_cw_kg"] = comp.n_ropes * comp.rope_mass_per_length_kg_m * l_kc
    return out


def static_drive_torque_nm(params: VerticalParams, car_position_m: float) -> float:
    """Torque [N m] holding the model in static equilibrium at ``car_position_m``:
    ``(m_FR + m_CA + m_PA + m_mf − m_CW − m_mc + (m_kf − m_kc)/2) g R / n``.

    Without compensating ropes this is Table 1's ``T0``; the compensating falls
    add half their mass difference (the halves lumped on the car and the
    counterweight; the other halves hang on the tension sheave, shared equally).
    """
    m = rope_masses_kg(params, car_position_m)
    ms = params.masses
    imbalance = (
        ms.frame_kg + ms.car_kg + params.passengers.mass_kg + m["car_sling_kg"]
        - ms.counterweight_kg - m["cw_sling_kg"] + 0.5 * (m["comp_car_kg"] - m["comp_cw_kg"])
    )
    return imbalance * params.gravity_m_s2 * params.installation.sheave_radius_m / params.roping.ratio


# --------------------------------------------------------------------------- assembly


@dataclass(frozen=True)
class VerticalSystem:
    """Assembled matrices at one car position, over the active DOFs.

    ``mass_kg``, ``damping_n_s_m``, ``stiffness_n_m``: shape ``(N, N)``;
    ``gravity_n``: generalised gravity forces, shape ``(N,)``; read-only arrays.
    """

    dof_names: tuple[str, ...]
    car_position_m: float
    mass_kg: FloatArray
    damping_n_s_m: FloatArray
    stiffness_n_m: FloatArray
    gravity_n: FloatArray
    car_sling_stiffness_n_m: float
    cw_sling_stiffness_n_m: float


def _unit(i: int) -> FloatArray:
    e = np.zeros(_N_FULL)
    e[i] = 1.0
    return e


@functools.lru_cache(maxsize=256)
def _assemble_cached(
    params: VerticalParams, car_position_m: float, brake: bool, emergency: bool
) -> VerticalSystem:
    r, inst, ms, mounts, pas = (
        params.roping, params.installation, params.masses, params.mounts, params.passengers,
    )
    n = r.ratio
    g = params.gravity_m_s2
    y = car_position_m
    l_f, l_c = sling_lengths_m(params, y)
    rm = rope_masses_kg(params, y)
    m_mf, m_mc, m_kf, m_kc = rm["car_sling_kg"], rm["cw_sling_kg"], rm["comp_car_kg"], rm["comp_cw_kg"]

    # ---- mass matrix (kinetic energy)
    mass = np.zeros((_N_FULL, _N_FULL))
    pulley_inertia = sum(p.inertia_kg_m2 / p.radius_m**2 for p in r.diverter_pulleys)
    mass[SHEAVE, SHEAVE] = inst.sheave_inertia_kg_m2 / inst.sheave_radius_m**2 + pulley_inertia
    mass[MACHINE, MACHINE] = ms.machine_kg
    mass[FRAME, FRAME] = ms.frame_kg + 0.5 * m_mf + 0.5 * m_kf
    mass[CAR, CAR] = ms.car_kg
    mass[PASSENGERS, PASSENGERS] = pas.mass_kg
    mass[COUNTERWEIGHT, COUNTERWEIGHT] = ms.counterweight_kg + 0.5 * m_mc + 0.5 * m_kc
    comp = params.compensation
    if comp is not None:
        mass[COMP_SHEAVE, COMP_SHEAVE] = comp.sheave_mass_kg + 0.5 * (m_kf + m_kc)
    top_f = _unit(SHEAVE) / n + _unit(MACHINE)  # car-side sling top node
    top_c = -_unit(SHEAVE) / n + _unit(MACHINE)  # cw-side sling top node
    mass += 0.5 * m_mf * np.outer(top_f, top_f) + 0.5 * m_mc * np.outer(top_c, top_c)

    # ---- gravity (potential of the same lumps)
    grav = np.zeros(_N_FULL)
    grav -= g * (0.5 * m_mf * top_f + 0.5 * m_mc * top_c)
    grav[MACHINE] -= g * ms.machine_kg
    grav[FRAME] -= g * (ms.frame_kg + 0.5 * m_mf + 0.5 * m_kf)
    grav[CAR] -= g * ms.car_kg
    grav[PASSENGERS] -= g * pas.mass_kg
    grav[COUNTERWEIGHT] -= g * (ms.counterweight_kg + 0.5 * m_mc + 0.5 * m_kc)
    if comp is not None:
        grav[COMP_SHEAVE] -= g * (comp.sheave_mass_kg + 0.5 * (m_kf + m_kc))

    # ---- elements: (B, k, c)
    k_f = roping.sling_rope_direction_stiffness_n_m(
        n_ropes=r.n_ropes, rope_ea_n=r.rope_ea_n, length_m=l_f,
        end_stiffness_per_rope_n_m=r.end_stiffness_car_n_m,
        pulley_stiffnesses_n_m=[p.stiffness_n_m for p in r.diverter_pulleys if p.side == "car"],
    )
    k_c = roping.sling_rope_direction_stiffness_n_m(
        n_ropes=r.n_ropes, rope_ea_n=r.rope_ea_n, length_m=l_c,
        end_stiffness_per_rope_n_m=r.end_stiffness_cw_n_m,
        pulley_stiffnesses_n_m=[p.stiffness_n_m for p in r.diverter_pulleys if p.side == "cw"],
    )
    m_susp_f = ms.frame_kg + ms.car_kg + pas.mass_kg
    c_f = 2.0 * r.rope_damping_ratio * math.sqrt(k_f * m_susp_f / n**2)
    c_c = 2.0 * r.rope_damping_ratio * math.sqrt(k_c * ms.counterweight_kg / n**2)
    elements: list[tuple[FloatArray, float, float]] = [
        (_unit(SHEAVE) + n * _unit(MACHINE) - n * _unit(FRAME), k_f, c_f),
        (-_unit(SHEAVE) + n * _unit(MACHINE) - n * _unit(COUNTERWEIGHT), k_c, c_c),
        (_unit(MACHINE), mounts.machine_stiffness_n_m, mounts.machine_damping_n_s_m),
        (_unit(CAR) - _unit(FRAME), mounts.car_stiffness_n_m, mounts.car_damping_n_s_m),
    ]
    if pas.count > 0:
        elements.append(
            (_unit(PASSENGERS) - _unit(CAR), pas.count * pas.one_stiffness_n_m, pas.count * pas.one_damping_n_s_m)
        )
    if comp is not None:
        l_kf, l_kc = _comp_lengths_m(comp, inst.travel_m, y)
        k_k = comp.n_ropes * comp.rope_ea_n / (l_kf + l_kc)
        c_k = comp.damping_ratio * math.sqrt(k_k * comp.sheave_mass_kg)
        elements.append((_unit(FRAME) + _unit(COUNTERWEIGHT) - 2.0 * _unit(COMP_SHEAVE), k_k, c_k))
    bb = params.brake_buffer
    if brake:
        elements.append((_unit(SHEAVE), bb.brake_stiffness_n_m, bb.brake_damping_n_s_m))
    if emergency:
        elements.append((_unit(FRAME), bb.emergency_stiffness_n_m, bb.emergency_damping_n_s_m))
    stiff = np.zeros((_N_FULL, _N_FULL))
    damp = np.zeros((_N_FULL, _N_FULL))
    for b, k, c in elements:
        bb_outer = np.outer(b, b)
        stiff += k * bb_outer
        damp += c * bb_outer

    act = np.array(_active(params))
    sub = np.ix_(act, act)
    out = VerticalSystem(
        dof_names=dof_names(params),
        car_position_m=y,
        mass_kg=mass[sub],
        damping_n_s_m=damp[sub],
        stiffness_n_m=stiff[sub],
        gravity_n=grav[act],
        car_sling_stiffness_n_m=k_f,
        cw_sling_stiffness_n_m=k_c,
    )
    for a in (out.mass_kg, out.damping_n_s_m, out.stiffness_n_m, out.gravity_n):
        a.setflags(write=False)
    return out


def assemble(
    params: VerticalParams,
    car_position_m: float,
    *,
    brake_engaged: bool = False,
    emergency_engaged: bool = False,
) -> VerticalSystem:
    """Assemble ``M``, ``C``, ``K`` and gravity at a car position [m] (cached per position)."""
    return _assemble_cached(params, float(_finite("car_position_m", car_position_m)), brake_engaged, emergency_engaged)


def rigid_travel_mode(params: VerticalParams) -> FloatArray:
    """Displacement of every active DOF per metre of car travel (rigid: nothing strained)."""
    n = params.roping.ratio
    full = {
        "alpha_r_m": float(n),
        "y_ma_m": 0.0,
        "y_fr_m": 1.0,
        "y_ca_m": 1.0,
        "y_pa_m": 1.0,
        "y_cw_m": -1.0,
        "y_cs_m": 0.0,
    }
    return np.array([full[name] for name in dof_names(params)])


def speed_controller_gains(params: VerticalParams, bandwidth_hz: float) -> tuple[float, float, float]:
    """PI gains ``(kp [N m s/m], ki [N m/m], m_eq [kg])`` of a critically damped speed loop.

    Tuned on the rigid travel mode: periphery-referred mass ``m_eq = rᵀ M r / n²``
    (``r`` per metre of car travel, M at mid-travel), closed-loop natural
    frequency ``bandwidth_hz``: ``kp = 2 ω R m_eq``, ``ki = ω² R m_eq``.
    """
    bw = _positive("speed_controller.bandwidth_hz", bandwidth_hz)
    n = params.roping.ratio
    rigid = rigid_travel_mode(params)
    m_eq = float(rigid @ assemble(params, 0.5 * params.installation.travel_m).mass_kg @ rigid) / n**2
    w = 2.0 * math.pi * bw
    r_m = params.installation.sheave_radius_m
    return 2.0 * w * r_m * m_eq, w * w * r_m * m_eq, m_eq


# --------------------------------------------------------------------------- dynamics


def _car_position(x: FloatArray, inputs: VerticalInputs, params: VerticalParams) -> float:
    if inputs.frozen_car_position_m is not None:
        return inputs.frozen_car_position_m
    return float(x[0]) / params.roping.ratio


def drive_torque_nm(t: float, x: FloatArray, inputs: VerticalInputs, params: VerticalParams) -> float:
    """Drive torque [N m] at ``(t, x)`` excluding the ``−kd α̈R`` term of a PID."""
    if inputs.torque_nm is not None:
        return float(inputs.torque_nm(t))
    ctl = inputs.controller
    assert ctl is not None
    ndof = x.shape[0] // 2
    alpha, alpha_dot = float(x[0]), float(x[ndof])
    torque = ctl.kp_nm_s_per_m * (ctl.velocity_setpoint_m_s(t) - alpha_dot)
    torque += ctl.ki_nm_per_m * (ctl.position_setpoint_m(t) - alpha)
    if ctl.acceleration_setpoint_m_s2 is not None:
        torque += ctl.kd_nm_s2_per_m * ctl.acceleration_setpoint_m_s2(t)
    if ctl.feedforward_torque_nm is not None:
        torque += ctl.feedforward_torque_nm(t)
    if ctl.static_feedforward:
        torque += static_drive_torque_nm(params, _car_position(x, inputs, params))
    return torque


def generalized_force(
    t: float, x: FloatArray, inputs: VerticalInputs, params: VerticalParams
) -> tuple[FloatArray, FloatArray]:
    """Mass-matrix form: returns ``(M, f)`` with ``M q̈ = f`` at ``(t, x)``.

    ``x = [q, q̇]``, shape ``(2N,)``, DOFs as :func:`dof_names`.
    """
    ndof = x.shape[0] // 2
    q, qd = x[:ndof], x[ndof:]
    sys = assemble(
        params, _car_position(x, inputs, params),
        brake_engaged=inputs.brake_engaged, emergency_engaged=inputs.emergency_engaged,
    )
    if sys.mass_kg.shape[0] != ndof:
        raise ConfigError("x", x.shape, f"state must have 2 x {sys.mass_kg.shape[0]} entries")
    f = sys.gravity_n - sys.damping_n_s_m @ qd - sys.stiffness_n_m @ q
    r_m = params.installation.sheave_radius_m
    f[0] += drive_torque_nm(t, x, inputs, params) / r_m
    bb = params.brake_buffer
    if inputs.brake_engaged:
        f[0] += bb.brake_stiffness_n_m * inputs.brake_anchor_m
    if inputs.emergency_engaged:
        f[2] += bb.emergency_stiffness_n_m * inputs.emergency_anchor_m
    mass = sys.mass_kg
    if inputs.controller is not None and inputs.controller.kd_nm_s2_per_m > 0.0:
        mass = mass.copy()
        mass[0, 0] += inputs.controller.kd_nm_s2_per_m / r_m
    return mass, f


def rhs(t: float, x: FloatArray, inputs: VerticalInputs, params: VerticalParams) -> FloatArray:
    """``ẋ = [q̇, M⁻¹ f]`` for ``scipy.integrate.solve_ivp`` (``args=(inputs, params)``)."""
    ndof = x.shape[0] // 2
    mass, f = generalized_force(t, x, inputs, params)
    out = np.empty_like(x, dtype=float)
    out[:ndof] = x[ndof:]
    out[ndof:] = np.linalg.solve(mass, f)
    return out


def mechanical_energy_j(
    x: FloatArray, params: VerticalParams, car_position_m: float, torque_nm: float = 0.0
) -> float:
    """Total energy [J] of the frozen-length system under gravity and a constant
    drive torque: ``½ q̇ᵀMq̇ + ½ qᵀKq − f_gᵀq − (T/R) αR`` (conserved when damping,
    brake and buffer are off)."""
    sys = assemble(params, car_position_m)
    ndof = sys.mass_kg.shape[0]
    q, qd = x[:ndof], x[ndof:]
    kinetic = 0.5 * qd @ sys.mass_kg @ qd
    potential = 0.5 * q @ sys.stiffness_n_m @ q - sys.gravity_n @ q
    potential -= torque_nm / params.installation.sheave_radius_m * q[0]
    return float(kinetic + potential)


# --------------------------------------------------------------------------- statics, modes


@dataclass(frozen=True)
class StaticEquilibrium:
    """Static state with the sheave held at ``αR = n y``: displacements ``q_m``
    (active DOFs, shape ``(N,)``) and the holding torque [N m]."""

    dof_names: tuple[str, ...]
    q_m: FloatArray
    holding_torque_nm: float


def static_equilibrium(params: VerticalParams, car_position_m: float) -> StaticEquilibrium:
    """Static equilibrium under gravity with the sheave held at ``αR = n y``.

    Solves ``K q = f_g`` for every DOF but ``αR``; the holding torque is
    ``R (K q − f_g)[αR]``.
    """
    sys = assemble(params, car_position_m)
    k, f = sys.stiffness_n_m, sys.gravity_n
    ndof = k.shape[0]
    alpha0 = params.roping.ratio * float(car_position_m)
    q = np.zeros(ndof)
    q[0] = alpha0
    free = slice(1, ndof)
    q[free] = np.linalg.solve(k[free, free], f[free] - k[free, 0] * alpha0)
    torque = params.installation.sheave_radius_m * float(k[0] @ q - f[0])
    q.setflags(write=False)
    return StaticEquilibrium(dof_names=sys.dof_names, q_m=q, holding_torque_nm=torque)


def modal_analysis(
    params: VerticalParams, car_position_m: float, sheave: Literal["held", "free"] = "held"
) -> tuple[FloatArray, FloatArray, tuple[str, ...]]:
    """Undamped modes at a car position: ``(freq_hz (m,), shapes (N, m), dof_names)``.

    ``sheave="held"`` locks ``αR`` (brake on, or a stiff speed loop); ``"free"``
    keeps it (the rigid travel mode appears at 0 Hz).  Mass-normalised shapes.
    """
    if sheave not in ("held", "free"):
        raise ConfigError("sheave", sheave, "must be 'held' or 'free'")
    sys = assemble(params, car_position_m)
    names = sys.dof_names
    k, m = sys.stiffness_n_m, sys.mass_kg
    if sheave == "held":
        k, m, names = k[1:, 1:], m[1:, 1:], names[1:]
    w2, shapes = scipy.linalg.eigh(k, m)
    w2 = np.clip(w2, 0.0, None)
    return np.sqrt(w2) / (2.0 * math.pi), shapes, names


def natural_frequencies_hz(
    params: VerticalParams, car_position_m: float, sheave: Literal["held", "free"] = "held"
) -> FloatArray:
    """Undamped natural frequencies [Hz], ascending (see :func:`modal_analysis`)."""
    return modal_analysis(params, car_position_m, sheave)[0]


