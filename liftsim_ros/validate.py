"""The small value checks configuration and settings classes share.

Each raises :class:`~liftsim_ros.errors.ConfigError` naming the field, the value
and the rule. ``bool`` is not a number here (``True`` is not a length).
"""

from __future__ import annotations

import math

from liftsim_ros.errors import ConfigError


def finite(field: str, value: object, source: str | None = None) -> float:
    """``value`` as a float; it must be a finite int or float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(field, value, "must be a finite number", source)
    return float(value)


def positive(field: str, value: object, allow_zero: bool = False, source: str | None = None) -> float:
    """``value`` as a float; finite and > 0 (>= 0 with ``allow_zero``)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    ok = ok and (value >= 0 if allow_zero else value > 0)  # type: ignore[operator]
    if not ok:
        rule = "must be a finite number >= 0" if allow_zero else "must be a finite number > 0"
        raise ConfigError(field, value, rule, source)
    return float(value)  # type: ignore[arg-type]


__all__ = ["finite", "positive"]
