"""Building sway (docs/model.md §3): mode shapes ψ(s) and sources of the machine-room motion S(t).

The lateral displacement of the building at height z is ξ(z, t) = ψ(z/H)·S(t), with
S = (S_v in-plane, S_w out-of-plane) the displacement at the machine-room level H and
ψ(1) = 1. Every source returns, for a time t (s), the array

    [[S_v, Ṡ_v, S̈_v],
     [S_w, Ṡ_w, S̈_w]]          shape (2, 3), units m, m/s, m/s²

so the rope-end excitation and its derivatives come from one call. ``sample`` takes an
optional ``out`` array to stay allocation-free in the integrator's inner loop.

Modelling choices:

* ψ(s) = 0 with zero derivatives for s ≤ 0: the pit lies below ground level, where
  the building does not sway. For s > 1 the shape formulas are simply continued.
* StochasticSway synthesises each direction as a sum of cosines on the frequency grid
  f_k = k/T (T the record length), amplitudes from |H(f)|²·S_F(f) with H the
  lightly damped building mode and S_F the wind-load spectrum, random phases from a
  seeded ``numpy.random.Generator``. On that grid the record is exactly periodic and the
  cosines are orthogonal, so the RMS over the record equals the target exactly; past
  ``duration_s`` the record repeats. S, Ṡ and S̈ are evaluated exactly on a dt_s grid (FFT)
  and joined by quintic Hermite interpolation, so the three are mutually consistent
  (Ṡ is the derivative of S) and C² in time.
* SampledSway (replay, GNSS/laser) uses a natural cubic spline: C² between the first
  and last sample; outside it holds the end value with zero velocity and acceleration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.validate import finite as _finite
from liftsim_ros.validate import positive as _positive

FloatArray = NDArray[np.float64]
F = TypeVar("F", float, FloatArray)

TWO_PI = 2.0 * math.pi




# ---------------------------------------------------------------------------
# mode shapes
# ---------------------------------------------------------------------------


class ModeShape(Protocol):
    """ψ(s), dψ/ds, d²ψ/ds² of the first building mode, s = z/H (dimensionless).

    Accept a float (returns float) or an ndarray (returns an ndarray of the same shape).
    """

    def value(self, s: F) -> F: ...
    def d1(self, s: F) -> F: ...
    def d2(self, s: F) -> F: ...


@dataclass(frozen=True)
class CubicModeShape:
    """ψ(s) = (3 s² − s³)/2: the static deflection of a cantilever under a tip load.

    ψ(0) = ψ'(0) = 0, ψ(1) = 1, ψ''(1) = 0 (no moment at the top); ψ'''(1) ≠ 0.
    """

    def value(self, s: F) -> F:
        if isinstance(s, np.ndarray):
            return np.where(s > 0.0, 0.5 * s * s * (3.0 - s), 0.0)
        return 0.5 * s * s * (3.0 - s) if s > 0.0 else 0.0

    def d1(self, s: F) -> F:
        if isinstance(s, np.ndarray):
            return np.where(s > 0.0, 1.5 * s * (2.0 - s), 0.0)
        return 1.5 * s * (2.0 - s) if s > 0.0 else 0.0

    def d2(self, s: F) -> F:
        if isinstance(s, np.ndarray):
            return np.where(s > 0.0, 3.0 * (1.0 - s), 0.0)
        return 3.0 * (1.0 - s) if s > 0.0 else 0.0


@dataclass(frozen=True)
class EulerBernoulliModeShape:
    """Exact first bending mode of a uniform Euler–Bernoulli cantilever, ψ(1) = 1.

    φ(s) = cosh βs − cos βs − σ (sinh βs − sin βs), σ = (cosh β + cos β)/(sinh β + sin β),
    β = βL = 1.8751040687 (root of 1 + cos β cosh β = 0); ψ = φ/φ(1). Boundary
    conditions: ψ(0) = ψ'(0) = 0 (clamped), ψ''(1) = ψ'''(1) = 0 (free).
    """

    beta: float = 1.8751040687

    @property
    def _sigma(self) -> float:
        b = self.beta
        return (math.cosh(b) + math.cos(b)) / (math.sinh(b) + math.sin(b))

    @property
    def _norm(self) -> float:
        b, sg = self.beta, self._sigma
        return math.cosh(b) - math.cos(b) - sg * (math.sinh(b) - math.sin(b))

    def _eval(self, s: F, k: int) -> F:
        b, sg, nrm = self.beta, self._sigma, self._norm
        scale = b**k / nrm
        if isinstance(s, np.ndarray):
            x = b * np.maximum(s, 0.0)
            ch, c, sh, sn = np.cosh(x), np.cos(x), np.sinh(x), np.sin(x)
            out = scale * _eb_combo(k, ch, c, sh, sn, sg)
            return np.where(s > 0.0, out, 0.0)
        if s <= 0.0:
            return 0.0
        x = b * s
        return scale * _eb_combo(k, math.cosh(x), math.cos(x), math.sinh(x), math.sin(x), sg)

    def value(self, s: F) -> F:
        return self._eval(s, 0)

    def d1(self, s: F) -> F:
        return self._eval(s, 1)

    def d2(self, s: F) -> F:
        return self._eval(s, 2)

    def d3(self, s: F) -> F:
        """d³ψ/ds³ (shear at the free end: zero at s = 1)."""
        return self._eval(s, 3)


def _eb_combo(k: int, ch: F, c: F, sh: F, sn: F, sg: float) -> F:
    """k-th derivative of cosh − cos − σ(sinh − sin) divided by β^k."""
    if k == 0:
        return ch - c - sg * (sh - sn)
    if k == 1:
        return sh + sn - sg * (ch - c)
    if k == 2:
        return ch + c - sg * (sh + sn)
    return sh - sn - sg * (ch + c)


# ---------------------------------------------------------------------------
# sway sources
# ---------------------------------------------------------------------------


class SwaySource(Protocol):
    """Machine-room displacement S(t) for the in-plane (v) and out-of-plane (w) directions."""

    @property
    def dominant_freq_hz(self) -> tuple[float, float]: ...
    def sample(self, t_s: float, out: FloatArray | None = None) -> FloatArray: ...


def _smoothstep5(x: float) -> tuple[float, float, float]:
    """Quintic ramp r(x) = 10x³ − 15x⁴ + 6x⁵ on [0, 1] and its first two derivatives in x."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    x2 = x * x
    return (
        x2 * x * (10.0 + x * (-15.0 + 6.0 * x)),
        30.0 * x2 * (1.0 - x) * (1.0 - x),
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
    )


@dataclass(frozen=True)
class HarmonicSway:
    """S_v = A_v sin(2π f_v t + φ_v), S_w = A_w sin(2π f_w t + φ_w), times an optional ramp.

    amp_* in m, freq_* in Hz, phase_* in rad. With ramp_s > 0 both are multiplied by the
    C² quintic ramp r(t/ramp_s) (0 for t ≤ 0, 1 for t ≥ ramp_s), so S, Ṡ, S̈ start from
    zero smoothly; with ramp_s = 0 the sines hold for all t.
    """

    amp_v_m: float
    freq_v_hz: float
    amp_w_m: float
    freq_w_hz: float
    phase_v_rad: float = 0.0
    phase_w_rad: float = 0.0
    ramp_s: float = 0.0

    def __post_init__(self) -> None:
        _positive("amp_v_m", self.amp_v_m, allow_zero=True)
        _positive("amp_w_m", self.amp_w_m, allow_zero=True)
        _positive("freq_v_hz", self.freq_v_hz)
        _positive("freq_w_hz", self.freq_w_hz)
        _finite("phase_v_rad", self.phase_v_rad)
        _finite("phase_w_rad", self.phase_w_rad)
        _positive("ramp_s", self.ramp_s, allow_zero=True)

    @classmethod
    def thesis(cls, ramp_s: float = 0.0) -> HarmonicSway:
        """Thesis case: 0.90 m at 0.30 Hz in plane, 0.35 m at 0.25 Hz out of plane."""
        return cls(0.90, 0.30, 0.35, 0.25, ramp_s=ramp_s)

    @property
    def dominant_freq_hz(self) -> tuple[float, float]:
        return (self.freq_v_hz, self.freq_w_hz)

    def sample(self, t_s: float, out: FloatArray | None = None) -> FloatArray:
        """[[S, Ṡ, S̈]_v, [S, Ṡ, S̈]_w] at t_s (m, m/s, m/s²), shape (2, 3)."""
        res = np.empty((2, 3)) if out is None else out
        if self.ramp_s > 0.0:
            r, r1, r2 = _smoothstep5(t_s / self.ramp_s)
            r1 /= self.ramp_s
            r2 /= self.ramp_s * self.ramp_s
        else:
            r, r1, r2 = 1.0, 0.0, 0.0
        for row, amp, f, ph in (
            (0, self.amp_v_m, self.freq_v_hz, self.phase_v_rad),
            (1, self.amp_w_m, self.freq_w_hz, self.phase_w_rad),
        ):
            w = TWO_PI * f
            arg = w * t_s + ph
            g = amp * math.sin(arg)
            g1 = amp * w * math.cos(arg)
            g2 = -w * w * g
            res[row, 0] = r * g
            res[row, 1] = r1 * g + r * g1
            res[row, 2] = r2 * g + 2.0 * r1 * g1 + r * g2
        return res


# -- wind-load spectra (shape only: the response is rescaled to the target RMS) -----


def davenport_spectrum(f_hz: FloatArray, mean_wind_m_s: float) -> FloatArray:
    """Davenport along-wind gust spectrum shape, f·S(f) ∝ x²/(1 + x²)^(4/3), x = 1200 f/U."""
    x = 1200.0 * f_hz / mean_wind_m_s
    return np.asarray(x * x / (f_hz * (1.0 + x * x) ** (4.0 / 3.0)), dtype=np.float64)


def kaimal_spectrum(f_hz: FloatArray, mean_wind_m_s: float, height_m: float) -> FloatArray:
    """Kaimal along-wind spectrum shape, f·S(f) ∝ 200 n/(1 + 50 n)^(5/3), n = f z/U."""
    n = f_hz * height_m / mean_wind_m_s
    return np.asarray(200.0 * n / (f_hz * (1.0 + 50.0 * n) ** (5.0 / 3.0)), dtype=np.float64)


def vortex_spectrum(f_hz: FloatArray, shedding_freq_hz: float, bandwidth: float) -> FloatArray:
    """Narrow-band across-wind (vortex-shedding) load: Gaussian in f/f_s of relative
    half-width ``bandwidth`` (Vickery–Clark form), S ∝ exp(−((1 − f/f_s)/B)²)."""
    return np.asarray(np.exp(-(((1.0 - f_hz / shedding_freq_hz) / bandwidth) ** 2)), dtype=np.float64)


_SPECTRA = ("davenport", "kaimal", "vortex")


def _quintic_coeffs(y: FloatArray, yd: FloatArray, ydd: FloatArray, h: float, periodic: bool) -> FloatArray:
    """Per-interval quintic Hermite coefficients in τ = (t − t_k)/h, shape (n_int, 6)."""
    if periodic:
        y1, d1, s1 = np.roll(y, -1), np.roll(yd, -1) * h, np.roll(ydd, -1) * h * h
        y0, d0, s0 = y, yd * h, ydd * h * h
    else:
        y0, d0, s0 = y[:-1], yd[:-1] * h, ydd[:-1] * h * h
        y1, d1, s1 = y[1:], yd[1:] * h, ydd[1:] * h * h
    dy = y1 - y0
    c = np.empty((len(y0), 6))
    c[:, 0] = y0
    c[:, 1] = d0
    c[:, 2] = 0.5 * s0
    c[:, 3] = 10.0 * dy - 6.0 * d0 - 4.0 * d1 - 0.5 * (3.0 * s0 - s1)
    c[:, 4] = -15.0 * dy + 8.0 * d0 + 7.0 * d1 + 0.5 * (3.0 * s0 - 2.0 * s1)
    c[:, 5] = 6.0 * dy - 3.0 * (d0 + d1) - 0.5 * (s0 - s1)
    return c


class StochasticSway:
    """Wind-induced random sway: a lightly damped building mode per direction driven by a
    wind-load spectrum, reproducible for a seed (see the module docstring).

    Parameters (SI, frequencies in Hz): freq_v_hz / freq_w_hz building frequencies f_b;
    damping_ratio ζ_b (≈ 0.01–0.02); rms_v_m / rms_w_m target displacement RMS at the
    machine room, met exactly over the record; seed for ``numpy.random.default_rng``;
    duration_s record length (periodic beyond); dt_s interpolation grid; spectrum one name
    or a (v, w) pair from "davenport", "kaimal" (along-wind) and "vortex" (across-wind,
    narrow band centred on vortex_ratio·f_b, relative half-width vortex_bandwidth);
    mean_wind_m_s and ref_height_m set the along-wind spectra; f_max_hz the highest
    frequency synthesised (default min(4 f_b, 1/(8 dt_s))). Response PSD:
    S_x(f) = |H(f)|²·S_F(f), |H|² = 1/((1 − r²)² + (2ζ r)²), r = f/f_b.
    """

    def __init__(
        self,
        freq_v_hz: float,
        freq_w_hz: float,
        damping_ratio: float,
        rms_v_m: float,
        rms_w_m: float,
        seed: int,
        duration_s: float,
        dt_s: float = 0.05,
        spectrum: str | tuple[str, str] = "davenport",
        mean_wind_m_s: float = 25.0,
        ref_height_m: float = 200.0,
        vortex_ratio: float = 1.0,
        vortex_bandwidth: float = 0.1,
        f_max_hz: float | None = None,
    ):
        self._fb = (_positive("freq_v_hz", freq_v_hz), _positive("freq_w_hz", freq_w_hz))
        zeta = _positive("damping_ratio", damping_ratio)
        if zeta >= 1.0:
            raise ConfigError("damping_ratio", damping_ratio, "must be < 1 (lightly damped)")
        rms = (_positive("rms_v_m", rms_v_m, allow_zero=True), _positive("rms_w_m", rms_w_m, allow_zero=True))
        if not isinstance(seed, (int, np.integer)):
            raise ConfigError("seed", seed, "must be an integer")
        dt = _positive("dt_s", dt_s)
        dur = _positive("duration_s", duration_s)
        n = round(dur / dt)
        if n < 64:
            raise ConfigError("duration_s", duration_s, f"must cover at least 64 steps of dt_s={dt}")
        specs = (spectrum, spectrum) if isinstance(spectrum, str) else tuple(spectrum)
        if len(specs) != 2 or any(s not in _SPECTRA for s in specs):
            raise ConfigError("spectrum", spectrum, f"must be one of {_SPECTRA} or a pair")
        u = _positive("mean_wind_m_s", mean_wind_m_s)
        zref = _positive("ref_height_m", ref_height_m)
        vr = _positive("vortex_ratio", vortex_ratio)
        vb = _positive("vortex_bandwidth", vortex_bandwidth)
        self._dt = dt
        self._n = n
        self._period = n * dt
        self._seed = int(seed)
        self._spectra = (str(specs[0]), str(specs[1]))

        rng = np.random.default_rng(self._seed)
        t_rec = self._period
        coeffs = np.empty((2, n, 6))
        self._grid = np.empty((2, 3, n))  # exact S, Ṡ, S̈ on the grid (for tests/plots)
        self._components: list[tuple[FloatArray, FloatArray, FloatArray]] = []
        for d in range(2):
            fb = self._fb[d]
            fmax = f_max_hz if f_max_hz is not None else min(4.0 * fb, 1.0 / (8.0 * dt))
            k_max = min(int(fmax * t_rec), n // 2 - 1)
            if k_max < 1:
                raise ConfigError("duration_s", duration_s, "too short for the frequency band")
            k = np.arange(1, k_max + 1)
            f = k / t_rec
            name = self._spectra[d]
            if name == "davenport":
                s_f = davenport_spectrum(f, u)
            elif name == "kaimal":
                s_f = kaimal_spectrum(f, u, zref)
            else:
                s_f = vortex_spectrum(f, vr * fb, vb)
            r = f / fb
            h2 = 1.0 / ((1.0 - r * r) ** 2 + (2.0 * zeta * r) ** 2)
            power = h2 * s_f
            phases = rng.uniform(0.0, TWO_PI, size=k_max)
            total = float(np.sum(power))
            amp = np.sqrt(power / total * 2.0) * rms[d] if total > 0 else np.zeros_like(power)
            self._components.append((f, amp, phases))
            spec = np.zeros(n // 2 + 1, dtype=np.complex128)
            spec[1 : k_max + 1] = 0.5 * n * amp * np.exp(1j * phases)
            w = TWO_PI * f
            y = np.fft.irfft(spec, n=n)
            spec_d = spec.copy()
            spec_d[1 : k_max + 1] *= 1j * w
            yd = np.fft.irfft(spec_d, n=n)
            spec_dd = spec.copy()
            spec_dd[1 : k_max + 1] *= -(w * w)
            ydd = np.fft.irfft(spec_dd, n=n)
            self._grid[d] = (y, yd, ydd)
            coeffs[d] = _quintic_coeffs(y, yd, ydd, dt, periodic=True)
        self._coef = coeffs
        self._pmat = np.zeros((6, 3))

    @classmethod
    def of_spec(cls, spec: Any, record_s: float) -> StochasticSway:
        """The scenario's stochastic sway (``physics.config`` ``scenario.sway`` of kind ``stochastic``),
        a record of ``record_s`` seconds: what the building_sway node and the batch runner synthesise."""
        return cls(spec.in_plane.freq_hz, spec.out_of_plane.freq_hz, spec.damping_ratio, spec.rms_in_plane_m,
                   spec.rms_out_of_plane_m, spec.seed, record_s, spectrum=spec.spectrum)  # fmt: skip

    @property
    def dominant_freq_hz(self) -> tuple[float, float]:
        """Nominal building frequencies (f_b,v, f_b,w) in Hz."""
        return self._fb

    @property
    def period_s(self) -> float:
        """Record length (s); the synthesised motion repeats with this period."""
        return self._period

    @property
    def grid(self) -> tuple[FloatArray, FloatArray]:
        """(t_s shape (n,), values shape (2, 3, n)): the exact S, Ṡ, S̈ on the dt grid."""
        t = np.arange(self._n, dtype=np.float64) * self._dt
        return t, self._grid

    def sample_exact(self, t_s: float) -> FloatArray:
        """Reference evaluation of the cosine sums at t_s (slow: for tests), shape (2, 3)."""
        res = np.empty((2, 3))
        for d, (f, amp, ph) in enumerate(self._components):
            w = TWO_PI * f
            arg = w * t_s + ph
            c, s = np.cos(arg), np.sin(arg)
            res[d] = (np.sum(amp * c), -np.sum(amp * w * s), -np.sum(amp * w * w * c))
        return res

    def sample(self, t_s: float, out: FloatArray | None = None) -> FloatArray:
        """[[S, Ṡ, S̈]_v, [S, Ṡ, S̈]_w] at t_s (m, m/s, m/s²), shape (2, 3)."""
        res = np.empty((2, 3)) if out is None else out
        x = (t_s % self._period) / self._dt
        k = int(x)
        if k >= self._n:
            k = self._n - 1
        tau = x - k
        h = self._dt
        pm = self._pmat
        t2 = tau * tau
        t3 = t2 * tau
        pm[0, 0], pm[1, 0], pm[2, 0], pm[3, 0] = 1.0, tau, t2, t3
        pm[4, 0], pm[5, 0] = t3 * tau, t3 * t2
        pm[1, 1], pm[2, 1], pm[3, 1] = 1.0 / h, 2.0 * tau / h, 3.0 * t2 / h
        pm[4, 1], pm[5, 1] = 4.0 * t3 / h, 5.0 * t3 * tau / h
        h2 = h * h
        pm[2, 2], pm[3, 2] = 2.0 / h2, 6.0 * tau / h2
        pm[4, 2], pm[5, 2] = 12.0 * t2 / h2, 20.0 * t3 / h2
        np.dot(self._coef[:, k, :], pm, out=res)
        return res


class SampledSway:
    """Machine-room displacement from samples (replay, GNSS, laser): natural cubic spline.

    t_s strictly increasing (s), disp_v / disp_w in m, at least 2 samples, all finite.
    Before the first sample the first value is held, after the last the last value
    (velocity and acceleration 0 there). ``dominant_freq_hz`` is given or estimated from
    the periodogram peak of the (resampled, detrended) record.
    """

    def __init__(
        self,
        t_s: ArrayLike,
        disp_v: ArrayLike,
        disp_w: ArrayLike,
        dominant_freq_hz: tuple[float, float] | None = None,
    ):
        t = np.asarray(t_s, dtype=np.float64)
        dv = np.asarray(disp_v, dtype=np.float64)
        dw = np.asarray(disp_w, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise ConfigError("t_s", t.shape, "must be 1-D with at least 2 samples")
        if dv.shape != t.shape or dw.shape != t.shape:
            raise ConfigError("disp_v/disp_w", (dv.shape, dw.shape), f"must both have shape {t.shape} like t_s")
        y = np.vstack([dv, dw])
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
            raise ConfigError("t_s/disp", "non-finite", "samples must be finite")
        dt = np.diff(t)
        if np.any(dt <= 0.0):
            i = int(np.argmax(dt <= 0.0))
            raise ConfigError(f"t_s[{i + 1}]", float(t[i + 1]), "must be > the previous stamp")
        self._t = t
        self._tl = (float(t[0]), float(t[-1]))
        self._y_end = (y[:, 0].copy(), y[:, -1].copy())
        self._coef = np.stack([_natural_spline(t, y[d]) for d in range(2)])  # (2, n-1, 4)
        if dominant_freq_hz is None:
            self._fdom = (self._peak_freq(0), self._peak_freq(1))
        else:
            self._fdom = (
                _positive("dominant_freq_hz[0]", dominant_freq_hz[0]),
                _positive("dominant_freq_hz[1]", dominant_freq_hz[1]),
            )

    def _peak_freq(self, d: int) -> float:
        t = self._t
        if t.size < 8:
            return math.nan
        dt = float(np.median(np.diff(t)))
        tu = np.arange(t[0], t[-1], dt)
        yu = self._eval_array(tu, d)
        yu = yu - np.polyval(np.polyfit(tu - tu[0], yu, 1), tu - tu[0])
        spec = np.abs(np.fft.rfft(yu * np.hanning(yu.size))) ** 2
        spec[0] = 0.0
        k = int(np.argmax(spec))
        return k / (yu.size * dt) if k > 0 else math.nan

    def _eval_array(self, tu: FloatArray, d: int) -> FloatArray:
        i = np.clip(np.searchsorted(self._t, tu, side="right") - 1, 0, self._t.size - 2)
        x = tu - self._t[i]
        c = self._coef[d, i]
        return np.asarray(c[:, 0] + x * (c[:, 1] + x * (c[:, 2] + x * c[:, 3])))

    @property
    def dominant_freq_hz(self) -> tuple[float, float]:
        return self._fdom

    @property
    def t_range_s(self) -> tuple[float, float]:
        return self._tl

    def sample(self, t_s: float, out: FloatArray | None = None) -> FloatArray:
        """[[S, Ṡ, S̈]_v, [S, Ṡ, S̈]_w] at t_s (m, m/s, m/s²), shape (2, 3)."""
        res = np.empty((2, 3)) if out is None else out
        t0, t1 = self._tl
        if t_s <= t0 or t_s >= t1:
            yv = self._y_end[0] if t_s <= t0 else self._y_end[1]
            res[0, 0], res[1, 0] = yv[0], yv[1]
            res[:, 1:] = 0.0
            return res
        i = int(np.searchsorted(self._t, t_s, side="right")) - 1
        x = t_s - float(self._t[i])
        for d in range(2):
            a, b, c, e = self._coef[d, i]
            res[d, 0] = a + x * (b + x * (c + x * e))
            res[d, 1] = b + x * (2.0 * c + 3.0 * e * x)
            res[d, 2] = 2.0 * c + 6.0 * e * x
        return res


def _natural_spline(t: FloatArray, y: FloatArray) -> FloatArray:
    """Natural cubic spline coefficients (a, b, c, d) per interval, shape (n − 1, 4):
    y = a + b x + c x² + d x³ with x = t − t_i (Thomas algorithm for the moments)."""
    n = t.size
    h = np.diff(t)
    m = np.zeros(n)
    if n > 2:
        rhs = 6.0 * np.diff(np.diff(y) / h)  # length n-2
        diag = 2.0 * (h[:-1] + h[1:])
        lower = h[1:-1].tolist()
        upper = h[1:-1].tolist()
        dg = diag.tolist()
        r = rhs.tolist()
        nn = n - 2
        for i in range(1, nn):  # forward sweep
            w = lower[i - 1] / dg[i - 1]
            dg[i] -= w * upper[i - 1]
            r[i] -= w * r[i - 1]
        sol = [0.0] * nn
        sol[-1] = r[-1] / dg[-1]
        for i in range(nn - 2, -1, -1):
            sol[i] = (r[i] - upper[i] * sol[i + 1]) / dg[i]
        m[1:-1] = sol
    coef = np.empty((n - 1, 4))
    coef[:, 0] = y[:-1]
    coef[:, 1] = np.diff(y) / h - h * (2.0 * m[:-1] + m[1:]) / 6.0
    coef[:, 2] = 0.5 * m[:-1]
    coef[:, 3] = (m[1:] - m[:-1]) / (6.0 * h)
    return coef


# ---------------------------------------------------------------------------
# building displacement at a height
# ---------------------------------------------------------------------------


def building_displacement(z_m: float, height_m: float, shape: ModeShape, s_vw: FloatArray) -> FloatArray:
    """ξ and its partial time derivatives at a fixed height z_m (m): ψ(z/H)·S, shape (2, 3)
    as ``s_vw`` = [[S, Ṡ, S̈]_v, [S, Ṡ, S̈]_w] (m, m/s, m/s²); H = height_m (m)."""
    return np.asarray(shape.value(z_m / height_m) * s_vw, dtype=np.float64)


def xi_at_moving_point(
    z: float | FloatArray,
    zdot: float | FloatArray,
    zddot: float | FloatArray,
    height_m: float,
    shape: ModeShape,
    s3: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """ξ(z(t), t) and its total time derivatives for points moving at z (m), ż (m/s),
    z̈ (m/s²); s3 = [[S, Ṡ, S̈]_v, [S, Ṡ, S̈]_w]. Returns (ξ, ξ̇, ξ̈), each of shape
    (2,) + shape(z) (v, w first) in m, m/s, m/s²:

        ξ  = ψ S
        ξ̇  = ψ Ṡ + ψ' (ż/H) S
        ξ̈  = ψ S̈ + 2 ψ' (ż/H) Ṡ + (ψ'' ż²/H² + ψ' z̈/H) S
    """
    s = np.asarray(z, dtype=np.float64) / height_m
    p0, p1, p2 = shape.value(s), shape.d1(s), shape.d2(s)
    u = np.asarray(zdot, dtype=np.float64) / height_m
    zddot = np.asarray(zddot, dtype=np.float64)
    cols = np.asarray(s3, dtype=np.float64).reshape((2, 3) + (1,) * s.ndim)
    sv, sd, sdd = cols[:, 0], cols[:, 1], cols[:, 2]
    xi = p0 * sv
    xid = p0 * sd + (p1 * u) * sv
    xidd = p0 * sdd + (2.0 * p1 * u) * sd + (p2 * u * u + p1 * zddot / height_m) * sv
    return xi, xid, xidd


def sample_many(source: SwaySource, t_s: Sequence[float] | FloatArray) -> FloatArray:
    """Convenience: stack ``source.sample`` over times, shape (n, 2, 3) (not a hot path)."""
    t = np.asarray(t_s, dtype=np.float64)
    out = np.empty((t.size, 2, 3))
    for i, ti in enumerate(t):
        source.sample(float(ti), out[i])
    return out
