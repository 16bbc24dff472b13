"""Seed 001's vertical n:1 model: its parameters (validated, frozen) and the DOF layout.

Split from :mod:`liftsim_ros.physics.vertical_nroping` (the model's description is there); the
assembly and dynamics are in :mod:`.vertical_assembly`, reading a YAML file in :mod:`.vertical_loading`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics import roping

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


