"""The compiled input frames (physics/kernel_frames.py) against the Python reference (LiftInputs.frame_reference).

Every field of the frame equal to relative 1e-12 along a trip, for 1:1 and 2:1 (every fall a
section), the thesis and the seed-001 vertical structure (static tensions), cubic and
Euler-Bernoulli mode shapes, harmonic and sampled sway, S-curve trips, trip sequences and a
parked car; inputs the compiled frame does not cover fall back to the reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from liftsim_ros.physics.builders import UniformShape, build_lift
from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.kernel_frames import frame_spec
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence
from liftsim_ros.physics.sway import CubicModeShape, EulerBernoulliModeShape, HarmonicSway, SampledSway

ROOT = Path(__file__).resolve().parent.parent
RTOL = 1e-12
FIELDS = (
    "length_m", "length_rate_m_s", "length_acc_m_s2", "z_top_m", "z_top_rate_m_s", "z_top_acc_m_s2", "w_m_s",
    "w_rate_m_s2", "tension_top_n", "tension_bot_n", "end_xi", "sway",
)  # fmt: skip

CASES = {
    "1to1_thesis": ("highrise.yaml", {}),
    "1to1_seed001": ("highrise.yaml", {"vertical_model": "seed001", "vertical_config": "vertical_1to1.yaml"}),
    "2to1_all_falls": ("midrise_2to1.yaml", {"lateral_falls": "all"}),
}


def _case(name: str):
    cfg, opts = CASES[name]
    opts = dict(opts)
    if "vertical_config" in opts:
        opts["vertical_config"] = str(ROOT / "config" / opts["vertical_config"])
    return load_lift_case(ROOT / "config" / cfg).with_options(n_modes=2, **opts)


def _sampled_sway() -> SampledSway:
    t = np.linspace(0.0, 80.0, 801)
    s = np.stack([0.4 * np.sin(2 * np.pi * 0.3 * t) + 0.05 * np.sin(1.7 * t), 0.2 * np.cos(2 * np.pi * 0.22 * t)])
    return SampledSway(t, s[0], s[1])


def _motion(kind: str, travel: float):
    lim = DriveLimits(2.5, 1.0, 1.2)
    if kind == "scurve":
        return SCurveTrip.plan(0.0, travel, lim, t0_s=1.0)
    if kind == "sequence":
        return TripSequence.through([0.0, 0.6 * travel, 0.2 * travel], lim, 2.0, 0.5)
    return Stationary(0.4 * travel)


def _compare(inputs, times) -> None:
    assert inputs.frame_data() is not None
    for t in times:
        ref, got = inputs.frame_reference(float(t)), inputs.frame(float(t))
        assert got.t_s == ref.t_s
        assert np.allclose(got.car, ref.car, rtol=0.0, atol=0.0)
        for name in FIELDS:
            a, b = np.asarray(getattr(got, name)), np.asarray(getattr(ref, name))
            assert a.shape == b.shape, name
            scale = max(float(np.max(np.abs(b))), 1e-300)
            err = float(np.max(np.abs(a - b))) / scale
            assert err <= RTOL, f"{name} at t = {t}: compiled vs reference relative difference {err:.2e}"


@pytest.mark.parametrize("shape", [CubicModeShape(), EulerBernoulliModeShape()], ids=["cubic", "euler_bernoulli"])
@pytest.mark.parametrize("case_name", list(CASES))
def test_compiled_frame_equals_reference(case_name, shape):
    case = _case(case_name)
    travel = case.installation.geometry.travel_m
    trip = _motion("scurve", travel)
    _, inputs = build_lift(case, trip, HarmonicSway(0.5, 0.3, 0.3, 0.25, ramp_s=3.0), shape, moving=True)
    inputs.compiled_frames = True
    _compare(inputs, np.linspace(-0.5, trip.t_end_s + 1.0, 97))


@pytest.mark.parametrize("motion", ["scurve", "sequence", "parked"])
def test_compiled_frame_drive_profiles_and_sampled_sway(motion):
    case = _case("1to1_thesis")
    prof = _motion(motion, case.installation.geometry.travel_m)
    _, inputs = build_lift(case, prof, _sampled_sway(), CubicModeShape(), moving=motion != "parked")
    inputs.compiled_frames = True
    _compare(inputs, np.linspace(0.0, 79.0, 83))


def test_uncovered_inputs_fall_back_to_the_reference():
    case = _case("1to1_thesis")
    trip = _motion("scurve", case.installation.geometry.travel_m)
    _, inputs = build_lift(case, trip, HarmonicSway(0.5, 0.3, 0.3, 0.25), UniformShape(), moving=True)
    inputs.compiled_frames = True
    assert frame_spec(inputs) is None and inputs.frame_data() is None
    fr, ref = inputs.frame(3.0), inputs.frame_reference(3.0)
    assert np.array_equal(fr.end_xi, ref.end_xi) and np.array_equal(fr.tension_top_n, ref.tension_top_n)
    inputs.compiled_frames = False
    _, cubic = build_lift(case, trip, HarmonicSway(0.5, 0.3, 0.3, 0.25), CubicModeShape(), moving=True)
    cubic.compiled_frames = False
    assert cubic.frame_data() is None


def test_frame_data_follows_a_replaced_mode_shape():
    case = _case("1to1_thesis")
    trip = _motion("scurve", case.installation.geometry.travel_m)
    _, inputs = build_lift(case, trip, HarmonicSway(0.5, 0.3, 0.3, 0.25), CubicModeShape(), moving=True)
    inputs.compiled_frames = True
    fd = inputs.frame_data()
    assert fd is not None and fd.shape_kind == 0
    inputs.shape = UniformShape()
    assert inputs.frame_data() is None
    inputs.shape = EulerBernoulliModeShape()
    fd = inputs.frame_data()
    assert fd is not None and fd.shape_kind == 1
    _compare(inputs, [2.0, 11.0])
