"""``simulate --sway-operation`` (issue 10.2): the controller prototype runs on sim time from the same station
the node runs, and its speed limit replans the batch run's drive as drive_profile would."""

from __future__ import annotations

from typing import Any

from liftsim_ros.batch.bus import MonitorOptions
from liftsim_ros.batch.runner import BatchOptions, simulate
from liftsim_ros.io import messages as m
from liftsim_ros.outputs.monitors import SwayOperationStation
from liftsim_ros.physics.config import default_case_path, load_lift_case


def test_speed_limit_from_the_risk_replans_the_drive() -> None:
    case = load_lift_case(default_case_path()).with_options(n_modes=2)
    got: dict[str, list[tuple[int, Any]]] = {}

    def emit(topic: str, t_ns: int, msg: Any) -> None:
        got.setdefault(topic, []).append((t_ns, msg))

    simulate(case, BatchOptions(duration_s=7.0, forecast=False, monitors=MonitorOptions(sway_operation=True)), emit)
    reduced = SwayOperationStation.DEFAULTS["reduced_speed_m_s"]
    limits = [(t, msg.data) for t, msg in got.get("/drive/speed_limit", [])]
    reduce = [t for t, v in limits if v == reduced]
    assert reduce, f"no reduced speed limit: {limits}"  # the thesis sway puts ropes at the walls at once
    t_limit = reduce[0]
    plan_times = [t for t, _ in got["/drive/plan"]]
    assert len(plan_times) == 1 + len(limits) and t_limit in plan_times  # every command replanned the drive
    speeds = [m.drive_state_from_msg(msg)[1][1] for t, msg in got["/drive/state"] if t > t_limit + 4 * 10**9]
    assert speeds and max(abs(v) for v in speeds) <= reduced + 1e-9
    assert any(st.name == "sway_operation" for _, msg in got["/diagnostics"] for st in msg.status)
