"""Live building sway from a top-floor accelerometer (docs/model.md, live sway source).

Four pieces, each fed explicitly stamped samples (``t_ns`` integer nanoseconds; time
is always injected, never read from a clock):

* :class:`SampleValidator` rejects invalid stamp fields, stamps ahead of the clock,
  NaN/inf, absurd magnitudes, stamps going backwards or repeated, and gaps; it counts
  rejections per reason and reports staleness.
* :class:`Resampler` puts samples arriving at any rate (1 Hz to 10 kHz) on the
  integrator's fixed grid (box average of the dense stream, band-limited interpolation
  of a sparse one), so the displacement does not depend on the sensor's rate.
* :class:`AccelToDisplacement` turns horizontal acceleration (m/s²) into displacement (m)
  by drift-free double integration: a stable IIR filter (see its docstring).
* :class:`SwayEstimator` estimates the dominant sway frequency (Hz) and amplitude (m)
  per direction over a sliding window.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.timeunits import NS_PER_S
from liftsim_ros.validate import positive as _positive

FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------------------
# sample validation
# ---------------------------------------------------------------------------

OK = "ok"
REJECT_STAMP_TYPE = "stamp_type"
REJECT_BACKWARDS = "backwards"
REJECT_DUPLICATE = "duplicate"
REJECT_NAN = "nan"
REJECT_INF = "inf"
REJECT_MAGNITUDE = "magnitude"
REJECT_GAP = "gap"
REJECT_FUTURE = "future"
REJECT_SEC = "sec_range"
REJECT_NANOSEC = "nanosec_range"
REASON_CODES = (
    OK, REJECT_STAMP_TYPE, REJECT_BACKWARDS, REJECT_DUPLICATE, REJECT_NAN, REJECT_INF,
    REJECT_MAGNITUDE, REJECT_GAP, REJECT_FUTURE, REJECT_SEC, REJECT_NANOSEC,
)


@dataclass(frozen=True)
class SampleVerdict:
    """Outcome of :meth:`SampleValidator.check`.

    accepted: use the sample; code: "ok" or one of the reject codes; reason: empty or a
    message naming the field and the value; resync: a gap was found, the stream restarts
    at this stamp and downstream filters (AccelToDisplacement) must be reset.
    """

    accepted: bool
    code: str
    reason: str = ""
    resync: bool = False


_ACCEPTED = SampleVerdict(True, OK)


class SampleValidator:
    """Checks accelerometer samples (t_ns, a_x, a_y) where they enter.

    Rules, in order: (:meth:`check_fields`, on the message's stamp) sec within int32 and
    >= 0, nanosec in [0, 1e9) ("sec_range", "nanosec_range"); t_ns an int; with now_ns,
    t_ns at most max_future_s ahead of the receiver's clock ("future": such a stamp is
    never adopted as the reference, so it cannot make later valid samples look
    backwards); t_ns strictly after the reference stamp (else "backwards" or "duplicate");
    a_x, a_y finite ("nan", "inf"); |a| = hypot(a_x, a_y) ≤
    max_abs_m_s2 ("magnitude"); t_ns − reference ≤ max_gap_s ("gap"). The reference is the
    last accepted stamp; a rejected sample does not move it, except a gap, which is
    rejected with resync=True and becomes the new reference (the stream restarts there,
    so the next regular sample is accepted). ``is_stale(now_ns)`` is True when no sample
    was accepted in the last stale_after_s seconds (or none ever).
    """

    def __init__(
        self, max_abs_m_s2: float = 5.0, max_gap_s: float = 0.5, stale_after_s: float = 2.0,
        max_future_s: float = 0.25,
    ):
        self.max_abs_m_s2 = _positive("max_abs_m_s2", max_abs_m_s2)
        self.max_future_ns = round(_positive("max_future_s", max_future_s) * NS_PER_S)
        self.max_gap_ns = round(_positive("max_gap_s", max_gap_s) * NS_PER_S)
        self.stale_after_ns = round(_positive("stale_after_s", stale_after_s) * NS_PER_S)
        self._ref_ns: int | None = None
        self._last_ok_ns: int | None = None
        self.counts: dict[str, int] = dict.fromkeys(REASON_CODES, 0)

    def _reject(self, code: str, reason: str, resync: bool = False) -> SampleVerdict:
        self.counts[code] += 1
        return SampleVerdict(False, code, reason, resync)

    def check_fields(self, sec: int, nanosec: int, field: str = "header.stamp") -> SampleVerdict | None:
        """The stamp's fields as received (before they are combined into ns): a rejected
        verdict (counted), or None when they are valid."""
        from liftsim_ros.monitors import input_checks as ic

        v = ic.check_time_fields(sec, nanosec, field)
        if v.accepted:
            return None
        return self._reject(REJECT_SEC if v.code == ic.SEC_RANGE else REJECT_NANOSEC, v.message)

    def check(self, t_ns: int, a_x: float, a_y: float, now_ns: int | None = None) -> SampleVerdict:
        """Validate one sample: t_ns (int ns), a_x, a_y (m/s²); now_ns: the receiver's clock (int ns)."""
        if isinstance(t_ns, bool) or not isinstance(t_ns, (int, np.integer)):
            return self._reject(REJECT_STAMP_TYPE, f"t_ns = {t_ns!r}: must be integer nanoseconds")
        t_ns = int(t_ns)
        if now_ns is not None and t_ns - now_ns > self.max_future_ns:
            return self._reject(
                REJECT_FUTURE,
                f"t_ns = {t_ns}: {(t_ns - now_ns) / NS_PER_S:.6g} s ahead of the clock "
                f"(max_future_s = {self.max_future_ns / NS_PER_S:g}); dropped, not used as the reference",
            )
        ref = self._ref_ns
        if ref is not None and t_ns < ref:
            return self._reject(
                REJECT_BACKWARDS, f"t_ns = {t_ns}: goes backwards from previous stamp {ref}"
            )
        if ref is not None and t_ns == ref:
            return self._reject(REJECT_DUPLICATE, f"t_ns = {t_ns}: duplicates previous stamp")
        for name, val in (("a_x", a_x), ("a_y", a_y)):
            if math.isnan(val):
                return self._reject(REJECT_NAN, f"{name} = nan: must be finite")
            if math.isinf(val):
                return self._reject(REJECT_INF, f"{name} = {val}: must be finite")
        mag = math.hypot(a_x, a_y)
        if mag > self.max_abs_m_s2:
            return self._reject(
                REJECT_MAGNITUDE,
                f"|a| = {mag:.6g} m/s² (a_x = {a_x:.6g}, a_y = {a_y:.6g}): "
                f"exceeds max_abs_m_s2 = {self.max_abs_m_s2:g}",
            )
        if ref is not None and t_ns - ref > self.max_gap_ns:
            self._ref_ns = t_ns
            return self._reject(
                REJECT_GAP,
                f"t_ns = {t_ns}: gap of {(t_ns - ref) / NS_PER_S:.6g} s after stamp {ref} "
                f"exceeds max_gap_s = {self.max_gap_ns / NS_PER_S:g} (stream restarts)",
                resync=True,
            )
        self._ref_ns = t_ns
        self._last_ok_ns = t_ns
        self.counts[OK] += 1
        return _ACCEPTED

    @property
    def last_accepted_ns(self) -> int | None:
        return self._last_ok_ns

    def is_stale(self, now_ns: int) -> bool:
        """True if no sample was accepted within stale_after_s before now_ns (ns)."""
        last = self._last_ok_ns
        return last is None or now_ns - last > self.stale_after_ns

    @property
    def rejected(self) -> int:
        """Total number of rejected samples."""
        return sum(v for k, v in self.counts.items() if k != OK)


# ---------------------------------------------------------------------------
# drift-free double integration
# ---------------------------------------------------------------------------


def _bilinear_section(num: tuple[float, float, float], den: tuple[float, float, float],
                      k: float) -> tuple[float, float, float, float, float]:
    """Bilinear transform s = k(1 − z⁻¹)/(1 + z⁻¹) of (n2 s² + n1 s + n0)/(d2 s² + d1 s + d0);
    returns (b0, b1, b2, a1, a2) normalised to a0 = 1."""
    n2, n1, n0 = num
    d2, d1, d0 = den
    kk = k * k
    b = (n2 * kk + n1 * k + n0, 2.0 * (n0 - n2 * kk), n2 * kk - n1 * k + n0)
    a = (d2 * kk + d1 * k + d0, 2.0 * (d0 - d2 * kk), d2 * kk - d1 * k + d0)
    return (b[0] / a[0], b[1] / a[0], b[2] / a[0], a[1] / a[0], a[2] / a[0])


class Resampler:
    """Two-axis samples at any rate onto a fixed grid of period 1/fs_hz (grid times k/fs_hz, int ns).

    The double integrator (:class:`AccelToDisplacement`) is a discrete filter designed for
    one sample rate; fed at another it integrates the wrong time step (a 7 kHz stream read
    as 50 Hz is 140× too fast). This puts every stream on the integrator's grid first:

    * dense input (median interval of the last 8 samples ≤ linear_max_interval_s, 50 ms,
      i.e. ≥ 20 Hz): the value at grid time g is the mean over [g − 1/fs, g] of the
      piecewise-linear signal through the samples (a box anti-alias filter; for a 0.3 Hz
      sway at 20 Hz the linear interpolation loses < 0.1 %, the box 0.006 %);
    * sparse input (< 20 Hz): the normalised Lanczos kernel of order ``lanczos_a`` (6) on
      the samples, evaluated at the centre g − 1/(2 fs) of the same box (amplitude error
      < 0.4 % up to 0.3 cycles per input sample, i.e. a 0.3 Hz sway sampled at 1 Hz).

    A grid value is emitted once the samples it needs have arrived: the dense path waits
    for the first sample at or after g, the sparse one for ``lanczos_a`` samples after g
    (6 s at 1 Hz, the price of interpolating a sway sampled barely above its Nyquist rate).
    Stamps must increase (the validator sees to that); :meth:`reset` after a gap.
    """

    def __init__(self, fs_hz: float, linear_max_interval_s: float = 0.05, lanczos_a: int = 6):
        self.fs_hz = _positive("fs_hz", fs_hz)
        self.period_ns = round(NS_PER_S / self.fs_hz)
        self.linear_max_interval_ns = round(_positive("linear_max_interval_s", linear_max_interval_s) * NS_PER_S)
        if not isinstance(lanczos_a, int) or isinstance(lanczos_a, bool) or not 2 <= lanczos_a <= 16:
            raise ConfigError("lanczos_a", lanczos_a, "must be an integer in [2, 16]")
        self.a = lanczos_a
        self.reset()

    def reset(self) -> None:
        self._t: list[int] = []
        self._x: list[float] = []
        self._y: list[float] = []
        self._cx: list[float] = []  # running integrals of the piecewise-linear signal (unit·ns)
        self._cy: list[float] = []
        self._next_g: int | None = None

    def _interval_ns(self) -> float:
        t = self._t
        n = min(len(t) - 1, 8)
        return (t[-1] - t[-1 - n]) / n if n > 0 else float(self.period_ns)

    def push(self, t_ns: int, a_x: float, a_y: float) -> list[tuple[int, float, float]]:
        """Add a sample (t_ns int ns, increasing); returns the grid samples (g_ns, x, y) now complete."""
        t_ns = int(t_ns)
        t = self._t
        if t and t_ns <= t[-1]:
            raise ConfigError("t_ns", t_ns, f"must be > the previous stamp {t[-1]}")
        if t:
            dt = t_ns - t[-1]
            self._cx.append(self._cx[-1] + 0.5 * (a_x + self._x[-1]) * dt)
            self._cy.append(self._cy[-1] + 0.5 * (a_y + self._y[-1]) * dt)
        else:
            self._cx.append(0.0)
            self._cy.append(0.0)
        t.append(t_ns)
        self._x.append(float(a_x))
        self._y.append(float(a_y))
        if self._next_g is None:  # the first grid time whose box starts at or after the first sample
            self._next_g = -(-t_ns // self.period_ns) * self.period_ns + self.period_ns
        out: list[tuple[int, float, float]] = []
        dense = self._interval_ns() <= self.linear_max_interval_ns
        while True:
            g = self._next_g
            val = self._box(g) if dense else self._lanczos(g - self.period_ns // 2)
            if val is None:
                break
            out.append((g, val[0], val[1]))
            self._next_g = g + self.period_ns
        self._trim()
        return out

    def _trim(self) -> None:
        assert self._next_g is not None
        i = bisect.bisect_right(self._t, self._next_g - self.period_ns) - 1
        i = min(i, len(self._t) - (2 * self.a + 1))
        if i > 64:  # drop in blocks (list deletes are O(n))
            for arr in (self._t, self._x, self._y, self._cx, self._cy):
                del arr[:i]

    def _integral(self, tq: int) -> tuple[float, float]:
        """Running integrals at tq (within the samples' span)."""
        t, x, y = self._t, self._x, self._y
        j = bisect.bisect_right(t, tq) - 1
        if j >= len(t) - 1:
            return self._cx[-1], self._cy[-1]
        tau = tq - t[j]
        f = tau / (t[j + 1] - t[j])
        ix = self._cx[j] + tau * (x[j] + 0.5 * f * (x[j + 1] - x[j]))
        iy = self._cy[j] + tau * (y[j] + 0.5 * f * (y[j + 1] - y[j]))
        return ix, iy

    def _box(self, g: int) -> tuple[float, float] | None:
        """Mean of the piecewise-linear signal over [g − T, g]; None until a sample at or after g."""
        t = self._t
        lo = g - self.period_ns
        if t[-1] < g or len(t) < 2 or lo < t[0]:
            return None if t[-1] < g or len(t) < 2 else (self._x[-1], self._y[-1])
        hx, hy = self._integral(g)
        lx, ly = self._integral(lo)
        return (hx - lx) / self.period_ns, (hy - ly) / self.period_ns

    def _lanczos(self, tc: int) -> tuple[float, float] | None:
        """Lanczos-a interpolation at time tc; None until a samples after tc have arrived."""
        t = self._t
        i = bisect.bisect_right(t, tc) - 1  # t[i] <= tc < t[i+1]
        a = self.a
        if i < 0 or i + a >= len(t):
            return None if i + a >= len(t) else (self._x[0], self._y[0])
        lo, hi = max(i - a + 1, 0), i + a
        idx = np.arange(lo, hi + 1)
        u = i + (tc - t[i]) / (t[i + 1] - t[i])  # position in sample units, from the local spacing
        d = u - idx
        w = np.sinc(d) * np.sinc(d / a)
        w /= np.sum(w)
        return float(w @ np.asarray(self._x[lo : hi + 1])), float(w @ np.asarray(self._y[lo : hi + 1]))


class AccelToDisplacement:
    """Acceleration (m/s²) → displacement (m) for two horizontal axes, drift-free.

    Design: conceptually a Butterworth high-pass of order ``order`` at highpass_hz on the
    acceleration (removes the bias), a double integration, and the same high-pass on
    the displacement (removes the integration drift). Fused analytically,

        H(s) = HP(s)² / s² = s^(2n−2) / B(s)²,      B the Butterworth polynomial,

    the 1/s² poles cancel exactly, so H is a *stable* IIR (all poles those of B, inside
    the unit circle after the bilinear transform, pre-warped at the cut-off) with no
    marginal integrator that could drift. For n ≥ 2 the numerator has s^(≥2): a constant
    or linearly drifting accelerometer bias gives zero displacement in steady state.
    It is run as a cascade of second-order sections (transposed direct form II), high-pass
    sections first; states are initialised to the steady state of the first sample, so a
    constant bias produces no start-up transient.

    The cut-off must sit well below the building frequency (0.1–0.3 Hz): at f/f_c = 6
    the gain is 0.9994, but being causal the filter leads in phase (≈ 27° for n = 2 at
    0.3 Hz with f_c = 0.05 Hz; ≈ Σ 2ζ_i·f_c/f rad); :meth:`response` gives the exact complex gain relative to the
    true displacement, so the phase lead can be accounted for. Samples are assumed at
    the nominal rate fs_hz; a stamp jump larger than reset_gap_s restarts the filter.
    ``settled`` is True once settle_s = 12/(ζ_min·2π·f_c) have passed since the (re)start.
    """

    def __init__(
        self, fs_hz: float, highpass_hz: float = 0.05, order: int = 2, reset_gap_s: float = 0.5
    ):
        self.fs_hz = _positive("fs_hz", fs_hz)
        self.highpass_hz = _positive("highpass_hz", highpass_hz)
        if not isinstance(order, int) or isinstance(order, bool) or not 2 <= order <= 6:
            raise ConfigError("order", order, "must be an integer in [2, 6]")
        if self.highpass_hz >= 0.25 * self.fs_hz:
            raise ConfigError("highpass_hz", highpass_hz, f"must be < fs_hz/4 = {fs_hz / 4:g}")
        self.order = order
        self.reset_gap_ns = round(_positive("reset_gap_s", reset_gap_s) * NS_PER_S)
        wc = 2.0 * math.pi * self.highpass_hz
        t = 1.0 / self.fs_hz
        k = wc / math.tan(0.5 * wc * t)  # pre-warped bilinear constant
        quads = [math.sin(math.pi * (2 * i + 1) / (2 * order)) for i in range(order // 2)]
        zeta_min = min(quads) if quads else 1.0
        # B(s)² = every Butterworth factor twice. Numerators: s² on each quadratic
        # high-pass section, s on each first-order one, 1 on one quadratic section
        # (the fused double integrator), which runs last: total degree 2n − 2.
        hp: list[tuple[float, float, float, float, float]] = []
        for z in quads:
            q = (1.0, 2.0 * z * wc, wc * wc)
            hp += [_bilinear_section((1.0, 0.0, 0.0), q, k)] * 2
        if order % 2 == 1:
            hp += [_bilinear_section((0.0, 1.0, 0.0), (0.0, 1.0, wc), k)] * 2
        hp.pop(0)  # one high-pass s²/Q_0 becomes the integrator 1/Q_0
        q0 = (1.0, 2.0 * quads[0] * wc, wc * wc)
        sections = [*hp, _bilinear_section((0.0, 0.0, 1.0), q0, k)]
        self._sos = sections
        self._zeta_min = zeta_min
        self.settle_s = 12.0 / (zeta_min * wc)
        self._z: list[list[float]] = []
        self._last_ns: int | None = None
        self._n_since_reset = 0
        self.reset()

    def reset(self) -> None:
        """Forget the filter state; the next sample restarts it."""
        self._z = [[0.0, 0.0, 0.0, 0.0] for _ in self._sos]  # (z1x, z2x, z1y, z2y)
        self._last_ns = None
        self._n_since_reset = 0

    @property
    def settled(self) -> bool:
        """True once the start-up transient has decayed (settle_s since the last reset)."""
        return self._n_since_reset / self.fs_hz >= self.settle_s

    def _init_steady(self, ax: float, ay: float) -> None:
        for sec, z in zip(self._sos, self._z, strict=True):
            b0, b1, b2, a1, a2 = sec
            g = (b0 + b1 + b2) / (1.0 + a1 + a2)
            for c, x in ((0, ax), (2, ay)):
                y = g * x
                z[c + 1] = b2 * x - a2 * y
                z[c] = b1 * x - a1 * y + z[c + 1]
            ax, ay = g * ax, g * ay

    def update(self, t_ns: int, a_x: float, a_y: float) -> tuple[float, float]:
        """Feed one sample (t_ns int ns, a_x, a_y m/s²); returns displacement (d_x, d_y) m."""
        if self._last_ns is not None and t_ns - self._last_ns > self.reset_gap_ns:
            self.reset()
        if self._last_ns is None:
            self._init_steady(a_x, a_y)
        self._last_ns = t_ns
        self._n_since_reset += 1
        x, y = a_x, a_y
        for (b0, b1, b2, a1, a2), z in zip(self._sos, self._z, strict=True):
            ox = b0 * x + z[0]
            z[0] = b1 * x - a1 * ox + z[1]
            z[1] = b2 * x - a2 * ox
            oy = b0 * y + z[2]
            z[2] = b1 * y - a1 * oy + z[3]
            z[3] = b2 * y - a2 * oy
            x, y = ox, oy
        return x, y

    def process(self, t_ns: NDArray[np.int64], acc: FloatArray) -> FloatArray:
        """Batch :meth:`update`: t_ns shape (n,), acc shape (n, 2) m/s² → (n, 2) m."""
        out = np.empty((len(t_ns), 2))
        for i in range(len(t_ns)):
            out[i] = self.update(int(t_ns[i]), float(acc[i, 0]), float(acc[i, 1]))
        return out

    def response(self, freq_hz: float) -> complex:
        """Complex gain of the discrete filter relative to the true displacement at
        freq_hz: output ≈ response · displacement (|·| gain, angle the phase lead, rad)."""
        w = 2.0 * math.pi * freq_hz
        zi = complex(math.cos(w / self.fs_hz), -math.sin(w / self.fs_hz))  # z⁻¹
        h = complex(1.0, 0.0)
        for b0, b1, b2, a1, a2 in self._sos:
            h *= (b0 + b1 * zi + b2 * zi * zi) / (1.0 + a1 * zi + a2 * zi * zi)
        return h * (-(w * w))  # displacement d ↔ acceleration −ω² d


# ---------------------------------------------------------------------------
# dominant frequency and amplitude
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class DirectionEstimate:
    """Sway estimate for one direction: freq_hz dominant frequency (Hz); amplitude_m of
    the best-fit sinusoid at that frequency (m); rms_m (m); valid and, if not, why."""

    freq_hz: float
    amplitude_m: float
    rms_m: float
    valid: bool
    reason: str = ""


@dataclass(frozen=True)
class SwayEstimate:
    """Estimates for both directions at stamp t_ns (ns); x/y as fed to the estimator."""

    t_ns: int
    x: DirectionEstimate
    y: DirectionEstimate

    @property
    def valid(self) -> bool:
        return self.x.valid and self.y.valid


_NAN_DIR = DirectionEstimate(math.nan, math.nan, math.nan, False, "no data")


class SwayEstimator:
    """Dominant sway frequency and amplitude per direction over the last window_s seconds.

    Feed displacement samples with :meth:`update`; call :meth:`estimate` when an estimate
    is wanted (O(N log N), e.g. once a second). Method: mean removed, Hann window,
    zero-padded FFT (pad_factor), peak in [min_freq_hz, max_freq_hz], parabolic
    interpolation of the log power around the peak bin (bias ≪ 0.1 % of a bin for a
    tone), then a least-squares sinusoid fit at that frequency for the amplitude.
    Irregular stamps are linearly resampled to the median interval first.

    An estimate is valid when the buffer spans ≥ min_fill·window_s, the amplitude is
    ≥ min_amplitude_m, the peak is not on the band edge, and the peak power is at least
    peak_ratio times the mean power in the band (a clear dominant frequency).
    """

    def __init__(
        self,
        window_s: float = 60.0,
        min_freq_hz: float = 0.05,
        max_freq_hz: float = 2.0,
        min_amplitude_m: float = 0.005,
        min_fill: float = 0.9,
        pad_factor: int = 8,
        peak_ratio: float = 5.0,
    ):
        self.window_ns = round(_positive("window_s", window_s) * NS_PER_S)
        self.min_freq_hz = _positive("min_freq_hz", min_freq_hz)
        self.max_freq_hz = _positive("max_freq_hz", max_freq_hz)
        if self.max_freq_hz <= self.min_freq_hz:
            raise ConfigError("max_freq_hz", max_freq_hz, f"must be > min_freq_hz = {min_freq_hz}")
        self.min_amplitude_m = _positive("min_amplitude_m", min_amplitude_m)
        if not 0.0 < min_fill <= 1.0:
            raise ConfigError("min_fill", min_fill, "must be in (0, 1]")
        self.min_fill = float(min_fill)
        if not isinstance(pad_factor, int) or pad_factor < 1:
            raise ConfigError("pad_factor", pad_factor, "must be an integer >= 1")
        self.pad_factor = pad_factor
        self.peak_ratio = _positive("peak_ratio", peak_ratio)
        self._t: deque[int] = deque()
        self._x: deque[float] = deque()
        self._y: deque[float] = deque()

    def reset(self) -> None:
        self._t.clear()
        self._x.clear()
        self._y.clear()

    def update(self, t_ns: int, d_x: float, d_y: float) -> None:
        """Append a displacement sample (t_ns int ns, increasing; d_x, d_y m)."""
        if self._t and t_ns <= self._t[-1]:
            raise ConfigError("t_ns", t_ns, f"must be > the previous stamp {self._t[-1]}")
        self._t.append(int(t_ns))
        self._x.append(float(d_x))
        self._y.append(float(d_y))
        limit = t_ns - self.window_ns
        while self._t and self._t[0] < limit:
            self._t.popleft()
            self._x.popleft()
            self._y.popleft()

    def estimate(self) -> SwayEstimate:
        """Current estimate (see the class docstring for the validity rules)."""
        n = len(self._t)
        if n < 16:
            return SwayEstimate(self._t[-1] if n else 0, _NAN_DIR, _NAN_DIR)
        t_ns = np.fromiter(self._t, dtype=np.int64, count=n)
        t = (t_ns - t_ns[0]).astype(np.float64) / NS_PER_S
        span = float(t[-1])
        dt = float(np.median(np.diff(t)))
        if np.max(np.abs(np.diff(t) - dt)) > 0.25 * dt:
            tu = np.arange(0.0, span + 0.5 * dt, dt)
            xs = np.interp(tu, t, np.fromiter(self._x, dtype=np.float64, count=n))
            ys = np.interp(tu, t, np.fromiter(self._y, dtype=np.float64, count=n))
        else:
            tu = t
            xs = np.fromiter(self._x, dtype=np.float64, count=n)
            ys = np.fromiter(self._y, dtype=np.float64, count=n)
        filled = span >= self.min_fill * self.window_ns / NS_PER_S
        return SwayEstimate(
            int(t_ns[-1]),
            self._one(tu, xs, dt, filled),
            self._one(tu, ys, dt, filled),
        )

    def _one(self, t: FloatArray, d: FloatArray, dt: float, filled: bool) -> DirectionEstimate:
        d = d - np.mean(d)
        rms = float(np.sqrt(np.mean(d * d)))
        nfft = 1 << math.ceil(math.log2(len(d) * self.pad_factor))
        power = np.abs(np.fft.rfft(d * np.hanning(len(d)), n=nfft)) ** 2
        df = 1.0 / (nfft * dt)
        k_lo = max(math.ceil(self.min_freq_hz / df), 1)
        k_hi = min(int(self.max_freq_hz / df), len(power) - 2)
        if k_hi - k_lo < 2:
            return DirectionEstimate(math.nan, math.nan, rms, False, "frequency band too narrow")
        band = power[k_lo : k_hi + 1]
        k = k_lo + int(np.argmax(band))
        reasons = []
        if not filled:
            reasons.append("window not filled")
        if k in (k_lo, k_hi):
            reasons.append("peak at band edge")
        l0, l1, l2 = (math.log(max(float(p), 1e-300)) for p in power[k - 1 : k + 2])
        den = l0 - 2.0 * l1 + l2
        delta = 0.5 * (l0 - l2) / den if den < 0.0 else 0.0
        freq = (k + max(-0.5, min(0.5, delta))) * df
        w = 2.0 * math.pi * freq
        basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
        coef = np.linalg.lstsq(basis, d, rcond=None)[0]
        amp = float(math.hypot(coef[0], coef[1]))
        if amp < self.min_amplitude_m:
            reasons.append(f"amplitude {amp:.3g} m below {self.min_amplitude_m:g} m")
        mean_band = float(np.mean(band))
        if mean_band > 0.0 and float(power[k]) < self.peak_ratio * mean_band:
            reasons.append("no clear dominant peak")
        return DirectionEstimate(freq, amp, rms, not reasons, "; ".join(reasons))
