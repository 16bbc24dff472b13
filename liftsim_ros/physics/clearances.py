"""The installation's rope clearances per section and direction (``installation.clearances``).

Plain configuration data, validated by :func:`parse_clearances`; the impact monitor
(:mod:`liftsim_ros.monitors.impact`) compares the rope displacement with it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from liftsim_ros.contract import SECTIONS
from liftsim_ros.errors import ConfigError


@dataclass(frozen=True)
class SectionClearance:
    """Clearances of one rope section (m); ``None`` = that obstacle is not present."""

    in_plane_m: float
    out_of_plane_m: float
    neighbour_rope_m: float | None = None
    travelling_cable_m: float | None = None

    def directions(self) -> list[tuple[str, float]]:
        """(direction, clearance_m) of every configured direction."""
        out = [("in_plane", self.in_plane_m), ("out_of_plane", self.out_of_plane_m)]
        if self.neighbour_rope_m is not None:
            out.append(("neighbour_rope", self.neighbour_rope_m))
        if self.travelling_cable_m is not None:
            out.append(("travelling_cable", self.travelling_cable_m))
        return out


@dataclass(frozen=True)
class Clearances:
    """The installation's clearances per section; a section left ``None`` is not monitored."""

    susp_car: SectionClearance | None = None
    comp_car: SectionClearance | None = None
    comp_cw: SectionClearance | None = None
    susp_cw: SectionClearance | None = None

    def of(self, section: str) -> SectionClearance | None:
        if section not in SECTIONS:
            raise KeyError(section)
        value: SectionClearance | None = getattr(self, section)
        return value

    def items(self) -> list[tuple[str, SectionClearance]]:
        return [(s, c) for s in SECTIONS if (c := self.of(s)) is not None]


_REQUIRED = ("in_plane_m", "out_of_plane_m")
_OPTIONAL = ("neighbour_rope_m", "travelling_cable_m")
_QUANTITY = re.compile(r"^\s*([-+0-9.eE]+)\s*m\s*$")


def _length(field_name: str, value: Any, source: str | None) -> float:
    if isinstance(value, str):
        m = _QUANTITY.match(value)
        if m is None:
            raise ConfigError(field_name, value, "must be a length in m (a number, or a string like '0.6 m')", source)
        value = m.group(1)
    if isinstance(value, bool):
        raise ConfigError(field_name, value, "must be a number (m)", source)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field_name, value, "must be a number (m)", source) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(field_name, value, "must be a finite clearance > 0 m", source)
    return v


def parse_clearances(
    data: Mapping[str, Any] | None, path: str = "installation.clearances", source: str | None = None
) -> Clearances:
    """Validate the ``installation.clearances`` mapping.

    Format::

        clearances:
          susp_car: {in_plane_m: 0.6, out_of_plane_m: 0.4, travelling_cable_m: 0.3}
          comp_car: {in_plane_m: 0.5, out_of_plane_m: 0.4}
          comp_cw:  {in_plane_m: 0.5, out_of_plane_m: 0.4}
          susp_cw:  {in_plane_m: 0.6, out_of_plane_m: 0.4, neighbour_rope_m: 0.25}

    Keys are sections of the contract; ``in_plane_m`` and ``out_of_plane_m`` are
    required, ``neighbour_rope_m`` and ``travelling_cable_m`` optional; every
    value a length > 0 m. Unknown keys are errors. At least one section.
    """
    if not isinstance(data, Mapping) or not data:
        raise ConfigError(path, data, f"must be a non-empty mapping of sections {SECTIONS}", source)
    out: dict[str, SectionClearance] = {}
    for sec, body in data.items():
        where = f"{path}.{sec}"
        if sec not in SECTIONS:
            raise ConfigError(path, sec, f"unknown section; must be one of {SECTIONS}", source)
        if not isinstance(body, Mapping):
            raise ConfigError(where, body, f"must be a mapping with {_REQUIRED} and optionally {_OPTIONAL}", source)
        for key in body:
            if key not in _REQUIRED + _OPTIONAL:
                raise ConfigError(f"{where}.{key}", body[key], f"unknown key; allowed {_REQUIRED + _OPTIONAL}", source)
        for key in _REQUIRED:
            if key not in body:
                raise ConfigError(f"{where}.{key}", None, "is required", source)
        vals = {k: _length(f"{where}.{k}", body[k], source) for k in _REQUIRED + _OPTIONAL if k in body}
        out[sec] = SectionClearance(**vals)
    return Clearances(**out)


__all__ = ["Clearances", "SectionClearance", "parse_clearances"]
