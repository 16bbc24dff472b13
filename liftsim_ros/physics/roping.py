"""n:1 roping relations of Alonso & Herrera (2016), Table 1, as functions.

In an n:1 roping the car (and the counterweight) hang on ``n`` falls of each of
``n_R`` ropes.  With frictionless, freely rotating pulleys the tension is uniform
along a rope, so for a suspended weight ``P``:

- each rope carries ``N1 = P / (n n_R)``           (rope tension ratio ``n n_R``);
- the sheave pays out ``n`` metres of rope per metre of car travel
  (``αR / y_FR = n`` in steady running);
- the drive torque is divided by ``n``;
- a rope elongation ``Δl`` moves the car by ``Δl / n`` while the rope pull on the
  car is ``n`` times the rope tension, so every compliance met along the rope
  (rope, end terminal, diverter pulley) is seen by the car multiplied by
  ``1/n²``: car-referred stiffness = ``n² ×`` rope-direction stiffness.

The last rule gives every stiffness row of Table 1: a top-drive sling of length
``n h`` (``n`` falls of height ``h``) gives ``n² n_R EA/(n h) = n n_R EA/h``; a
bottom drive adds one fall, ``(n+1) h``; ``n_R`` rope ends per side give
``n² n_R k_1e``; ``n_df`` diverter pulleys in series give ``n² k_d1 / n_df``.

Conventions: SI units; ``n`` is the roping ratio (integer ≥ 1), ``n_ropes`` the
number of parallel ropes ``n_R``.  "Rope-direction" stiffness means total rope
force (all ropes) per unit rope elongation; "car-referred" means force on the
car per unit car displacement.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from liftsim_ros.errors import ConfigError
from liftsim_ros.validate import positive as _positive

__all__ = [
    "car_referred_stiffness_n_m",
    "diverter_pulley_stiffness_n_m",
    "diverter_stiffness_factor",
    "mass_matrix_pulley_factor",
    "min_diverter_pulleys",
    "min_drive_torque_nm",
    "rope_end_stiffness_factor",
    "rope_length_over_travel",
    "rope_stiffness_factor_bottom_drive",
    "rope_stiffness_factor_top_drive",
    "rope_tension_per_rope_n",
    "rope_tension_ratio",
    "series_stiffness_n_m",
    "sheave_to_car_ratio",
    "sling_rope_direction_stiffness_n_m",
]


def _ratio(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError("roping.ratio", n, "must be an integer >= 1")
    return n


def _ropes(n_ropes: int) -> int:
    if isinstance(n_ropes, bool) or not isinstance(n_ropes, int) or n_ropes < 1:
        raise ConfigError("roping.n_ropes", n_ropes, "must be an integer >= 1")
    return n_ropes



def rope_tension_ratio(n: int, n_ropes: int) -> int:
    """Table 1 row 1: ``(m_FR + m_CA + m_PA + m_mf) g / N1 = n n_R`` (dimensionless)."""
    return _ratio(n) * _ropes(n_ropes)


def rope_tension_per_rope_n(
    suspended_mass_kg: float, n: int, n_ropes: int, gravity_m_s2: float = 9.81
) -> float:
    """Static tension of one rope [N] holding ``suspended_mass_kg`` on ``n n_R`` falls."""
    return suspended_mass_kg * gravity_m_s2 / rope_tension_ratio(n, n_ropes)


def min_drive_torque_nm(
    *,
    frame_kg: float,
    car_kg: float,
    passengers_kg: float,
    car_sling_kg: float,
    counterweight_kg: float,
    cw_sling_kg: float,
    sheave_radius_m: float,
    n: int,
    gravity_m_s2: float = 9.81,
) -> float:
    """Table 1 row 2: static drive torque [N m],
    ``T0 = (m_FR + m_CA + m_PA + m_mf − m_CW − m_mc) g R / n``.

    Positive when the car side is heavier (the drive must pull the car side up).
    ``car_sling_kg``/``cw_sling_kg`` are the masses ``m_mf``/``m_mc`` of the rope
    pieces between the sheave and the car/counterweight hitches.
    """
    imbalance_kg = frame_kg + car_kg + passengers_kg + car_sling_kg - counterweight_kg - cw_sling_kg
    return imbalance_kg * gravity_m_s2 * _positive("sheave_radius_m", sheave_radius_m) / _ratio(n)


def sheave_to_car_ratio(n: int) -> int:
    """Table 1 row 3: ``αR / y_FR = n`` in steady running (sheave periphery over car travel)."""
    return _ratio(n)


def rope_length_over_travel(n: int, n_ropes: int) -> int:
    """Table 1 row 4: necessary rope length (all ropes, car side) over travel ``h``: ``n n_R``."""
    return _ratio(n) * _ropes(n_ropes)


def rope_end_stiffness_factor(n: int, n_ropes: int) -> int:
    """Table 1 row 5: car-referred stiffness of the rope ends over one end's ``k_1fe``: ``n² n_R``."""
    return _ratio(n) ** 2 * _ropes(n_ropes)


def rope_stiffness_factor_top_drive(n: int, n_ropes: int) -> float:
    """Table 1 row 6: car-referred rope stiffness over ``EA/h``, top drive: ``n n_R``.

    The sling is ``n`` falls of height ``h`` (car at the bottom landing).
    """
    return float(_ratio(n) * _ropes(n_ropes))


def rope_stiffness_factor_bottom_drive(n: int, n_ropes: int) -> float:
    """Table 1 row 7: the same for a bottom drive (one extra fall): ``n² n_R / (n + 1)``."""
    n = _ratio(n)
    return n**2 * _ropes(n_ropes) / (n + 1)


def min_diverter_pulleys(n: int) -> int:
    """Table 1 row 8: minimum number of diverter pulleys with wrap β = π: ``2 (n − 1)``.

    Half of them (``n − 1``) are in the car sling, half in the counterweight sling.
    """
    return 2 * (_ratio(n) - 1)


def diverter_stiffness_factor(n: int, n_df: int) -> float:
    """Table 1 row 9: car-referred stiffness of ``n_df`` pulleys in series over one
    pulley's rope-direction stiffness ``k_d1``: ``n² / n_df`` (Table 1 uses the
    minimum ``n_df = n − 1``: 4 for 2:1, 16/3 for 4:1)."""
    if isinstance(n_df, bool) or not isinstance(n_df, int) or n_df < 1:
        raise ConfigError("n_df", n_df, "must be an integer >= 1")
    return _ratio(n) ** 2 / n_df


def mass_matrix_pulley_factor(n: int) -> int:
    """Table 1 row 10: minimum diverter-pulley contribution to ``M(1,1)`` over ``I_d/r_d²``:
    ``2 (n − 1)`` (each pulley adds ``I_d/r_d²``, paper eq. 8)."""
    return min_diverter_pulleys(n)


def diverter_pulley_stiffness_n_m(
    axle_youngs_modulus_pa: float,
    axle_second_moment_m4: float,
    axle_length_m: float,
    wrap_angle_rad: float,
) -> float:
    """Rope-direction stiffness [N/m] of a pulley on a hinged-hinged axle (paper fig. 4).

    The ropes (total tension ``N``) wrapped by ``β`` load the axle mid-span with
    ``F = 2 N sin(β/2)``; mid-span deflection ``f = F l³ / (48 E I)``; the rope path
    lengthens by ``2 f sin(β/2)``.  Hence ``N / Δl = 48 E I / (4 sin²(β/2) l³)``
    (``12 E I / l³`` for β = π).
    """
    e = _positive("axle_youngs_modulus_pa", axle_youngs_modulus_pa)
    i = _positive("axle_second_moment_m4", axle_second_moment_m4)
    length = _positive("axle_length_m", axle_length_m)
    if not (math.isfinite(wrap_angle_rad) and 0.0 < wrap_angle_rad <= math.pi):
        raise ConfigError("wrap_angle_rad", wrap_angle_rad, "must be in (0, pi]")
    s = math.sin(0.5 * wrap_angle_rad)
    return 48.0 * e * i / (4.0 * s * s * length**3)


def series_stiffness_n_m(stiffnesses_n_m: Iterable[float]) -> float:
    """Springs in series [N/m]: ``1 / Σ 1/k_i``; ``math.inf`` entries (rigid) are skipped."""
    compliance = 0.0
    for k in stiffnesses_n_m:
        if math.isinf(k):
            continue
        compliance += 1.0 / _positive("stiffness_n_m", k)
    return math.inf if compliance == 0.0 else 1.0 / compliance


def sling_rope_direction_stiffness_n_m(
    *,
    n_ropes: int,
    rope_ea_n: float,
    length_m: float,
    end_stiffness_per_rope_n_m: float,
    pulley_stiffnesses_n_m: Iterable[float] = (),
) -> float:
    """Rope-direction stiffness [N/m] of a sling: ``n_R`` ropes of length ``length_m``
    (all falls), ``n_R`` end terminals (``math.inf`` = rigid) and the pulleys in series."""
    n_r = _ropes(n_ropes)
    rope = n_r * _positive("rope_ea_n", rope_ea_n) / _positive("length_m", length_m)
    ends = math.inf if math.isinf(end_stiffness_per_rope_n_m) else n_r * end_stiffness_per_rope_n_m
    return series_stiffness_n_m([rope, ends, *pulley_stiffnesses_n_m])


def car_referred_stiffness_n_m(n: int, rope_direction_stiffness_n_m: float) -> float:
    """Car-referred stiffness [N/m] = ``n²`` × rope-direction stiffness (paper eq. 12)."""
    return _ratio(n) ** 2 * rope_direction_stiffness_n_m
