"""The live twin's health, as plain logic: output stamps, output rate, lag, recovery.

No middleware here; the twin node (or its outputs layer) feeds times in integer
nanoseconds of its own clock and asks for a level.

- :func:`worst_level` is the parent rule of ROS's diagnostic_aggregator: the worst of
  the children (OK < WARN < ERROR); STALE only when every child is STALE, otherwise a
  STALE child counts as ERROR.
- :class:`OutputHealth` never lets a stamp out twice (a stamp not after the last one is
  skipped and counted), measures the output rate over ``window_s`` of the node's clock
  and grades lag: WARN when the rate is below ``rate_warn_fraction`` of nominal or the
  lag exceeds ``lag_warn_s``; ERROR when the lag exceeds ``lag_error_s``.
- :class:`Recovery` decides how the twin restarts after a solver failure: from the last
  good state (finite, physically bounded, taken at least ``good_every_s`` before) the
  first time, from rest when that state failed again within ``retry_window_s``; it
  reports RECOVERING (WARN) until the core has run ``healthy_s`` without failure.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from liftsim_ros.levels import ERROR, OK, STALE, WARN
from liftsim_ros.timeunits import NS_PER_S


def worst_level(levels: Iterable[int]) -> int:
    """Parent level of children levels (diagnostic_aggregator): max of OK/WARN/ERROR; all STALE → STALE;
    some STALE → at least ERROR. No children: OK."""
    ls = [int(x) for x in levels]
    if not ls:
        return OK
    if all(x == STALE for x in ls):
        return STALE
    worst = max(x for x in ls if x != STALE) if any(x != STALE for x in ls) else OK
    if any(x == STALE for x in ls):
        worst = max(worst, ERROR)
    return worst


@dataclass(frozen=True)
class HealthBounds:
    """nominal_rate_hz of the output; window_s (s of the node's clock) of the rate measurement;
    rate_warn_fraction; lag_warn_s < lag_error_s (s)."""

    nominal_rate_hz: float = 100.0
    window_s: float = 5.0
    rate_warn_fraction: float = 0.95
    lag_warn_s: float = 0.1
    lag_error_s: float = 1.0

    def __post_init__(self) -> None:
        from liftsim_ros.errors import ConfigError

        for name in ("nominal_rate_hz", "window_s", "rate_warn_fraction", "lag_warn_s", "lag_error_s"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(name, v, "must be a finite number > 0")
        if self.lag_error_s <= self.lag_warn_s:
            raise ConfigError("lag_error_s", self.lag_error_s, f"must be > lag_warn_s = {self.lag_warn_s}")


class OutputHealth:
    """Output stamps, rate and lag of a periodic publisher (times: int ns of its clock)."""

    def __init__(self, bounds: HealthBounds):
        self.bounds = bounds
        self.last_stamp_ns: int | None = None
        self.skipped_stamps = 0
        self.published = 0
        self._times: deque[int] = deque()
        self._since_ns: int | None = None  # the measurement (re)started here

    def restart(self, now_ns: int) -> None:
        """Start the rate window afresh (core (re)started at now_ns): no rate verdict for window_s."""
        self._times.clear()
        self._since_ns = int(now_ns)

    def admit(self, stamp_ns: int) -> bool:
        """True if stamp_ns is after the last stamp let out (then publish it and call :meth:`sent`);
        False: skip it (counted in skipped_stamps)."""
        if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
            self.skipped_stamps += 1
            return False
        return True

    def sent(self, stamp_ns: int, now_ns: int) -> None:
        """A message with stamp_ns went out at now_ns (the node's clock)."""
        self.last_stamp_ns = int(stamp_ns)
        self.published += 1
        self._times.append(int(now_ns))
        self._trim(now_ns)

    def _trim(self, now_ns: int) -> None:
        lim = now_ns - round(self.bounds.window_s * NS_PER_S)
        while self._times and self._times[0] <= lim:
            self._times.popleft()

    def rate_hz(self, now_ns: int) -> float | None:
        """Output rate over the last window_s (Hz); None until window_s has passed since the (re)start."""
        if self._since_ns is None or now_ns - self._since_ns < round(self.bounds.window_s * NS_PER_S):
            return None
        self._trim(now_ns)
        return len(self._times) / self.bounds.window_s

    def grade(self, now_ns: int, lag_s: float) -> tuple[int, str, dict[str, object]]:
        """(level, reason, key-values) from the rate and the lag (s)."""
        b = self.bounds
        rate = self.rate_hz(now_ns)
        values: dict[str, object] = {
            "output_rate_hz": rate if rate is not None else "-",
            "nominal_rate_hz": b.nominal_rate_hz,
            "skipped_stamps": self.skipped_stamps,
            "lag_warn_s": b.lag_warn_s,
            "lag_error_s": b.lag_error_s,
        }
        if lag_s > b.lag_error_s:
            return ERROR, f"lag {lag_s:.3f} s exceeds lag_error_s = {b.lag_error_s:g} s", values
        reasons = []
        if lag_s > b.lag_warn_s:
            reasons.append(f"lag {lag_s:.3f} s exceeds lag_warn_s = {b.lag_warn_s:g} s")
        if rate is not None and rate < b.rate_warn_fraction * b.nominal_rate_hz:
            reasons.append(
                f"output rate {rate:.1f} Hz over {b.window_s:g} s below "
                f"{100 * b.rate_warn_fraction:.0f} % of {b.nominal_rate_hz:g} Hz"
            )
        if reasons:
            return WARN, "; ".join(reasons), values
        return OK, "", values


def state_is_good(q: np.ndarray, v: np.ndarray, max_abs: float = 1e3) -> bool:
    """A state worth restarting from: finite and every entry within ±max_abs (SI units)."""
    return bool(np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.max(np.abs(q), initial=0.0) <= max_abs
                and np.max(np.abs(v), initial=0.0) <= max_abs)  # fmt: skip


class Recovery:
    """Restart policy after solver failures (times: s of the core's clock or the node's clock).

    Call :meth:`keep` with the state regularly while the core is healthy, :meth:`failed` on a
    failure, :meth:`restart_from` to learn what to restart from ("last good state" with its (t,
    q, v), or "rest"), :meth:`restarted` after the restart, and :meth:`level` for the status.
    """

    def __init__(self, good_every_s: float = 1.0, retry_window_s: float = 5.0, healthy_s: float = 2.0,
                 retry_every_s: float = 1.0):  # fmt: skip
        self.good_every_s = good_every_s
        self.retry_window_s = retry_window_s
        self.healthy_s = healthy_s
        self.retry_every_s = retry_every_s
        self._good: list[tuple[float, np.ndarray, np.ndarray]] = []  # the two newest, oldest first
        self.failures = 0
        self.restarts = {"last good state": 0, "rest": 0}
        self.last_error = ""
        self.failed_at_s: float | None = None
        self.restarted_at_s: float | None = None
        self.restarted_from = ""
        self._last_from_good_s: float | None = None

    def keep(self, t_s: float, q: np.ndarray, v: np.ndarray) -> None:
        """Offer the current (healthy) state; kept every good_every_s."""
        if self._good and t_s - self._good[-1][0] < self.good_every_s:
            return
        if state_is_good(q, v):
            self._good = [*self._good[-1:], (t_s, q.copy(), v.copy())]

    def failed(self, t_s: float, error: str) -> None:
        self.failures += 1
        self.last_error = error
        self.failed_at_s = t_s

    @property
    def failing(self) -> bool:
        return self.failed_at_s is not None

    def may_retry(self, t_s: float) -> bool:
        """A restart is due (failing, and retry_every_s since the failure)."""
        return self.failed_at_s is not None and t_s - self.failed_at_s >= self.retry_every_s

    def restart_from(self, t_s: float) -> tuple[str, tuple[float, np.ndarray, np.ndarray] | None]:
        """("last good state", (t, q, v)) or ("rest", None). The last good state is the older kept one
        (at least good_every_s before the failure); it is not used again if a restart from a good
        state failed within retry_window_s."""
        recent = self._last_from_good_s is not None and t_s - self._last_from_good_s < self.retry_window_s
        if self._good and not recent:
            return "last good state", self._good[0]
        return "rest", None

    def restarted(self, t_s: float, source: str) -> None:
        self.restarts[source] += 1
        self.restarted_from = source
        self.restarted_at_s = t_s
        self.failed_at_s = None
        if source == "last good state":
            self._last_from_good_s = t_s
        self._good = []

    def recovering(self, t_s: float) -> bool:
        """Restarted less than healthy_s ago."""
        return self.restarted_at_s is not None and t_s - self.restarted_at_s < self.healthy_s

    def values(self) -> dict[str, object]:
        return {
            "solver_failures": self.failures,
            "restarts_from_last_good_state": self.restarts["last good state"],
            "restarts_from_rest": self.restarts["rest"],
            "last_solver_error": self.last_error or "-",
        }


__all__ = ["HealthBounds", "OutputHealth", "Recovery", "state_is_good", "worst_level"]
