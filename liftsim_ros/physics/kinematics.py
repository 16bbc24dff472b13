"""Jerk-limited ("S-curve") drive profiles: single trips, a parked car, trip sequences.

Every profile is piecewise-cubic in position with piecewise-constant jerk. A trip is
stored as a list of phases ``(t_start_s, t_end_s, jerk_m_s3)`` plus the exact state
(position m, velocity m/s, acceleration m/s²) at every phase boundary, so sampling is a
bisection and one cubic: cheap enough to be called at every integrator step.

Rest-to-rest trip (docs/model.md §2) over a distance d with limits V, A, J — seven phases
+J, 0 (hold +A), −J, 0 (cruise at V), −J, 0 (hold −A), +J. The peak velocity v_p solves
d = v_p·T_acc(v_p), where T_acc(v) = v/A + A/J when v ≥ A²/J (a_max reached) and
T_acc(v) = 2·sqrt(v/J) otherwise; in closed form

* v_p = V                                       if d ≥ V·T_acc(V) (cruise exists),
* v_p = (−A²/J + sqrt(A⁴/J² + 4·d·A))/2         if that v_p ≥ A²/J,
* v_p = (d·sqrt(J)/2)^(2/3)                      otherwise (neither limit reached).

With a cruise the duration is T = d/V + V/A + A/J (for V ≥ A²/J).

Replanning from a moving state (v0, a0) ≠ 0, in the frame where the target lies ahead:

1. the minimum-time stop from (v0, a0) (jerk-limited, |a| ≤ A) gives d_stop. If the
   target is nearer than d_stop it cannot be reached without overshoot: the car stops
   as soon as possible and then travels back with a rest-to-rest trip.
2. otherwise the profile is "velocity change (v0, a0) → v_p, cruise, stop from v_p",
   each velocity change the time-optimal jerk-limited one (closed form, see
   ``_velocity_change``). v_p ∈ [max(v_s, 0), V] (v_s = v0 + a0|a0|/(2J), the velocity
   when the acceleration is ramped straight to zero) is found by bisection on the
   continuous distance function; the cruise absorbs the bisection residual, so the
   car lands on the target to round-off.
3. if the target lies between d_stop and the reach of the smallest v_p (already
   braking hard, target a little further than the shortest stop), or the car is above
   V with too little room to come down to V before stopping, the car makes a single
   softer stop: peak deceleration a_p ∈ (0, a_stop] found by bisection on the (then
   monotonic) stopping distance.

Position, velocity and acceleration are continuous everywhere; |a| ≤ A and |v| ≤ V
hold except for the unavoidable transient when the initial state itself is outside
the (possibly new) limits, which is removed at the maximum jerk.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.errors import ConfigError
from liftsim_ros.validate import finite as _check_finite

FloatArray = NDArray[np.float64]
State4 = tuple[float, float, float, float]

_BISECT_ITER = 200
_OVERSHOOT_TOL_M = 1e-10


@dataclass(frozen=True)
class DriveLimits:
    """Drive limits: speed v_max_m_s (m/s), acceleration a_max_m_s2 (m/s²), jerk j_max_m_s3
    (m/s³); all finite and > 0."""

    v_max_m_s: float
    a_max_m_s2: float
    j_max_m_s3: float

    def __post_init__(self) -> None:
        for name in ("v_max_m_s", "a_max_m_s2", "j_max_m_s3"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(name, value, "must be a finite number > 0")


class Profile(Protocol):
    """What every drive profile offers (SCurveTrip, Stationary, TripSequence)."""

    @property
    def t0_s(self) -> float: ...
    @property
    def t_end_s(self) -> float: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def phases(self) -> list[tuple[float, float, float]]: ...
    def sample(self, t_s: float) -> State4: ...
    def sample_array(
        self, t_s: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]: ...


# ---------------------------------------------------------------------------
# closed-form building blocks (normalised frame, plain floats)
# ---------------------------------------------------------------------------

Phase = tuple[float, float]  # (duration s, jerk m/s³)


def _velocity_change(v0: float, a0: float, v1: float, j: float, a_cap: float) -> list[Phase]:
    """Time-optimal jerk-limited change from (v0, a0) to (v1, a = 0), |a| ≤ a_cap.

    Three phases: jerk to the peak acceleration σ·a_p, hold, jerk back to zero. σ = +1
    when v1 ≥ v_s = v0 + a0|a0|/(2j) (the velocity reached ramping a0 straight to zero).
    In the σ frame (a0s = σ·a0, Δv = σ·(v1 − v0) ≥ a0s|a0s|/(2j)) the unconstrained peak
    is a_nat = sqrt(j·Δv + a0s²/2) ≥ max(a0s, 0); a_p = min(a_nat, a_cap) and the hold
    t2 = (Δv − Δv1 − Δv3)/a_p ≥ 0. If a0s > a_cap the first jerk has the opposite sign.
    """
    vs = v0 + a0 * abs(a0) / (2.0 * j)
    sig = 1.0 if v1 >= vs else -1.0
    a0s = sig * a0
    dv = sig * (v1 - v0)
    a_nat = math.sqrt(max(j * dv + 0.5 * a0s * a0s, 0.0))
    ap = min(a_nat, a_cap)
    t1 = abs(ap - a0s) / j
    j1 = sig * j * (1.0 if ap >= a0s else -1.0)
    dv1 = 0.5 * (a0s + ap) * t1
    t3 = ap / j
    dv3 = 0.5 * ap * ap / j
    t2 = max((dv - dv1 - dv3) / ap, 0.0) if ap > 0.0 else 0.0
    return [(t1, j1), (t2, 0.0), (t3, -sig * j)]


def _integrate(phases: Sequence[Phase], p: float, v: float, a: float) -> tuple[float, float, float]:
    """State after running ``phases`` from (p, v, a)."""
    for dt, jk in phases:
        p += dt * (v + dt * (0.5 * a + dt * jk / 6.0))
        v += dt * (a + 0.5 * dt * jk)
        a += dt * jk
    return p, v, a


def _rest_to_rest_peak(d: float, lim: DriveLimits) -> float:
    """Closed-form peak velocity (m/s) of a rest-to-rest trip over d ≥ 0 (see module doc)."""
    vmax, amax, jmax = lim.v_max_m_s, lim.a_max_m_s2, lim.j_max_m_s3
    v_knee = amax * amax / jmax  # velocity at which a_max is just reached
    t_acc_v = vmax / amax + amax / jmax if vmax >= v_knee else 2.0 * math.sqrt(vmax / jmax)
    if d >= vmax * t_acc_v:
        return vmax
    c = amax * amax / jmax
    vp = 0.5 * (-c + math.sqrt(c * c + 4.0 * d * amax))
    if vp >= v_knee:
        return min(vp, vmax)
    return min((0.5 * d * math.sqrt(jmax)) ** (2.0 / 3.0), vmax)


def _via_peak(v0: float, a0: float, vp: float, lim: DriveLimits) -> tuple[list[Phase], list[Phase]]:
    """(change to vp, stop from vp) phase lists; a cruise goes between them."""
    j, a = lim.j_max_m_s3, lim.a_max_m_s2
    return _velocity_change(v0, a0, vp, j, a), _velocity_change(vp, 0.0, 0.0, j, a)


def _plan_normalised(e: float, v0: float, a0: float, lim: DriveLimits) -> list[Phase]:
    """Phases reaching distance e ≥ 0 ahead from (v0, a0), ending at rest (normalised frame)."""
    vmax, amax, jmax = lim.v_max_m_s, lim.a_max_m_s2, lim.j_max_m_s3

    def reach(vp: float) -> float:
        first, second = _via_peak(v0, a0, vp, lim)
        p, v, a = _integrate(first, 0.0, v0, a0)
        return _integrate(second, p, v, a)[0]

    def with_cruise(vp: float) -> list[Phase]:
        first, second = _via_peak(v0, a0, vp, lim)
        t_c = max((e - reach(vp)) / vp, 0.0) if vp > 0.0 else 0.0
        return [*first, (t_c, 0.0), *second]

    stop = _velocity_change(v0, a0, 0.0, jmax, amax)
    d_stop = _integrate(stop, 0.0, v0, a0)[0]
    if e < d_stop - _OVERSHOOT_TOL_M:
        # Overshoot unavoidable: stop as soon as possible, then travel back from rest.
        back = d_stop - e
        return [*stop, *((dt, -jk) for dt, jk in _plan_normalised(back, 0.0, 0.0, lim))]

    if v0 == 0.0 and a0 == 0.0:
        return with_cruise(_rest_to_rest_peak(e, lim))

    if reach(vmax) <= e:
        return with_cruise(vmax)

    vs = v0 + a0 * abs(a0) / (2.0 * jmax)
    if vs <= vmax:
        lo = max(vs, 0.0)
        if reach(lo) <= e:
            hi = vmax
            for _ in range(_BISECT_ITER):
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                if reach(mid) <= e:
                    lo = mid
                else:
                    hi = mid
            return with_cruise(lo)

    # Single softer stop: peak deceleration a_p in (0, a_stop]; distance decreases with a_p.
    a_top = max(abs(a) for a in _accels(stop, a0)) if stop else amax
    a_top = min(max(a_top, 1e-300), amax)

    def soft(ap: float) -> list[Phase]:
        return _velocity_change(v0, a0, 0.0, jmax, ap)

    def soft_reach(ap: float) -> float:
        return _integrate(soft(ap), 0.0, v0, a0)[0]

    hi_a, lo_a = a_top, a_top * 1e-9
    if soft_reach(lo_a) < e:
        # Cannot stretch a single stop that far (v_s ≈ 0): stop, then continue from rest.
        return [*stop, *_plan_normalised(e - d_stop, 0.0, 0.0, lim)]
    for _ in range(_BISECT_ITER):
        mid = math.sqrt(lo_a * hi_a)
        if mid <= lo_a or mid >= hi_a:
            break
        if soft_reach(mid) >= e:
            lo_a = mid
        else:
            hi_a = mid
    best = lo_a if abs(soft_reach(lo_a) - e) <= abs(soft_reach(hi_a) - e) else hi_a
    return soft(best)


def _accels(phases: Sequence[Phase], a0: float) -> list[float]:
    out = [a0]
    a = a0
    for dt, jk in phases:
        a += dt * jk
        out.append(a)
    return out


def _merge(phases: Sequence[Phase]) -> list[Phase]:
    """Drop empty phases (round-off leftovers shorter than 1e-12 s) and merge neighbours
    with the same jerk."""
    out: list[Phase] = []
    for dt, jk in phases:
        if dt <= 1e-12:
            continue
        if out and out[-1][1] == jk:
            out[-1] = (out[-1][0] + dt, jk)
        else:
            out.append((dt, jk))
    return out


# ---------------------------------------------------------------------------
# profiles
# ---------------------------------------------------------------------------



class SCurveTrip:
    """A jerk-limited trip from ``start_m`` to ``target_m``; build it with :meth:`plan`.

    Before ``t0_s`` the profile holds (start_m, 0, 0, 0); from ``t_end_s`` on it holds
    (target_m, 0, 0, 0) exactly. ``phases`` lists the non-empty phases as
    (t_start_s, t_end_s, jerk_m_s3); neighbours with equal jerk are merged, so the full
    rest-to-rest case has exactly seven and short trips fewer.
    """

    __slots__ = ("_a", "_jk", "_p", "_start", "_t0", "_target", "_tb", "_tb_arr", "_v")

    def __init__(
        self,
        start_m: float,
        target_m: float,
        t0_s: float,
        v0_m_s: float,
        a0_m_s2: float,
        phases: Sequence[Phase],
    ):
        """Low-level constructor from (duration s, jerk m/s³) phases; prefer :meth:`plan`."""
        self._start = start_m
        self._target = target_m
        self._t0 = t0_s
        tb = [t0_s]
        p, v, a = [start_m], [v0_m_s], [a0_m_s2]
        jk: list[float] = []
        for dt, j in phases:
            pn, vn, an = _integrate([(dt, j)], p[-1], v[-1], a[-1])
            tb.append(tb[-1] + dt)
            p.append(pn)
            v.append(vn)
            a.append(an)
            jk.append(j)
        self._tb = tb
        self._p, self._v, self._a, self._jk = p, v, a, jk
        self._tb_arr = np.asarray(tb, dtype=np.float64)

    @classmethod
    def plan(
        cls,
        start_m: float,
        target_m: float,
        limits: DriveLimits,
        t0_s: float = 0.0,
        v0_m_s: float = 0.0,
        a0_m_s2: float = 0.0,
    ) -> SCurveTrip:
        """Plan a trip (m, s, m/s, m/s²) from a state at t0_s to rest at target_m.

        Up and down trips; non-zero v0_m_s / a0_m_s2 for replanning mid-trip (see the
        module docstring for the policy, including stop-and-return on overshoot).
        """
        if not isinstance(limits, DriveLimits):
            raise ConfigError("limits", limits, "must be a DriveLimits")
        start_m = _check_finite("start_m", start_m)
        target_m = _check_finite("target_m", target_m)
        t0_s = _check_finite("t0_s", t0_s)
        v0_m_s = _check_finite("v0_m_s", v0_m_s)
        a0_m_s2 = _check_finite("a0_m_s2", a0_m_s2)
        e = target_m - start_m
        sgn = 1.0 if e >= 0.0 else -1.0
        norm = _plan_normalised(sgn * e, sgn * v0_m_s, sgn * a0_m_s2, limits)
        phases = _merge([(dt, sgn * jk) for dt, jk in norm])
        return cls(start_m, target_m, t0_s, v0_m_s, a0_m_s2, phases)

    def replan(self, t_s: float, target_m: float, limits: DriveLimits) -> SCurveTrip:
        """A new trip from this trip's state at t_s (s) to target_m (m) under ``limits``
        (e.g. a new target or a lower speed limit arriving mid-trip)."""
        p, v, a, _ = self.sample(t_s)
        return SCurveTrip.plan(p, target_m, limits, t0_s=t_s, v0_m_s=v, a0_m_s2=a)

    @property
    def start_m(self) -> float:
        return self._start

    @property
    def target_m(self) -> float:
        return self._target

    @property
    def t0_s(self) -> float:
        return self._t0

    @property
    def t_end_s(self) -> float:
        return self._tb[-1]

    @property
    def duration_s(self) -> float:
        return self._tb[-1] - self._t0

    @property
    def phases(self) -> list[tuple[float, float, float]]:
        tb = self._tb
        return [(tb[k], tb[k + 1], self._jk[k]) for k in range(len(self._jk))]

    def sample(self, t_s: float) -> State4:
        """(position m, velocity m/s, acceleration m/s², jerk m/s³) at t_s."""
        tb = self._tb
        if t_s >= tb[-1]:
            return (self._target, 0.0, 0.0, 0.0)
        if t_s < tb[0]:
            return (self._start, 0.0, 0.0, 0.0)
        k = bisect.bisect_right(tb, t_s) - 1
        dt = t_s - tb[k]
        j = self._jk[k]
        a = self._a[k]
        v = self._v[k]
        return (
            self._p[k] + dt * (v + dt * (0.5 * a + dt * j / 6.0)),
            v + dt * (a + 0.5 * dt * j),
            a + dt * j,
            j,
        )

    def sample_array(
        self, t_s: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Vectorised :meth:`sample`: four arrays shaped like t_s (m, m/s, m/s², m/s³)."""
        t = np.asarray(t_s, dtype=np.float64)
        n = len(self._jk)
        if n == 0:
            z = np.zeros_like(t)
            before = t < self._t0
            return np.where(before, self._start, self._target), z, z.copy(), z.copy()
        k = np.clip(np.searchsorted(self._tb_arr, t, side="right") - 1, 0, n - 1)
        p0 = np.asarray(self._p)[k]
        v0 = np.asarray(self._v)[k]
        a0 = np.asarray(self._a)[k]
        j = np.asarray(self._jk)[k]
        dt = t - self._tb_arr[k]
        pos = p0 + dt * (v0 + dt * (0.5 * a0 + dt * j / 6.0))
        vel = v0 + dt * (a0 + 0.5 * dt * j)
        acc = a0 + dt * j
        before = t < self._tb[0]
        after = t >= self._tb[-1]
        hold = before | after
        pos = np.where(before, self._start, np.where(after, self._target, pos))
        vel = np.where(hold, 0.0, vel)
        acc = np.where(hold, 0.0, acc)
        j = np.where(hold, 0.0, j)
        return pos, vel, acc, j


class Stationary:
    """The car parked at pos_m (m): same interface as SCurveTrip, no phases."""

    __slots__ = ("_pos", "_t0")

    def __init__(self, pos_m: float, t0_s: float = 0.0):
        self._pos = _check_finite("pos_m", pos_m)
        self._t0 = _check_finite("t0_s", t0_s)

    @property
    def start_m(self) -> float:
        return self._pos

    @property
    def target_m(self) -> float:
        return self._pos

    @property
    def t0_s(self) -> float:
        return self._t0

    @property
    def t_end_s(self) -> float:
        return self._t0

    @property
    def duration_s(self) -> float:
        return 0.0

    @property
    def phases(self) -> list[tuple[float, float, float]]:
        return []

    def sample(self, t_s: float) -> State4:
        """(pos_m, 0, 0, 0) at any t_s."""
        return (self._pos, 0.0, 0.0, 0.0)

    def sample_array(
        self, t_s: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t_s, dtype=np.float64)
        z = np.zeros_like(t)
        return np.full_like(t, self._pos), z, z.copy(), z.copy()


class TripSequence:
    """Trips one after another with dwell (parked) time between them.

    ``trips`` must be in time order, each starting where the previous one ended
    (within 1e-9 m) and not before it ended. Before the first trip the sequence holds
    the first start; during a dwell and after the last trip it holds the last target.
    """

    __slots__ = ("_starts", "_trips")

    def __init__(self, trips: Sequence[SCurveTrip]):
        if len(trips) == 0:
            raise ConfigError("trips", list(trips), "needs at least one trip")
        for i in range(1, len(trips)):
            prev, cur = trips[i - 1], trips[i]
            if abs(cur.start_m - prev.target_m) > 1e-9:
                raise ConfigError(
                    f"trips[{i}].start_m", cur.start_m,
                    f"must equal trips[{i - 1}].target_m = {prev.target_m}",
                )
            if cur.t0_s < prev.t_end_s - 1e-12:
                raise ConfigError(
                    f"trips[{i}].t0_s", cur.t0_s,
                    f"must be >= trips[{i - 1}].t_end_s = {prev.t_end_s}",
                )
        self._trips = list(trips)
        self._starts = [tr.t0_s for tr in self._trips]

    @classmethod
    def through(
        cls,
        stops_m: Sequence[float],
        limits: DriveLimits,
        dwell_s: float | Sequence[float] = 0.0,
        t0_s: float = 0.0,
    ) -> TripSequence:
        """Rest-to-rest trips through ``stops_m`` (m), dwelling dwell_s (s; one value or
        one per intermediate stop) at every intermediate stop."""
        if len(stops_m) < 2:
            raise ConfigError("stops_m", list(stops_m), "needs at least two stops")
        n_dw = len(stops_m) - 2
        dwells = [float(dwell_s)] * n_dw if isinstance(dwell_s, (int, float)) else list(dwell_s)
        if len(dwells) != n_dw:
            raise ConfigError("dwell_s", dwell_s, f"needs one value or {n_dw} values")
        for d in dwells:
            if not math.isfinite(d) or d < 0:
                raise ConfigError("dwell_s", dwell_s, "dwell times must be finite and >= 0")
        trips: list[SCurveTrip] = []
        t = t0_s
        for i in range(len(stops_m) - 1):
            trip = SCurveTrip.plan(stops_m[i], stops_m[i + 1], limits, t0_s=t)
            trips.append(trip)
            t = trip.t_end_s + (dwells[i] if i < n_dw else 0.0)
        return cls(trips)

    @classmethod
    def round_trip(
        cls, start_m: float, target_m: float, limits: DriveLimits, dwell_s: float = 0.0,
        t0_s: float = 0.0,
    ) -> TripSequence:
        """start → target, dwell dwell_s (s), target → start."""
        return cls.through([start_m, target_m, start_m], limits, dwell_s, t0_s)

    @property
    def trips(self) -> list[SCurveTrip]:
        return list(self._trips)

    @property
    def start_m(self) -> float:
        return self._trips[0].start_m

    @property
    def target_m(self) -> float:
        return self._trips[-1].target_m

    @property
    def t0_s(self) -> float:
        return self._trips[0].t0_s

    @property
    def t_end_s(self) -> float:
        return self._trips[-1].t_end_s

    @property
    def duration_s(self) -> float:
        return self.t_end_s - self.t0_s

    @property
    def phases(self) -> list[tuple[float, float, float]]:
        return [ph for tr in self._trips for ph in tr.phases]

    def sample(self, t_s: float) -> State4:
        """(position m, velocity m/s, acceleration m/s², jerk m/s³) at t_s."""
        k = bisect.bisect_right(self._starts, t_s) - 1
        return self._trips[max(k, 0)].sample(t_s)

    def sample_array(
        self, t_s: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        t = np.asarray(t_s, dtype=np.float64)
        k = np.maximum(np.searchsorted(np.asarray(self._starts), t, side="right") - 1, 0)
        outs = [np.empty_like(t) for _ in range(4)]
        for i, tr in enumerate(self._trips):
            mask = k == i
            if np.any(mask):
                for o, r in zip(outs, tr.sample_array(t[mask]), strict=True):
                    o[mask] = r
        return outs[0], outs[1], outs[2], outs[3]
