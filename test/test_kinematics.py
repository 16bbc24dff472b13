"""S-curve drive profiles against closed forms (docs/model.md §2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary, TripSequence

THESIS = [
    DriveLimits(15.0, 1.8, 1.8),
    DriveLimits(4.0, 1.8, 1.8),
    DriveLimits(2.0, 1.0, 1.0),
]
TRAVEL_M = 236.0


def _check_trip(tr: SCurveTrip, lim: DriveLimits, v_bound: float | None = None,
                a_bound: float | None = None) -> None:
    """Limits everywhere, continuity at every phase boundary, exact arrival."""
    vb = lim.v_max_m_s if v_bound is None else v_bound
    ab = lim.a_max_m_s2 if a_bound is None else a_bound
    t = np.linspace(tr.t0_s - 1.0, tr.t_end_s + 1.0, 20001)
    p, v, a, j = tr.sample_array(t)
    assert np.max(np.abs(v)) <= vb + 1e-9
    assert np.max(np.abs(a)) <= ab + 1e-9
    assert np.max(np.abs(j)) <= lim.j_max_m_s3 + 1e-12
    eps = 1e-9
    # (before t0 a trip holds its start at rest, so t0 itself is only checked from
    # the right; a replanned trip's continuity with its parent is tested separately)
    for t_a, t_b, _ in tr.phases:
        for tb in (t_a, t_b):
            if tb <= tr.t0_s:
                continue
            lo, hi = tr.sample(tb - eps), tr.sample(tb + eps)
            assert abs(lo[0] - hi[0]) < 1e-7
            assert abs(lo[1] - hi[1]) < 1e-7
            assert abs(lo[2] - hi[2]) < 1e-7
    # arrival: exact at and after the end, continuous into it
    assert tr.sample(tr.t_end_s) == (tr.target_m, 0.0, 0.0, 0.0)
    pe, ve, ae, _ = tr.sample(tr.t_end_s - 1e-12)
    assert abs(pe - tr.target_m) < 1e-9
    assert abs(ve) < 1e-9
    assert abs(ae) < 1e-9
    # velocity is the derivative of position, acceleration of velocity
    dt = t[1] - t[0]
    inside = t > tr.t0_s + dt
    p, v, a = p[inside], v[inside], a[inside]
    assert np.max(np.abs(np.gradient(p, dt) - v)[1:-1]) < 1e-3 * max(1.0, vb)
    assert np.max(np.abs(np.gradient(v, dt) - a)[1:-1]) < 1e-2 * lim.j_max_m_s3 + 1e-3


@pytest.mark.parametrize("lim", THESIS, ids=["15ms", "4ms", "2ms"])
@pytest.mark.parametrize("direction", [1.0, -1.0], ids=["up", "down"])
def test_full_trip_matches_closed_form(lim: DriveLimits, direction: float) -> None:
    start = 0.0 if direction > 0 else TRAVEL_M
    target = TRAVEL_M if direction > 0 else 0.0
    tr = SCurveTrip.plan(start, target, lim, t0_s=3.0)
    v, a, j = lim.v_max_m_s, lim.a_max_m_s2, lim.j_max_m_s3
    expected = TRAVEL_M / v + v / a + a / j
    assert tr.duration_s == pytest.approx(expected, abs=1e-9)
    assert tr.t_end_s == pytest.approx(3.0 + expected, abs=1e-9)
    assert len(tr.phases) == 7
    jerks = [ph[2] for ph in tr.phases]
    assert jerks == pytest.approx([direction * x for x in (j, 0, -j, 0, -j, 0, j)])
    durations = [ph[1] - ph[0] for ph in tr.phases]
    t_j, t_a = a / j, v / a - a / j
    t_c = TRAVEL_M / v - (v / a + a / j)
    assert durations == pytest.approx([t_j, t_a, t_j, t_c, t_j, t_a, t_j], abs=1e-9)
    # cruise at exactly v_max, hold at exactly a_max
    mid_cruise = 0.5 * (tr.phases[3][0] + tr.phases[3][1])
    assert tr.sample(mid_cruise)[1] == pytest.approx(direction * v, abs=1e-12)
    assert tr.sample(0.5 * (tr.phases[1][0] + tr.phases[1][1]))[2] == pytest.approx(
        direction * a, abs=1e-12)
    _check_trip(tr, lim)
    assert tr.sample(0.0) == (start, 0.0, 0.0, 0.0)
    assert tr.sample(1e6) == (target, 0.0, 0.0, 0.0)


def test_short_floor_to_floor_trip_reaches_neither_limit() -> None:
    lim = THESIS[0]
    tr = SCurveTrip.plan(10.0, 13.0, lim)
    j = lim.j_max_m_s3
    # neither a_max nor v_max: v_p = (d sqrt(J)/2)^(2/3), T = 4 sqrt(v_p/J)
    vp = (0.5 * 3.0 * math.sqrt(j)) ** (2.0 / 3.0)
    assert vp < lim.a_max_m_s2**2 / j  # below the velocity at which a_max would be reached
    assert tr.duration_s == pytest.approx(4.0 * math.sqrt(vp / j), rel=1e-12)
    t = np.linspace(tr.t0_s, tr.t_end_s, 5001)
    _, v, a, _ = tr.sample_array(t)
    assert np.max(v) == pytest.approx(vp, rel=1e-6)
    assert np.max(np.abs(a)) == pytest.approx(math.sqrt(vp * j), rel=1e-6)
    assert np.max(np.abs(a)) < lim.a_max_m_s2
    assert [ph[2] for ph in tr.phases] == pytest.approx([j, -j, j])
    _check_trip(tr, lim)


@pytest.mark.parametrize("lim", THESIS, ids=["15ms", "4ms", "2ms"])
@pytest.mark.parametrize("d", [3.0, -3.0, 6.0])
def test_floor_to_floor_trips_all_thesis_drives(lim: DriveLimits, d: float) -> None:
    tr = SCurveTrip.plan(100.0, 100.0 + d, lim)
    a, j = lim.a_max_m_s2, lim.j_max_m_s3
    dist = abs(d)
    vp = (0.5 * dist * math.sqrt(j)) ** (2.0 / 3.0)
    if vp <= a * a / j:
        expected = 4.0 * math.sqrt(vp / j)
    else:  # a_max reached (e.g. 2 m/s, 1 m/s², 1 m/s³ over 3 m), v_max not
        c = a * a / j
        vp = 0.5 * (-c + math.sqrt(c * c + 4.0 * dist * a))
        expected = 2.0 * (vp / a + a / j)
    assert vp <= lim.v_max_m_s + 1e-12  # 6 m at 2 m/s: v_max reached, zero cruise
    assert tr.duration_s == pytest.approx(expected, rel=1e-12)
    _check_trip(tr, lim)


def test_trip_reaching_a_max_but_not_v_max() -> None:
    lim = THESIS[0]
    d = 30.0
    tr = SCurveTrip.plan(0.0, d, lim)
    a, j = lim.a_max_m_s2, lim.j_max_m_s3
    c = a * a / j
    vp = 0.5 * (-c + math.sqrt(c * c + 4.0 * d * a))
    assert c < vp < lim.v_max_m_s
    assert tr.duration_s == pytest.approx(2.0 * (vp / a + a / j), rel=1e-12)
    _check_trip(tr, lim)


def test_reduced_velocity_reached_exactly_when_jerk_limited() -> None:
    # V < A²/J: a_max is never reached even on a long trip (peak a = sqrt(V J))
    lim = DriveLimits(1.0, 1.8, 1.0)
    tr = SCurveTrip.plan(0.0, 50.0, lim)
    t = np.linspace(tr.t0_s, tr.t_end_s, 20001)
    _, v, a, _ = tr.sample_array(t)
    assert np.max(v) == pytest.approx(1.0, abs=1e-12)
    assert np.max(np.abs(a)) == pytest.approx(1.0, rel=2e-3)  # apex between samples
    # +j, −j for sqrt(V/J) = 1 s each, cruise, −j, +j
    assert [ph[1] - ph[0] for ph in tr.phases] == pytest.approx([1.0, 1.0, 48.0, 1.0, 1.0])
    assert tr.duration_s == pytest.approx(50.0 / 1.0 + 2.0 * math.sqrt(1.0 / 1.0), rel=1e-12)
    _check_trip(tr, lim)


@pytest.mark.parametrize("d", [1e-6, 0.01, 0.5, 3.0, 7.0, 60.0, 139.9, 140.1, 400.0])
def test_distance_sweep(d: float) -> None:
    lim = THESIS[0]
    tr = SCurveTrip.plan(5.0, 5.0 + d, lim)
    _check_trip(tr, lim)
    # duration is continuous and increasing in distance
    tr2 = SCurveTrip.plan(5.0, 5.0 + d * 1.001, lim)
    assert tr2.duration_s > tr.duration_s


def test_zero_length_trip_and_stationary() -> None:
    lim = THESIS[1]
    tr = SCurveTrip.plan(7.0, 7.0, lim, t0_s=2.0)
    assert tr.duration_s == 0.0
    assert tr.phases == []
    assert tr.sample(5.0) == (7.0, 0.0, 0.0, 0.0)
    st = Stationary(12.5)
    assert st.sample(123.0) == (12.5, 0.0, 0.0, 0.0)
    p, v, a, j = st.sample_array(np.linspace(0, 10, 11))
    assert np.all(p == 12.5)
    assert not np.any(v) and not np.any(a) and not np.any(j)
    assert st.duration_s == 0.0
    assert st.phases == []


def test_scalar_and_vector_sampling_agree() -> None:
    tr = SCurveTrip.plan(236.0, 20.0, THESIS[1], t0_s=1.5)
    t = np.linspace(0.0, tr.t_end_s + 2.0, 997)
    arr = tr.sample_array(t)
    for i in range(0, t.size, 37):
        s = tr.sample(float(t[i]))
        for k in range(4):
            assert s[k] == pytest.approx(arr[k][i], abs=1e-12)


# ---------------------------------------------------------------------------
# replanning from a moving state
# ---------------------------------------------------------------------------


def test_new_target_mid_trip_is_continuous() -> None:
    lim = THESIS[1]
    tr = SCurveTrip.plan(0.0, 200.0, lim)
    for t_re in (0.7, 1.5, 3.0, 20.0):  # jerk phase, const-a phase, cruise
        for new_target in (120.0, 60.0, 236.0):
            re = tr.replan(t_re, new_target, lim)
            before = tr.sample(t_re)
            after = re.sample(t_re + 1e-12)
            assert after[0] == pytest.approx(before[0], abs=1e-9)
            assert after[1] == pytest.approx(before[1], abs=1e-9)
            assert after[2] == pytest.approx(before[2], abs=1e-9)
            _check_trip(re, lim)


def test_speed_limit_drop_mid_trip() -> None:
    fast = THESIS[0]
    slow = DriveLimits(4.0, 1.8, 1.8)
    tr = SCurveTrip.plan(0.0, 236.0, fast)
    t_re = 12.0  # cruising at 15 m/s
    assert tr.sample(t_re)[1] == pytest.approx(15.0)
    re = tr.replan(t_re, 236.0, slow)
    _check_trip(re, slow, v_bound=15.0)
    # once the speed is down to 4 m/s it never exceeds it again
    t = np.linspace(re.t0_s, re.t_end_s, 20001)
    _, v, a, _ = re.sample_array(t)
    below = np.nonzero(v <= slow.v_max_m_s)[0][0]
    assert np.all(v[below:] <= slow.v_max_m_s + 1e-9)
    assert np.all(np.diff(v[:below]) <= 1e-12)  # monotonic slow-down first
    assert np.max(np.abs(a)) <= slow.a_max_m_s2 + 1e-9


def test_overshoot_stops_then_travels_back() -> None:
    lim = THESIS[0]
    tr = SCurveTrip.plan(0.0, 236.0, lim)
    t_re = 12.0  # 15 m/s; stopping needs ≈ 15·(15/1.8 + 1)/2 ≈ 70 m
    p_re = tr.sample(t_re)[0]
    re = tr.replan(t_re, p_re + 10.0, lim)
    t = np.linspace(re.t0_s, re.t_end_s, 40001)
    p, v, _, _ = re.sample_array(t)
    assert np.max(p) > p_re + 10.0 + 1.0  # overshoots
    k_stop = int(np.argmax(v <= 0.0))
    assert np.all(v[k_stop:] <= 1e-9)  # then travels back, never forward again
    _check_trip(re, lim)


def test_already_braking_target_a_little_further() -> None:
    # decelerating hard; target slightly beyond the shortest stop: one softer stop
    lim = THESIS[1]
    v0, a0 = 3.0, -1.5
    stop = SCurveTrip.plan(0.0, 0.0, lim, v0_m_s=v0, a0_m_s2=a0)  # overshoot → back
    d_stop = max(stop.sample_array(np.linspace(0, stop.t_end_s, 5001))[0])
    tr = SCurveTrip.plan(0.0, d_stop + 0.2, lim, v0_m_s=v0, a0_m_s2=a0)
    _, v, _, _ = tr.sample_array(np.linspace(0.0, tr.t_end_s, 5001))
    assert np.all(np.diff(v) <= 1e-12)  # velocity never rises again
    _check_trip(tr, lim)


def test_random_replans_land_exactly_and_respect_limits() -> None:
    rng = np.random.default_rng(7)
    for _ in range(400):
        lim = DriveLimits(rng.uniform(0.5, 15.0), rng.uniform(0.3, 2.0), rng.uniform(0.3, 2.0))
        v0 = rng.uniform(-lim.v_max_m_s, lim.v_max_m_s)
        a0 = rng.uniform(-lim.a_max_m_s2, lim.a_max_m_s2)
        target = rng.uniform(-250.0, 250.0) * rng.choice([1.0, 0.01])
        tr = SCurveTrip.plan(0.0, target, lim, v0_m_s=v0, a0_m_s2=a0)
        # the only unavoidable excess: ramping a0 to zero already passes v_s
        vs = abs(v0 + a0 * abs(a0) / (2.0 * lim.j_max_m_s3))
        _check_trip(tr, lim, v_bound=max(lim.v_max_m_s, vs))
        assert tr.sample(0.0)[1] == pytest.approx(v0, abs=1e-12)
        assert tr.sample(0.0)[2] == pytest.approx(a0, abs=1e-12)


# ---------------------------------------------------------------------------
# sequences and validation
# ---------------------------------------------------------------------------


def test_round_trip_with_dwell() -> None:
    lim = THESIS[2]
    seq = TripSequence.round_trip(0.0, TRAVEL_M, lim, dwell_s=10.0, t0_s=1.0)
    one = TRAVEL_M / 2.0 + 2.0 / 1.0 + 1.0 / 1.0
    assert seq.duration_s == pytest.approx(2.0 * one + 10.0, abs=1e-9)
    assert seq.sample(0.0) == (0.0, 0.0, 0.0, 0.0)
    assert seq.sample(1.0 + one + 5.0) == (TRAVEL_M, 0.0, 0.0, 0.0)  # dwelling at the top
    assert seq.sample(seq.t_end_s + 1.0) == (0.0, 0.0, 0.0, 0.0)
    assert len(seq.phases) == 14
    t = np.linspace(0.0, seq.t_end_s + 5.0, 30001)
    p, v, _, _ = seq.sample_array(t)
    assert np.max(p) == pytest.approx(TRAVEL_M, abs=1e-9)
    assert np.max(np.abs(v)) <= 2.0 + 1e-9
    for i in range(0, t.size, 997):
        assert seq.sample(float(t[i]))[0] == pytest.approx(p[i], abs=1e-12)
    dt = t[1] - t[0]
    assert np.max(np.abs(np.diff(p))) <= 2.0 * dt + 1e-9


def test_sequence_rejects_discontinuous_trips() -> None:
    lim = THESIS[1]
    a = SCurveTrip.plan(0.0, 10.0, lim)
    b = SCurveTrip.plan(11.0, 0.0, lim, t0_s=a.t_end_s)
    with pytest.raises(ConfigError, match=r"trips\[1\]\.start_m = 11\.0"):
        TripSequence([a, b])
    c = SCurveTrip.plan(10.0, 0.0, lim, t0_s=a.t_end_s - 1.0)
    with pytest.raises(ConfigError, match=r"trips\[1\]\.t0_s"):
        TripSequence([a, c])


@pytest.mark.parametrize("field", ["v_max_m_s", "a_max_m_s2", "j_max_m_s3"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_limits_validated(field: str, bad: float) -> None:
    kwargs = {"v_max_m_s": 4.0, "a_max_m_s2": 1.0, "j_max_m_s3": 1.0, field: bad}
    with pytest.raises(ConfigError, match=f"{field} = .*must be a finite number > 0"):
        DriveLimits(**kwargs)


def test_plan_rejects_non_finite_positions() -> None:
    with pytest.raises(ConfigError, match="target_m = nan"):
        SCurveTrip.plan(0.0, math.nan, THESIS[0])
