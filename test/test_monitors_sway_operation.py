"""Sway-operation policy: speed reduction, restore after a clear period, parking at a safe floor."""

from __future__ import annotations

import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.monitors.levels import ERROR, OK, WARN
from liftsim_ros.monitors.sway_operation import (
    RiskSummary,
    SwayOperation,
    SwayOperationSettings,
    parse_impact_risk,
    parse_resonance_risk,
)
from liftsim_ros.physics.config import default_case_path, load_lift_case
from liftsim_ros.physics.modes import floors_to_avoid, resonance_map

FLOORS = (0.0, 20.0, 40.0, 60.0, 80.0)


def _risk(impact: int = OK, resonance: int = OK) -> RiskSummary:
    return RiskSummary({"comp_car/in_plane": resonance}, {"comp_car": impact}, {"comp_car": 0.2})


def test_speed_drops_on_impact_warning_and_returns_after_the_clear_period() -> None:
    op = SwayOperation(FLOORS, SwayOperationSettings(normal_speed_m_s=4.0, reduced_speed_m_s=2.0, restore_after_s=10.0))
    d = op.update(0.0, 10.0, 3.0, _risk())
    assert d.speed_limit_m_s == 4.0 and d.mode == "normal"  # the first decision states the limit
    assert op.update(1.0, 12.0, 3.0, _risk()).speed_limit_m_s is None  # unchanged: nothing sent
    d = op.update(2.0, 14.0, 3.0, _risk(impact=WARN))
    assert (d.speed_limit_m_s, d.mode) == (2.0, "reduced") and "reduced speed" in d.reason
    assert op.update(3.0, 16.0, 2.0, _risk(resonance=WARN)).speed_limit_m_s is None
    assert op.update(12.9, 30.0, 2.0, _risk()).speed_limit_m_s is None  # clear since 3 s: not yet 10 s
    d = op.update(13.0, 31.0, 2.0, _risk())
    assert (d.speed_limit_m_s, d.mode) == (4.0, "normal")


def test_resonance_error_reduces_speed_but_warning_does_not() -> None:
    op = SwayOperation(FLOORS)
    op.update(0.0, 10.0, 3.0, _risk())
    assert op.update(1.0, 10.0, 3.0, _risk(resonance=WARN)).mode == "normal"
    assert op.update(2.0, 10.0, 3.0, _risk(resonance=ERROR)).mode == "reduced"


def test_a_parked_car_at_a_floor_to_avoid_goes_to_the_nearest_safe_floor_once() -> None:
    op = SwayOperation(FLOORS, SwayOperationSettings(command_hold_s=30.0))
    op.set_floors_to_avoid([40.0, 60.0])
    d = op.update(0.0, 40.0, 0.0, _risk())
    assert d.park_target_m == 20.0 and "parking at 20.0 m" in d.reason
    assert op.update(1.0, 40.0, 0.0, _risk()).park_target_m is None  # waiting for the car
    assert op.update(5.0, 30.0, -2.0, _risk()).park_target_m is None  # moving
    assert op.update(10.0, 20.0, 0.0, _risk()).park_target_m is None  # arrived at a safe floor
    assert op.commands == 1


def test_a_moving_car_is_never_redirected() -> None:
    op = SwayOperation(FLOORS)
    op.set_floors_to_avoid([40.0])
    assert op.update(0.0, 40.0, 3.0, _risk(impact=ERROR)).park_target_m is None


def test_impact_error_moves_a_car_standing_between_floors_but_not_one_at_a_safe_floor() -> None:
    op = SwayOperation(FLOORS)
    assert op.update(0.0, 20.0, 0.0, _risk(impact=ERROR)).park_target_m is None  # at a safe floor already
    op2 = SwayOperation(FLOORS)
    assert op2.update(0.0, 47.0, 0.0, _risk(impact=ERROR)).park_target_m == 40.0


def test_no_safe_floor_is_reported() -> None:
    op = SwayOperation((0.0, 20.0))
    op.set_floors_to_avoid([0.0, 20.0])
    d = op.update(0.0, 20.0, 0.0, _risk())
    assert d.park_target_m is None and "no safe parking floor" in d.reason


def test_floors_to_avoid_of_the_thesis_case_drive_the_policy() -> None:
    case = load_lift_case(default_case_path())
    rmap = resonance_map(case, n_heights=60, sway_hz=(0.3, 0.25))
    avoid = floors_to_avoid(rmap, case.installation.floors_m)
    assert avoid  # the thesis case has resonant floors under 0.3 / 0.25 Hz sway
    op = SwayOperation(case.installation.floors_m)
    op.set_floors_to_avoid(avoid)
    d = op.update(0.0, avoid[0], 0.0, RiskSummary.clear())
    assert d.park_target_m is not None and d.park_target_m not in avoid


def test_parse_risk() -> None:
    res = parse_resonance_risk(["susp_car/in_plane/level", "car_side/out_of_plane/level"], [2.0, 0.0])
    imp = parse_impact_risk(["comp_cw/margin_m", "comp_cw/level"], [0.12, 1.0])
    assert res.resonance == {"susp_car/in_plane": 2, "car_side/out_of_plane": 0}
    assert imp.impact == {"comp_cw": 1} and imp.impact_margin_m == {"comp_cw": 0.12}
    merged = RiskSummary.clear().merged(res).merged(imp).merged(RiskSummary({}, {"comp_cw": 2}, {}))
    assert merged.max_impact() == 2 and merged.max_resonance() == 2
    with pytest.raises(ConfigError, match="0, 1 or 2"):
        parse_impact_risk(["comp_cw/level"], [1.5])
    with pytest.raises(ConfigError, match="well-formed"):
        parse_impact_risk(["comp_cw/Level "], [1.0])


def test_parse_risk_skips_unknown_names() -> None:
    """A newer monitor may add names: readers skip well-formed names they do not know."""
    imp = parse_impact_risk(["comp_cw/margin_m", "comp_cw/level", "comp_cw/time_to_contact_s", "pit/level"],
                            [0.3, 0.0, 12.0, 2.0])  # fmt: skip
    assert imp.impact == {"comp_cw": 0} and imp.impact_margin_m == {"comp_cw": 0.3}
    res = parse_resonance_risk(["susp_cw/in_plane/level", "susp_cw/in_plane/detuning"], [1.0, 0.05])
    assert res.resonance == {"susp_cw/in_plane": 1}


def test_settings_are_validated() -> None:
    with pytest.raises(ConfigError, match="reduced_speed_m_s"):
        SwayOperation(FLOORS, SwayOperationSettings(reduced_speed_m_s=5.0))
    with pytest.raises(ConfigError, match="park_on_impact_level"):
        SwayOperation(FLOORS, SwayOperationSettings(park_on_impact_level=0))
    with pytest.raises(ConfigError, match="floors_m"):
        SwayOperation(())
