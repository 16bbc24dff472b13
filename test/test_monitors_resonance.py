"""Resonance monitor logic: primary, parametric and 2:1 autoparametric conditions with known answers."""

from __future__ import annotations

import math

import pytest

from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.levels import ERROR, OK, WARN
from liftsim_ros.monitors.resonance import (
    ResonanceMonitor,
    ResonanceSettings,
    RopeFrequencies,
    SwayEstimate,
    closest_condition,
    parse_frequencies,
    parse_sway_estimate,
    status_values,
)

F_SWAY = 0.30


def _freqs(hz: float, section: str = "comp_car", plane: str = "in_plane", far: float = 5.0) -> RopeFrequencies:
    """Every section/plane far from the sway, one section/plane with a single mode at ``hz``."""
    lat = {(s, p): (far,) for s in SECTIONS for p in PLANES}
    lat[(section, plane)] = (hz,)
    return RopeFrequencies(lat, ())


SWAY = SwayEstimate((F_SWAY, F_SWAY), (0.5, 0.5), True)


def _levels(mon: ResonanceMonitor, t: float, fr: RopeFrequencies, sway: SwayEstimate = SWAY) -> dict[str, int]:
    return {st.key: st.level for st in mon.update(t, fr, sway)}


def test_primary_exactly_at_the_sway_frequency_is_error_20_percent_away_ok() -> None:
    mon = ResonanceMonitor(ResonanceSettings(include_car_side=False))
    lv = _levels(mon, 0.0, _freqs(F_SWAY))
    assert lv["comp_car/in_plane"] == ERROR
    assert {k for k, v in lv.items() if v != OK} == {"comp_car/in_plane"}
    fresh = ResonanceMonitor(ResonanceSettings(include_car_side=False))
    assert _levels(fresh, 0.0, _freqs(1.2 * F_SWAY))["comp_car/in_plane"] == OK
    fresh = ResonanceMonitor(ResonanceSettings(include_car_side=False))
    assert _levels(fresh, 0.0, _freqs(0.8 * F_SWAY))["comp_car/in_plane"] == OK


@pytest.mark.parametrize(("offset", "level"), [(0.0, ERROR), (0.029, ERROR), (0.05, WARN), (0.099, WARN), (0.11, OK)])
def test_primary_bands(offset: float, level: int) -> None:
    mon = ResonanceMonitor(ResonanceSettings(include_car_side=False))
    assert _levels(mon, 0.0, _freqs(F_SWAY * (1 + offset)))["comp_car/in_plane"] == level


def test_parametric_at_half_the_sway_frequency() -> None:
    c = closest_condition([F_SWAY / 2], F_SWAY)
    assert c.kind == "parametric" and c.mode == 1 and c.detuning == pytest.approx(0.0)
    assert c.ratio == pytest.approx(2.0)
    mon = ResonanceMonitor(ResonanceSettings(include_car_side=False))
    st = {s.key: s for s in mon.update(0.0, _freqs(F_SWAY / 2, "susp_cw", "out_of_plane"), SWAY)}
    assert st["susp_cw/out_of_plane"].level == ERROR
    assert st["susp_cw/out_of_plane"].condition.kind == "parametric"


def test_mode_two_primary_is_found_among_several_modes() -> None:
    c = closest_condition([0.16, 0.31, 0.47], F_SWAY, kinds=("primary",))
    assert (c.kind, c.mode) == ("primary", 2)
    assert c.detuning == pytest.approx(0.01 / F_SWAY)


def test_autoparametric_needs_both_conditions() -> None:
    # f_v = 2 f_n and f_sway = f_v: met exactly
    c = closest_condition([0.15], F_SWAY, vertical_hz=[0.30], kinds=("autoparametric",))
    assert c.kind == "autoparametric" and c.detuning == pytest.approx(0.0) and c.vertical_hz == 0.30
    # f_v = 2 f_n but the sway is 20 % off f_v: not met
    c = closest_condition([0.15], 0.36, vertical_hz=[0.30], kinds=("autoparametric",))
    assert c.detuning == pytest.approx(1 / 6)
    # sway at f_v but f_v is not 2 f_n: the worse of the two counts
    c = closest_condition([0.10], F_SWAY, vertical_hz=[0.30], kinds=("autoparametric",))
    assert c.detuning == pytest.approx(1 / 3)
    # the monitor picks it up for the section whose f_n is f_v / 2
    mon = ResonanceMonitor(ResonanceSettings(include_car_side=False, kinds=("autoparametric",)))
    fr = RopeFrequencies(_freqs(0.15, "susp_car").lateral, (0.30, 5.3, 8.4))
    lv = _levels(mon, 0.0, fr)
    assert lv["susp_car/in_plane"] == ERROR
    assert sum(v != OK for v in lv.values()) == 1


def test_sway_off_gives_ok_and_no_condition() -> None:
    for sway in (SwayEstimate.off(), SwayEstimate((F_SWAY, F_SWAY), (0.0, 0.0), True)):
        mon = ResonanceMonitor()
        sts = mon.update(0.0, _freqs(F_SWAY), sway)
        assert all(s.level == OK for s in sts)
        assert all(math.isinf(s.condition.detuning) for s in sts)


def test_hysteresis_and_dwell_on_a_frequency_sweep() -> None:
    mon = ResonanceMonitor(ResonanceSettings(min_dwell_s=2.0, include_car_side=False))
    # the rope frequency sweeps up through the sway frequency (a travelling car)
    seq = [(0.0, 0.85), (1.0, 0.95), (2.0, 1.0), (3.0, 1.035), (4.0, 1.05), (5.0, 1.11), (6.0, 1.13), (7.0, 1.2)]
    got = [_levels(mon, t, _freqs(F_SWAY * r))["comp_car/in_plane"] for t, r in seq]
    # 1.035: inside the 4 % ERROR exit band, held; 1.05: WARN (ERROR held 2 s since t=2);
    # 1.11 inside the 12 % WARN exit band; 1.13: beyond it but WARN entered at 4 s -> dwell to 6 s
    assert got == [OK, WARN, ERROR, ERROR, WARN, WARN, OK, OK]


def test_car_side_and_next_crossing_from_the_plan() -> None:
    mon = ResonanceMonitor(ResonanceSettings())
    lat = {**_freqs(5.0).lateral, ("car_side", "out_of_plane"): (0.2, F_SWAY * 1.02)}
    mon.set_plan_crossings(100.0, [(12.5, 40.0, "comp_car", "in_plane", 1, "primary"),
                                   (30.0, 90.0, "comp_car", "in_plane", 2, "parametric")])
    sts = {s.key: s for s in mon.update(110.0, RopeFrequencies(lat), SWAY)}
    assert sts["car_side/out_of_plane"].level == ERROR
    nc = sts["comp_car/in_plane"].next_crossing
    assert nc is not None and (nc.t_s, nc.car_height_m, nc.mode) == (112.5, 40.0, 1)
    kv = dict(status_values(sts["comp_car/in_plane"]))
    assert kv["next_crossing_in_s"] == "2.50" and kv["next_crossing_car_height_m"] == "40.00"
    sts = {s.key: s for s in mon.update(115.0, RopeFrequencies(lat), SWAY)}
    nc = sts["comp_car/in_plane"].next_crossing
    assert nc is not None and nc.kind == "parametric"
    assert sts["susp_car/in_plane"].next_crossing is None


def test_parse_frequencies_groups_and_orders_modes() -> None:
    names = ["susp_car/in_plane/f2_hz", "susp_car/in_plane/f1_hz", "car_side/out_of_plane/f1_hz", "vertical/f1_hz"]
    fr = parse_frequencies(names, [0.4, 0.2, 0.21, 1.07])
    assert fr.lateral[("susp_car", "in_plane")] == (0.2, 0.4)
    assert fr.lateral[("car_side", "out_of_plane")] == (0.21,)
    assert fr.vertical == (1.07,)


def test_parse_frequencies_skips_unknown_names() -> None:
    """Forward compatible: names the contract does not know (a newer twin's fields, another section or
    plane) are skipped; the known ones are read as before."""
    base = parse_frequencies(["susp_car/in_plane/f1_hz", "vertical/f1_hz"], [0.3, 1.1])
    more = parse_frequencies(
        ["susp_car/in_plane/f1_hz", "lobby/in_plane/f1_hz", "susp_car/sideways/f1_hz", "vertical/f1_hz",
         "vertical/f1_damping_ratio", "model/f1_hz"],
        [0.3, 9.0, 9.0, 1.1, 0.02, 9.0],
    )  # fmt: skip
    assert more == base


@pytest.mark.parametrize(
    ("names", "values", "match"),
    [
        (["susp_car/in_plane/f1_hz"], [math.nan], "finite frequency"),
        (["susp_car/in_plane/f1_hz"], [-0.2], "finite frequency"),
        (["susp_car/in_plane/f1_hz"], [0.2, 0.3], "one value per name"),
        (["susp_car/in_plane/freq1"], [0.2], "no known frequency names"),
        (["lobby/in_plane/f1_hz"], [0.2], "no known frequency names"),
        (["susp_car/sideways/f1_hz"], [0.2], "no known frequency names"),
        (["susp_car/in_plane/f1_hz", "Susp car/f1"], [0.2, 0.2], "well-formed"),
        (["susp_car/in_plane/f1_hz", "susp_car/in_plane/f1_hz"], [0.2, 0.2], "twice"),
        (["susp_car/in_plane/f1_hz", "susp_car/in_plane/f3_hz"], [0.2, 0.6], "without gaps"),
        ([], [], "empty"),
    ],
)
def test_parse_frequencies_rejects_bad_messages(names: list[str], values: list[float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_frequencies(names, values)


def test_parse_sway_estimate() -> None:
    names = ["in_plane/freq_hz", "in_plane/amplitude_m", "out_of_plane/freq_hz", "out_of_plane/amplitude_m", "valid"]
    est = parse_sway_estimate(names, [0.3, 0.9, 0.25, 0.35, 1.0])
    assert est == SwayEstimate((0.3, 0.25), (0.9, 0.35), True)
    # an invalid estimate may carry NaN (older publishers) or zeros
    assert parse_sway_estimate(names, [math.nan] * 4 + [0.0]) == SwayEstimate.off()
    with pytest.raises(ConfigError, match="must be finite"):
        parse_sway_estimate(names, [math.nan, 0.9, 0.25, 0.35, 1.0])
    with pytest.raises(ConfigError, match="missing"):
        parse_sway_estimate(names[:4], [0.3, 0.9, 0.25, 0.35])
    with pytest.raises(ConfigError, match="0 or 1"):
        parse_sway_estimate(names, [0.3, 0.9, 0.25, 0.35, 0.5])


def test_settings_are_validated() -> None:
    with pytest.raises(ConfigError, match="warn_exit"):
        ResonanceMonitor(ResonanceSettings(warn_band=0.1, warn_exit_band=0.05))
    with pytest.raises(ConfigError, match="kinds"):
        ResonanceMonitor(ResonanceSettings(kinds=("subharmonic",)))
