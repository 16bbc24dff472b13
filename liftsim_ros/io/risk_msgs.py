"""Monitor output topics: ``/twin/risk/resonance``, ``/twin/risk/impact`` and ``/twin/ride_quality``.

Names come from the contract's name schemas; each topic carries one layout, so an index of
``position`` means the same thing in every message of a run.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from sensor_msgs.msg import JointState

from liftsim_ros.contract import CAR_SIDE, frame_of, schema
from liftsim_ros.io.named_vector import named_vector_msg

_RESONANCE = schema("/twin/risk/resonance")
_IMPACT = schema("/twin/risk/impact")


def resonance_risk_msg(t_ns: int, levels: Iterable[tuple[str, str, int]]) -> JointState:
    """/twin/risk/resonance from (section or ``car_side``, plane, level 0..2), in the monitor's fixed order."""
    names, vals = [], []
    for section, plane, level in levels:
        if section == CAR_SIDE:
            names.append(_RESONANCE.name("car_side_level", plane=plane))
        else:
            names.append(_RESONANCE.name("level", section, plane))
        vals.append(float(level))
    return named_vector_msg(t_ns, frame_of("/twin/risk/resonance"), names, vals)


def impact_risk_msg(t_ns: int, sections: Iterable[tuple[str, float, int]]) -> JointState:
    """/twin/risk/impact from (section, margin_m, level 0..2) per monitored section."""
    names, vals = [], []
    for section, margin_m, level in sections:
        names += [_IMPACT.name("margin_m", section), _IMPACT.name("level", section)]
        vals += [float(margin_m), float(level)]
    return named_vector_msg(t_ns, frame_of("/twin/risk/impact"), names, vals)


def ride_quality_msg(t_ns: int, values: Sequence[tuple[str, float]]) -> JointState:
    """/twin/ride_quality from (name with unit, value) of a finished trip."""
    names = [n for n, _ in values]
    return named_vector_msg(t_ns, frame_of("/twin/ride_quality"), names, [v for _, v in values])


__all__ = ["impact_risk_msg", "resonance_risk_msg", "ride_quality_msg"]
