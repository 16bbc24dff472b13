"""``sensor_msgs/JointState`` as a stamped, named float vector (names carry the quantity and unit).

Readers look values up by name, never by index, so extra names are tolerated. The
``<section>/<plane>/<key>`` grid helpers index arrays ``[plane, section]`` in the
contract's order (:data:`~liftsim_ros.contract.PLANES`, :data:`~liftsim_ros.contract.SECTIONS`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from sensor_msgs.msg import JointState

from liftsim_ros.contract import PLANES, SECTIONS, NameSchema
from liftsim_ros.io.ros_time import header

#: a short float vector: a sequence or a 1-D array
Vec = Sequence[float] | np.ndarray


def named_vector_msg(
    t_ns: int,
    frame_id: str,
    names: Sequence[str],
    position: Iterable[float],
    velocity: Iterable[float] | None = None,
    effort: Iterable[float] | None = None,
) -> JointState:
    """A JointState used as a stamped, named float vector."""
    msg = JointState(header=header(t_ns, frame_id))
    msg.name = list(names)
    msg.position = [float(x) for x in position]
    if len(msg.position) != len(msg.name):
        raise ValueError(f"named vector: {len(msg.name)} names but {len(msg.position)} positions")
    if velocity is not None:
        msg.velocity = [float(x) for x in velocity]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg


def named_values(msg: JointState, field: str = "position") -> dict[str, float]:
    """name -> value of a JointState's ``position`` (or ``velocity``/``effort``)."""
    vals = list(getattr(msg, field))
    return {n: float(v) for n, v in zip(msg.name, vals, strict=False)}


def grid(values: Mapping[str, float], names: Sequence[Sequence[str]]) -> np.ndarray:
    """values[name] over a grid of names (NaN where a name is absent)."""
    return np.array([[values.get(n, math.nan) for n in row] for row in names])


def per_section_plane(schema: NameSchema, key: str) -> list[list[str]]:
    """names[plane][section] of one ``{section}/{plane}/...`` pattern of a topic's name schema."""
    return [[schema.name(key, s, p) for s in SECTIONS] for p in PLANES]


def plane_section_grids(schema: NameSchema, grids: tuple[tuple[str, np.ndarray], ...]) -> tuple[list[str], list[float]]:
    """Names (pattern ``key`` of the schema, per section and plane) and values of (2 planes, 4 sections)
    arrays, key by key."""
    names: list[str] = []
    vals: list[float] = []
    for key, arr in grids:
        a = np.asarray(arr, dtype=float).reshape(2, len(SECTIONS))
        for p, row in enumerate(per_section_plane(schema, key)):
            names += row
            vals += [float(x) for x in a[p]]
    return names, vals


__all__ = [
    "Vec",
    "grid",
    "named_values",
    "named_vector_msg",
    "per_section_plane",
    "plane_section_grids",
]
