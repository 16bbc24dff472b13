"""``/diagnostics``: plain levels 0..3 (:mod:`liftsim_ros.levels`) <-> ``DiagnosticStatus`` constants,
statuses, arrays."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from liftsim_ros.io.ros_time import header

#: the DiagnosticStatus constants of the plain levels OK, WARN, ERROR, STALE
LEVEL_CONSTANTS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE)


def level_const(level: int) -> bytes:
    """DiagnosticStatus class constant for a plain level 0..3."""
    return LEVEL_CONSTANTS[int(level)]


def level_of(status: DiagnosticStatus) -> int:
    """Plain level 0..3 of a DiagnosticStatus."""
    lv = status.level
    return LEVEL_CONSTANTS.index(lv) if lv in LEVEL_CONSTANTS else int.from_bytes(bytes(lv), "little")


def _kv_str(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def diagnostic_status(
    name: str, level: int, message: str, values: Mapping[str, object] | None = None, hardware_id: str = "liftsim"
) -> DiagnosticStatus:
    """One DiagnosticStatus; ``values`` become KeyValues (floats formatted %.6g)."""
    st = DiagnosticStatus(level=level_const(level), name=name, message=message, hardware_id=hardware_id)
    st.values = [KeyValue(key=str(k), value=_kv_str(v)) for k, v in (values or {}).items()]
    return st


def diagnostics_msg(t_ns: int, statuses: Iterable[DiagnosticStatus]) -> DiagnosticArray:
    return DiagnosticArray(header=header(t_ns), status=list(statuses))


def diagnostic_values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


__all__ = [
    "LEVEL_CONSTANTS",
    "DiagnosticArray",
    "DiagnosticStatus",
    "diagnostic_status",
    "diagnostic_values",
    "diagnostics_msg",
    "level_const",
    "level_of",
]
