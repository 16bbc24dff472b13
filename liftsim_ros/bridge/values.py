"""Checks on the decoded values ingress forwards: the graph's edge rules applied to Zenoh input.

The rules are :mod:`liftsim_ros.monitors.input_checks` (the same ones the nodes apply to
their ROS subscriptions), so a value refused on the ROS graph is refused when it arrives
over Zenoh, and counted under the same reason code:

- every ``builtin_interfaces/Time`` field: ``sec`` in int32 (>= 0), ``nanosec`` in
  [0, 1e9) (``sec_range`` / ``nanosec_range``); every ``Duration`` likewise (sec may be < 0);
- every ``header.stamp`` (and a gateway sample's ``stamp_ns``): at most ``tolerance_ns``
  ahead of the receiver's wall clock (``future``), so a stamp from the future is never
  forwarded to become a validator's reference;
- every ``float``/``double`` (scalars, arrays, sequences, nested messages): finite
  (``non_finite``) and ``|x| <= max_abs`` (``out_of_range``), or inside a key's
  :class:`~liftsim_ros.bridge.config.ValueBound` when one matches the key.

No middleware: messages are walked through ``get_fields_and_field_types()``, which every
rclpy message class has; tests use small stand-ins.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from liftsim_ros.bridge.config import DEFAULT_MAX_ABS_VALUE as DEFAULT_MAX_ABS
from liftsim_ros.bridge.config import ValueBound
from liftsim_ros.monitors import input_checks as ic

#: how far ahead of the receiver's clock a stamp may be by default (clock skew between hosts), ns
DEFAULT_FUTURE_TOLERANCE_NS = 250_000_000
#: nested message depth walked at most (ROS messages are shallow; this stops a cycle)
_MAX_DEPTH = 16

_FLOAT_TYPES = ("double", "float")
_TIME = "builtin_interfaces/Time"
_DURATION = "builtin_interfaces/Duration"


def check_sample_stamp(stamp_ns: int, now_ns: int, tolerance_ns: int, field: str = "stamp_ns") -> ic.Verdict:
    """A gateway sample's stamp (int ns since the epoch): a valid Time, not ahead of the clock."""
    sec, nanosec = divmod(int(stamp_ns), ic.NS_PER_S)
    v = ic.check_time_fields(sec, nanosec, field)
    if not v.accepted:
        return v
    return ic.check_not_future(int(stamp_ns), now_ns, tolerance_ns, field)


def _number(x: float, field: str, lo: float, hi: float) -> ic.Verdict | None:
    v = float(x)
    if not math.isfinite(v):
        return ic.Verdict(False, v, ic.NON_FINITE, f"{field} = {v!r}: must be finite; dropped")
    if not lo <= v <= hi:
        return ic.Verdict(False, v, ic.OUT_OF_RANGE, f"{field} = {v:.6g}: must be in [{lo:g}, {hi:g}]; dropped")
    return None


def _elements(type_name: str) -> tuple[str, bool]:
    """(element type, is a collection) of a field type such as ``sequence<double, 3>`` or ``double[9]``."""
    if type_name.startswith("sequence<"):
        return type_name[len("sequence<") :].rstrip(">").split(",")[0].strip(), True
    if type_name.endswith("]") and "[" in type_name:
        return type_name[: type_name.index("[")], True
    return type_name, False


def check_message(
    msg: Any,
    now_ns: int,
    *,
    tolerance_ns: int = DEFAULT_FUTURE_TOLERANCE_NS,
    max_abs: float = DEFAULT_MAX_ABS,
    bound: tuple[float, float] | None = None,
) -> ic.Verdict:
    """The first rule ``msg`` (an rclpy message) breaks, or an accepted Verdict."""
    lo, hi = bound if bound is not None else (-max_abs, max_abs)
    bad = _walk(msg, "", 0, now_ns, tolerance_ns, lo, hi)
    return bad if bad is not None else ic.Verdict(True, 0)


def _walk(msg: Any, path: str, depth: int, now_ns: int, tol_ns: int, lo: float, hi: float) -> ic.Verdict | None:
    fields = getattr(type(msg), "get_fields_and_field_types", None)
    if fields is None or depth > _MAX_DEPTH:
        return None
    for name, type_name in fields().items():
        value = getattr(msg, name)
        field = f"{path}.{name}" if path else name
        elem, many = _elements(type_name)
        items: Iterable[Any] = value if many else (value,)
        for i, item in enumerate(items):
            where = f"{field}[{i}]" if many else field
            if elem in _FLOAT_TYPES:
                bad = _number(item, where, lo, hi)
            elif elem in (_TIME, _DURATION):
                bad = _time(item, where, elem == _DURATION, name == "stamp" and path.endswith("header"), now_ns, tol_ns)
            elif "/" in elem:
                bad = _walk(item, where, depth + 1, now_ns, tol_ns, lo, hi)
            else:
                bad = None  # integers, strings, bools: their wire types bound them
            if bad is not None:
                return bad
    return None


def _time(t: Any, field: str, duration: bool, is_stamp: bool, now_ns: int, tol_ns: int) -> ic.Verdict | None:
    v = ic.check_time_fields(int(t.sec), int(t.nanosec), field, allow_negative=duration)
    if not v.accepted:
        return v
    if is_stamp:
        f = ic.check_not_future(int(v.value), now_ns, tol_ns, field)
        if not f.accepted:
            return f
    return None


__all__ = ["DEFAULT_FUTURE_TOLERANCE_NS", "DEFAULT_MAX_ABS", "ValueBound", "check_message", "check_sample_stamp"]
