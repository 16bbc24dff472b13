"""Validation of values arriving at the graph's edge (ROS subscriptions, zenoh ingress).

Pure functions and small counters, no middleware: the nodes and ``bridge/`` call the
same rules so a value refused on the ROS graph is refused when it comes over Zenoh.
Each check returns a :class:`Verdict` (``accepted``, the value to use, a reason code
and a message naming the field, the value and the rule); :class:`RejectCounts`
counts verdicts per reason code for ``/diagnostics``.

Rules
-----
- **time fields** (``builtin_interfaces/Time`` and ``Duration``): ``sec`` within int32
  (``Time.sec`` >= 0, as ROS stamps are), ``nanosec`` in [0, 1e9) (the wire type is
  uint32, so 4e9 fits the message but is not a valid nanosecond count);
- **future stamps**: a stamp more than ``tolerance_ns`` ahead of the receiver's clock is
  rejected (code ``future``) and must never become a reference (validators keep their
  reference untouched on any reject);
- **durations**: a planned duration (s) must be finite, >= 0 and representable as a
  ``Duration`` (``sec`` <= int32 max), else ``duration_range``;
- **speed limit** (m/s): finite, >= ``min_m_s`` (below: rejected), <= ``rated_m_s``
  (above: capped to the rated speed, action ``capped``);
- **car target** (m): finite, in [0, travel].
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from liftsim_ros.timeunits import NS_PER_S

INT32_MAX = 2**31 - 1
INT32_MIN = -(2**31)
UINT32_MAX = 2**32 - 1
#: largest duration (s) a builtin_interfaces/Duration carries
MAX_DURATION_S = float(INT32_MAX)

# reason codes
OK = "ok"
CAPPED = "capped"
NON_FINITE = "non_finite"
BELOW_MIN = "below_min"
OUT_OF_RANGE = "out_of_range"
SEC_RANGE = "sec_range"
NANOSEC_RANGE = "nanosec_range"
FUTURE = "future"
DURATION_RANGE = "duration_range"


@dataclass(frozen=True)
class Verdict:
    """Outcome of a check: ``accepted`` (use ``value``), ``code`` (``ok``, ``capped`` or a
    reject code), ``message`` ("" when ok; else field = value: rule, and what was done)."""

    accepted: bool
    value: float | int
    code: str = OK
    message: str = ""

    @property
    def capped(self) -> bool:
        return self.code == CAPPED


def _ok(value: float | int) -> Verdict:
    return Verdict(True, value)


def _reject(value: float | int, code: str, message: str) -> Verdict:
    return Verdict(False, value, code, message)


class RejectCounts:
    """Verdict counts per reason code (``ok`` and ``capped`` included) for diagnostics."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.last_message = ""

    def add(self, v: Verdict) -> Verdict:
        self.counts[v.code] += 1
        if v.message:
            self.last_message = v.message
        return v

    @property
    def rejected(self) -> int:
        return sum(n for k, n in self.counts.items() if k not in (OK, CAPPED))

    def values(self, prefix: str = "rejected_") -> dict[str, int]:
        """Per-reason counts of rejects (and ``capped``) as ``{prefix + code: n}``."""
        return {(k if k == CAPPED else prefix + k): n for k, n in sorted(self.counts.items()) if k != OK}


# -- time ------------------------------------------------------------------------


def check_time_fields(sec: int, nanosec: int, field: str = "header.stamp", allow_negative: bool = False) -> Verdict:
    """A builtin_interfaces/Time (or Duration with ``allow_negative``): sec within int32
    (>= 0 for a stamp), nanosec in [0, 1e9). The accepted value is the time in integer ns."""
    sec, nanosec = int(sec), int(nanosec)
    lo = INT32_MIN if allow_negative else 0
    if not lo <= sec <= INT32_MAX:
        return _reject(sec, SEC_RANGE, f"{field}.sec = {sec}: must be in [{lo}, {INT32_MAX}] (int32); dropped")
    if not 0 <= nanosec < NS_PER_S:
        return _reject(nanosec, NANOSEC_RANGE, f"{field}.nanosec = {nanosec}: must be in [0, 999999999]; dropped")
    return _ok(sec * NS_PER_S + nanosec)


def check_stamp(stamp: object, field: str = "header.stamp") -> Verdict:
    """:func:`check_time_fields` of a message stamp (anything with ``sec`` and ``nanosec``)."""
    return check_time_fields(int(stamp.sec), int(stamp.nanosec), field)  # type: ignore[attr-defined]


def check_not_future(t_ns: int, now_ns: int, tolerance_ns: int, field: str = "header.stamp") -> Verdict:
    """Reject a stamp more than tolerance_ns ahead of the receiver's clock now_ns (all int ns)."""
    ahead = int(t_ns) - int(now_ns)
    if ahead > tolerance_ns:
        return _reject(
            t_ns,
            FUTURE,
            f"{field} = {t_ns} ns: {ahead / NS_PER_S:.6g} s ahead of the clock "
            f"(tolerance {tolerance_ns / NS_PER_S:g} s); dropped, not used as a reference",
        )
    return _ok(t_ns)


def check_duration_s(d_s: float, field: str = "duration_s") -> Verdict:
    """A duration (s) that must fit builtin_interfaces/Duration: finite, in [0, int32 max] s."""
    d = float(d_s)
    if not math.isfinite(d):
        return _reject(d, NON_FINITE, f"{field} = {d!r}: must be finite; dropped")
    if not 0.0 <= d <= MAX_DURATION_S:
        return _reject(d, DURATION_RANGE, f"{field} = {d:.6g} s: must be in [0, {INT32_MAX}] s (Duration.sec int32)")
    return _ok(d)


# -- drive -----------------------------------------------------------------------


def check_speed_limit(v_m_s: float, min_m_s: float, rated_m_s: float, field: str = "/drive/speed_limit") -> Verdict:
    """A speed limit (m/s): non-finite or below min_m_s rejected; above rated_m_s capped to it."""
    v = float(v_m_s)
    if not math.isfinite(v):
        return _reject(v, NON_FINITE, f"{field} = {v!r}: must be a finite speed in m/s; ignored, limit unchanged")
    if v < min_m_s:
        return _reject(
            v, BELOW_MIN, f"{field} = {v:.6g} m/s: below the minimum {min_m_s:g} m/s; ignored, limit unchanged"
        )
    if v > rated_m_s:
        return Verdict(
            True, rated_m_s, CAPPED, f"{field} = {v:.6g} m/s: above the rated speed; capped to {rated_m_s:g} m/s"
        )
    return _ok(v)


def check_target_m(x_m: float, travel_m: float, field: str = "/drive/command") -> Verdict:
    """A car target height (m): finite, in [0, travel_m]."""
    x = float(x_m)
    if not math.isfinite(x) or not 0.0 <= x <= travel_m:
        return _reject(
            x,
            NON_FINITE if not math.isfinite(x) else OUT_OF_RANGE,
            f"{field} = {x!r}: car outside the shaft: must be a finite height in [0, {travel_m:g}] m; ignored",
        )
    return _ok(x)


__all__ = [
    "CAPPED", "DURATION_RANGE", "FUTURE", "INT32_MAX", "MAX_DURATION_S", "NANOSEC_RANGE", "NON_FINITE", "OK",
    "OUT_OF_RANGE", "SEC_RANGE", "RejectCounts", "Verdict", "check_duration_s", "check_not_future",
    "check_speed_limit", "check_stamp", "check_target_m", "check_time_fields",
]  # fmt: skip
