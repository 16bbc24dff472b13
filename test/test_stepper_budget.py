"""Cost budgets of the steppers (issue 10.8): steps, rejected steps and evaluations per trip, not time.

One short trip of the thesis case (0 -> 60 m at the case's drive limits, its harmonic sway, N = 4,
the travelling-car model, 19.2 s). The implicit-midpoint stepper's cost is known in closed form:
ceil(T / dt) steps, one assembly each, no rejections. The modal stepper's is a measured figure
(203 steps, 4 rejected, 420 assemblies, 1891 force evaluations when this test was written); the
budget is that plus 25 %, so a change that makes the error control take many more or smaller
steps, or assemble more often per step, fails here before it shows as a slower benchmark.
"""

from __future__ import annotations

import math

import pytest

from liftsim_ros.physics.config import default_case_path, load_lift_case
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.stepper import StepperStats
from liftsim_ros.physics.sway import HarmonicSway
from liftsim_ros.physics.twin_core import PlanProfile, TwinCore

DT_S = 0.02
MODAL_BUDGET = {"steps": 254, "rejected": 8, "assemblies": 525, "force_evaluations": 2364}


def _trip(method: str) -> tuple[float, StepperStats]:
    case = load_lift_case(default_case_path()).with_options(n_modes=4)
    d, sp = case.scenario.drive, case.scenario.sway
    trip = SCurveTrip.plan(0.0, 60.0, DriveLimits(d.v_max_m_s, d.a_max_m_s2, d.j_max_m_s3), 1.0)
    sway = HarmonicSway(sp.in_plane.amplitude_m, sp.in_plane.freq_hz, sp.out_of_plane.amplitude_m,
                        sp.out_of_plane.freq_hz)  # fmt: skip
    core = TwinCore(case, sway, PlanProfile.from_profile(trip), 0.0, DT_S if method == "midpoint" else None, 11,
                    moving=True, method=method)  # fmt: skip
    core.advance_to(trip.t_end_s)
    return trip.t_end_s, core.stepper.stats


def test_midpoint_cost_is_its_closed_form() -> None:
    t_end, st = _trip("midpoint")
    n = math.ceil(t_end / DT_S - 1e-9)
    assert st.steps == n and st.rejected == 0
    assert st.assemblies == n
    assert st.iterations <= 3 * n  # modified Newton: 2 iterations per step here


def test_modal_stepper_within_its_budget() -> None:
    _, st = _trip("modal")
    for name, budget in MODAL_BUDGET.items():
        if not hasattr(st, name):
            pytest.skip(f"StepperStats has no {name}")
        assert getattr(st, name) <= budget, f"modal stepper {name} = {getattr(st, name)} > budget {budget}"
    assert st.steps > 19.2 / 0.1  # it cannot take fewer than its 0.1 s maximum allows
