"""Diagnostic levels as plain integers, the one definition every layer uses.

Library code (monitors, the outputs layer, the recorder logic) works with the ints
0..3; the ROS edge (:mod:`liftsim_ros.io.diagnostics_msgs`) maps them to the
``diagnostic_msgs/DiagnosticStatus`` byte constants. ``/twin/risk/*`` carries
OK/WARN/ERROR as 0/1/2.
"""

from __future__ import annotations

OK = 0
WARN = 1
ERROR = 2
STALE = 3
LEVEL_NAMES = ("OK", "WARN", "ERROR", "STALE")


def level_name(level: int) -> str:
    """``"OK"``, ``"WARN"``, ``"ERROR"`` or ``"STALE"`` of a plain level."""
    return LEVEL_NAMES[int(level)]


__all__ = ["ERROR", "LEVEL_NAMES", "OK", "STALE", "WARN", "level_name"]
