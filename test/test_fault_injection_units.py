"""The pure pieces behind the live graph's fault handling: edge validators, resampling, twin health.

No middleware: input_checks (time fields, future stamps, durations, speed limits, targets),
the accelerometer Resampler (any input rate gives the 50 Hz displacement to 1 %),
SampleValidator's future/nanosec rules, twin_health (aggregator parent rule, stamp dedupe,
rate and lag grades, restart policy).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros.levels import ERROR, OK, STALE, WARN
from liftsim_ros.monitors import input_checks as ic
from liftsim_ros.monitors.sway_estimate import AccelToDisplacement, Resampler, SampleValidator
from liftsim_ros.monitors.twin_health import HealthBounds, OutputHealth, Recovery, worst_level

# -- input_checks -------------------------------------------------------------------------


def test_time_fields_int32_and_nanosec():
    assert ic.check_time_fields(5, 999_999_999).value == 5_999_999_999
    v = ic.check_time_fields(5, 4_000_000_000)
    assert not v.accepted and v.code == ic.NANOSEC_RANGE and "4000000000" in v.message
    assert ic.check_time_fields(2**31, 0).code == ic.SEC_RANGE
    assert ic.check_time_fields(-1, 0).code == ic.SEC_RANGE
    assert ic.check_time_fields(-1, 0, allow_negative=True).accepted


def test_future_stamp_and_duration():
    now = 10 * 10**9
    assert ic.check_not_future(now + 200_000_000, now, 250_000_000).accepted
    v = ic.check_not_future(now + 3600 * 10**9, now, 250_000_000)
    assert not v.accepted and v.code == ic.FUTURE and "3600 s ahead" in v.message
    assert ic.check_duration_s(2.0**31 - 1).accepted
    assert ic.check_duration_s(2.25e11).code == ic.DURATION_RANGE
    assert ic.check_duration_s(math.inf).code == ic.NON_FINITE


def test_speed_limit_rules():
    assert ic.check_speed_limit(2.0, 0.1, 4.0).value == 2.0
    for v in (1e-300, 1e-9, 0.0, -1.0):
        r = ic.check_speed_limit(v, 0.1, 4.0)
        assert not r.accepted and r.code == ic.BELOW_MIN and "limit unchanged" in r.message
    assert ic.check_speed_limit(math.nan, 0.1, 4.0).code == ic.NON_FINITE
    c = ic.check_speed_limit(1e9, 0.1, 4.0)
    assert c.accepted and c.capped and c.value == 4.0 and "capped to 4" in c.message
    assert ic.check_target_m(236.0, 236.0).accepted and ic.check_target_m(236.1, 236.0).code == ic.OUT_OF_RANGE


def test_reject_counts():
    rc = ic.RejectCounts()
    for v in (ic.check_speed_limit(x, 0.1, 4.0) for x in (1.0, 1e-9, 1e9, math.nan, 1e-300)):
        rc.add(v)
    assert rc.rejected == 3
    assert rc.values() == {"capped": 1, "rejected_below_min": 2, "rejected_non_finite": 1}


# -- SampleValidator: future and nanosec -------------------------------------------------


def test_future_stamp_never_becomes_the_reference():
    sv = SampleValidator(max_future_s=0.25)
    now = 100 * 10**9
    assert sv.check(now, 0.0, 0.0, now).accepted
    bad = sv.check(now + 3600 * 10**9, 0.0, 0.0, now + 10**7)
    assert not bad.accepted and bad.code == "future"
    for k in range(1, 50):  # every later valid sample is accepted (not "backwards")
        t = now + k * 20_000_000
        assert sv.check(t, 0.1, 0.1, t).accepted
    assert sv.counts["future"] == 1 and sv.counts["backwards"] == 0
    v = sv.check_fields(100, 4_000_000_000)
    assert v is not None and v.code == "nanosec_range" and sv.counts["nanosec_range"] == 1
    assert sv.check_fields(100, 999_999_999) is None


# -- Resampler ----------------------------------------------------------------------------

F_HZ, AMP_M = 0.3, 0.9  # the thesis case's in-plane sway


def _displacement(rate_hz: float, dur_s: float, phase_ns: int) -> dict[int, float]:
    """Feed a 0.3 Hz sway's acceleration sampled at rate_hz through Resampler -> AccelToDisplacement (50 Hz)."""
    r, f = Resampler(50.0), AccelToDisplacement(50.0, 0.05)
    w = 2 * np.pi * F_HZ
    out: dict[int, float] = {}
    for k in range(1, int(dur_s * rate_hz)):
        t = round(k * 1e9 / rate_hz) + phase_ns
        a = -w * w * AMP_M * math.sin(w * t / 1e9)
        for g, ax, ay in r.push(t, a, 0.5 * a):
            out[g] = f.update(g, ax, ay)[0]
    return out


@pytest.fixture(scope="module")
def reference_50hz() -> dict[int, float]:
    return _displacement(50.0, 120.0, 0)


@pytest.mark.parametrize("rate_hz", [1.0, 3.0, 10.0, 20.0, 49.0, 50.0, 51.0, 1500.0, 7000.0, 10000.0])
def test_any_input_rate_gives_the_50hz_displacement(reference_50hz, rate_hz):
    """After the filter has settled (60 s), every grid sample is within 1 % of the amplitude of the
    displacement the same motion gives when sampled at 50 Hz (the integrator's rate)."""
    dur = 120.0 if rate_hz <= 1500 else 75.0
    d = _displacement(rate_hz, dur, 3_000_000)  # the sensor's clock is offset from the grid
    common = sorted(g for g in set(d) & set(reference_50hz) if g > 65e9)
    assert len(common) > 400
    x = np.array([d[g] for g in common])
    y = np.array([reference_50hz[g] for g in common])
    assert np.max(np.abs(x - y)) < 0.01 * AMP_M, (rate_hz, np.max(np.abs(x - y)) / AMP_M)
    assert np.std(y) > 0.5 * AMP_M  # the reference really carries the sway


def test_resampler_grid_and_wait():
    r = Resampler(50.0)
    out = []
    for k in range(1, 200):  # 7 kHz: one grid sample per 20 ms, stamped on the grid
        out += r.push(k * 142_857, 1.0, 2.0)
    assert [g for g, _, _ in out] == [20_000_000 * (i + 1) for i in range(len(out))]
    assert all(x == pytest.approx(1.0) and y == pytest.approx(2.0) for _, x, y in out)
    slow = Resampler(50.0)  # 1 Hz: interpolated, emitted once lanczos_a samples lie beyond
    got = [slow.push(k * 10**9, 1.0, 1.0) for k in range(1, 10)]
    assert got[5] == [] and len(got[7]) == 50


# -- twin health ---------------------------------------------------------------------------


def test_worst_level_aggregator_rule():
    assert worst_level([]) == OK
    assert worst_level([OK, WARN, OK]) == WARN
    assert worst_level([OK, ERROR, WARN]) == ERROR
    assert worst_level([STALE, STALE]) == STALE
    assert worst_level([OK, STALE]) == ERROR


def test_output_health_dedupe_rate_and_lag():
    h = OutputHealth(HealthBounds(100.0, window_s=5.0, lag_warn_s=0.1, lag_error_s=1.0))
    h.restart(0)
    ms = 1_000_000
    for k in range(1, 501):  # 5 s at 100 Hz, but every 10th tick repeats the stamp
        stamp = (k - (k % 10 == 0)) * 10 * ms
        if h.admit(stamp):
            h.sent(stamp, k * 10 * ms)
    assert h.skipped_stamps == 50 and h.published == 450
    level, why, v = h.grade(5000 * ms, 0.0)
    assert level == WARN and "90.0 Hz" in why and v["skipped_stamps"] == 50
    assert h.grade(5000 * ms, 0.5)[0] == WARN and h.grade(5000 * ms, 1.5)[0] == ERROR
    h2 = OutputHealth(HealthBounds(100.0))
    h2.restart(0)
    for k in range(1, 501):
        h2.sent(k * 10 * ms, k * 10 * ms)
    assert h2.grade(5000 * ms, 0.0)[0] == OK
    assert h2.grade(4000 * ms, 0.0)[0] == OK and h2.rate_hz(4000 * ms) is None  # window not yet filled


def test_recovery_policy_good_state_then_rest():
    r = Recovery(good_every_s=1.0, retry_window_s=5.0, healthy_s=2.0, retry_every_s=1.0)
    q = np.ones(4)
    for t in np.arange(0.0, 3.01, 0.01):
        r.keep(float(t), q * t, q)
    r.failed(3.05, "SolverFailedError: x")
    assert not r.may_retry(3.5) and r.may_retry(4.1)
    src, good = r.restart_from(4.1)
    assert src == "last good state" and good is not None and good[0] == pytest.approx(2.0)
    r.restarted(4.1, src)
    assert r.recovering(5.0) and not r.recovering(6.2)
    r.keep(4.2, q, q)
    r.failed(4.5, "SolverFailedError: again")  # failed again soon after: from rest
    assert r.restart_from(5.6) == ("rest", None)
    r.restarted(5.6, "rest")
    r.keep(5.7, np.full(4, np.nan), q)  # a non-finite state is never kept
    assert r.values()["restarts_from_rest"] == 1 and r.values()["solver_failures"] == 2
    r.failed(6.0, "x")
    assert r.restart_from(20.0) == ("rest", None)


def test_monitor_parent_status_is_the_worst_of_its_children():
    """impact_monitor's own status (the parent of its per-rope statuses) is no longer OK beside an ERROR rope."""
    from liftsim_ros.io import messages as m
    from liftsim_ros.outputs.monitors import ImpactStation
    from liftsim_ros.physics.config import default_case_path, load_lift_case

    case = load_lift_case(str(default_case_path()))
    st = ImpactStation(case.installation.clearances)

    def parent_after(worst_m: float) -> tuple[int, str, list[int]]:
        w = np.full((2, 4), worst_m)
        msg = m.envelope_msg(10**9, w, np.full((2, 4), 100.0), w, np.full(4, worst_m))
        st.on_envelope(10**9, list(msg.name), list(msg.position))
        arr = next(o for o in st.publish(10**9) if o[0] == "/diagnostics")[2]
        parent = next(s for s in arr.status if s.name == "impact_monitor")
        children = [m.level_of(s) for s in arr.status if s.name.startswith("impact_monitor: ")]
        return m.level_of(parent), parent.message, children

    level, _, children = parent_after(0.0)
    assert level == OK and set(children) == {OK}
    level, message, children = parent_after(5.0)  # every rope far beyond its clearance
    assert ERROR in children and level == worst_level(children) == ERROR
    assert message.startswith("ERROR in ")
