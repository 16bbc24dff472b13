"""Quasi-static rope tensions (docs/model.md §4), per rope, for the 1:1 or n:1 lift.

Each section carries the weight and rigid-body inertia of what hangs from it
plus its own weight. With x measured down from a section's top end:

- T2(x) = M2 (g + a_cs) / (2 n2) + m2 (g + a_car) (L2 - x)       comp., car side
- T1(x) = [M1 (g + a_car) + n2 T2(0)] / n1 + m1 (g + a_car) (L1 - x)
- T3(x) = M2 (g + a_cs) / (2 n2) + m2 (g + a_cw) (L3 - x)        comp., cw side
- T4(x) = [M3 (g + a_cw) + n2 T3(0)] / n1 + m1 (g + a_cw) (L4 - x)

with a_cw = -a_car and a_cs = 0 (the compensating sheave hangs in the loop
and does not travel). Free bodies: the car is held by n1 ropes of section 1
pulling up and loaded by n2 ropes of section 2 pulling down; the sheave hangs
in 2 n2 rope ends; the counterweight mirrors the car. Tensions are linear in x,
so each section is described by its top and bottom tension.

With n:1 suspension roping (sections 1 and 4 the falls over the traction
sheave) the car and counterweight hang in n falls of n1 ropes each: the
bracketed terms are divided by n n1 instead of n1 (Table 1 of seed 001: rope
tension ratio 1/n). Pulleys turn freely, so every fall carries that tension.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.physics.config import LiftInstallation


@dataclass(frozen=True)
class SectionTensions:
    """Per-rope tension at the top and bottom end of each section, N; shape ``(4,)``."""

    top_n: NDArray[np.float64]
    bottom_n: NDArray[np.float64]

    @property
    def mean_n(self) -> NDArray[np.float64]:
        return 0.5 * (self.top_n + self.bottom_n)


def quasi_static_tensions(
    inst: LiftInstallation,
    lengths_m: NDArray[np.float64],
    a_car_m_s2: float,
    a_cs_m_s2: float = 0.0,
    roping_ratio: int = 1,
) -> SectionTensions:
    """Tensions of the four sections for the given lengths and car acceleration (upward)."""
    g = inst.gravity_m_s2
    n1, n2 = inst.suspension.count * roping_ratio, inst.compensating.count
    m1, m2 = inst.suspension.mass_per_length_kg_m, inst.compensating.mass_per_length_kg_m
    l1, l2, l3, l4 = lengths_m
    a_cw = -a_car_m_s2
    t2_bot = inst.comp_sheave_kg * (g + a_cs_m_s2) / (2 * n2)
    t2_top = t2_bot + m2 * (g + a_car_m_s2) * l2
    t1_bot = (inst.car_kg * (g + a_car_m_s2) + n2 * t2_top) / n1
    t1_top = t1_bot + m1 * (g + a_car_m_s2) * l1
    t3_bot = t2_bot
    t3_top = t3_bot + m2 * (g + a_cw) * l3
    t4_bot = (inst.counterweight_kg * (g + a_cw) + n2 * t3_top) / n1
    t4_top = t4_bot + m1 * (g + a_cw) * l4
    return SectionTensions(np.array([t1_top, t2_top, t3_top, t4_top]), np.array([t1_bot, t2_bot, t3_bot, t4_bot]))


def static_residuals_n(
    inst: LiftInstallation, lengths_m: NDArray[np.float64], roping_ratio: int = 1
) -> dict[str, float]:
    """Net vertical force on every body at rest (should all be zero), N.

    The traction sheave's residual checks that it carries the total weight of
    car, counterweight, compensating sheave and every rope. With n:1 roping
    the car and counterweight hang in n falls each and the sheave, hitches and
    diverters together carry the falls' tops (the other falls' rope weight,
    n − 1 falls of the same length per side, is added to the load).
    """
    g = inst.gravity_m_s2
    n = roping_ratio
    n1, n2 = inst.suspension.count * n, inst.compensating.count
    t = quasi_static_tensions(inst, lengths_m, 0.0, roping_ratio=n)
    m1, m2 = inst.suspension.mass_per_length_kg_m, inst.compensating.mass_per_length_kg_m
    rope_weight = g * (n1 * m1 * (lengths_m[0] + lengths_m[3]) + n2 * m2 * (lengths_m[1] + lengths_m[2]))
    total = (inst.car_kg + inst.comp_sheave_kg + inst.counterweight_kg) * g + rope_weight
    return {
        "car": n1 * t.bottom_n[0] - n2 * t.top_n[1] - inst.car_kg * g,
        "comp_sheave": n2 * (t.bottom_n[1] + t.bottom_n[2]) - inst.comp_sheave_kg * g,
        "counterweight": n1 * t.bottom_n[3] - n2 * t.top_n[2] - inst.counterweight_kg * g,
        "traction_sheave": n1 * (t.top_n[0] + t.top_n[3]) - total,
    }
