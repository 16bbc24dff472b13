"""Findings in words from monitor statuses (pure: no ROS, no bag).

Statuses are built the way the impact and resonance monitors publish them (their
key-values); the expected episodes, penetrations, counts and verdicts follow from the
inputs by hand.
"""

from __future__ import annotations

import math

import pytest

from liftsim_ros.batch.findings import (
    Status,
    comparison_rows,
    findings_from_statuses,
    format_table,
    trip_time,
)


def impact(t: float, sec: str, level: int, disp: float, clr: float, direction: str, contacts: int) -> Status:
    kv = {
        "direction": direction,
        "clearance_m": f"{clr:.4f}",
        "displacement_m": f"{disp:.4f}",
        "margin_m": f"{clr - disp:.4f}",
        "worst_z_m": "120.00",
        "contacts": str(contacts),
    }
    return Status(t, f"impact_monitor: {sec}", level, "msg", kv)


def resonance(t: float, item: str, level: int) -> Status:
    kv = {"rope_freq_hz": "0.2950", "sway_freq_hz": "0.3000", "detuning": "0.0167"}
    return Status(t, f"resonance_monitor: {item}", level, "primary resonance of mode 1", kv)


# car goes 0 -> 100 m over 0..10 s, then stays
HEIGHTS = ([0.0, 10.0, 20.0], [0.0, 100.0, 100.0])


def statuses() -> list[Status]:
    out = []
    for t in range(0, 20):
        # susp_car: contact from 2 s to 6 s (2 events: touches at 2 and 5), then clear
        if 2 <= t <= 6:
            disp = 0.8 if t != 4 else 0.1  # leaves the wall at 4 s, back at 5 s
            n = 1 if t < 5 else 2
            out.append(impact(t, "susp_car", 2, disp, 0.6, "in_plane", n))
        else:
            out.append(impact(t, "susp_car", 0, 0.05, 0.6, "in_plane", 0 if t < 2 else 2))
        # comp_car: a WARN from 10 s to the end (never touches; smallest margin 0.1 m at 15 s)
        disp = 0.3 if t == 15 else 0.2
        out.append(impact(t, "comp_car", 1 if t >= 10 else 0, disp, 0.4, "out_of_plane", 0))
        out.append(resonance(t, "susp_car/in_plane", 2 if 3 <= t <= 8 else 0))
        out.append(Status(t, "liftsim/twin", 0, "running", {}))
    return out


def test_episodes_penetration_contacts_and_car_heights() -> None:
    f = findings_from_statuses(statuses(), HEIGHTS)
    assert f.monitored == ["susp_car", "comp_car"]
    by = {s: eps for s, eps in f.impact_by_rope()}
    (hit,) = by["susp_car"]
    assert (hit.level, hit.t0_s, hit.t1_s) == (2, 2.0, 7.0)  # ends at the first OK status
    assert hit.penetration_m == pytest.approx(0.2)  # 0.8 m toward the wall against 0.6 m
    assert hit.contacts == 2
    assert hit.direction == "in_plane"
    assert hit.car_from_m == pytest.approx(20.0) and hit.car_to_m == pytest.approx(70.0)
    (warn,) = by["comp_car"]
    assert warn.level == 1 and warn.ongoing and warn.t0_s == 10.0
    assert warn.margin_m == pytest.approx(0.1) and warn.t_worst_s == 15.0 and not warn.hit
    assert f.contacts == {"susp_car": 2, "comp_car": 0}
    assert f.ropes_hit() == ["susp_car"]
    (res,) = f.resonance
    assert (res.rope, res.plane, res.level, res.t0_s, res.t1_s) == ("susp_car", "in_plane", 2, 3.0, 9.0)
    assert res.rope_hz == pytest.approx(0.295)


def test_verdict_and_text_name_the_rope_obstacle_time_and_car() -> None:
    f = findings_from_statuses(statuses(), HEIGHTS)
    v = f.verdict()
    assert v.startswith("1 of 2 ropes hit the in-plane wall")
    assert "2 contact events" in v and "suspension rope, car side" in v
    assert "at 2.0 s with the car at 20 m" in v
    text = f.text()
    assert "0.200 m past it" in text  # penetration, not a 'closest' distance
    assert "margin 0.100 m (25 % of the clearance)" in text
    # longest first: comp_car's 9 s WARN comes before susp_car's 5 s ERROR
    assert text.index("compensating rope, car side:") < text.index("suspension rope, car side:")


def test_quiet_run_verdict_gives_the_smallest_margin() -> None:
    quiet = [impact(t, "susp_cw", 0, 0.1 + 0.01 * t, 0.6, "in_plane", 0) for t in range(10)]
    f = findings_from_statuses(quiet, HEIGHTS)
    assert f.impact == [] and f.ropes_hit() == []
    verdict = f.verdict()
    assert verdict.startswith("no rope reached an obstacle on this trip (1 rope monitored); smallest margin 0.410 m")
    s = f.summary()
    assert s.contacts == 0 and s.worst_penetration_m == pytest.approx(-0.41)
    assert s.smallest_margin_m == pytest.approx(0.41)


def test_comparison_rows_and_trip_time() -> None:
    a = findings_from_statuses(statuses(), HEIGHTS).summary()
    slow = ([0.0, 20.0, 30.0], [0.0, 100.0, 100.0])
    quiet = [impact(t, "susp_car", 0, 0.1, 0.6, "in_plane", 0) for t in range(10)]
    b = findings_from_statuses(quiet, slow).summary()
    rows = comparison_rows([("without", a), ("with", b)])
    table = {r[0]: r[1:] for r in rows[1:]}
    assert rows[0] == ["", "without", "with"]
    assert table["contact events (all ropes)"] == ["2", "0"]
    assert table["ropes that touched"] == ["1 of 2", "0 of 1"]
    assert table["worst penetration, displacement - clearance (m)"] == ["0.200", "none"]
    assert table["trip time, first departure to last arrival (s)"][0] == f"{a.trip_time_s:.1f}"
    lost = b.trip_time_s - a.trip_time_s
    assert lost > 5.0
    assert table["trip time lost against the first run (s)"] == ["-", f"{lost:+.1f}"]
    assert "contact events (all ropes)" in format_table(rows).splitlines()[1]


def test_trip_time_of_a_car_that_never_moves() -> None:
    t, end = trip_time(((0.0, 1.0, 2.0), (5.0, 5.0, 5.0)))
    assert math.isnan(t) and end == 5.0
