"""The published numbers of docs/model.md §8 (thesis Ch. 3–5), model value against thesis value.

Figures in the thesis were read off plots and depend on its modelling
choices; where the model misses a number by more than a few per cent the
test asserts the model's own value and the size of the discrepancy, and its
docstring says why. No constant is tuned to hit a number.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from liftsim_ros.errors import SimulationError, SlackRopeError
from liftsim_ros.physics.builders import build_lift, build_rig
from liftsim_ros.physics.config import LiftCase, RigCase, load_case, parse_case
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary
from liftsim_ros.physics.modes import FrequencyAnalyser, resonance_map
from liftsim_ros.physics.stepper import simulate
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway
from liftsim_ros.physics.tension import quasi_static_tensions

G = 9.81


def _lift(d: dict, **options) -> LiftCase:
    case = parse_case(d, "highrise")
    assert isinstance(case, LiftCase)
    return case.with_options(**options) if options else case


def _with_guides(case: LiftCase, k_n_m: float) -> LiftCase:
    inst = case.installation
    guides = dataclasses.replace(inst.guides, in_plane_stiffness_n_m=k_n_m, out_of_plane_stiffness_n_m=k_n_m)
    return dataclasses.replace(case, installation=dataclasses.replace(inst, guides=guides))


def _peak_hz(x: np.ndarray, dt: float) -> tuple[float, np.ndarray, np.ndarray]:
    x = (x - x.mean()) * np.hanning(x.size)
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(x.size, dt)
    return float(f[np.argmax(spec)]), f, spec


# --------------------------------------------------------------------------
# rig (Ch. 3)
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rig() -> RigCase:
    case = load_case(Path(__file__).resolve().parent.parent / "config" / "rig.yaml")
    assert isinstance(case, RigCase)
    return case


def test_rig_frequencies(rig):
    """Lateral 0.4039 / 0.8071 / 1.2075 / 1.6234 Hz (thesis Galerkin), measured 0.395; longitudinal 16.10 Hz.

    Model (N = 4): 0.3998 / 0.8001 / 1.2007 / 1.6205 Hz, i.e. −1.0 %, −0.9 %,
    −0.6 %, −0.2 % against the thesis and +1.2 % against the measured
    fundamental; the FD oracle agrees with the model to 1e-4 (see
    test_physics_oracle), so the −1 % is the thesis's own discretisation or
    rounding of the end tension, not this model's. Longitudinal: end mass on
    EA/L, 16.102 Hz (thesis 16.10; measured 14.88, the rig's frame compliance).
    """
    model, inputs = build_rig(rig, HarmonicSway(0.0, 0.4, 0.0, 0.4))
    mats, _ = model.matrices(inputs.frame(0.0))
    nm = rig.scenario.model.n_modes
    idx = np.arange(nm + 1)  # in plane: 4 sine modes + the end mass on the frame spring
    lam = sla.eigh(mats.K[np.ix_(idx, idx)], mats.M[np.ix_(idx, idx)], eigvals_only=True)
    f = np.sqrt(lam[:4]) / (2 * np.pi)
    thesis = np.array([0.4039, 0.8071, 1.2075, 1.6234])
    rel = f / thesis - 1.0
    print(f"rig lateral model {np.round(f, 4)} vs thesis {thesis}: {np.round(100 * rel, 2)} %")
    assert np.all(np.abs(rel) < 0.015)
    assert f[0] == pytest.approx(0.3998, abs=2e-4)
    assert f[0] / 0.395 - 1.0 == pytest.approx(0.012, abs=0.002)
    vb = model.vert_base
    f_long = np.sqrt(mats.K[vb, vb] / mats.M[vb, vb]) / (2 * np.pi)
    print(f"rig longitudinal {f_long:.4f} Hz vs thesis 16.10 Hz")
    assert f_long == pytest.approx(16.10, rel=0.005)


@pytest.fixture(scope="module")
def rig_run(rig):
    """750 s of the rig under 5 mm at 0.40 Hz in plane, out-of-plane seed 1e-6 m on W mode 1 (≈ 9 s)."""
    sway = HarmonicSway(0.005, 0.40, 0.0, 0.40)
    model, inputs = build_rig(rig, sway)
    q0 = np.zeros(model.n_dof)
    q0[model.lat_base[1]] = 1e-6
    res = simulate(model, inputs, 750.0, out_dt_s=0.05, dt_s=0.05, q0=q0)
    return model, inputs, res


def _window_max(res, x: np.ndarray, t0: float, t1: float) -> float:
    sel = (res.t_s >= t0) & (res.t_s < t1)
    return float(np.abs(x[sel]).max())


@pytest.mark.slow
def test_rig_mass_moves_longitudinally_at_twice_the_excitation(rig_run):
    """Thesis Fig. 3.42: under 0.40 Hz lateral excitation the end mass moves vertically at 0.80 Hz."""
    model, _, res = rig_run
    sel = (res.t_s >= 150.0) & (res.t_s < 250.0)
    peak, _, _ = _peak_hz(res.q[sel, model.vert_base], 0.05)
    print(f"rig end-mass vertical spectrum peak {peak:.3f} Hz (excitation 0.40 Hz)")
    assert peak == pytest.approx(0.80, abs=0.011)


@pytest.mark.slow
def test_rig_whirling_out_of_plane_growth(rig, rig_run):
    """Whirling (1:1 internal resonance): the out-of-plane motion grows from a 1e-6 m seed.

    The thesis sees the out-of-plane motion grow "after ~100 s". In the model
    the in-plane resonant motion (≈ 0.096 m on mode 1) pumps the end mass
    vertically at 2Ω, and the critically damped longitudinal mode turns that
    into a dynamic tension at 2Ω of ≈ 25 N on ≈ 870 N static: parametric
    excitation of the out-of-plane mode (ε ≈ 0.028 > 4 ζ_w = 0.012). The
    growth is exponential with rate σ ≈ ω(ε/4 − ζ_w) ≈ 0.010 1/s (Mathieu,
    computed below from the model's own strains), an e-folding time of
    ≈ 100 s. The seed first decays (its non-growing part is damped; at
    300 s the amplitude is ≈ 0.3× the seed, the same with the fourth-order
    modal stepper at 50 ms and the implicit midpoint rule at 5 ms — an
    earlier "≈ 2×" came from the midpoint rule at 50 ms, too coarse for a
    1e-6 m signal); "orders of magnitude above the seed" takes ≈ 750 s
    (≈ 35×) and keeps growing at σ. All three are asserted.
    """
    model, inputs, res = rig_run
    w = res.q[:, model.lat_base[1]]
    v = res.q[:, 0]
    seed = 1e-6
    windows = np.arange(0.0, 750.0, 50.0)
    amp = np.array([_window_max(res, w, t, t + 50.0) for t in windows])
    print("out-of-plane amplitude per 50 s window / seed:", np.round(amp / seed, 2).tolist())
    assert amp[1] < seed  # no growth in the first 100 s
    grow = amp[4:] / amp[3:-1]  # from 150 s on
    assert np.all(grow > 1.4)
    # at 300 s: still below the seed (the decaying part has only just been overtaken)
    assert 0.1 < amp[5] / seed < 1.0
    # at 750 s: more than an order of magnitude above the seed, still small against the in-plane motion
    assert amp[-1] / seed > 20.0
    assert amp[-1] < 0.01 * _window_max(res, v, 700.0, 750.0)
    # growth rate against the Mathieu estimate from the model's own dynamic tension
    t_fit = windows[4:] + 25.0
    sigma = np.polyfit(t_fit, np.log(amp[4:]), 1)[0]
    inst = rig.installation
    sel = np.nonzero((res.t_s >= 200.0) & (res.t_s < 250.0))[0]
    dyn = []
    for k in sel:
        fr = inputs.frame(float(res.t_s[k]))
        _, bnd = model.matrices(fr)
        e, _ = model.strains(fr, model.extended(res.q[k], bnd))
        dyn.append(inst.axial_stiffness_n * e[0])
    dyn = np.array(dyn)
    t_mean = inst.end_mass_kg * G + 0.5 * inst.mass_per_length_kg_m * G * inst.length_m
    eps = 0.5 * (dyn.max() - dyn.min()) / t_mean
    omega = 2 * np.pi * 0.40
    sigma_mathieu = omega * (eps / 4.0 - inst.damping_ratio_out_of_plane)
    print(f"whirling growth rate {sigma:.4f} 1/s, Mathieu estimate {sigma_mathieu:.4f} 1/s (eps = {eps:.4f})")
    assert sigma == pytest.approx(sigma_mathieu, rel=0.15)


# --------------------------------------------------------------------------
# high-rise, stationary (Ch. 4)
# --------------------------------------------------------------------------


@pytest.fixture
def highrise(highrise_dict) -> LiftCase:
    return _lift(highrise_dict, n_modes=4)


def test_uncoupled_car_side_crossing(highrise):
    """Thesis: uncoupled car-side suspension and compensating fundamentals cross at ≈ 84 m, ≈ 0.317 Hz.

    Model: 83.2 m (−1 %) at 0.3221 Hz (+1.6 %) — within the few per cent of a
    figure read off a plot.
    """
    an = FrequencyAnalyser(highrise)
    heights = np.linspace(70.0, 100.0, 301)
    d = np.array([an.section_hz(h, n=1)[0, 0, 0] - an.section_hz(h, n=1)[0, 1, 0] for h in heights])
    k = int(np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0][0])
    h_x = heights[k] + d[k] / (d[k] - d[k + 1]) * (heights[k + 1] - heights[k])
    f_x = an.section_hz(h_x, n=1)[0, 0, 0]
    print(f"uncoupled crossing at {h_x:.2f} m, {f_x:.4f} Hz (thesis 84 m, 0.317 Hz)")
    assert h_x == pytest.approx(84.0, rel=0.02)
    assert f_x == pytest.approx(0.317, rel=0.02)


def test_coupled_veering_high_guide_stiffness(highrise):
    """k = 80 kN/m: the two lowest coupled car-side branches veer at ≈ 84 m around 0.317 Hz.

    Model: closest approach at 84 m, 0.3125 / 0.3216 Hz (gap 0.009 Hz), centre
    0.3170 Hz against the thesis 0.317 Hz.
    """
    an = FrequencyAnalyser(highrise)
    heights = np.arange(60.0, 110.5, 1.0)
    cs = np.array([an.car_side_hz(h, 2)[0] for h in heights])
    gap = cs[:, 1] - cs[:, 0]
    k = int(np.argmin(gap))
    centre = cs[k].mean()
    print(f"k = 80 kN/m: closest approach at {heights[k]} m, {np.round(cs[k], 4)} Hz, centre {centre:.4f} Hz")
    assert heights[k] == pytest.approx(84.0, abs=3.0)
    assert centre == pytest.approx(0.317, rel=0.01)
    assert gap[k] < 0.2 * (gap[0] + gap[-1]) / 2  # a real veering, not parallel curves


def test_coupled_veering_low_guide_stiffness(highrise):
    """k = 30 kN/m: thesis ≈ 0.305 Hz. The model's answer, and why it differs from the k = 80 picture.

    With 30 kN/m the car's own guide mode (≈ 0.29 Hz) falls between the rope
    fundamentals, so three branches interact instead of two. At 84 m the
    model gives 0.2664 / 0.3210 / 0.3575 Hz; the avoided crossing of the two
    lowest branches is at 96 m with the upper branch at 0.3043 Hz, which is
    what matches the thesis's 0.305 Hz (−0.2 %); the lowest branch at 84 m is
    13 % below it. The thesis figure does not say which branch it quotes: a
    read-off ambiguity, documented, not tuned.
    """
    an = FrequencyAnalyser(_with_guides(highrise, 30e3))
    f84 = an.car_side_hz(84.0, 3)[0]
    np.testing.assert_allclose(f84, [0.2664, 0.3210, 0.3575], atol=5e-4)
    heights = np.arange(60.0, 130.5, 1.0)
    cs = np.array([an.car_side_hz(h, 2)[0] for h in heights])
    k = int(np.argmin(cs[:, 1] - cs[:, 0]))
    print(f"k = 30 kN/m: at 84 m {np.round(f84, 4)}; lowest pair veers at {heights[k]} m, {np.round(cs[k], 4)} Hz")
    assert heights[k] == pytest.approx(96.0, abs=3.0)
    assert cs[k, 1] == pytest.approx(0.305, rel=0.01)
    assert f84[0] / 0.305 - 1.0 == pytest.approx(-0.127, abs=0.01)


@pytest.mark.parametrize(
    ("ht", "thesis"),
    [(0.0, (1.074, 5.3085, 8.4475)), (84.0, (1.147, 2.2491, 2.9492)), (236.0, (1.1007, 4.9549, 8.6533))],
)
def test_vertical_frequencies(highrise, ht, thesis):
    """The three vertical modes (car, compensating sheave, counterweight) at three car positions."""
    f = FrequencyAnalyser(highrise).vertical_hz(ht)
    print(f"vertical at {ht} m: {np.round(f, 4)} vs thesis {thesis}")
    np.testing.assert_allclose(f, thesis, rtol=1e-3)


def test_vertical_frequencies_one_rope_interpretation(highrise_dict):
    """Reading EA = 95 276 193 N as one rope's stiffness multiplies every vertical frequency by sqrt(6).

    This documents the choice made in config/highrise.yaml (``axial_stiffness_of:
    rope_set``): only that reading reproduces the thesis's vertical table.
    """
    set_case = _lift(highrise_dict)
    for key in ("suspension_ropes", "compensating_ropes"):
        highrise_dict["installation"][key]["axial_stiffness_of"] = "one_rope"
    one_case = _lift(highrise_dict)
    assert one_case.installation.suspension.axial_stiffness_one_rope_n == pytest.approx(95276193.0)
    a_set, a_one = FrequencyAnalyser(set_case), FrequencyAnalyser(one_case)
    for ht in (0.0, 84.0, 236.0):
        ratio = a_one.vertical_hz(ht) / a_set.vertical_hz(ht)
        np.testing.assert_allclose(ratio, np.sqrt(6.0), rtol=1e-10)
    assert a_one.vertical_hz(0.0)[0] / 1.074 - 1.0 > 1.4  # one_rope misses the thesis by +145 %


@pytest.mark.slow
def test_car_vertical_response_at_twice_the_sway_frequency(highrise_dict):
    """Thesis Fig. 4.27: sway at Ω drives the vertical masses at 2Ω.

    Car parked at 84 m on its guides, a third of the thesis sway (0.30 m at
    0.30 Hz in plane, 0.117 m at 0.25 Hz out of plane), full nonlinear model.
    The car's vertical elastic displacement peaks at 2 × 0.30 = 0.60 Hz: the
    in-plane sway's slope squared dominates; the out-of-plane 2 × 0.25 =
    0.50 Hz line is much weaker ((0.35/0.90)² ≈ 0.15 of the forcing).

    With the full thesis sway and the car parked at the veering height the
    suspension rope's resonant swing (metres) lifts the car by ~0.1 m at 2Ω;
    the compensating sheave follows and the counterweight-side compensating
    rope goes slack after ≈ 13 s (the same to 0.1 s with the implicit
    midpoint rule at 5 ms and the modal stepper at 20 and 100 ms). With
    ``slack: error`` the model stops there with a SlackRopeError (checked
    here); by default the rope goes slack (carries no compression), which is
    logged. The spectrum uses the smaller sway, whose dynamic tensions are
    ≈ 1/9 as large and keep every rope taut.
    """
    strict = _lift(highrise_dict, n_modes=4, nonlinear=True, vertical=True, guides="on", slack="error")
    model, inputs = build_lift(strict, Stationary(84.0), HarmonicSway.thesis(ramp_s=10.0), CubicModeShape(), False)
    with pytest.raises(SlackRopeError, match=r"comp_cw went slack at t = 1[23]\.\d+ s"):
        simulate(model, inputs, 30.0, out_dt_s=0.5)
    case = _lift(highrise_dict, n_modes=4, nonlinear=True, vertical=True, guides="on")
    sway = HarmonicSway(0.30, 0.30, 0.35 / 3.0, 0.25, ramp_s=10.0)
    model, inputs = build_lift(case, Stationary(84.0), sway, CubicModeShape(), False)
    res = simulate(model, inputs, 120.0, out_dt_s=0.05, dt_s=0.02)
    sel = res.t_s >= 40.0
    peak, f, spec = _peak_hz(res.q[sel, model.vert_base], 0.05)
    at_05 = spec[np.argmin(np.abs(f - 0.5))] / spec.max()
    print(f"car vertical spectrum peak {peak:.4f} Hz; 0.50 Hz line {at_05:.3f} of the peak")
    assert peak == pytest.approx(0.60, abs=0.013)
    assert at_05 < 0.3


# --------------------------------------------------------------------------
# moving (Ch. 5)
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_resonance_passage_heights(highrise):
    """Car-side primary resonances with the 0.30 Hz sway along the travel (resonance map).

    Thesis (Ch. 5, read off plots): suspension rope ≈ 50 m, compensating rope
    ≈ 100 m (mode 1) and ≈ 200 m (mode 2). Model: 71.5 m, 90.4 m, 202.8 m.

    The suspension-rope figure cannot come from the Ch. 4 parameters: f1 =
    0.30 Hz with the car at 50 m (L1 = 198 m) needs a mean per-rope tension of
    m (2 L f)² ≈ 30.3 kN, and the Ch. 4 masses give ≈ 23.9 kN there (−21 %).
    The same parameters reproduce the Ch. 4 84 m crossing within 2 %
    (test_uncoupled_car_side_crossing), so the discrepancy is a Ch. 5
    parameter difference or a read-off error, not a model error. The
    compensating mode-1 figure is −10 % (needs ≈ 18 % more tension at 100 m),
    mode 2 within 1.5 %. The values are asserted as the model gives them.
    """
    rmap = resonance_map(highrise, n_heights=237, speed_m_s=0.0)
    prim = [c for c in rmap.crossings if c.kind == "primary" and c.plane == "in_plane"]
    susp = [c.car_height_m for c in prim if c.section == "susp_car" and c.mode == 1]
    comp1 = [c.car_height_m for c in prim if c.section == "comp_car" and c.mode == 1]
    comp2 = [c.car_height_m for c in prim if c.section == "comp_car" and c.mode == 2]
    print(f"passages: susp_car {susp}, comp_car mode 1 {comp1}, mode 2 {comp2} (thesis 50, 100, 200 m)")
    assert susp == [pytest.approx(71.5, abs=0.5)]
    assert comp1 == [pytest.approx(90.4, abs=0.5)]
    assert comp2 == [pytest.approx(202.8, abs=0.5)]
    assert susp[0] / 50.0 - 1.0 == pytest.approx(0.43, abs=0.02)
    assert comp1[0] / 100.0 - 1.0 == pytest.approx(-0.096, abs=0.01)
    assert abs(comp2[0] / 200.0 - 1.0) < 0.015
    # the tension argument
    inst = highrise.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(50.0)
    t_model = quasi_static_tensions(inst, lengths, 0.0).mean_n[0]
    t_needed = inst.suspension.mass_per_length_kg_m * (2 * lengths[0] * 0.30) ** 2
    print(f"at 50 m: mean tension {t_model:.0f} N per rope, f1 = 0.30 Hz needs {t_needed:.0f} N")
    assert t_model == pytest.approx(23.9e3, rel=0.01)
    assert t_needed == pytest.approx(30.3e3, rel=0.01)
    # moving at 4 m/s the gyroscopic terms lower f1 only slightly: the passage stays near 71 m
    moving = resonance_map(highrise, n_heights=119, speed_m_s=4.0)
    susp_v = [c.car_height_m for c in moving.crossings
              if c.kind == "primary" and c.plane == "in_plane" and c.section == "susp_car" and c.mode == 1]
    print(f"susp_car passage at 4 m/s: {susp_v}")
    assert len(susp_v) == 1 and abs(susp_v[0] - susp[0]) < 3.0


def _trip_peak(case: LiftCase, v_max: float, dt_s: float) -> tuple[float, float]:
    """Max |V − ξ| of the in-plane car-side suspension rope during a 0 → 236 m trip, and the car height there.

    The sway ramps up over 10 s with the car parked at the bottom; the car
    leaves at t = 15 s, so both speeds share the same start.
    """
    shape = CubicModeShape()
    trip = SCurveTrip.plan(0.0, 236.0, DriveLimits(v_max, 1.8, 1.8), t0_s=15.0)
    model, inputs = build_lift(case, trip, HarmonicSway.thesis(ramp_s=10.0), shape, moving=True)
    res = simulate(model, inputs, trip.t_end_s, out_dt_s=0.1, dt_s=dt_s)
    s = np.linspace(0.0, 1.0, 21)
    best, where = 0.0, 0.0
    for t, q in zip(res.t_s, res.q, strict=True):
        if t < 15.0:
            continue
        fr = inputs.frame(float(t))
        rel = np.abs(model.displacement_field(fr, q, s, shape)[1][0, 0]).max()
        if rel > best:
            best, where = float(rel), float(fr.car[0])
    return best, where


@pytest.mark.slow
@pytest.mark.parametrize("nonlinear", [False, True])
def test_slower_passage_gives_larger_amplitude(highrise_dict, nonlinear):
    """Thesis Ch. 5: the car-side suspension rope's amplitude is larger at 4 m/s than at 15 m/s.

    Linear model: 6.8 m vs 4.5 m (ratio 1.5; a linear sweep through
    resonance scales as 1/sqrt(sweep rate), sqrt(15/4) = 1.9 for the peak
    alone). Full nonlinear model (dt = 10 ms, see the slack-rope test):
    3.9 m vs 3.2 m, the stretching nonlinearity saturates both. With the
    thesis's 0.90 m sway these are metres: the thesis case is extreme.
    """
    case = _lift(highrise_dict, n_modes=4, nonlinear=nonlinear, vertical=nonlinear)
    dt = 0.01 if nonlinear else 0.02
    slow, h_slow = _trip_peak(case, 4.0, dt)
    fast, h_fast = _trip_peak(case, 15.0, dt)
    print(f"nonlinear={nonlinear}: max |V - xi| susp_car {slow:.3f} m at {h_slow:.0f} m (4 m/s), "
          f"{fast:.3f} m at {h_fast:.0f} m (15 m/s), ratio {slow / fast:.2f}")
    assert slow > 1.15 * fast


@pytest.mark.slow
def test_slack_rope_is_detected(highrise_dict):
    """BUG (engine): a rope whose total tension goes negative is integrated on silently.

    Full nonlinear model, thesis sway, 15 m/s trip 0 → 236 m at the default
    dt = 20 ms: near the end of the trip the counterweight-side compensating
    rope (then ≈ 10 m long) has T_qs + EA_one e < 0 (≈ −14 kN per rope): a
    compressed rope, so its lateral stiffness is negative and the results are
    unphysical, yet ``simulate`` returns normally (with a 50 ms output grid the
    same run instead dies with an uninformative "fixed-point iteration did not
    converge"). Expected: either every rope stays in tension, or a typed
    SimulationError that names the slack section. This test fails until the
    engine checks the total tension (model.py, ``nonlinear_force`` /
    stepper.py ``_try_step``).
    """
    case = _lift(highrise_dict, n_modes=4, nonlinear=True, vertical=True)
    trip = SCurveTrip.plan(0.0, 236.0, DriveLimits(15.0, 1.8, 1.8), t0_s=15.0)
    model, inputs = build_lift(case, trip, HarmonicSway.thesis(ramp_s=10.0), CubicModeShape(), moving=True)
    try:
        with np.errstate(all="ignore"):
            res = simulate(model, inputs, trip.t_end_s, out_dt_s=0.1, dt_s=0.02)
    except SimulationError as exc:
        assert "slack" in str(exc).lower(), f"simulation failed without naming the slack rope: {exc}"
        return
    if res.slack.episodes:  # the rope went slack, the model held it at zero tension and logged it
        assert all(ep[0] in model.params.section_names for ep in res.slack.episodes)
        print(res.slack.summary())
        return
    ea = model.params.ea_one_rope_n
    t_min = np.inf
    for t, q in zip(res.t_s, res.q, strict=True):
        fr = inputs.frame(float(t))
        _, bnd = model.matrices(fr)
        e, _ = model.strains(fr, model.extended(q, bnd))
        t_min = min(t_min, float(np.min(np.minimum(fr.tension_top_n, fr.tension_bot_n) + ea * e)))
    print(f"minimum total per-rope tension over the trip: {t_min:.0f} N")
    assert t_min > 0.0, f"rope went slack (total tension {t_min:.0f} N per rope) and simulate() did not say so"
