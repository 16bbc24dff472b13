"""Closed-form checks of the Galerkin rope–car model.

- uniform tension: the sine basis is exact, frequencies n/(2L) sqrt(T/m);
- linear tension (the real hanging rope): exact Bessel-function frequencies;
- energy conservation of the undamped stationary linear model under the
  symplectic implicit-midpoint stepper;
- convergence as the mode count N grows (frequencies and a forced response).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import j0, y0

from liftsim_ros.physics.builders import build_lift
from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.geometry import ShaftGeometry
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.modes import FrequencyAnalyser
from liftsim_ros.physics.stepper import MidpointStepper, simulate
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway
from liftsim_ros.physics.tension import quasi_static_tensions


class NoSway:
    def sample(self, t_s: float) -> np.ndarray:
        return np.zeros((2, 3))


def _case(d: dict, **options) -> LiftCase:
    case = parse_case(d, "test")
    assert isinstance(case, LiftCase)
    return case.with_options(**options) if options else case


def bessel_fixed_fixed_hz(length_m: float, m: float, t_top: float, t_bot: float, n_roots: int) -> np.ndarray:
    """Exact frequencies of a string with tension linear in height, both ends fixed.

    With x up from the bottom, T = T_bot + α x, α = (T_top − T_bot)/L, the mode
    shape is a J0(ξ) + b Y0(ξ) with ξ = 2 ω sqrt(m T)/α; fixed ends give
    J0(ξ_b) Y0(ξ_t) − J0(ξ_t) Y0(ξ_b) = 0.
    """
    alpha = (t_top - t_bot) / length_m

    def det(f: float) -> float:
        om = 2 * np.pi * f
        xt = 2 * om * np.sqrt(m * t_top) / alpha
        xb = 2 * om * np.sqrt(m * t_bot) / alpha
        return float(j0(xb) * y0(xt) - j0(xt) * y0(xb))

    f_mean = np.sqrt(0.5 * (t_top + t_bot) / m) / (2 * length_m)
    grid = np.linspace(0.3 * f_mean, (n_roots + 0.7) * f_mean, 4000 * n_roots)
    vals = np.array([det(f) for f in grid])
    changes = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]
    roots = [brentq(det, grid[i], grid[i + 1], xtol=1e-14) for i in changes]
    assert len(roots) >= n_roots
    return np.array(roots[:n_roots])


# --------------------------------------------------------------------------
# frequencies
# --------------------------------------------------------------------------


@pytest.mark.parametrize("ht", [20.0, 84.0, 200.0])
def test_uniform_tension_string_frequencies(highrise_dict, ht):
    """A near-massless rope carries a nearly uniform tension: f_n = n/(2L) sqrt(T/m).

    With rope mass 1e-3 kg/m the tension varies by δ = m g L / T < 5e-4 along a
    section; the sine modes are the exact eigenvectors of the uniform string
    and the linear tension variation shifts f_n only at O(δ²) once T is the
    mean tension, so 1e-7 relative is a strict bound.
    """
    for key in ("suspension_ropes", "compensating_ropes"):
        highrise_dict["installation"][key]["mass_per_length_kg_m"] = 1e-3
    case = _case(highrise_dict, n_modes=4)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    f = FrequencyAnalyser(case).section_hz(ht)
    n = np.arange(1, 5)
    for i in range(4):
        delta = (ten.top_n[i] - ten.bottom_n[i]) / ten.mean_n[i]
        assert delta < 5e-4
        exact = n / (2 * lengths[i]) * np.sqrt(ten.mean_n[i] / 1e-3)
        for p in range(2):
            np.testing.assert_allclose(f[p, i], exact, rtol=1e-7)


@pytest.mark.parametrize("ht", [10.0, 84.0, 200.0])
def test_linear_tension_frequencies_match_bessel(highrise_dict, ht):
    """Thesis ropes (tension varies by up to ±25 % along a section): Galerkin N = 8 vs exact Bessel.

    The sine basis is not the eigenbasis of the linearly tensioned string; with
    N = 8 the first four frequencies converge to better than 0.1 %.
    """
    case = _case(highrise_dict, n_modes=8)
    inst = case.installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    f = FrequencyAnalyser(case).section_hz(ht, n=4)
    worst = 0.0
    for i in range(4):
        m = inst.suspension.mass_per_length_kg_m if i in (0, 3) else inst.compensating.mass_per_length_kg_m
        exact = bessel_fixed_fixed_hz(lengths[i], m, ten.top_n[i], ten.bottom_n[i], 4)
        rel = np.abs(f[0, i] / exact - 1.0)
        worst = max(worst, float(rel.max()))
        assert rel.max() < 1e-3, f"section {i}: {f[0, i]} vs Bessel {exact}"
        np.testing.assert_allclose(f[1, i], f[0, i], rtol=1e-12)  # planes identical without guides
    print(f"ht = {ht} m: worst Galerkin(N=8)/Bessel - 1 = {worst:.2e}")


def test_frequencies_converge_with_mode_count(highrise_dict):
    """Error against the exact Bessel frequencies shrinks monotonically with N = 2, 4, 8, 16.

    The compensating rope with the car at 200 m has the strongest tension
    gradient (top 10.9 kN, bottom 6.5 kN per rope).
    """
    ht = 200.0
    inst = _case(highrise_dict).installation
    lengths = ShaftGeometry(inst.geometry).lengths_m(ht)
    ten = quasi_static_tensions(inst, lengths, 0.0)
    exact = bessel_fixed_fixed_hz(lengths[1], 2.15, ten.top_n[1], ten.bottom_n[1], 2)
    errs = []
    for n in (2, 4, 8, 16):
        f = FrequencyAnalyser(_case(highrise_dict, n_modes=n)).section_hz(ht, n=2)[0, 1]
        errs.append(np.abs(f / exact - 1.0))
    errs = np.array(errs)
    print("rel. error of f1, f2 for N = 2, 4, 8, 16:", errs.tolist())
    assert np.all(np.diff(errs, axis=0) < 0)
    assert errs[-1].max() < 1e-4
    # the Galerkin (Rayleigh–Ritz) frequencies are upper bounds of the exact ones
    assert np.all(errs >= -1e-12)


# --------------------------------------------------------------------------
# energy
# --------------------------------------------------------------------------


def _undamped(d: dict) -> dict:
    for key in ("suspension_ropes", "compensating_ropes"):
        d["installation"][key]["lateral_damping_ratio"] = 0.0
    d["installation"]["masses"]["vertical_damping_ratio"] = 0.0
    d["installation"]["guides"]["damping_ratio"] = 0.0
    return d


@pytest.mark.parametrize("guides", ["on", "off"])
def test_energy_conserved_undamped_stationary_linear(highrise_dict, guides):
    """E = ½ vᵀMv + ½ qᵀKq is a quadratic invariant of the implicit midpoint rule.

    Undamped, stationary (M, K constant and symmetric, no gyroscopic terms),
    linear, no sway, vertical masses on, every DOF started away from rest:
    the relative drift over 50 s (2500 steps) must stay below 1e-8 (round-off only).
    """
    case = _case(_undamped(highrise_dict), n_modes=4, nonlinear=False, vertical=True, guides=guides)
    model, inputs = build_lift(case, Stationary(84.0), NoSway(), CubicModeShape(), moving=False)
    mats, bnd = model.matrices(inputs.frame(0.0))
    M, C, K = mats.M, mats.C, mats.K
    assert np.allclose(M, M.T, rtol=0, atol=1e-9 * np.abs(M).max())
    assert np.allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max())
    assert np.abs(C).max() == 0.0 and np.abs(mats.F).max() == 0.0 and np.abs(bnd).max() == 0.0
    rng = np.random.default_rng(7)
    q0 = 0.05 * rng.standard_normal(model.n_dof)
    q0[model.vert_base :] = 1e-3 * rng.standard_normal(model.n_vert)
    v0 = 0.05 * rng.standard_normal(model.n_dof)

    def energy(q: np.ndarray, v: np.ndarray) -> float:
        return 0.5 * v @ M @ v + 0.5 * q @ K @ q

    e0 = energy(q0, v0)
    st = MidpointStepper(model, inputs, 0.0, q0, v0, 0.02)
    drift = 0.0
    for t in np.arange(1.0, 50.0 + 1e-9, 1.0):
        st.advance_to(float(t))
        drift = max(drift, abs(energy(st.q, st.v) / e0 - 1.0))
    print(f"guides {guides}: max relative energy drift over 50 s = {drift:.2e}, steps = {st.stats.steps}")
    assert st.status == "ok" and st.stats.steps == 2500
    assert drift < 1e-8


def test_energy_decays_with_damping(highrise_dict):
    """With the configured damping the same motion loses energy monotonically (sanity of the sign of C)."""
    case = _case(highrise_dict, n_modes=4, nonlinear=False, vertical=True, guides="on")
    model, inputs = build_lift(case, Stationary(84.0), NoSway(), CubicModeShape(), moving=False)
    mats, _ = model.matrices(inputs.frame(0.0))
    rng = np.random.default_rng(3)
    q0 = 0.05 * rng.standard_normal(model.n_dof)
    q0[model.vert_base :] = 0.0
    st = MidpointStepper(model, inputs, 0.0, q0, None, 0.02)
    energies = []
    for t in (5.0, 10.0, 20.0, 40.0):
        st.advance_to(t)
        energies.append(0.5 * st.v @ mats.M @ st.v + 0.5 * st.q @ mats.K @ st.q)
    assert np.all(np.diff(energies) < 0)


# --------------------------------------------------------------------------
# forced response convergence
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_forced_response_converges_with_mode_count(highrise_dict):
    """Stationary car at 84 m, thesis sway (linear model): V(s) histories (20 s) for N = 2, 4, 8 vs N = 16.

    The difference to the N = 16 reference shrinks as N grows, for the
    suspension rope mid-span and quarter point and for the car's lateral motion.
    """
    sway = HarmonicSway.thesis(ramp_s=5.0)
    s = np.array([0.25, 0.5])
    hist = {}
    for n in (2, 4, 8, 16):
        case = _case(highrise_dict, n_modes=n, nonlinear=False, vertical=False, guides="on")
        model, inputs = build_lift(case, Stationary(84.0), sway, CubicModeShape(), moving=False)
        res = simulate(model, inputs, 20.0, out_dt_s=0.2, dt_s=0.02)
        v = np.array(
            [
                model.displacement_field(inputs.frame(t), q, s, None)[0][:, 0]
                for t, q in zip(res.t_s, res.q, strict=True)
            ]
        )
        car = res.q[:, [model.lat_base[0] + 4 * n, model.lat_base[1] + 4 * n]]
        hist[n] = (v, car)
    ref_v, ref_car = hist[16]
    scale_v, scale_car = np.abs(ref_v).max(), np.abs(ref_car).max()
    dv = [np.abs(hist[n][0] - ref_v).max() / scale_v for n in (2, 4, 8)]
    dc = [np.abs(hist[n][1] - ref_car).max() / scale_car for n in (2, 4, 8)]
    print("forced response, max |V_N - V_16| / max |V_16| for N = 2, 4, 8:", dv, "car:", dc)
    assert dv[0] > dv[1] > dv[2]
    assert dc[0] > dc[1] > dc[2]
    assert dv[2] < 1e-2 and dc[2] < 1e-2
