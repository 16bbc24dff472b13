"""Seed 001's vertical n:1 model: its parameters from a mapping or a YAML file (strict reading,
errors naming the field and the rule).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

from liftsim_ros.errors import ConfigError
from liftsim_ros.physics.vertical_parameters import (
    BrakeBufferParams,
    CompensationParams,
    DiverterPulley,
    InstallationParams,
    MassParams,
    MountParams,
    PassengerParams,
    RopingParams,
    VerticalParams,
)

# --------------------------------------------------------------------------- config loading

_SECTIONS: dict[str, type] = {
    "roping": RopingParams,
    "installation": InstallationParams,
    "masses": MassParams,
    "mounts": MountParams,
    "passengers": PassengerParams,
    "compensation": CompensationParams,
    "brake_buffer": BrakeBufferParams,
}


def _build(cls: type, data: object, where: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(where, data, "must be a mapping")
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}", data[unknown[0]], f"unknown key; expected one of {sorted(names)}")
    kwargs = dict(data)
    if cls is RopingParams and "diverter_pulleys" in kwargs:
        pulleys = kwargs["diverter_pulleys"] or []
        if not isinstance(pulleys, list):
            raise ConfigError(f"{where}.diverter_pulleys", pulleys, "must be a list of mappings")
        kwargs["diverter_pulleys"] = tuple(
            _build(DiverterPulley, p, f"{where}.diverter_pulleys[{i}]") for i, p in enumerate(pulleys)
        )
    for key, value in kwargs.items():
        if isinstance(value, int) and not isinstance(value, bool) and key not in (
            "ratio", "n_ropes", "n_isolation_blocks", "count",
        ):
            kwargs[key] = float(value)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise ConfigError(where, sorted(data), f"missing keys: {exc}") from None


def vertical_params_from_mapping(data: Mapping[str, Any]) -> VerticalParams:
    """Build :class:`VerticalParams` from a mapping of sections (a YAML document's
    ``vertical_model`` block); unknown keys are errors."""
    if not isinstance(data, Mapping):
        raise ConfigError("vertical_model", data, "must be a mapping")
    allowed = {*_SECTIONS, "gravity_m_s2"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(
            f"vertical_model.{unknown[0]}", data[unknown[0]], f"unknown section; expected {sorted(allowed)}"
        )
    kwargs: dict[str, Any] = {}
    for name, cls in _SECTIONS.items():
        if name in data and data[name] is not None:
            kwargs[name] = _build(cls, data[name], f"vertical_model.{name}")
        elif name not in ("compensation", "brake_buffer"):
            raise ConfigError(f"vertical_model.{name}", None, "section is required")
    if "gravity_m_s2" in data:
        kwargs["gravity_m_s2"] = data["gravity_m_s2"]
    return VerticalParams(**kwargs)


def load_vertical_params(path: str | Path) -> VerticalParams:
    """Read a YAML file whose top-level key ``vertical_model`` holds the sections."""
    from liftsim_ros.physics.config import read_yaml

    doc = read_yaml(path)  # strict: UTF-8 text, no duplicate keys; errors name the file and line
    if not isinstance(doc, Mapping) or "vertical_model" not in doc:
        raise ConfigError("vertical_model", None, f"{path}: top-level key 'vertical_model' is required")
    return vertical_params_from_mapping(doc["vertical_model"])

