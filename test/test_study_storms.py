"""Storms: the wind history, the response law, the narrow-band sway, recordings (CSV, bag)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.study.storms import (
    ResponseLaw,
    StormSway,
    WindHistory,
    storm_from_accel_csv,
    storm_from_bag,
    storm_from_spec,
)


def test_wind_history_ramp_peak_decay_without_gusts():
    w = WindHistory(calm_m_s=5.0, peak_m_s=25.0, ramp_s=100.0, peak_s=50.0, decay_s=100.0, gust_intensity=0.0)
    assert w.speed(0.0)[0] == pytest.approx(5.0)
    assert w.speed(50.0)[0] == pytest.approx(15.0)  # the quintic ramp passes its midpoint at half time
    assert w.speed(120.0) == pytest.approx((25.0, 0.0, 0.0))
    assert w.speed(200.0)[0] == pytest.approx(15.0)
    assert w.speed(400.0)[0] == pytest.approx(5.0)
    assert w.duration_s == 250.0


def test_wind_derivatives_are_those_of_the_speed():
    w = WindHistory(ramp_s=100.0, peak_s=50.0, decay_s=100.0, gust_intensity=0.2, seed=3)
    h = 1e-3
    for t in (20.0, 80.0, 130.0, 190.0):
        _, u1, u2 = w.speed(t)
        up, um = w.speed(t + h), w.speed(t - h)
        assert u1 == pytest.approx((up[0] - um[0]) / (2 * h), rel=1e-5, abs=1e-8)
        assert u2 == pytest.approx((up[1] - um[1]) / (2 * h), rel=1e-5, abs=1e-8)


def test_response_law_reference_point_and_exponent():
    law = ResponseLaw(ref_wind_m_s=30.0, rms_ref_m=(0.1, 0.2), exponent=2.5)
    assert law.rms_m(30.0)[:, 0] == pytest.approx([0.1, 0.2])
    assert law.rms_m(60.0)[:, 0] == pytest.approx([0.1 * 2**2.5, 0.2 * 2**2.5])
    # sigma-dot = k sigma U-dot / U
    assert law.rms_m(60.0, 1.0, 0.0)[0, 1] == pytest.approx(2.5 * 0.1 * 2**2.5 / 60.0)


def _constant_storm(seed: int = 1) -> StormSway:
    wind = WindHistory(calm_m_s=30.0, peak_m_s=30.0, ramp_s=0.0, peak_s=2000.0, decay_s=0.0, gust_intensity=0.0)
    return StormSway((0.2, 0.25), 0.015, wind, ResponseLaw(30.0, (0.05, 0.08), 2.0), seed=seed, duration_s=1600.0)


def test_storm_rms_follows_the_law_and_peaks_at_the_building_frequency():
    st = _constant_storm()
    t = np.arange(0.0, 1600.0, 0.05)
    s = np.array([st.sample(float(x))[:, 0] for x in t])
    # the narrow-band record has exactly unit RMS over its period, so S has the law's RMS
    assert np.sqrt(np.mean(s**2, axis=0)) == pytest.approx([0.05, 0.08], rel=2e-3)
    for d, f_b in enumerate((0.2, 0.25)):
        spec = np.abs(np.fft.rfft(s[:, d])) ** 2
        f = np.fft.rfftfreq(t.size, 0.05)
        assert f[int(np.argmax(spec))] == pytest.approx(f_b, rel=0.03)


def test_storm_derivatives_are_consistent():
    wind = WindHistory(ramp_s=100.0, peak_s=50.0, decay_s=100.0, gust_intensity=0.2, seed=5)
    st = StormSway((0.2, 0.18), (0.01, 0.02), wind, ResponseLaw(), seed=2)
    h = 1e-4
    for t in (30.0, 77.7, 160.0, 210.0):
        s0, sp, sm = st.sample(t), st.sample(t + h), st.sample(t - h)
        np.testing.assert_allclose(s0[:, 1], (sp[:, 0] - sm[:, 0]) / (2 * h), rtol=1e-4, atol=1e-9)
        np.testing.assert_allclose(s0[:, 2], (sp[:, 1] - sm[:, 1]) / (2 * h), rtol=1e-4, atol=1e-9)


def test_storm_is_seeded():
    a, b, c = _constant_storm(1), _constant_storm(1), _constant_storm(2)
    assert np.array_equal(a.sample(123.4), b.sample(123.4))
    assert not np.allclose(a.sample(123.4), c.sample(123.4))


def test_storm_spec_errors_name_the_field():
    base = {"freq_hz": [0.2, 0.18], "damping_ratio": 0.015, "seed": 1}
    with pytest.raises(ConfigError, match=r"storm\.freq_hz"):
        storm_from_spec({"damping_ratio": 0.01, "seed": 1})
    with pytest.raises(ConfigError, match=r"storm\.response\.exponent"):
        storm_from_spec({**base, "response": {"exponent": -1.0}})
    with pytest.raises(ConfigError, match=r"storm\.wind\.gusts"):
        storm_from_spec({**base, "wind": {"gusts": 1}})
    with pytest.raises(ConfigError, match=r"storm\.kind"):
        storm_from_spec({**base, "kind": "hurricane"})


def test_storm_from_accel_csv_recovers_a_sinusoid(tmp_path):
    amp, f, fs = 0.12, 0.25, 20.0
    t = np.arange(0.0, 400.0, 1.0 / fs)
    w = 2 * math.pi * f
    path = tmp_path / "accel.csv"
    rows = ["t_s,ax_m_s2,ay_m_s2"] + [
        f"{x:.4f},{-w * w * amp * math.sin(w * x):.9f},{-w * w * 0.5 * amp * math.cos(w * x):.9f}" for x in t
    ]
    path.write_text("\n".join(rows) + "\n")
    sway = storm_from_accel_csv(path)
    late = np.arange(250.0, 399.0, 0.05)
    s = np.array([sway.sample(float(x))[:, 0] for x in late])
    assert np.ptp(s[:, 0]) / 2 == pytest.approx(amp, rel=0.01)
    assert np.ptp(s[:, 1]) / 2 == pytest.approx(0.5 * amp, rel=0.01)


def test_storm_from_accel_csv_rejects_bad_files(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("time,ax\n0,1\n")
    with pytest.raises(ConfigError, match=r"needs columns"):
        storm_from_accel_csv(p)
    with pytest.raises(ConfigError, match=r"existing CSV"):
        storm_from_accel_csv(tmp_path / "missing.csv")


def test_storm_from_bag_reads_the_sway_state(tmp_path):
    from liftsim_ros.batch.bagio import ContractBag
    from liftsim_ros.io.sway_msgs import sway_state_msg

    bag = tmp_path / "bag"
    with ContractBag(bag) as b:
        for k in range(200):
            t_ns = 1_000_000_000 + k * 20_000_000
            t = t_ns / 1e9
            s = np.array([[0.1 * math.sin(t), 0.1 * math.cos(t), 0.0], [0.05 * t, 0.05, 0.0]])
            b.write("/building/sway/state", t_ns, sway_state_msg(t_ns, s))
    sway = storm_from_bag(bag)
    assert sway.t_range_s == pytest.approx((0.0, 199 * 0.02))
    assert sway.sample(1.0)[:, 0] == pytest.approx([0.1 * math.sin(2.0), 0.05 * 2.0], abs=1e-6)
