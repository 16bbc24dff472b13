"""Building sway: mode shapes, sway sources and ξ at a moving point (docs/model.md §3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.sway import (
    CubicModeShape,
    EulerBernoulliModeShape,
    HarmonicSway,
    SampledSway,
    StochasticSway,
    building_displacement,
    sample_many,
    xi_at_moving_point,
)

SHAPES = [CubicModeShape(), EulerBernoulliModeShape()]


def _fd(f, x: float, h: float = 1e-4) -> tuple[float, float]:
    """Central first and second differences."""
    return (f(x + h) - f(x - h)) / (2 * h), (f(x + h) - 2 * f(x) + f(x - h)) / (h * h)


# ---------------------------------------------------------------------------
# mode shapes
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES, ids=["cubic", "euler_bernoulli"])
def test_mode_shape_normalised_and_derivatives_consistent(shape) -> None:
    assert shape.value(1.0) == pytest.approx(1.0, abs=1e-12)
    assert shape.value(0.0) == 0.0
    for s in (0.1, 0.37, 0.8, 1.0):
        d1, d2 = _fd(shape.value, s)
        assert shape.d1(s) == pytest.approx(d1, rel=1e-6, abs=1e-8)
        assert shape.d2(s) == pytest.approx(d2, rel=1e-4, abs=1e-5)
        assert shape.d2(s) == pytest.approx(_fd(shape.d1, s)[0], rel=1e-6, abs=1e-7)
    s_arr = np.array([-0.5, 0.0, 0.25, 0.5, 0.9, 1.0])
    for name in ("value", "d1", "d2"):
        vec = getattr(shape, name)(s_arr)
        assert vec.shape == s_arr.shape
        assert vec == pytest.approx([getattr(shape, name)(float(x)) for x in s_arr])


@pytest.mark.parametrize("shape", SHAPES, ids=["cubic", "euler_bernoulli"])
def test_pit_below_ground_does_not_sway(shape) -> None:
    for s in (-1.0, -0.01, 0.0):
        assert shape.value(s) == 0.0
        assert shape.d1(s) == 0.0
        assert shape.d2(s) == 0.0
    assert np.all(shape.value(np.array([-2.0, -0.1])) == 0.0)


def test_cubic_closed_form() -> None:
    sh = CubicModeShape()
    for s in (0.2, 0.5, 0.9):
        assert sh.value(s) == pytest.approx((3 * s**2 - s**3) / 2)
        assert sh.d1(s) == pytest.approx(3 * s - 1.5 * s**2)
        assert sh.d2(s) == pytest.approx(3 - 3 * s)
    assert sh.d2(1.0) == 0.0


def test_euler_bernoulli_boundary_conditions_numerically() -> None:
    sh = EulerBernoulliModeShape()
    h = 1e-3
    # clamped base: ψ(0) = 0, ψ'(0) = 0 (one-sided differences of the value only)
    assert sh.value(0.0) == 0.0
    assert (sh.value(h) - sh.value(0.0)) / h == pytest.approx(0.0, abs=2e-3)
    assert sh.value(h) / h**2 == pytest.approx(0.5 * sh.d2(1e-12), rel=1e-2)  # ψ ≈ ψ''(0) s²/2
    # free top: ψ''(1) = ψ'''(1) = 0 from finite differences of ψ itself
    v = [sh.value(1.0 - k * h) for k in range(5)]  # backward stencil
    d2 = (2 * v[0] - 5 * v[1] + 4 * v[2] - v[3]) / h**2
    d3 = (5 * v[0] - 18 * v[1] + 24 * v[2] - 14 * v[3] + 3 * v[4]) / (2 * h**3)
    curv_scale = sh.d2(0.5)
    assert abs(d2) < 1e-2 * abs(curv_scale)
    assert abs(d3) < 2e-2 * abs(curv_scale)
    assert sh.d3(1.0) == pytest.approx(0.0, abs=1e-8)
    # βL is the first root of 1 + cos β cosh β = 0
    b = sh.beta
    assert 1 + math.cos(b) * math.cosh(b) == pytest.approx(0.0, abs=1e-9)
    # it is not the cubic, but close (both are first-mode-like)
    assert sh.value(0.5) == pytest.approx(0.3395, abs=1e-3)
    assert CubicModeShape().value(0.5) == pytest.approx(0.3125)


# ---------------------------------------------------------------------------
# harmonic
# ---------------------------------------------------------------------------


def test_harmonic_thesis_case_and_derivatives() -> None:
    h = HarmonicSway.thesis()
    assert h.dominant_freq_hz == (0.30, 0.25)
    assert 2 * math.pi * 0.30 == pytest.approx(1.885, abs=1e-3)  # Ω_v in the thesis
    for t in (0.0, 0.4, 2.5, 13.7):
        s = h.sample(t)
        assert s.shape == (2, 3)
        assert s[0, 0] == pytest.approx(0.90 * math.sin(2 * math.pi * 0.30 * t))
        assert s[1, 0] == pytest.approx(0.35 * math.sin(2 * math.pi * 0.25 * t))
        assert s[0, 2] == pytest.approx(-((2 * math.pi * 0.3) ** 2) * s[0, 0])


@pytest.mark.parametrize("ramp", [0.0, 20.0])
def test_harmonic_derivatives_match_finite_differences(ramp: float) -> None:
    h = HarmonicSway(0.9, 0.3, 0.35, 0.25, phase_v_rad=0.3, phase_w_rad=-1.0, ramp_s=ramp)
    dt = 1e-4
    for t in (1.0, 7.3, 10.0, 19.9, 30.0):
        a, b, c = h.sample(t - dt), h.sample(t), h.sample(t + dt)
        assert b[:, 1] == pytest.approx((c[:, 0] - a[:, 0]) / (2 * dt), abs=1e-7)
        assert b[:, 2] == pytest.approx((c[:, 1] - a[:, 1]) / (2 * dt), abs=1e-7)
        assert b[:, 2] == pytest.approx((c[:, 0] - 2 * b[:, 0] + a[:, 0]) / dt**2, abs=1e-5)


def test_harmonic_ramp_starts_at_rest_and_reaches_full_amplitude() -> None:
    h = HarmonicSway.thesis(ramp_s=30.0)
    assert np.all(h.sample(-1.0) == 0.0)
    assert np.all(h.sample(0.0) == 0.0)
    plain = HarmonicSway.thesis()
    assert h.sample(45.0) == pytest.approx(plain.sample(45.0))
    out = np.empty((2, 3))
    assert h.sample(12.0, out) is out


def test_harmonic_validates() -> None:
    with pytest.raises(ConfigError, match=r"freq_v_hz = 0\.0: must be a finite number > 0"):
        HarmonicSway(0.9, 0.0, 0.35, 0.25)
    with pytest.raises(ConfigError, match="amp_w_m = -1"):
        HarmonicSway(0.9, 0.3, -1, 0.25)


# ---------------------------------------------------------------------------
# stochastic
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def stoch() -> StochasticSway:
    return StochasticSway(
        0.30, 0.25, 0.015, rms_v_m=0.30, rms_w_m=0.12, seed=42, duration_s=1200.0,
        spectrum=("davenport", "vortex"),
    )


def test_stochastic_rms_is_exact(stoch: StochasticSway) -> None:
    _, grid = stoch.grid
    rms = np.sqrt(np.mean(grid[:, 0, :] ** 2, axis=1))
    assert rms == pytest.approx([0.30, 0.12], rel=1e-12)
    # also for the interpolated signal sampled off-grid over the whole record
    t = np.arange(0.0, stoch.period_s, 0.0371)
    s = sample_many(stoch, t)
    assert np.sqrt(np.mean(s[:, :, 0] ** 2, axis=0)) == pytest.approx([0.30, 0.12], rel=1e-2)


@pytest.mark.parametrize("spectrum", ["davenport", "kaimal", "vortex"])
def test_stochastic_spectral_peak_at_building_frequency(spectrum: str) -> None:
    st = StochasticSway(0.30, 0.20, 0.01, 0.3, 0.3, seed=1, duration_s=1800.0,
                        spectrum=spectrum)
    _, grid = st.grid
    for d, fb in enumerate((0.30, 0.20)):
        x = grid[d, 0]
        # band-averaged periodogram (averaging 0.01 Hz bands tames the random scatter)
        p = np.abs(np.fft.rfft(x)) ** 2
        f = np.fft.rfftfreq(x.size, st._dt)
        width = 0.01
        centres = np.arange(0.02, 1.0, width)
        band = [p[(f >= c - width / 2) & (f < c + width / 2)].sum() for c in centres]
        f_peak = centres[int(np.argmax(band))]
        assert f_peak == pytest.approx(fb, abs=0.015)


def test_stochastic_reproducible_per_seed() -> None:
    kw = dict(freq_v_hz=0.3, freq_w_hz=0.25, damping_ratio=0.02, rms_v_m=0.2, rms_w_m=0.1,
              duration_s=300.0)
    a = StochasticSway(seed=5, **kw)
    b = StochasticSway(seed=5, **kw)
    c = StochasticSway(seed=6, **kw)
    for t in (0.0, 12.345, 250.0):
        assert np.array_equal(a.sample(t), b.sample(t))
    assert not np.allclose(a.sample(12.345), c.sample(12.345))


def test_stochastic_interpolation_matches_cosine_sum_and_is_consistent(
    stoch: StochasticSway,
) -> None:
    for t in (0.0, 0.013, 17.777, 600.01, 1199.99):
        ref = stoch.sample_exact(t)
        got = stoch.sample(t)
        assert got[:, 0] == pytest.approx(ref[:, 0], abs=1e-6)
        assert got[:, 1] == pytest.approx(ref[:, 1], abs=1e-5)
        assert got[:, 2] == pytest.approx(ref[:, 2], abs=1e-4)
    # Ṡ is the derivative of S, S̈ of Ṡ (including across grid knots)
    dt = 1e-5
    for t in (3.0, 3.05, 100.02, 777.7777):
        a, c = stoch.sample(t - dt), stoch.sample(t + dt)
        b = stoch.sample(t)
        assert b[:, 1] == pytest.approx((c[:, 0] - a[:, 0]) / (2 * dt), abs=1e-6)
        assert b[:, 2] == pytest.approx((c[:, 1] - a[:, 1]) / (2 * dt), abs=1e-5)
    # the record is periodic
    assert stoch.sample(5.0) == pytest.approx(stoch.sample(5.0 + stoch.period_s), abs=1e-9)


def test_stochastic_validates() -> None:
    with pytest.raises(ConfigError, match="spectrum = 'gusty'"):
        StochasticSway(0.3, 0.25, 0.01, 0.1, 0.1, seed=0, duration_s=100.0, spectrum="gusty")
    with pytest.raises(ConfigError, match=r"damping_ratio = 0\.0"):
        StochasticSway(0.3, 0.25, 0.0, 0.1, 0.1, seed=0, duration_s=100.0)
    with pytest.raises(ConfigError, match=r"duration_s = 1\.0"):
        StochasticSway(0.3, 0.25, 0.01, 0.1, 0.1, seed=0, duration_s=1.0)


# ---------------------------------------------------------------------------
# sampled
# ---------------------------------------------------------------------------


def test_sampled_reproduces_a_sinusoid_with_derivatives() -> None:
    t = np.arange(0.0, 60.0, 0.05)
    w = 2 * math.pi * 0.3
    sw = SampledSway(t, 0.9 * np.sin(w * t), 0.35 * np.cos(0.5 * w * t))
    for tt in (5.0, 5.013, 31.4159, 50.0):
        s = sw.sample(tt)
        assert s[0, 0] == pytest.approx(0.9 * math.sin(w * tt), abs=1e-5)
        assert s[0, 1] == pytest.approx(0.9 * w * math.cos(w * tt), abs=1e-4)
        assert s[0, 2] == pytest.approx(-0.9 * w * w * math.sin(w * tt), abs=2e-3)
        assert s[1, 0] == pytest.approx(0.35 * math.cos(0.5 * w * tt), abs=1e-5)
    assert sw.dominant_freq_hz[0] == pytest.approx(0.3, abs=0.02)
    assert sw.dominant_freq_hz[1] == pytest.approx(0.15, abs=0.02)
    # interpolates the samples exactly, holds the ends
    assert sw.sample(float(t[100]))[0, 0] == pytest.approx(0.9 * math.sin(w * t[100]), abs=1e-12)
    last = sw.sample(1000.0)
    assert last[0, 0] == pytest.approx(0.9 * math.sin(w * t[-1]))
    assert np.all(last[:, 1:] == 0.0)
    assert sw.sample(-5.0)[1, 0] == pytest.approx(0.35)


def test_sampled_validates() -> None:
    with pytest.raises(ConfigError, match=r"t_s\[2\] = 1.0: must be > the previous stamp"):
        SampledSway([0.0, 1.0, 1.0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ConfigError, match="disp_v/disp_w"):
        SampledSway([0.0, 1.0, 2.0], [0, 0], [0, 0, 0])
    with pytest.raises(ConfigError, match="must be finite"):
        SampledSway([0.0, 1.0], [0, math.nan], [0, 0])


# ---------------------------------------------------------------------------
# ξ at a height and at a moving point
# ---------------------------------------------------------------------------


def test_building_displacement_fixed_point() -> None:
    sh = CubicModeShape()
    s3 = HarmonicSway.thesis().sample(1.3)
    xi = building_displacement(100.0, 200.0, sh, s3)
    assert xi == pytest.approx(0.3125 * s3)
    assert building_displacement(-5.0, 200.0, sh, s3) == pytest.approx(np.zeros((2, 3)))
    assert building_displacement(200.0, 200.0, sh, s3) == pytest.approx(s3)


@pytest.mark.parametrize("shape", SHAPES, ids=["cubic", "euler_bernoulli"])
def test_xi_total_derivatives_match_finite_differences(shape) -> None:
    src = HarmonicSway(0.9, 0.3, 0.35, 0.25, phase_w_rad=0.7)
    height = 240.0

    def car(t: float) -> tuple[float, float, float]:  # a moving car: z, ż, z̈
        return 40.0 + 3.0 * t + 0.4 * t * t, 3.0 + 0.8 * t, 0.8

    def xi(t: float):
        z, zd, zdd = car(t)
        return xi_at_moving_point(z, zd, zdd, height, shape, src.sample(t))

    dt = 1e-4
    for t in (0.5, 4.0, 11.0):
        x0, xd, xdd = xi(t)
        xm, xp = xi(t - dt)[0], xi(t + dt)[0]
        assert x0.shape == (2,)
        assert xd == pytest.approx((xp - xm) / (2 * dt), abs=1e-7)
        assert xdd == pytest.approx((xp - 2 * x0 + xm) / dt**2, abs=1e-4)
        assert xdd == pytest.approx((xi(t + dt)[1] - xi(t - dt)[1]) / (2 * dt), abs=1e-7)
    # a parked car sees only ψ·S and its partial derivatives
    s3 = src.sample(2.0)
    x, xd, xdd = xi_at_moving_point(120.0, 0.0, 0.0, height, shape, s3)
    expected = building_displacement(120.0, height, shape, s3)
    assert np.column_stack([x, xd, xdd]) == pytest.approx(expected)
