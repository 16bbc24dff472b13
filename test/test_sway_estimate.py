"""Live sway from a top-floor accelerometer: validation, double integration, estimation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.sway_estimate import (
    AccelToDisplacement,
    SampleValidator,
    SwayEstimator,
)

FS_HZ = 50.0
NS = 1_000_000_000


def _record(duration_s: float, bias=(0.04, -0.03), noise=0.01, seed=0):
    """Accelerometer record of the thesis sway: 0.9 m at 0.30 Hz (x), 0.35 m at 0.25 Hz (y)."""
    n = int(duration_s * FS_HZ)
    t = np.arange(n) / FS_HZ
    t_ns = np.round(t * NS).astype(np.int64)
    wx, wy = 2 * math.pi * 0.30, 2 * math.pi * 0.25
    rng = np.random.default_rng(seed)
    acc = np.column_stack([
        -0.9 * wx * wx * np.sin(wx * t) + bias[0] + noise * rng.standard_normal(n),
        -0.35 * wy * wy * np.sin(wy * t) + bias[1] + noise * rng.standard_normal(n),
    ])
    return t, t_ns, acc


@pytest.fixture(scope="module")
def integrated():
    t, t_ns, acc = _record(240.0)
    f = AccelToDisplacement(FS_HZ, highpass_hz=0.05, order=2)
    return t, t_ns, f, f.process(t_ns, acc)


# ---------------------------------------------------------------------------
# double integration
# ---------------------------------------------------------------------------


def test_recovers_sinusoid_amplitude_within_3_percent(integrated) -> None:
    t, _, f, d = integrated
    assert f.settle_s < 90.0
    late = t > 90.0
    for col, amp in ((0, 0.9), (1, 0.35)):
        peak = np.max(np.abs(d[late, col]))
        rms = np.sqrt(np.mean(d[late, col] ** 2))
        assert peak == pytest.approx(amp, rel=0.03)
        assert rms * math.sqrt(2) == pytest.approx(amp, rel=0.03)
        # no drift: the bias leaves no offset or trend
        assert abs(np.mean(d[late, col])) < 0.01 * amp


def test_recovers_waveform_up_to_the_known_phase_lead(integrated) -> None:
    t, _, f, d = integrated
    late = t > 90.0
    for col, amp, fr in ((0, 0.9, 0.30), (1, 0.35, 0.25)):
        g = f.response(fr)
        assert abs(g) == pytest.approx(1.0, abs=3e-3)  # gain well inside the pass band
        w = 2 * math.pi * fr
        expected = amp * abs(g) * np.sin(w * t[late] + np.angle(g))
        assert np.max(np.abs(d[late, col] - expected)) < 0.03 * amp


def test_response_matches_continuous_design() -> None:
    f = AccelToDisplacement(FS_HZ, highpass_hz=0.05, order=2)
    for fr in (0.02, 0.05, 0.3, 1.0):
        r = fr / 0.05
        hp = -(r * r) / complex(1 - r * r, math.sqrt(2) * r)  # Butterworth HP2 at jω
        # bilinear warping of 1/s² at f: ≈ 2·(π f/fs)²/3 (0.26 % at 1 Hz, 50 Hz)
        assert f.response(fr) == pytest.approx(hp * hp, rel=4e-3, abs=1e-6)
    assert abs(f.response(0.3)) > 0.998
    assert math.degrees(np.angle(f.response(0.3))) == pytest.approx(27.25, abs=0.2)


@pytest.mark.parametrize("order", [2, 3, 4])
def test_constant_and_ramping_bias_give_no_displacement(order: int) -> None:
    f = AccelToDisplacement(FS_HZ, order=order)
    n = int(400 * FS_HZ)
    t = np.arange(n) / FS_HZ
    acc = np.column_stack([0.2 + 0.0 * t, -0.1 + 1e-4 * t])  # offset; slow thermal drift
    d = f.process(np.round(t * NS).astype(np.int64), acc)
    assert np.max(np.abs(d[:, 0])) < 1e-9  # steady-state start: no transient at all
    assert np.max(np.abs(d[t > 300.0, 1])) < 1e-3


def test_gap_resets_and_settled_flag() -> None:
    f = AccelToDisplacement(FS_HZ)
    assert not f.settled
    step = NS // 50
    for i in range(int(f.settle_s * FS_HZ) + 1):
        f.update(i * step, 0.0, 0.0)
    assert f.settled
    f.update(10**12, 0.0, 0.0)  # long gap: restart
    assert not f.settled


def test_integrator_validates() -> None:
    with pytest.raises(ConfigError, match="order = 1: must be an integer in"):
        AccelToDisplacement(FS_HZ, order=1)
    with pytest.raises(ConfigError, match="fs_hz = 0"):
        AccelToDisplacement(0)
    with pytest.raises(ConfigError, match="highpass_hz = 20"):
        AccelToDisplacement(FS_HZ, highpass_hz=20)


# ---------------------------------------------------------------------------
# estimator
# ---------------------------------------------------------------------------


def test_estimator_finds_frequency_within_1_percent(integrated) -> None:
    t, t_ns, _, d = integrated
    est = SwayEstimator(window_s=60.0)
    assert not est.estimate().valid
    for i in range(t.size):
        est.update(int(t_ns[i]), float(d[i, 0]), float(d[i, 1]))
        if t[i] == 30.0:
            half = est.estimate()
            assert not half.x.valid and "window not filled" in half.x.reason
    e = est.estimate()
    assert e.valid
    assert e.x.freq_hz == pytest.approx(0.30, rel=0.01)
    assert e.y.freq_hz == pytest.approx(0.25, rel=0.01)
    assert e.x.amplitude_m == pytest.approx(0.9, rel=0.03)
    assert e.y.amplitude_m == pytest.approx(0.35, rel=0.03)
    assert e.x.rms_m == pytest.approx(0.9 / math.sqrt(2), rel=0.03)
    assert e.t_ns == int(t_ns[-1])


def test_estimator_irregular_stamps_and_no_sway() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.04, 4000))
    est = SwayEstimator(window_s=60.0)
    for ti in t:
        est.update(int(ti * NS), 0.5 * math.sin(2 * math.pi * 0.2 * ti), 1e-4 * rng.standard_normal())
    e = est.estimate()
    assert e.x.valid and e.x.freq_hz == pytest.approx(0.2, rel=0.01)
    assert not e.y.valid and "amplitude" in e.y.reason
    with pytest.raises(ConfigError, match="t_ns = 0"):
        est.update(0, 0.0, 0.0)


# ---------------------------------------------------------------------------
# validator
# ---------------------------------------------------------------------------


def test_validator_rejects_with_reasons_and_counts() -> None:
    v = SampleValidator(max_abs_m_s2=5.0, max_gap_s=0.5, stale_after_s=2.0)
    ms = 1_000_000
    assert v.check(0, 0.1, 0.2).accepted
    r = v.check(20 * ms, math.nan, 0.0)
    assert (r.accepted, r.code) == (False, "nan") and r.reason == "a_x = nan: must be finite"
    r = v.check(40 * ms, 0.0, -math.inf)
    assert r.code == "inf" and "a_y = -inf" in r.reason
    r = v.check(60 * ms, 4.0, 4.0)
    assert r.code == "magnitude" and "|a| = 5.65685" in r.reason and "max_abs_m_s2 = 5" in r.reason
    assert v.check(80 * ms, 0.0, 0.0).accepted
    r = v.check(70 * ms, 0.0, 0.0)
    assert r.code == "backwards" and "t_ns = 70000000" in r.reason and "80000000" in r.reason
    r = v.check(80 * ms, 0.0, 0.0)
    assert r.code == "duplicate" and "t_ns = 80000000" in r.reason
    r = v.check(1_000 * ms, 0.0, 0.0)  # 0.92 s after the last good stamp
    assert r.code == "gap" and r.resync and "gap of 0.92 s" in r.reason
    assert v.check(1_020 * ms, 0.0, 0.0).accepted  # the stream restarted at the gap
    r = v.check(1.04e9, 0.0, 0.0)  # type: ignore[arg-type]
    assert r.code == "stamp_type"
    assert v.counts == {
        "ok": 3, "stamp_type": 1, "backwards": 1, "duplicate": 1, "nan": 1, "inf": 1,
        "magnitude": 1, "gap": 1, "future": 0, "nanosec_range": 0, "sec_range": 0,
    }
    assert v.rejected == 7


def test_validator_staleness_uses_injected_time() -> None:
    v = SampleValidator(stale_after_s=2.0)
    assert v.is_stale(0)
    v.check(5 * NS, 0.0, 0.0)
    assert not v.is_stale(6 * NS)
    assert not v.is_stale(7 * NS)
    assert v.is_stale(7 * NS + 1)
    v.check(5 * NS + 10_000_000, math.nan, 0.0)  # rejected samples do not refresh
    assert v.is_stale(7 * NS + 20_000_000)
    assert v.last_accepted_ns == 5 * NS


def test_validator_validates_its_settings() -> None:
    with pytest.raises(ConfigError, match="max_gap_s = -1"):
        SampleValidator(max_gap_s=-1)


def test_pipeline_validator_integrator_estimator() -> None:
    """Bad samples are dropped, a gap restarts the filter, the estimate recovers."""
    t, t_ns, acc = _record(200.0, seed=4)
    acc[500, 0] = math.nan
    acc[900, 1] = 50.0
    keep = (t < 100.0) | (t > 101.0)  # a 1 s dropout
    val = SampleValidator()
    f = AccelToDisplacement(FS_HZ)
    est = SwayEstimator(window_s=60.0)
    for i in np.nonzero(keep)[0]:
        verdict = val.check(int(t_ns[i]), float(acc[i, 0]), float(acc[i, 1]))
        if verdict.resync:
            f.reset()
            est.reset()
        if not verdict.accepted:
            continue
        dx, dy = f.update(int(t_ns[i]), float(acc[i, 0]), float(acc[i, 1]))
        if f.settled:
            est.update(int(t_ns[i]), dx, dy)
    assert val.counts["nan"] == 1 and val.counts["magnitude"] == 1 and val.counts["gap"] == 1
    e = est.estimate()
    assert not e.valid  # restarted at 101 s: settling (54 s) + window not yet filled
    assert e.x.freq_hz == pytest.approx(0.30, rel=0.02)
