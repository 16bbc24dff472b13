"""Reading a named-vector input (JointState names and values) through the contract's name schema.

Known names are returned taken apart; unknown well-formed names are skipped (a newer
publisher's extra fields break no monitor); malformed names and a name/value count
mismatch are :class:`~liftsim_ros.errors.ConfigError` naming the field.
"""

from __future__ import annotations

from collections.abc import Sequence

from liftsim_ros.contract import MalformedName, ParsedName, schema
from liftsim_ros.errors import ConfigError


def check_lengths(names: Sequence[str], values: Sequence[float], what: str) -> None:
    if len(names) != len(values):
        raise ConfigError(f"{what}.position", len(values), f"must have one value per name ({len(names)} names)")
    if len(names) == 0:
        raise ConfigError(f"{what}.name", [], "must not be empty")


def known_names(
    topic: str, names: Sequence[str], values: Sequence[float], what: str
) -> list[tuple[ParsedName, str, float]]:
    """(parsed, name, value) of the names the topic's contract schema knows; unknown well-formed
    names are skipped, a malformed name or a length mismatch is a ConfigError."""
    check_lengths(names, values, what)
    sch = schema(topic)
    out = []
    for name, value in zip(names, values, strict=True):
        try:
            parsed = sch.parse(name)
        except MalformedName:
            rule = "is not a well-formed name ([a-z0-9_] words joined by '/')"
            raise ConfigError(f"{what}.name", name, rule) from None
        if parsed is not None:
            out.append((parsed, name, float(value)))
    return out


__all__ = ["check_lengths", "known_names"]
