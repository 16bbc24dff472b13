"""Verification of the independent finite-difference oracle (test/fd_oracle.py).

Every test compares against an answer that does not come from the oracle
itself: closed forms, Bessel-function solutions, or a manufactured solution.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from fd_oracle import (
    junction_frequencies_fd,
    moving_string_frequencies_fd,
    simulate_moving_string_fd,
    string_frequencies_fd,
)
from scipy.optimize import brentq
from scipy.special import j0, j1, y0, y1

G = 9.81
# lift suspension rope
M_SUSP, T_SUSP = 2.15, 22e3
# rig rope
RIG_L, RIG_M, RIG_MASS, RIG_K = 32.7, 1.25, 68.0, 4.354e5
RIG_T_BOT = RIG_MASS * G
RIG_T_TOP = RIG_T_BOT + RIG_M * G * RIG_L


def _roots(fun, f_lo, f_hi, n_roots, df=1e-3):
    """First n_roots sign changes of fun(f) on [f_lo, f_hi], refined by brentq."""
    grid = np.arange(f_lo, f_hi, df)
    vals = np.array([fun(f) for f in grid])
    roots = []
    for i in np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0]:
        roots.append(brentq(fun, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-14))
        if len(roots) == n_roots:
            break
    assert len(roots) == n_roots
    return np.array(roots)


def _bessel_frequencies(length, m, t_top, t_bot, n_roots, end_mass=None, spring=None):
    """Exact frequencies for linear tension T = T_bot + alpha x (x up from the bottom).

    Y = a J0(xi) + b Y0(xi) with xi = 2 omega sqrt(m T) / alpha.
    """
    alpha = (t_top - t_bot) / length

    def det(f):
        om = 2 * np.pi * f
        xt = 2 * om * np.sqrt(m * t_top) / alpha
        xb = 2 * om * np.sqrt(m * t_bot) / alpha
        if end_mass is None:
            return j0(xb) * y0(xt) - j0(xt) * y0(xb)
        # bottom mass: (k - M om^2) Y + T Y_x = 0, T Y_x = (alpha xb / 2) dY/dxi
        kk = spring - end_mass * om**2
        rb_j = kk * j0(xb) + 0.5 * alpha * xb * j1(xb)
        rb_y = kk * y0(xb) + 0.5 * alpha * xb * y1(xb)
        return j0(xt) * rb_y - y0(xt) * rb_j

    return _roots(det, 0.01, 2.5, n_roots)


# --------------------------------------------------------------------------
# Eigenfrequencies of the stationary string
# --------------------------------------------------------------------------
def test_uniform_string_frequencies_closed_form():
    length = 120.0
    f = string_frequencies_fd(length, M_SUSP, T_SUSP, T_SUSP, n_points=400, n_freqs=4)
    exact = np.arange(1, 5) / (2 * length) * np.sqrt(T_SUSP / M_SUSP)
    rel = np.abs(f / exact - 1)
    # FD theory: rel error = (n pi h)^2 / 24 -> 4.1e-5 for mode 4 at h = 1/401
    assert rel.max() < 5e-5
    assert rel.max() <= 1e-3  # the brief's 0.1 % requirement


def test_uniform_string_second_order_convergence():
    length = 60.0
    exact = np.arange(1, 4) / (2 * length) * np.sqrt(T_SUSP / M_SUSP)
    errs = [
        np.abs(string_frequencies_fd(length, M_SUSP, T_SUSP, T_SUSP, n, 3) / exact - 1)
        for n in (49, 99, 199)
    ]
    for coarse, fine in itertools.pairwise(errs):
        ratio = coarse / fine  # halving h -> error / 4
        assert np.all((ratio > 3.8) & (ratio < 4.2)), ratio


def test_linear_tension_fixed_matches_bessel_and_converges():
    exact = _bessel_frequencies(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 4)
    errs = []
    for n in (99, 199, 399):
        f = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, n, 4)
        errs.append(np.abs(f / exact - 1))
    assert errs[-1].max() < 5e-5
    assert np.all(errs[0] / errs[1] > 3.5) and np.all(errs[1] / errs[2] > 3.5)
    assert 0.39 < exact[0] < 0.41


def test_rig_rope_end_mass_spring_matches_bessel():
    exact = _bessel_frequencies(
        RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 4, end_mass=RIG_MASS, spring=RIG_K
    )
    errs = []
    for n in (99, 199, 399):
        f = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, n, 4, RIG_MASS, RIG_K)
        errs.append(np.abs(f / exact - 1))
    assert errs[-1].max() < 5e-5
    assert np.all(errs[0] / errs[1] > 3.5) and np.all(errs[1] / errs[2] > 3.5)
    assert abs(exact[0] - 0.40) < 0.005  # expected fundamental of the rig


def test_soft_end_spring_matches_bessel():
    # spring soft enough that the end really moves (mode shapes differ from fixed)
    exact = _bessel_frequencies(
        RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 3, end_mass=RIG_MASS, spring=300.0
    )
    f = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 400, 3, RIG_MASS, 300.0)
    fixed = _bessel_frequencies(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 3)
    assert np.abs(exact / fixed - 1).max() > 0.02  # the test is not trivial
    assert np.abs(f / exact - 1).max() < 5e-5


def test_end_mass_infinite_spring_equals_fixed_end():
    fixed = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 300, 4)
    inf = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 300, 4, RIG_MASS, np.inf)
    np.testing.assert_array_equal(inf, fixed)
    stiff = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 300, 4, RIG_MASS, 1e10)
    np.testing.assert_allclose(stiff, fixed, rtol=1e-6)


def test_uniform_end_mass_spring_closed_form():
    length, m, t, mass, k = 40.0, M_SUSP, T_SUSP, 500.0, 3000.0

    def char(f):  # (k - M om^2) sin(kappa L) + T kappa cos(kappa L) = 0
        om = 2 * np.pi * f
        kap = om * np.sqrt(m / t)
        return (k - mass * om**2) * np.sin(kap * length) + t * kap * np.cos(kap * length)

    exact = _roots(char, 1e-3, 6.0, 4)
    f = string_frequencies_fd(length, m, t, t, 400, 4, mass, k)
    assert np.abs(f / exact - 1).max() < 5e-5


# --------------------------------------------------------------------------
# Junction (car between suspension and compensating rope sets)
# --------------------------------------------------------------------------
def test_junction_uniform_closed_form():
    la, ma, ta, na = 117.3, 0.6, 3300.0, 6
    lb, mb, tb, nb = 81.9, 1.5, 1200.0, 2
    mass, k = 2000.0, 2.0e4

    def char(f):
        om = 2 * np.pi * f
        ka, kb = om * np.sqrt(ma / ta), om * np.sqrt(mb / tb)
        sa, ca = np.sin(ka * la), np.cos(ka * la)
        sb, cb = np.sin(kb * lb), np.cos(kb * lb)
        return (k - mass * om**2) * sa * sb + na * ta * ka * ca * sb + nb * tb * kb * cb * sa

    exact = _roots(char, 1e-3, 1.0, 4, df=2e-4)
    f = junction_frequencies_fd(la, ma, ta, ta, na, lb, mb, tb, tb, nb, mass, k, 300, 4)
    assert np.abs(f / exact - 1).max() < 5e-5  # measured 1.8e-5


def test_junction_without_lower_ropes_equals_single_rope_with_end_mass():
    f_j = junction_frequencies_fd(
        RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 1, 10.0, 1.0, 100.0, 100.0, 0,
        RIG_MASS, RIG_K, 300, 4,
    )  # fmt: skip
    f_s = string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 300, 4, RIG_MASS, RIG_K)
    np.testing.assert_allclose(f_j, f_s, rtol=1e-12)


def test_junction_linear_tension_grid_convergence():
    args = (95.0, M_SUSP, 21e3, 19e3, 4, 40.0, 1.0, 1500.0, 1100.0, 2, 1500.0, 1e4)
    f_ref = junction_frequencies_fd(*args, n_points=3200, n_freqs=4)
    e1 = np.abs(junction_frequencies_fd(*args, n_points=199, n_freqs=4) / f_ref - 1)
    e2 = np.abs(junction_frequencies_fd(*args, n_points=399, n_freqs=4) / f_ref - 1)
    assert e2.max() < 5e-5
    assert np.all(e1 / e2 > 3.5)


# --------------------------------------------------------------------------
# Axially moving string (constant L, fixed supports, material flowing through)
# --------------------------------------------------------------------------
def test_axially_moving_string_frequencies_closed_form():
    length, m, t = 40.0, M_SUSP, T_SUSP
    c = np.sqrt(t / m)
    errs = []
    for n in (100, 200):
        for w in (0.5 * c, -0.3 * c):
            f = moving_string_frequencies_fd(length, m, t, t, w, n_points=n, n_freqs=4)
            exact = np.arange(1, 5) / (2 * length) * c * (1 - w**2 * m / t)
            errs.append(np.abs(f / exact - 1).max())
    assert max(errs[2:]) < 2e-4
    assert errs[0] / errs[2] > 3.5  # second order in h


def test_moving_operator_at_rest_matches_bessel():
    exact = _bessel_frequencies(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 3)
    f = moving_string_frequencies_fd(RIG_L, RIG_M, RIG_T_TOP, RIG_T_BOT, 0.0, 200, 3)
    assert np.abs(f / exact - 1).max() < 1e-4


# --------------------------------------------------------------------------
# Time domain: harmonic steady states (damped, closed form)
# --------------------------------------------------------------------------
L_H, M_H, T_H, C_H = 10.0, 1.0, 1000.0, 4.0  # wave speed 31.6 m/s, decay rate 2/s
S_SAMPLE = np.array([0.2, 0.5, 0.8])
T_SAMPLE = np.linspace(7.0, 8.0, 21)  # transients decayed by exp(-14)
TOL = {"rtol": 1e-8, "atol": 1e-11}


def _const(v):
    return lambda t: v


def _sine(a, om):
    return lambda t: a * np.sin(om * t)


def test_stationary_string_harmonic_top_excitation_steady_state():
    a, om = 0.01, 2 * np.pi * 2.3
    v = simulate_moving_string_fd(
        _const(L_H), _const(0.0), _const(0.0), _const(0.0), lambda s, t: T_H + 0 * s,
        M_H, C_H, _sine(a, om), _const(0.0), T_SAMPLE[-1], T_SAMPLE, S_SAMPLE,
        n_points=100, **TOL,
    )  # fmt: skip
    kap = np.sqrt((M_H * om**2 - 1j * C_H * om) / T_H)
    x = S_SAMPLE * L_H  # from the top
    y = a * np.sin(kap * (L_H - x)) / np.sin(kap * L_H)
    exact = np.imag(y[None, :] * np.exp(1j * om * T_SAMPLE[:, None]))
    assert np.abs(y - a * (1 - S_SAMPLE)).max() > 0.5 * a  # dynamic, not a quasi-static chord
    assert np.abs(v - exact).max() < 5e-4 * np.abs(y).max()  # measured 2.5e-4


def _moving_closed_form(length, m, t, c, w, a, om, z):
    """Steady state Y(z) (z from bottom) of a uniform moving string, Y(0)=0, Y(L)=a."""
    r = np.roots([m * w**2 - t, 2j * m * om * w + c * w, 1j * c * om - m * om**2])
    return a * (np.exp(r[0] * z) - np.exp(r[1] * z)) / (
        np.exp(r[0] * length) - np.exp(r[1] * length)
    )


@pytest.mark.parametrize("w", [10.0, -10.0])
def test_axially_moving_string_harmonic_steady_state(w):
    a, om = 0.01, 2 * np.pi * 2.3
    v = simulate_moving_string_fd(
        _const(L_H), _const(0.0), _const(w), _const(0.0), lambda s, t: T_H + 0 * s,
        M_H, C_H, _sine(a, om), _const(0.0), T_SAMPLE[-1], T_SAMPLE, S_SAMPLE,
        n_points=100, **TOL,
    )  # fmt: skip
    y = _moving_closed_form(L_H, M_H, T_H, C_H, w, a, om, L_H * (1 - S_SAMPLE))
    exact = np.imag(y[None, :] * np.exp(1j * om * T_SAMPLE[:, None]))
    y_still = a * np.sin(
        np.sqrt((M_H * om**2 - 1j * C_H * om) / T_H) * L_H * (1 - S_SAMPLE)
    ) / np.sin(np.sqrt((M_H * om**2 - 1j * C_H * om) / T_H) * L_H)
    assert np.abs(y - y_still).max() > 0.1 * np.abs(y).max()  # motion matters here
    assert np.abs(v - exact).max() < 5e-4 * np.abs(y).max()  # measured 1.4e-4 / 2.6e-4


def _end_mass_closed_form(length, m, t, c, mass, k, ce, a_far, b_base, om, x):
    """Y(x), x measured along the rope from the mass end; far end displaced a_far."""
    kap = np.sqrt((m * om**2 - 1j * c * om) / t)
    kc = k + 1j * om * ce
    mat = np.array([[kc - mass * om**2, -t * kap], [np.cos(kap * length), np.sin(kap * length)]])
    p, q = np.linalg.solve(mat, np.array([kc * b_base, a_far]))
    return p * np.cos(kap * x) + q * np.sin(kap * x)


@pytest.mark.parametrize("at", ["bottom", "top"])
def test_end_mass_harmonic_steady_state(at):
    a, b, om = 0.01, 0.02, 2 * np.pi * 1.1
    mass, k, ce = 5.0, 2000.0, 20.0
    far = _sine(a, om)
    v = simulate_moving_string_fd(
        _const(L_H), _const(0.0), _const(0.0), _const(0.0), lambda s, t: T_H + 0 * s,
        M_H, C_H, far if at == "bottom" else None, far if at == "top" else None,
        T_SAMPLE[-1], T_SAMPLE, np.append(S_SAMPLE, 1.0 if at == "bottom" else 0.0),
        n_points=100, **TOL, end_mass_kg=mass, end_mass_at=at, end_spring_n_m=k,
        end_damper_n_s_m=ce, end_base_fn=_sine(b, om),
    )  # fmt: skip
    s = np.append(S_SAMPLE, 1.0 if at == "bottom" else 0.0)
    x = L_H * (1 - s) if at == "bottom" else L_H * s
    y = _end_mass_closed_form(L_H, M_H, T_H, C_H, mass, k, ce, a, b, om, x)
    exact = np.imag(y[None, :] * np.exp(1j * om * T_SAMPLE[:, None]))
    assert np.abs(v - exact).max() < 3e-4 * np.abs(y).max()  # measured 7.7e-5


# --------------------------------------------------------------------------
# Time domain: time-varying length and speed
# --------------------------------------------------------------------------
def _mms_case():
    """Manufactured V(z,t) = (1 - cos Om t) A sin(kap z + th) with moving ends and w(t)."""
    m, c, t0, ta, tb = 1.0, 0.5, 1000.0, 0.3, 0.1
    amp, kap, th, om = 0.05, 2 * np.pi / 12.0, 0.4, 2 * np.pi * 0.8
    zt = lambda t: 40.0 + 0.5 * np.sin(0.4 * t)  # noqa: E731
    ztd = lambda t: 0.2 * np.cos(0.4 * t)  # noqa: E731
    zb = lambda t: 10.0 + 3.0 * np.sin(0.3 * t)  # noqa: E731
    zbd = lambda t: 0.9 * np.cos(0.3 * t)  # noqa: E731
    w = lambda t: 1.5 + 3.0 * np.sin(2.0 * t)  # noqa: E731
    wd = lambda t: 6.0 * np.cos(2.0 * t)  # noqa: E731
    tension = lambda s, t: t0 * (1 + ta * (1 - s)) * (1 + tb * np.sin(0.7 * t))  # noqa: E731

    def exact(z, t):
        return (1 - np.cos(om * t)) * amp * np.sin(kap * z + th)

    def forcing(s, t):
        length = zt(t) - zb(t)
        z = zt(t) - s * length
        ph, phd, phdd = 1 - np.cos(om * t), om * np.sin(om * t), om**2 * np.cos(om * t)
        g, gz, gzz = (amp * np.sin(kap * z + th), amp * kap * np.cos(kap * z + th),
                      -amp * kap**2 * np.sin(kap * z + th))  # fmt: skip
        v_t, v_tt, v_z, v_zz, v_zt = phd * g, phdd * g, ph * gz, ph * gzz, phd * gz
        tz = t0 * ta * (1 + tb * np.sin(0.7 * t)) / length  # T_z = -T_s / L
        ww = w(t)
        return (m * (v_tt + 2 * ww * v_zt + ww**2 * v_zz + wd(t) * v_z)
                - (tz * v_z + tension(s, t) * v_zz) + c * (v_t + ww * v_z))  # fmt: skip

    return dict(
        m=m, c=c, zt=zt, zb=zb, w=w, wd=wd, tension=tension, exact=exact, forcing=forcing,
        ztd=ztd, zbd=zbd,
    )  # fmt: skip


def test_manufactured_solution_time_varying_length_and_speed():
    """Exercises every convective term (beta, beta_t, beta_s) incl. numerical derivatives."""
    cs = _mms_case()
    times = np.array([1.5, 3.0, 4.5])
    s_out = np.array([0.1, 0.35, 0.6, 0.9])
    z_out = cs["zt"](times)[:, None] - s_out[None, :] * (cs["zt"](times) - cs["zb"](times))[:, None]
    exact = cs["exact"](z_out, times[:, None])
    errs = []
    for n in (29, 59, 119):
        v = simulate_moving_string_fd(
            cs["zt"], cs["zb"], cs["w"], cs["wd"], cs["tension"], cs["m"], cs["c"],
            lambda t: cs["exact"](cs["zt"](t), t), lambda t: cs["exact"](cs["zb"](t), t),
            times[-1], times, s_out, n_points=n, forcing_fn=cs["forcing"], rtol=1e-8, atol=1e-11,
        )  # fmt: skip
        errs.append(np.abs(v - exact).max() / np.abs(exact).max())
    print("MMS rel. errors", errs)
    assert errs[-1] < 1.5e-3
    assert errs[0] / errs[1] > 3.5 and errs[1] / errs[2] > 3.5, errs


def test_manufactured_solution_detects_missing_convective_term():
    """Sanity of the MMS test: dropping wdot from the solver gives a visibly wrong answer."""
    cs = _mms_case()
    times, s_out = np.array([4.5]), np.array([0.35, 0.6])
    z_out = cs["zt"](4.5) - s_out * (cs["zt"](4.5) - cs["zb"](4.5))
    exact = cs["exact"](z_out, 4.5)
    v = simulate_moving_string_fd(
        cs["zt"], cs["zb"], cs["w"], _const(0.0), cs["tension"], cs["m"], cs["c"],
        lambda t: cs["exact"](cs["zt"](t), t), lambda t: cs["exact"](cs["zb"](t), t),
        4.5, times, s_out, n_points=59, forcing_fn=cs["forcing"], rtol=1e-8, atol=1e-11,
    )  # fmt: skip
    err = np.abs(v[0] - exact).max() / np.abs(exact).max()
    print(f"MMS rel. error with wdot dropped {err:.2e}")
    assert err > 1e-2


def _lift_travel_deviation(eps):
    """Max deviation (relative to peak) of the simulated response from the frozen steady state.

    Sheave fixed, car end attached to the rope material (``zdot_bot = w``);
    ``z_bot = Z(eps t)`` so ``eps`` scales the slowness of L(t) and w(t).
    """
    m, t_r = M_SUSP, T_SUSP
    c = 4.0 * m  # modal decay rate 2/s
    a, om = 0.02, 2 * np.pi * 1.3
    z_top = 80.0

    def zb3(t):
        tau = eps * t
        return (20.0 + 0.6 * tau + 1.0 - np.cos(0.2 * tau), eps * (0.6 + 0.2 * np.sin(0.2 * tau)),
                eps**2 * 0.04 * np.cos(0.2 * tau))  # fmt: skip

    t0 = 6.0 / eps
    times = np.linspace(t0, t0 + 10.0 / eps, 101)
    s_out = np.array([0.3, 0.5, 0.75])
    v = simulate_moving_string_fd(
        _const(z_top), lambda t: zb3(t)[0], lambda t: zb3(t)[1], lambda t: zb3(t)[2],
        lambda s, t: t_r + 0 * s, m, c, _sine(a, om), _const(0.0), times[-1], times, s_out,
        n_points=80, rtol=1e-8, atol=1e-11,
        z_top_derivs_fn=lambda t: (z_top, 0.0, 0.0), z_bot_derivs_fn=zb3,
        v_top_derivs_fn=lambda t: (a * np.sin(om * t), a * om * np.cos(om * t), 0.0),
        v_bot_derivs_fn=lambda t: (0.0, 0.0, 0.0),
    )  # fmt: skip

    def frozen(length, w, t):
        y = _moving_closed_form(length, m, t_r, c, w, a, om, length * (1 - s_out))
        return np.imag(y * np.exp(1j * om * t))

    qs = np.array([frozen(z_top - zb3(t)[0], zb3(t)[1], t) for t in times])
    l0, w0 = z_top - zb3(times[0])[0], zb3(times[0])[1]
    frozen_start = np.array([frozen(l0, w0, t) for t in times])
    peak = np.abs(qs).max()
    assert np.abs(frozen_start - qs).max() / peak > 0.2  # the L(t) variation matters
    return np.abs(v - qs).max() / peak


def test_lift_travel_quasi_stationary_response():
    """Slowly varying L(t), w(t): response -> frozen steady state, deviation O(slowness)."""
    dev_fast, dev_slow = _lift_travel_deviation(1.0), _lift_travel_deviation(0.5)
    print(f"quasi-stationary deviation: eps=1 {dev_fast:.2e}, eps=0.5 {dev_slow:.2e}")
    assert dev_fast < 0.02
    assert 0.35 < dev_slow / dev_fast < 0.65  # first order in the slowness parameter


def test_stretched_string_free_vibration_matches_duffing():
    """The oracle's stretching term (``stretch_ea_n``) against the Kirchhoff-Carrier closed form.

    A uniform string (L = 10 m, m = 1 kg/m, T = 100 N, fixed ends) is set swinging in mode 1 by a
    lateral load sin(πs)·sin²(πt/2 s) for 2 s, then left free. One-mode Galerkin of
    m V_tt = (T + EA e) V_zz, e = (1/2L)∫V_z² dz, gives the Duffing oscillator
    ä + ω0² a + β a³ = 0, β = EA π⁴ / (4 m L⁴), whose harmonic balance frequency is
    ω² = ω0² + ¾ β a² (a = the amplitude at mid-span). The measured ω² − ω0² (ω0 from the same
    run without stretching, removing the grid's own error) is within 3 % of ¾ β a² (harmonic
    balance neglects O((βa²/ω0²)²) ≈ 1e-2 of the shift and the mode-3 content the stretching feeds).
    """
    length, m, t0 = 10.0, 1.0, 100.0
    ea = 10800.0
    ts = np.arange(0.0, 14.0, 0.005)

    def omega(stretch: float) -> tuple[float, float]:
        def load(s, t):
            return 1.5 * np.sin(np.pi * s) * (np.sin(np.pi * t / 2.0) ** 2 if t < 2.0 else 0.0)

        u = simulate_moving_string_fd(
            lambda t: length, lambda t: 0.0, lambda t: 0.0, lambda t: 0.0, lambda s, t: t0 * np.ones_like(s),
            m, 0.0, lambda t: 0.0, lambda t: 0.0, ts[-1], ts, np.array([0.5]), n_points=60, rtol=1e-10, atol=1e-12,
            z_top_derivs_fn=lambda t: (length, 0.0, 0.0), z_bot_derivs_fn=lambda t: (0.0, 0.0, 0.0),
            v_top_derivs_fn=lambda t: (0.0, 0.0, 0.0), v_bot_derivs_fn=lambda t: (0.0, 0.0, 0.0),
            forcing_fn=load, stretch_ea_n=stretch,
        )[:, 0]  # fmt: skip
        free = ts > 2.5
        x, tt = u[free], ts[free]
        k = np.nonzero(np.sign(x[:-1]) != np.sign(x[1:]))[0]
        tz = tt[k] - x[k] * (tt[k + 1] - tt[k]) / (x[k + 1] - x[k])
        period = 2.0 * (tz[-1] - tz[0]) / (len(tz) - 1)
        return 2.0 * np.pi / period, float(np.abs(x).max())

    w0, _ = omega(0.0)
    w, a = omega(ea)
    beta = ea * np.pi**4 / (4.0 * m * length**4)
    shift, hb = w * w - w0 * w0, 0.75 * beta * a * a
    print(f"stretched string: a = {a:.4f} m, omega0 = {w0:.6f}, omega = {w:.6f}, shift {shift:.5f} vs HB {hb:.5f}")
    assert hb > 0.05 * w0 * w0  # the stretching really shifts the frequency
    assert abs(shift / hb - 1.0) < 0.03
