"""The contract of names (issue 10.4): writers build names from the per-topic schemas, readers read
through them, skip well-formed names they do not know and reject only malformed ones."""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros import contract
from liftsim_ros.contract import PLANES, SECTIONS, MalformedName, schema
from liftsim_ros.io import messages as m

RNG = np.random.default_rng(7)


def _writers() -> dict[str, object]:
    g = RNG.uniform(0.1, 1.0, (2, 4))
    return {
        "/twin/rope/envelope": m.envelope_msg(5, g, -g, 2 * g, g[0]),
        "/twin/rope/frequencies": m.frequencies_msg(5, RNG.uniform(0.1, 9, (2, 4, 3)), RNG.uniform(0.1, 1, (2, 4)),
                                                    RNG.uniform(1, 9, 3)),
        "/twin/forecast": m.forecast_msg(5, g, 10 * g, 100 * g),
        "/twin/rope/modal_state": m.modal_state_msg(5, RNG.normal(size=(2, 4, 3)), RNG.normal(size=(2, 4, 3))),
        "/building/sway/estimate": m.sway_estimate_msg(5, (0.3, 0.25), (0.9, 0.35), True),
        "/building/sway/state": m.sway_state_msg(5, RNG.normal(size=(2, 3))),
        "/drive/encoder": m.encoder_msg(5, 12.0, 1.5),
        "/twin/risk/resonance": m.resonance_risk_msg(5, [(s, p, 1) for s in SECTIONS for p in PLANES]
                                                      + [("car_side", p, 2) for p in PLANES]),
        "/twin/risk/impact": m.impact_risk_msg(5, [(s, 0.1, 0) for s in SECTIONS]),
    }


@pytest.mark.parametrize("topic", sorted(contract.SCHEMAS))
def test_every_written_name_is_known_to_its_schema(topic: str) -> None:
    msg = _writers()[topic]
    names = list(msg.name)  # type: ignore[attr-defined]
    assert names and all(schema(topic).parse(n) is not None for n in names)
    assert len(set(names)) == len(names)


def test_unknown_names_are_skipped_malformed_rejected() -> None:
    sch = schema("/twin/rope/envelope")
    assert sch.parse("susp_car/in_plane/worst_rate_m_s") is None  # a newer field
    assert sch.parse("pit/in_plane/worst_m") is None  # a section this contract does not have
    for bad in ("", "Susp_car/in_plane/worst_m", "susp_car//worst_m", "susp car/worst_m", "/susp_car/worst_m"):
        with pytest.raises(MalformedName):
            sch.parse(bad)


def test_io_readers_tolerate_unknown_names() -> None:
    """A newer publisher adds names: the io readers return exactly what they returned without them."""
    w = _writers()
    for topic, reader in (("/twin/rope/envelope", m.envelope_from_msg), ("/twin/forecast", m.forecast_from_msg),
                          ("/twin/rope/frequencies", m.frequencies_from_msg)):  # fmt: skip
        msg = w[topic]
        base = reader(msg)  # type: ignore[operator]
        msg.name = [*msg.name, "susp_car/in_plane/extra_m", "vertical/f1_damping_ratio"]  # type: ignore[attr-defined]
        msg.position = [*msg.position, 9.0, 0.5]  # type: ignore[attr-defined]
        more = reader(msg)  # type: ignore[operator]
        for a, b in zip(vars(base).values(), vars(more).values(), strict=True):
            np.testing.assert_array_equal(a, b)
    est = w["/building/sway/estimate"]
    est.name = [*est.name, "in_plane/damping_ratio"]  # type: ignore[attr-defined]
    est.position = [*est.position, 0.02]  # type: ignore[attr-defined]
    e = m.sway_estimate_from_msg(est)  # type: ignore[arg-type]
    assert e.valid and e.freq_hz == (0.3, 0.25) and e.amplitude_m == (0.9, 0.35)


def test_one_topic_one_layout() -> None:
    """Each risk topic's names have one shape (no monitor prefixes): an index means one thing."""
    w = _writers()
    res = [schema("/twin/risk/resonance").parse(n) for n in w["/twin/risk/resonance"].name]  # type: ignore[attr-defined]
    imp = [schema("/twin/risk/impact").parse(n) for n in w["/twin/risk/impact"].name]  # type: ignore[attr-defined]
    assert {p.key for p in res if p} == {"level", "car_side_level"}
    assert {p.key for p in imp if p} == {"margin_m", "level"}
    assert schema("/twin/risk/impact").parse("comp_cw/in_plane/level") is None  # a resonance name is not impact's
