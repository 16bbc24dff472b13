"""Per-case figures of a study: service (trips, waiting, out of service) and ropes (contacts, margins).

- ``trips_requested``: passengers who called a car during the case;
- ``trips_served``: of those, delivered to their floor before the case ended;
- ``trips_lost``: who gave up (patience ran out); the rest were still waiting or riding at the end;
- ``mean_wait_s`` / ``p95_wait_s``: call to boarding, over every requested trip; a passenger
  who never boarded counts with the time waited until giving up or the case's end (so a
  policy cannot look good by never picking people up; a lower bound for them);
- ``out_of_service_s``: time the car was parked by the policy, or held at a floor by it
  while someone was waiting;
- ``contacts``: distinct rope-contact events (the impact monitor's count, all sections);
  ``max_penetration_m``: the deepest contact (−smallest margin, 0 without contact);
- ``max_amplitude_m``: the largest |V − ξ| (any section, plane, time);
- ``min_margin_m``: the smallest clearance − displacement (any section, direction, time).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from liftsim_ros.study.case import CaseResult

#: the columns every study result has, in this order (more follow)
REQUIRED_COLUMNS = (
    "storm", "policy", "trips_requested", "trips_served", "mean_wait_s", "p95_wait_s",
    "out_of_service_s", "contacts", "max_amplitude_m", "min_margin_m",
)  # fmt: skip


def waits_s(result: CaseResult) -> np.ndarray:
    """Waiting time (s) of every requested trip, censored for those who never boarded (module docstring)."""
    out = []
    for p in result.passengers:
        if math.isfinite(p.t_board_s):
            out.append(p.t_board_s - p.t_arrive_s)
        elif math.isfinite(p.t_abandon_s):
            out.append(p.t_abandon_s - p.t_arrive_s)
        else:
            out.append(result.duration_s - p.t_arrive_s)
    return np.asarray(out, dtype=float)


def case_row(storm: str, policy: str, result: CaseResult, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """One results row (the required columns first)."""
    w = waits_s(result)
    served = sum(1 for p in result.passengers if math.isfinite(p.t_alight_s))
    lost = sum(1 for p in result.passengers if math.isfinite(p.t_abandon_s))
    row: dict[str, Any] = {
        "storm": storm,
        "policy": policy,
        "trips_requested": len(result.passengers),
        "trips_served": served,
        "mean_wait_s": float(w.mean()) if w.size else 0.0,
        "p95_wait_s": float(np.percentile(w, 95)) if w.size else 0.0,
        "out_of_service_s": float(result.out_of_service_s),
        "contacts": int(result.contacts),
        "max_amplitude_m": float(result.max_amplitude_m),
        "min_margin_m": float(result.min_margin_m),
        "trips_lost": lost,
        "max_penetration_m": float(max(0.0, -result.min_margin_m)),
        "availability": 1.0 - float(result.out_of_service_s) / max(result.duration_s, 1e-9),
        "car_trips": int(result.car_trips),
        "sim_s": float(result.duration_s),
        "wall_s": float(result.wall_s),
        "max_amplitude_where": result.max_amplitude_where,
        **{f"mode_{k}_s": float(v) for k, v in result.mode_s.items()},
        **{f"policy_{k}": float(v) for k, v in result.policy_stats.items()},
    }
    if extra:
        row.update(extra)
    return row


def format_table(rows: list[dict[str, Any]]) -> str:
    """The study table: one line per case (storm, policy) with the key figures."""
    head = (f"{'storm':<14} {'policy':<30} {'req':>4} {'served':>6} {'lost':>4} {'wait':>6} {'p95':>6} "
            f"{'out s':>7} {'cont':>4} {'pen m':>6} {'ampl m':>7} {'margin m':>8} {'wall s':>7}")  # fmt: skip
    lines = [head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: (str(r["storm"]), str(r["policy"]))):
        if r.get("error"):
            lines.append(f"{r['storm']:<14} {r['policy']:<30} FAILED: {str(r['error']).splitlines()[-1][:60]}")
            continue
        lines.append(
            f"{r['storm']:<14} {r['policy']:<30} {r['trips_requested']:>4} {r['trips_served']:>6} "
            f"{r.get('trips_lost', 0):>4} {r['mean_wait_s']:>6.1f} {r['p95_wait_s']:>6.1f} "
            f"{r['out_of_service_s']:>7.0f} "
            f"{r['contacts']:>4} {r.get('max_penetration_m', 0.0):>6.3f} {r['max_amplitude_m']:>7.3f} "
            f"{r['min_margin_m']:>8.3f} {r.get('wall_s', 0.0):>7.1f}"
        )
    return "\n".join(lines)


__all__ = ["REQUIRED_COLUMNS", "case_row", "format_table", "waits_s"]
