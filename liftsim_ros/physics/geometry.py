"""Shaft geometry: rope-section lengths, end heights and material velocities.

1:1 roping (docs/model.md §1), z upward from the bottom landing, car height ht.

=== ============================ ================= ================= =========================
 i  section                      top end           bottom end        length
=== ============================ ================= ================= =========================
 0  suspension, car side         traction sheave   car               L1 = h0 - ht
 1  compensating, car side       car               comp. sheave      L2 = ht + b1
 2  compensating, cw side        counterweight     comp. sheave      L3 = z_cw + b1
 3  suspension, cw side          diverter pulley   counterweight     L4 = h0 - b2 - z_cw
=== ============================ ================= ================= =========================

with z_cw = h_trav - ht + c0. The rope of sections 0 and 1 moves with the car
(axial material velocity w = +v_car, upward positive), that of 2 and 3 with the
counterweight (w = -v_car).

n:1 suspension roping (``roping_ratio`` n > 1, seed 001): sections 0 and 3
are the falls that run over the traction sheave, from the sheave (diverter)
down to the car (counterweight) pulleys; their lengths are those above but
their rope runs n times as fast as the car, w = ±n v_car. With ``falls=True``
the other n − 1 falls of each sling (between the car or counterweight
pulleys, the diverters above and the dead-end hitch) are sections too,
appended after the four (:func:`fall_names`): same length, top end and
length rate as their side's sheave fall, each with its own material
velocity. Counted from the dead end, the rope in the falls runs at
0, 2v, −2v, 4v, … (dead end in the machine room, n even) or v, −v, 3v, …
(dead end on the car, n odd): the rope keeps its speed relative to each pulley, so it
gains 2v round every car pulley and keeps it round every fixed one. Without
``falls`` they stretch with the sling (``ModelParams.axial_length_ratio``)
but their lateral motion is not modelled. The compensating ropes hang 1:1
from car and counterweight.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.config import LiftGeometry

SECTION_NAMES: tuple[str, ...] = ("susp_car", "comp_car", "comp_cw", "susp_cw")

SECTION_TITLES: dict[str, str] = {
    "susp_car": "suspension rope, car side",
    "comp_car": "compensating rope, car side",
    "comp_cw": "compensating rope, counterweight side",
    "susp_cw": "suspension rope, counterweight side",
    "rig": "rig rope",
}


def fall_names(roping_ratio: int) -> tuple[str, ...]:
    """Names of the extra falls of an n:1 sling, car side then counterweight side, counted from the
    sheave fall (fall 1, the section ``susp_car`` / ``susp_cw`` itself): ``susp_car_fall2`` …"""
    extra = range(2, roping_ratio + 1)
    return tuple(f"susp_car_fall{k}" for k in extra) + tuple(f"susp_cw_fall{k}" for k in extra)


def fall_speed_factors(roping_ratio: int) -> list[float]:
    """Material velocity of falls 1..n (from the sheave) per unit car speed, car side, upward positive."""
    n = roping_ratio
    speeds = []
    s = 0.0 if n % 2 == 0 else 1.0  # speed along the rope path, from the dead end
    up = n % 2 == 1  # the first fall from the dead end runs up from the car (odd n) or down from the hitch
    for _ in range(n):
        speeds.append(s if up else -s)
        if not up:  # round a car pulley: the rope gains twice the car's speed
            s += 2.0
        up = not up
    return speeds[::-1]


@dataclass(frozen=True)
class SectionMotion:
    """Kinematics of every section at one instant; arrays of shape ``(n_sections,)``.

    ``length_m`` L, ``length_rate_m_s`` dL/dt, ``length_acc_m_s2`` d²L/dt²,
    ``z_top_m`` and its rates (the top end's height), ``w_m_s`` the axial
    material velocity (upward positive) and ``w_rate_m_s2`` its rate.
    """

    length_m: NDArray[np.float64]
    length_rate_m_s: NDArray[np.float64]
    length_acc_m_s2: NDArray[np.float64]
    z_top_m: NDArray[np.float64]
    z_top_rate_m_s: NDArray[np.float64]
    z_top_acc_m_s2: NDArray[np.float64]
    w_m_s: NDArray[np.float64]
    w_rate_m_s2: NDArray[np.float64]

    @property
    def z_bot_m(self) -> NDArray[np.float64]:
        return self.z_top_m - self.length_m


class ShaftGeometry:
    """Lengths and end motions of the four sections as functions of the car's motion (1:1 or n:1)."""

    def __init__(self, geo: LiftGeometry, roping_ratio: int = 1, falls: bool = False):
        if isinstance(roping_ratio, bool) or not isinstance(roping_ratio, int) or roping_ratio < 1:
            raise ConfigError("roping_ratio", roping_ratio, "must be a whole number >= 1")
        self.geo = geo
        self.roping_ratio = roping_ratio
        self.falls = falls and roping_ratio > 1
        h0, b1, b2 = geo.sheave_height_m, geo.comp_sheave_depth_m, geo.diverter_drop_m
        self.sheave_height_m = h0
        self.diverter_height_m = h0 - b2
        self.pit_height_m = -b1
        # d(length)/d(ht) and d(z_top)/d(ht) per section; lengths are affine in ht
        self._dl = np.array([-1.0, 1.0, -1.0, 1.0])
        self._dz_top = np.array([0.0, 1.0, -1.0, 0.0])
        n = float(roping_ratio)
        self._w_sign = np.array([n, 1.0, -1.0, -n])
        zc0 = self.cw_height_m(0.0)
        self._l0 = np.array([h0, b1, zc0 + b1, h0 - b2 - zc0])
        self._z0 = np.array([h0, 0.0, zc0, h0 - b2])
        self.section_names = SECTION_NAMES
        if self.falls:
            k = roping_ratio - 1
            speeds = np.array(fall_speed_factors(roping_ratio)[1:]) + 0.0  # (no −0.0)
            idx = np.array([0] * k + [3] * k)  # each extra fall repeats its side's sheave fall ...
            self._dl, self._dz_top = self._dl[np.r_[0:4, idx]], self._dz_top[np.r_[0:4, idx]]
            self._l0, self._z0 = self._l0[np.r_[0:4, idx]], self._z0[np.r_[0:4, idx]]
            self._w_sign = np.concatenate([self._w_sign, speeds, -speeds])  # ... with its own rope speed
            self.section_names = SECTION_NAMES + fall_names(roping_ratio)
        # the first-four section each section belongs to (an extra fall: its side's sheave fall)
        extra = len(self.section_names) - 4
        self.side_index = np.array([0, 1, 2, 3] + [0] * (extra // 2) + [3] * (extra // 2), dtype=np.int64)

    def check_car_height(self, ht_m: float, field: str = "car_height_m") -> None:
        travel = self.geo.travel_m
        if not (-1e-9 <= ht_m <= travel + 1e-9) or not np.isfinite(ht_m):
            raise ConfigError(field, ht_m, f"car outside the shaft: must be in [0, {travel}] m")

    def cw_height_m(self, ht_m: float) -> float:
        """Counterweight height z_cw = h_trav - ht + c0."""
        return self.geo.travel_m - ht_m + self.geo.cw_offset_m

    def lengths_m(self, ht_m: float) -> NDArray[np.float64]:
        """Section lengths (L1, L2, L3, L4, then the extra falls) at car height ht."""
        return self._l0 + self._dl * ht_m

    def motion(self, ht_m: float, v_m_s: float, a_m_s2: float) -> SectionMotion:
        """Section kinematics for car height ht, velocity v and acceleration a (all upward)."""
        return SectionMotion(
            length_m=self._l0 + self._dl * ht_m,
            length_rate_m_s=self._dl * v_m_s,
            length_acc_m_s2=self._dl * a_m_s2,
            z_top_m=self._z0 + self._dz_top * ht_m,
            z_top_rate_m_s=self._dz_top * v_m_s,
            z_top_acc_m_s2=self._dz_top * a_m_s2,
            w_m_s=self._w_sign * v_m_s,
            w_rate_m_s2=self._w_sign * a_m_s2,
        )


def free_lengths_nroping_m(
    roping_ratio: int, car_height_m: float, travel_m: float, s0_suspension_m: float, s0_comp_m: float
) -> tuple[float, float]:
    """Free lengths of the n:1 suspension and compensating slings (seed 001).

    ``l_f = s0f + n (h - y)`` and ``l_c = s0c + n y``: with n:1 roping the free
    lengths change n times faster than the car moves, and the rope speed is n·v.
    """
    if roping_ratio < 1:
        raise ConfigError("roping_ratio", roping_ratio, "must be a whole number >= 1")
    n = float(roping_ratio)
    return s0_suspension_m + n * (travel_m - car_height_m), s0_comp_m + n * car_height_m
