"""Time units at the I/O edge: integer nanoseconds in messages and bags, float seconds inside."""

from __future__ import annotations

#: nanoseconds per second
NS_PER_S = 1_000_000_000


def s_to_ns(t_s: float) -> int:
    """Integer nanoseconds of a time in seconds (rounded to the nearest ns)."""
    return round(t_s * NS_PER_S)


def ns_to_s(t_ns: int) -> float:
    """Seconds (float) of integer nanoseconds."""
    return t_ns / NS_PER_S


__all__ = ["NS_PER_S", "ns_to_s", "s_to_ns"]
