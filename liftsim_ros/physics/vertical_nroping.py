"""Discrete vertical model of a traction lift with n:1 roping (Alonso & Herrera 2016).

The ElevaCAD model: rigid bodies moving vertically, joined by spring/damper
elements, in mass-matrix form ``M(y) q̈ + C(y) q̇ + K(y) q = F(t)``.

Degrees of freedom (``q``, metres, upward positive; the active subset is
``dof_names(params)``):

====== ========================================================================
alpha_r_m  ``αR``, displacement of a point on the traction-sheave periphery
           (positive hauls the car-side rope in, i.e. lifts the car)
y_ma_m     machine (stator + bedplate) on its silent blocks ``k_MA, c_MA``
y_fr_m     car frame
y_ca_m     car, on ``n_ib`` isolation blocks: ``k_CA = n_ib k_ib``
y_pa_m     passengers (only if ``passengers.count > 0``): ``k_PA = n_P k_1p``,
           ``k_1p`` the series of body, shoe and floor stiffness
y_cw_m     counterweight
y_cs_m     compensating (tension) sheave (only if ``compensation`` is given)
====== ========================================================================

Reference configuration ``q = 0``: every element unstretched, car at the bottom
landing.  The rigid travel mode ``q = y (n, 0, 1, 1, 1, −1, ½·0)`` strains
nothing; ``K`` acts on element elongations only.

Elements (each one a row ``B`` with elongation ``e = B q``; ``K = Σ k BᵀB``,
``C = Σ c BᵀB``):

- car sling ``e_f = αR + n y_MA − n y_FR`` and counterweight sling
  ``e_c = −αR + n y_MA − n y_CW`` (rope-direction elongations).  The sheave,
  the rope hitches and the top diverter pulleys sit on the machine bedplate
  (paper fig. 1: drive, diverter pulley and bed isolated together), so a
  machine displacement changes each sling by ``n y_MA``.  Stiffness: ``n_R``
  ropes ``EA/l``, ``n_R`` end terminals and that sling's diverter pulleys in
  series (:func:`liftsim_ros.physics.roping.sling_rope_direction_stiffness_n_m`);
  car-referred this is ``k_FR = n² k_f`` (paper eq. 12, Table 1).  Lengths from
  the car position ``y``: ``l_f = s0f + n (h − y)``, ``l_c = s0c + n y`` (eq. 9).
  Damping: ``c = 2 ς sqrt(k m_s / n²)``, i.e. the suspended mass ``m_s``
  (``m_FR + m_CA + m_PA`` resp. ``m_CW``, as in the paper's single-rope test)
  bouncing on its sling has damping ratio ``ς``, the single-rope damping
  factor.  End terminals and pulleys are treated as springs only.
- machine silent blocks ``e = y_MA`` (to the building).
- car isolation blocks ``e = y_CA − y_FR``; passengers ``e = y_PA − y_CA``.
- compensating ropes, 1:1 from car frame round the free tension sheave to the
  counterweight: ``e_k = y_FR + y_CW − 2 y_CS``, stiffness ``n_C EA_c/(l_kf+l_kc)``
  (uniform tension round a frictionless sheave; the loop length does not depend
  on car position), damping ratio ``ζ_c`` of the tension sheave on the loop.
- brake ``k_BR, c_BR`` on ``αR`` (relative to the stator, to an anchor) and
  buffer / safety gear ``k_EM, c_EM`` on ``y_FR`` (to an anchor): switched on by
  :class:`VerticalInputs`, off in normal running.

Masses (kinetic energy, hence ``M`` symmetric positive definite):
``M(1,1) = I_RM/R² + Σ I_d/r_d²`` (paper eq. 8, every diverter pulley counted at
the sheave rim speed, as in Table 1's ``M(1,1)`` row).  Half of each sling's rope
mass ``m_mf = n_R ρA l_f`` (``m_mc`` likewise, eq. 4) is lumped on the car frame
(counterweight); the other half on the sling's top node, whose car-equivalent
displacement is ``αR/n + y_MA`` (``−αR/n + y_MA`` on the counterweight side).
For ``n = 1`` this is exactly the paper's lumping (``(m_mf + m_mc)/2`` in
``M(1,1)`` and on the machine; gravity torque ``(m_mc − m_mf) g R / 2``); for any
``n`` it makes the model's static holding torque equal Table 1's
``(m_FR + m_CA + m_PA + m_mf − m_CW − m_mc) g R / n`` exactly (a real n:1 sling
hands the weight of all but the last fall to the hitches).  Half of each
compensating-rope fall is lumped on its upper end, half on the tension sheave.

Drive: either a torque ``T(t)`` [N m] or a PI(D) speed controller on the sheave
periphery following position/velocity setpoint callables
(:class:`SpeedController`).  The generalised force on ``αR`` is ``T / R``.

Lengths (and with them ``M``, ``C``, ``K`` and the rope weights) follow the car
position ``y = αR / n`` of the state, or stay frozen at
``VerticalInputs.frozen_car_position_m`` (linear time-invariant system: the
"instantaneous" model whose eigenfrequencies :func:`natural_frequencies_hz`
returns).  With moving lengths the coefficients are updated quasi-statically
(as in the paper); no ``dM/dt`` terms are kept.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics import roping

__all__ = [
    "DOF_NAMES",
    "BrakeBufferParams",
    "CompensationParams",
    "DiverterPulley",
    "InstallationParams",
    "MassParams",
    "MountParams",
    "PassengerParams",
    "RopingParams",
    "SpeedController",
    "StaticEquilibrium",
    "VerticalInputs",
    "VerticalParams",
    "VerticalSystem",
    "assemble",
    "dof_names",
    "drive_torque_nm",
    "generalized_force",
    "load_vertical_params",
    "mechanical_energy_j",
    "modal_analysis",
    "natural_frequencies_hz",
    "rhs",
    "rope_masses_kg",
    "sling_lengths_m",
    "static_drive_torque_nm",
    "static_equilibrium",
    "vertical_params_from_mapping",
]

FloatArray = NDArray[np.float64]

DOF_NAMES: tuple[str, ...] = ("alpha_r_m", "y_ma_m", "y_fr_m", "y_ca_m", "y_pa_m", "y_cw_m", "y_cs_m")
SHEAVE, MACHINE, FRAME, CAR, PASSENGERS, COUNTERWEIGHT, COMP_SHEAVE = range(7)
_N_FULL = 7


# --------------------------------------------------------------------------- validation


def _finite(field_name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(field_name, value, "must be a finite number")
    return float(value)


def _positive(field_name: str, value: object) -> float:
    v = _finite(field_name, value)
    if v <= 0.0:
        raise ConfigError(field_name, value, "must be > 0")
    return v


def _non_negative(field_name: str, value: object) -> float:
    v = _finite(field_name, value)
    if v < 0.0:
        raise ConfigError(field_name, value, "must be >= 0")
    return v


def _stiffness_or_rigid(field_name: str, value: object) -> float:
    """A stiffness [N/m] > 0, or ``inf`` for a rigid element."""
    if isinstance(value, float) and math.isinf(value) and value > 0:
        return value
    return _positive(field_name, value)


def _count(field_name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(field_name, value, f"must be an integer >= {minimum}")
    return value


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class DiverterPulley:
    """A diverter (or car / counterweight) pulley on a hinged-hinged axle.

    ``side`` is ``"car"`` or ``"cw"`` (which sling it deviates).  Its stiffness is
    the rope-direction stiffness of
    :func:`liftsim_ros.physics.roping.diverter_pulley_stiffness_n_m`.
    """

    side: str
    inertia_kg_m2: float
    radius_m: float
    axle_youngs_modulus_pa: float
    axle_second_moment_m4: float
    axle_length_m: float
    wrap_angle_rad: float = math.pi

    def __post_init__(self) -> None:
        if self.side not in ("car", "cw"):
            raise ConfigError("diverter_pulleys.side", self.side, "must be 'car' or 'cw'")
        _non_negative("diverter_pulleys.inertia_kg_m2", self.inertia_kg_m2)
        _positive("diverter_pulleys.radius_m", self.radius_m)
        _positive("diverter_pulleys.axle_youngs_modulus_pa", self.axle_youngs_modulus_pa)
        _positive("diverter_pulleys.axle_second_moment_m4", self.axle_second_moment_m4)
        _positive("diverter_pulleys.axle_length_m", self.axle_length_m)
        w = _finite("diverter_pulleys.wrap_angle_rad", self.wrap_angle_rad)
        if not 0.0 < w <= math.pi:
            raise ConfigError("diverter_pulleys.wrap_angle_rad", self.wrap_angle_rad, "must be in (0, pi]")

    @property
    def stiffness_n_m(self) -> float:
        """Rope-direction stiffness [N/m]."""
        return roping.diverter_pulley_stiffness_n_m(
            self.axle_youngs_modulus_pa, self.axle_second_moment_m4, self.axle_length_m, self.wrap_angle_rad
        )


@dataclass(frozen=True)
class RopingParams:
    """Suspension ropes: roping ratio ``n``, ``n_R`` ropes, one rope's ``EA`` [N],
    mass per length [kg/m], single-rope damping factor ``ς`` [-], end-terminal
    stiffness per rope [N/m] (``inf`` = rigid) and the diverter pulleys."""

    ratio: int
    n_ropes: int
    rope_ea_n: float
    rope_mass_per_length_kg_m: float
    rope_damping_ratio: float
    end_stiffness_car_n_m: float = math.inf
    end_stiffness_cw_n_m: float = math.inf
    diverter_pulleys: tuple[DiverterPulley, ...] = ()

    def __post_init__(self) -> None:
        _count("roping.ratio", self.ratio, 1)
        _count("roping.n_ropes", self.n_ropes, 1)
        _positive("roping.rope_ea_n", self.rope_ea_n)
        _non_negative("roping.rope_mass_per_length_kg_m", self.rope_mass_per_length_kg_m)
        z = _non_negative("roping.rope_damping_ratio", self.rope_damping_ratio)
        if z >= 1.0:
            raise ConfigError("roping.rope_damping_ratio", self.rope_damping_ratio, "must be < 1")
        _stiffness_or_rigid("roping.end_stiffness_car_n_m", self.end_stiffness_car_n_m)
        _stiffness_or_rigid("roping.end_stiffness_cw_n_m", self.end_stiffness_cw_n_m)
        if not isinstance(self.diverter_pulleys, tuple) or not all(
            isinstance(p, DiverterPulley) for p in self.diverter_pulleys
        ):
            raise ConfigError("roping.diverter_pulleys", self.diverter_pulleys, "must be a tuple of DiverterPulley")


@dataclass(frozen=True)
class InstallationParams:
    """Travel ``h`` [m], minimum free sling lengths ``s0f``/``s0c`` [m] (eq. 9, car at
    the top / bottom landing), traction-sheave radius ``R`` [m] and the inertia of
    the shaft (sheave, rotor, brake, flywheel) ``I_RM`` [kg m²]."""

    travel_m: float
    s0_car_m: float
    s0_cw_m: float
    sheave_radius_m: float
    sheave_inertia_kg_m2: float

    def __post_init__(self) -> None:
        _positive("installation.travel_m", self.travel_m)
        _non_negative("installation.s0_car_m", self.s0_car_m)
        _non_negative("installation.s0_cw_m", self.s0_cw_m)
        _positive("installation.sheave_radius_m", self.sheave_radius_m)
        _positive("installation.sheave_inertia_kg_m2", self.sheave_inertia_kg_m2)


@dataclass(frozen=True)
class MassParams:
    """Rigid masses [kg]: car frame ``m_FR``, car ``m_CA``, counterweight ``m_CW``,
    machine ``m_MA`` (stator, bedplate, sheave)."""

    frame_kg: float
    car_kg: float
    counterweight_kg: float
    machine_kg: float

    def __post_init__(self) -> None:
        for f in fields(self):
            _positive(f"masses.{f.name}", getattr(self, f.name))


@dataclass(frozen=True)
class MountParams:
    """Machine silent blocks ``k_MA`` [N/m], ``c_MA`` [N s/m] (the equivalent of the
    joints in series, paper §3) and car isolation blocks: ``n_ib`` blocks of
    ``k_ib`` [N/m], ``c_ib`` [N s/m] in parallel (eq. 1)."""

    machine_stiffness_n_m: float
    machine_damping_n_s_m: float
    n_isolation_blocks: int
    isolation_block_stiffness_n_m: float
    isolation_block_damping_n_s_m: float

    def __post_init__(self) -> None:
        _positive("mounts.machine_stiffness_n_m", self.machine_stiffness_n_m)
        _non_negative("mounts.machine_damping_n_s_m", self.machine_damping_n_s_m)
        _count("mounts.n_isolation_blocks", self.n_isolation_blocks, 1)
        _positive("mounts.isolation_block_stiffness_n_m", self.isolation_block_stiffness_n_m)
        _non_negative("mounts.isolation_block_damping_n_s_m", self.isolation_block_damping_n_s_m)

    @property
    def car_stiffness_n_m(self) -> float:
        """``k_CA = n_ib k_ib`` [N/m]."""
        return self.n_isolation_blocks * self.isolation_block_stiffness_n_m

    @property
    def car_damping_n_s_m(self) -> float:
        """``c_CA = n_ib c_ib`` [N s/m]."""
        return self.n_isolation_blocks * self.isolation_block_damping_n_s_m


@dataclass(frozen=True)
class PassengerParams:
    """``n_P`` passengers of ``m_1p`` [kg] moving in phase (eq. 6); one passenger's
    body (bare feet), shoe and floor spring/dampers in series (eq. 5)."""

    count: int
    mass_each_kg: float
    body_stiffness_n_m: float
    body_damping_n_s_m: float
    shoe_stiffness_n_m: float
    shoe_damping_n_s_m: float
    floor_stiffness_n_m: float
    floor_damping_n_s_m: float

    def __post_init__(self) -> None:
        _count("passengers.count", self.count, 0)
        _positive("passengers.mass_each_kg", self.mass_each_kg)
        for name in ("body", "shoe", "floor"):
            _stiffness_or_rigid(f"passengers.{name}_stiffness_n_m", getattr(self, f"{name}_stiffness_n_m"))
            d = getattr(self, f"{name}_damping_n_s_m")
            if not (isinstance(d, float) and math.isinf(d) and d > 0):
                _non_negative(f"passengers.{name}_damping_n_s_m", d)

    @property
    def one_stiffness_n_m(self) -> float:
        """``k_1p = 1 / (1/k_pa + 1/k_sh + 1/k_fl)`` [N/m]."""
        return roping.series_stiffness_n_m(
            [self.body_stiffness_n_m, self.shoe_stiffness_n_m, self.floor_stiffness_n_m]
        )

    @property
    def one_damping_n_s_m(self) -> float:
        """``c_1p`` [N s/m], the same series rule (a zero damper gives 0)."""
        cs = [self.body_damping_n_s_m, self.shoe_damping_n_s_m, self.floor_damping_n_s_m]
        if any(c == 0.0 for c in cs):
            return 0.0
        return roping.series_stiffness_n_m(cs)

    @property
    def mass_kg(self) -> float:
        """``m_PA = n_P m_1p``."""
        return self.count * self.mass_each_kg


@dataclass(frozen=True)
class CompensationParams:
    """Compensating ropes (1:1) round a free tension sheave of mass ``m_CS``.

    ``s0_car_m`` / ``s0_cw_m``: free length of the car-side fall with the car at the
    bottom landing / of the counterweight-side fall with the car at the top.
    """

    n_ropes: int
    rope_ea_n: float
    rope_mass_per_length_kg_m: float
    s0_car_m: float
    s0_cw_m: float
    sheave_mass_kg: float
    damping_ratio: float

    def __post_init__(self) -> None:
        _count("compensation.n_ropes", self.n_ropes, 1)
        _positive("compensation.rope_ea_n", self.rope_ea_n)
        _non_negative("compensation.rope_mass_per_length_kg_m", self.rope_mass_per_length_kg_m)
        _positive("compensation.s0_car_m", self.s0_car_m)
        _positive("compensation.s0_cw_m", self.s0_cw_m)
        _positive("compensation.sheave_mass_kg", self.sheave_mass_kg)
        z = _non_negative("compensation.damping_ratio", self.damping_ratio)
        if z >= 1.0:
            raise ConfigError("compensation.damping_ratio", self.damping_ratio, "must be < 1")


@dataclass(frozen=True)
class BrakeBufferParams:
    """Brake on the sheave periphery ``k_BR`` [N/m], ``c_BR`` [N s/m] and buffer /
    safety-gear element on the car frame ``k_EM`` [N/m], ``c_EM`` [N s/m]."""

    brake_stiffness_n_m: float = 1.0e8
    brake_damping_n_s_m: float = 1.0e4
    emergency_stiffness_n_m: float = 1.0e6
    emergency_damping_n_s_m: float = 1.0e4

    def __post_init__(self) -> None:
        _positive("brake_buffer.brake_stiffness_n_m", self.brake_stiffness_n_m)
        _non_negative("brake_buffer.brake_damping_n_s_m", self.brake_damping_n_s_m)
        _positive("brake_buffer.emergency_stiffness_n_m", self.emergency_stiffness_n_m)
        _non_negative("brake_buffer.emergency_damping_n_s_m", self.emergency_damping_n_s_m)


@dataclass(frozen=True)
class VerticalParams:
    """All parameters of the vertical model (SI units)."""

    roping: RopingParams
    installation: InstallationParams
    masses: MassParams
    mounts: MountParams
    passengers: PassengerParams
    compensation: CompensationParams | None = None
    brake_buffer: BrakeBufferParams = field(default_factory=BrakeBufferParams)
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        _positive("gravity_m_s2", self.gravity_m_s2)
        for name, cls in (
            ("roping", RopingParams),
            ("installation", InstallationParams),
            ("masses", MassParams),
            ("mounts", MountParams),
            ("passengers", PassengerParams),
            ("brake_buffer", BrakeBufferParams),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(name, getattr(self, name), f"must be a {cls.__name__}")
        if self.compensation is not None and not isinstance(self.compensation, CompensationParams):
            raise ConfigError("compensation", self.compensation, "must be CompensationParams or None")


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


# --------------------------------------------------------------------------- config loading

_SECTIONS: dict[str, type] = {
    "roping": RopingParams,
    "installation": InstallationParams,
    "masses": MassParams,
    "mounts": MountParams,
    "passengers": PassengerParams,
    "compensation": CompensationParams,
    "brake_buffer": BrakeBufferParams,
}


def _build(cls: type, data: object, where: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(where, data, "must be a mapping")
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}", data[unknown[0]], f"unknown key; expected one of {sorted(names)}")
    kwargs = dict(data)
    if cls is RopingParams and "diverter_pulleys" in kwargs:
        pulleys = kwargs["diverter_pulleys"] or []
        if not isinstance(pulleys, list):
            raise ConfigError(f"{where}.diverter_pulleys", pulleys, "must be a list of mappings")
        kwargs["diverter_pulleys"] = tuple(
            _build(DiverterPulley, p, f"{where}.diverter_pulleys[{i}]") for i, p in enumerate(pulleys)
        )
    for key, value in kwargs.items():
        if isinstance(value, int) and not isinstance(value, bool) and key not in (
            "ratio", "n_ropes", "n_isolation_blocks", "count",
        ):
            kwargs[key] = float(value)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(where, sorted(data), f"missing keys: {exc}") from None


def vertical_params_from_mapping(data: Mapping[str, Any]) -> VerticalParams:
    """Build :class:`VerticalParams` from a mapping of sections (a YAML document's
    ``vertical_model`` block); unknown keys are errors."""
    if not isinstance(data, Mapping):
        raise ConfigError("vertical_model", data, "must be a mapping")
    allowed = {*_SECTIONS, "gravity_m_s2"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(
            f"vertical_model.{unknown[0]}", data[unknown[0]], f"unknown section; expected {sorted(allowed)}"
        )
    kwargs: dict[str, Any] = {}
    for name, cls in _SECTIONS.items():
        if name in data and data[name] is not None:
            kwargs[name] = _build(cls, data[name], f"vertical_model.{name}")
        elif name not in ("compensation", "brake_buffer"):
            raise ConfigError(f"vertical_model.{name}", None, "section is required")
    if "gravity_m_s2" in data:
        kwargs["gravity_m_s2"] = data["gravity_m_s2"]
    return VerticalParams(**kwargs)


def load_vertical_params(path: str | Path) -> VerticalParams:
    """Read a YAML file whose top-level key ``vertical_model`` holds the sections."""
    from liftsim_ros.physics.config import read_yaml

    doc = read_yaml(path)  # strict: UTF-8 text, no duplicate keys; errors name the file and line
    if not isinstance(doc, Mapping) or "vertical_model" not in doc:
        raise ConfigError("vertical_model", None, f"{path}: top-level key 'vertical_model' is required")
    return vertical_params_from_mapping(doc["vertical_model"])
