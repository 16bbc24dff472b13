"""Impact monitor logic: clearances format, margins, levels, contact counting, time to contact."""

from __future__ import annotations

import math

import pytest
import yaml

from liftsim_ros.contract import PLANES, SECTIONS
from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.impact import (
    Clearances,
    GrowthTracker,
    ImpactMonitor,
    ImpactSettings,
    PlaneForecast,
    SectionClearance,
    SectionEnvelope,
    parse_clearances,
    parse_envelope,
    parse_forecast,
    status_values,
)
from liftsim_ros.monitors.levels import ERROR, OK, WARN

YAML = """
installation:
  clearances:
    susp_car: {in_plane_m: 0.6, out_of_plane_m: 0.4, travelling_cable_m: 0.3}
    comp_car: {in_plane_m: 0.5, out_of_plane_m: 0.4}
    comp_cw: {in_plane_m: "0.5 m", out_of_plane_m: 0.4}
    susp_cw: {in_plane_m: 0.6, out_of_plane_m: 0.4, neighbour_rope_m: 0.25}
"""


def _clearances() -> Clearances:
    return parse_clearances(yaml.safe_load(YAML)["installation"]["clearances"])


def _env(in_m: float = 0.0, out_m: float = 0.0, z: float = 50.0, env_in: float | None = None,
         env_out: float | None = None, radial: float | None = None) -> SectionEnvelope:
    return SectionEnvelope(
        (in_m, out_m), (z, z + 1.0),
        (in_m if env_in is None else env_in, out_m if env_out is None else env_out),
        math.hypot(in_m, out_m) if radial is None else radial,
    )  # fmt: skip


def test_clearances_yaml_format() -> None:
    c = _clearances()
    assert c.susp_car == SectionClearance(0.6, 0.4, None, 0.3)
    assert c.comp_cw == SectionClearance(0.5, 0.4)
    assert c.susp_cw is not None and c.susp_cw.neighbour_rope_m == 0.25
    assert [s for s, _ in c.items()] == list(SECTIONS)
    assert parse_clearances({"comp_car": {"in_plane_m": 1, "out_of_plane_m": 1}}).items()[0][0] == "comp_car"


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({}, "installation.clearances = {}: must be a non-empty mapping"),
        ({"lobby": {"in_plane_m": 0.5, "out_of_plane_m": 0.4}}, "unknown section"),
        ({"susp_car": {"in_plane_m": 0.5}}, r"installation.clearances.susp_car.out_of_plane_m = None: is required"),
        ({"susp_car": {"in_plane_m": -0.5, "out_of_plane_m": 0.4}}, r"susp_car.in_plane_m = -0.5: must be a finite"),
        ({"susp_car": {"in_plane_m": "0.5 mm", "out_of_plane_m": 0.4}}, "must be a length in m"),
        ({"susp_car": {"in_plane_m": 0.5, "out_of_plane_m": 0.4, "wall_m": 1}}, r"susp_car.wall_m = 1: unknown key"),
        ({"susp_car": {"in_plane_m": True, "out_of_plane_m": 0.4}}, "must be a number"),
        ({"susp_car": 0.5}, "must be a mapping"),
    ],
)
def test_clearances_are_validated(data: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_clearances(data)


def test_margin_is_clearance_minus_worst_displacement_of_the_limiting_direction() -> None:
    mon = ImpactMonitor(_clearances())
    st = {s.section: s for s in mon.update(0.0, {"comp_car": _env(0.30, 0.10), "susp_cw": _env(0.1, 0.05)})}
    assert set(st) == {"comp_car", "susp_cw"}  # only sections present in the message
    cc = st["comp_car"]
    # in-plane: 0.5 - 0.3 = 0.2 (40 %); out-of-plane: 0.4 - 0.1 = 0.3 (75 %)
    assert (cc.direction, cc.margin_m, cc.margin_fraction) == ("in_plane", pytest.approx(0.2), pytest.approx(0.4))
    assert cc.worst_z_m == 50.0 and cc.level == OK
    sc = st["susp_cw"]
    # rope-to-rope: 0.25 - hypot(0.1, 0.05) = 0.138 (55 %) is the limiting one
    assert sc.direction == "neighbour_rope"
    assert sc.margin_m == pytest.approx(0.25 - math.hypot(0.1, 0.05))


def test_levels_warn_below_the_fraction_and_error_at_contact_with_hysteresis() -> None:
    mon = ImpactMonitor(_clearances(), ImpactSettings(min_dwell_s=0.0))
    # comp_car in-plane clearance 0.5 m: WARN below 30 % margin (disp > 0.35), ERROR at 0.5
    disp = [0.1, 0.36, 0.33, 0.30, 0.5, 0.48, 0.47, 0.2]
    got = [mon.update(float(t), {"comp_car": _env(d)})[0].level for t, d in enumerate(disp)]
    # 0.33 -> 34 % margin: inside the 35 % exit band, WARN held; 0.30 -> 40 %: OK
    # 0.48 -> 4 %: inside the 5 % ERROR exit band; 0.47 -> 6 %: WARN
    assert got == [OK, WARN, WARN, OK, ERROR, ERROR, WARN, OK]


def test_contact_events_are_counted_once_each() -> None:
    mon = ImpactMonitor(_clearances())
    # two distinct contacts of comp_car in-plane (0.5 m), chatter inside the release band does not count
    disp = [0.2, 0.5, 0.52, 0.495, 0.51, 0.3, 0.2, 0.55, 0.1]
    sts = [mon.update(float(t), {"comp_car": _env(d)})[0] for t, d in enumerate(disp)]
    assert [s.contacts for s in sts] == [0, 1, 1, 1, 1, 1, 1, 2, 2]
    assert [s.in_contact for s in sts] == [False, True, True, True, True, False, False, True, False]
    assert sts[2].margin_m == pytest.approx(-0.02)
    assert mon.total_contacts == 2


def test_time_to_contact_on_a_linearly_growing_envelope() -> None:
    # envelope 0.1 + 0.01 t against 0.4 m out-of-plane: contact at t = 30 s
    mon = ImpactMonitor(_clearances(), ImpactSettings(growth_window_s=10.0))
    st = None
    for k in range(101):
        t = 0.1 * k
        st = mon.update(t, {"comp_cw": _env(0.0, 0.05, env_out=0.1 + 0.01 * t)})[0]
    assert st is not None
    assert st.time_to_contact_s == pytest.approx(20.0, rel=1e-6)
    assert st.min_margin_since_start_m == pytest.approx(0.4 - 0.2)
    assert dict(status_values(st))["time_to_contact_s"] == "20.00"


def test_growth_tracker_restarts_on_a_reset_and_ignores_a_flat_envelope() -> None:
    g = GrowthTracker(window_s=5.0, min_span_s=1.0)
    for k in range(20):
        g.push(0.5 * k, 0.2)
    assert g.rate_m_s() == 0.0 and math.isinf(g.time_to_reach_s(0.4))
    g.push(10.0, 0.05)  # envelope reset by the twin
    assert len(g._t) == 1 and g.rate_m_s() == 0.0
    g.push(10.5, 0.1)
    assert g.rate_m_s() == 0.0  # span below min_span_s
    g.push(11.0, 0.15)
    assert g.rate_m_s() == pytest.approx(0.1)
    assert g.time_to_reach_s(0.35) == pytest.approx(2.0)
    assert g.time_to_reach_s(0.1) == 0.0


def test_forecast_contact_warns_and_gives_the_time() -> None:
    mon = ImpactMonitor(_clearances())
    mon.set_forecast({("susp_car", "in_plane"): PlaneForecast(0.7, 130.0, 120.0),
                      ("susp_car", "out_of_plane"): PlaneForecast(0.1, 125.0, 100.0)})
    st = mon.update(100.0, {"susp_car": _env(0.05, 0.02)})[0]
    assert st.level == WARN and st.changed
    assert st.forecast_margin_m == pytest.approx(-0.1)
    assert st.forecast_contact_in_s == pytest.approx(30.0) and st.forecast_contact_car_height_m == 120.0
    assert st.time_to_contact_s == pytest.approx(30.0)
    st = mon.update(131.0, {"susp_car": _env(0.05, 0.02)})[0]  # the predicted worst is past
    assert st.level == OK and math.isinf(st.forecast_contact_in_s)


def test_parse_envelope_and_forecast() -> None:
    names, vals = [], []
    for s in SECTIONS:
        for p in PLANES:
            names += [f"{s}/{p}/worst_m", f"{s}/{p}/worst_z_m", f"{s}/{p}/envelope_m"]
            vals += [0.1, -3.0, 0.2]
        names.append(f"{s}/radial_m")
        vals.append(0.14)
    env = parse_envelope(names, vals)
    assert env["comp_cw"] == SectionEnvelope((0.1, 0.1), (-3.0, -3.0), (0.2, 0.2), 0.14)
    with pytest.raises(ConfigError, match="missing"):
        parse_envelope(names[:-1], vals[:-1])
    with pytest.raises(ConfigError, match="must be finite"):
        parse_envelope(names, [math.nan, *vals[1:]])
    with pytest.raises(ConfigError, match=">= 0 m"):
        parse_envelope(names, [-0.1, *vals[1:]])
    with pytest.raises(ConfigError, match="no known envelope names"):
        parse_envelope(["susp_car/in_plane/worst"], [0.1])
    with pytest.raises(ConfigError, match="well-formed"):
        parse_envelope([*names, "susp_car/in plane/worst_m"], [*vals, 0.1])
    # forward compatible: a name the contract does not know (a newer twin's field, another section) is skipped
    more = parse_envelope([*names, "susp_car/in_plane/worst_rate_m_s", "pit/in_plane/worst_m"], [*vals, 0.5, 9.0])
    assert more == env
    names = ["susp_car/in_plane/worst_m", "susp_car/in_plane/at_time_s", "susp_car/in_plane/at_car_height_m"]
    fc = parse_forecast(names, [0.3, 12.0, 80.0])
    assert fc[("susp_car", "in_plane")] == PlaneForecast(0.3, 12.0, 80.0)
    with pytest.raises(ConfigError, match="needs worst_m"):
        parse_forecast(["susp_car/in_plane/worst_m"], [0.3])


def test_settings_are_validated() -> None:
    with pytest.raises(ConfigError, match="warn_fraction"):
        ImpactMonitor(_clearances(), ImpactSettings(warn_fraction=1.5))
    with pytest.raises(ConfigError, match="warn_exit"):
        ImpactMonitor(_clearances(), ImpactSettings(warn_fraction=0.3, warn_exit_fraction=0.2))
    assert ERROR == 2
