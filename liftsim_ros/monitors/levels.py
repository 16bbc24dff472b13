"""Alarm levels with hysteresis: a small state machine shared by every monitor.

A monitor reduces what it watches to one scalar per item (a relative detuning,
a clearance margin fraction) and feeds it, with the time, to a
:class:`HysteresisLevel`. The level is one of :data:`OK`, :data:`WARN`,
:data:`ERROR` (the integers 0, 1, 2 published on ``/twin/risk/*``; nodes map
them to ``DiagnosticStatus`` constants).

Rules (``higher_is_worse=True``; with ``False`` every comparison is mirrored):

- **escalation is immediate**: ``value >= error_enter`` gives ERROR, else
  ``value >= warn_enter`` gives at least WARN;
- a level is **held** while the value stays beyond its exit threshold
  (ERROR while ``value > error_exit``, WARN or worse while ``value > warn_exit``),
  so a value chattering around an enter threshold does not chatter the level;
- **de-escalation waits for the minimum dwell**: a lower level is taken only
  once the current level has been held for at least ``min_dwell_s``.

Time is injected (``t_s``, seconds on any monotonic clock); a clock that jumps
backwards (a replayed bag restarting) restarts the dwell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liftsim_ros.errors import ConfigError
from liftsim_ros.levels import ERROR, LEVEL_NAMES, OK, WARN, level_name
from liftsim_ros.validate import finite as _finite


@dataclass(frozen=True)
class LevelThresholds:
    """Enter/exit thresholds of WARN and ERROR and the minimum dwell (s) before de-escalating.

    With ``higher_is_worse`` the rule is ``warn_exit <= warn_enter <= error_enter``
    and ``error_exit <= error_enter`` (mirrored otherwise); :meth:`validated`
    checks it and names the offending field.
    """

    warn_enter: float
    warn_exit: float
    error_enter: float
    error_exit: float
    min_dwell_s: float = 0.0
    higher_is_worse: bool = True

    def validated(self, prefix: str = "") -> LevelThresholds:
        p = f"{prefix}." if prefix else ""
        we = _finite(f"{p}warn_enter", self.warn_enter)
        wx = _finite(f"{p}warn_exit", self.warn_exit)
        ee = _finite(f"{p}error_enter", self.error_enter)
        ex = _finite(f"{p}error_exit", self.error_exit)
        dwell = _finite(f"{p}min_dwell_s", self.min_dwell_s)
        if dwell < 0.0:
            raise ConfigError(f"{p}min_dwell_s", self.min_dwell_s, "must be >= 0")
        s = 1.0 if self.higher_is_worse else -1.0
        word = "<=" if self.higher_is_worse else ">="
        if s * wx > s * we:
            raise ConfigError(f"{p}warn_exit", wx, f"must be {word} warn_enter = {we} (hysteresis)")
        if s * we > s * ee:
            raise ConfigError(f"{p}warn_enter", we, f"must be {word} error_enter = {ee}")
        if s * ex > s * ee:
            raise ConfigError(f"{p}error_exit", ex, f"must be {word} error_enter = {ee} (hysteresis)")
        return self


class HysteresisLevel:
    """OK/WARN/ERROR of one watched scalar (see the module docstring for the rules)."""

    def __init__(self, thresholds: LevelThresholds):
        self.th = thresholds.validated()
        self._sign = 1.0 if thresholds.higher_is_worse else -1.0
        self.level = OK
        self.since_s: float | None = None  # when the current level was entered
        self.last_t_s: float | None = None
        self.changed = False  # did the last update change the level
        self.transitions = 0

    def reset(self) -> None:
        self.level, self.since_s, self.last_t_s, self.changed = OK, None, None, False

    def _target(self, value: float) -> int:
        s, th = self._sign, self.th
        v = s * value
        if v >= s * th.error_enter:
            return ERROR
        held = OK
        if self.level == ERROR and v > s * th.error_exit:
            held = ERROR
        elif self.level >= WARN and v > s * th.warn_exit:
            held = WARN
        if v >= s * th.warn_enter:
            return max(WARN, held)
        return held

    def update(self, t_s: float, value: float) -> int:
        """Feed one value at time ``t_s`` (s); returns the level. ``value`` may be ±inf, not NaN."""
        if isinstance(value, float) and math.isnan(value):
            raise ConfigError("value", value, "must not be NaN (reject the input before the level)")
        if self.since_s is None or self.last_t_s is None or t_s < self.last_t_s:
            self.since_s = t_s
        self.last_t_s = t_s
        target = self._target(value)
        old = self.level
        if target > old or (target < old and t_s - self.since_s >= self.th.min_dwell_s):
            self.level = target
            self.since_s = t_s
        self.changed = self.level != old
        if self.changed:
            self.transitions += 1
        return self.level


__all__ = ["ERROR", "LEVEL_NAMES", "OK", "WARN", "HysteresisLevel", "LevelThresholds", "level_name"]
