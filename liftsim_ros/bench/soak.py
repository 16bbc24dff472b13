"""Soak benchmark: the live twin left running on wall time (``liftsim bench soak --duration S``).

:func:`run_soak_bench` starts building_sway (harmonic), drive_profile (round trips
bottom–top–bottom repeated for the whole run), twin and the monitors on wall time, on
their own DDS domain (localhost), with a :class:`~liftsim_ros.nodes.graph.Watchdog`, and
samples every ``sample_s``:

- resident memory (``VmRSS`` of this process, which holds every node, and of the twin's
  forecast worker process, from ``/proc``);
- the twin's counters from its /diagnostics values: ticks (published outputs), missed
  deadlines, skipped stamps, solver failures, lag;
- caught callback exceptions per node and the watchdog's problems.

Reported: RSS at the end of the warm-up (``warmup_s``) and at the end, the growth in MB
and MB per hour (a slope fitted over the samples after the warm-up, so one late
allocation does not dominate), missed deadlines (count and per cent of ticks), the
output rate (published / s over the measured part and its worst ``sample_s`` window),
and the watchdog's reports (counted per kind; the run goes on through them, and says
whether the watchdog would have given up). Measured, never asserted in tests.
"""

from __future__ import annotations

import itertools
import os
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

MONITORS = ("resonance_monitor", "impact_monitor", "ride_quality_monitor")


def rss_mb(pid: int | None = None) -> float:
    """Resident set size (MB) of a process from /proc/<pid>/status (this process by default)."""
    path = Path(f"/proc/{pid or 'self'}/status")
    try:
        for line in path.read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def _summary(lines: list[str]) -> str:
    """Watchdog report lines as counts per kind, with the longest silence (s)."""
    if not lines:
        return "none"
    kinds = Counter(line.removeprefix("liftsim watchdog: ").split(" for ")[0] for line in lines)
    longest = max((float(x.split(" for ")[1].split()[0]) for x in lines if " for " in x and "giving up" not in x),
                  default=0.0)  # fmt: skip
    return "; ".join(f"{k} x{n}" for k, n in kinds.most_common()) + f"; longest first report {longest:.1f} s"


def _num(values: dict[str, object], key: str) -> float:
    try:
        return float(values.get(key, "nan"))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")


def _worker_pids(twin: Any) -> list[int]:
    pool = getattr(twin, "_executor", None)
    return [p.pid for p in getattr(pool, "_processes", {}).values()] if pool is not None else []


def run_soak_bench(
    duration_s: float = 600.0,
    case_path: str | None = None,
    sample_s: float = 10.0,
    warmup_s: float = 60.0,
    domain_id: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, object]:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from liftsim_ros.nodes import ros_env
    from liftsim_ros.nodes.graph import CORE_NODES, Graph, Watchdog
    from liftsim_ros.physics.config import default_case_path, load_lift_case

    case = str(case_path or default_case_path())
    travel = load_lift_case(case).installation.geometry.travel_m
    # enough round trips for the whole run (a round trip at 4 m/s with dwells is about 2 min)
    trips = [travel, 0.0] * max(1, int(duration_s // 60) + 2)
    nodes = list(CORE_NODES) + list(MONITORS)
    params: dict[str, dict[str, Any]] = {
        "*": {"case": case},
        "building_sway": {"source": "harmonic"},
        "drive_profile": {"trips": trips, "dwell_s": 5.0, "start_delay_s": 2.0},
        "impact_monitor": {"clearances_file": case},
    }
    domain = domain_id if domain_id is not None else 150 + os.getpid() % 50
    problems: list[str] = []
    samples: list[dict[str, float]] = []
    log = progress or (lambda s: None)
    warmup_s = min(warmup_s, 0.25 * duration_s)
    with Graph(nodes, use_sim_time=False, params=params, domain_id=domain) as g:
        twin = g["twin"]
        dog = Watchdog(g, report=lambda line: problems.append(line), on_fatal=lambda reason: None).start()
        t0 = time.monotonic()
        try:
            next_t = t0
            while True:
                now = time.monotonic()
                el = now - t0
                if now >= next_t or el >= duration_s:
                    next_t += sample_s
                    worker = sum(rss_mb(p) for p in _worker_pids(twin))
                    v = twin.status.current()[2]  # type: ignore[attr-defined]  # the twin's /diagnostics values
                    rec = {
                        "t_s": el, "rss_mb": rss_mb(), "worker_rss_mb": worker,
                        "ticks": _num(v, "ticks"), "missed": _num(v, "missed_deadlines"),
                        "skipped": _num(v, "skipped_stamps"), "failures": _num(v, "solver_failures"),
                        "lag_s": _num(v, "lag_s"),
                    }  # fmt: skip
                    samples.append(rec)
                    log(f"soak {el:7.0f} s: rss {rec['rss_mb']:.1f} MB (+ worker {worker:.1f}), "
                        f"missed {rec['missed']:.0f} of {rec['ticks']:.0f} outputs")  # fmt: skip
                if el >= duration_s:  # a soak goes on through problems: they are what it counts
                    break
                time.sleep(min(0.5, max(0.0, next_t - time.monotonic())))
        finally:
            dog.stop()
        exceptions = {n: ros_env.faults(node).count for n, node in g.nodes.items()}
        level, message, _ = twin.status.current()  # type: ignore[attr-defined]
    wall = samples[-1]["t_s"]
    meas = [s for s in samples if s["t_s"] >= warmup_s] or samples
    first, last = meas[0], meas[-1]
    span = max(last["t_s"] - first["t_s"], 1e-9)
    ts = np.array([s["t_s"] for s in meas])
    rss = np.array([s["rss_mb"] + s["worker_rss_mb"] for s in meas])
    slope = float(np.polyfit(ts, rss, 1)[0]) * 3600.0 if len(meas) >= 3 else float("nan")
    rates = [(b["ticks"] - a["ticks"]) / (b["t_s"] - a["t_s"]) for a, b in itertools.pairwise(meas)
             if b["t_s"] > a["t_s"]]  # fmt: skip
    ticks = last["ticks"] - first["ticks"]
    missed = last["missed"] - first["missed"]
    return {
        "duration_s": round(wall, 1),
        "warmup_s": warmup_s,
        "load_avg_1min_start_end": f"{os.getloadavg()[0]:.2f}",
        "rss_after_warmup_mb": round(first["rss_mb"] + first["worker_rss_mb"], 1),
        "rss_end_mb": round(last["rss_mb"] + last["worker_rss_mb"], 1),
        "rss_growth_mb": round(last["rss_mb"] + last["worker_rss_mb"] - first["rss_mb"] - first["worker_rss_mb"], 2),
        "rss_slope_mb_per_h": round(slope, 2),
        "outputs": int(ticks),
        "missed_deadlines": int(missed),
        "missed_pct_of_outputs": round(100.0 * missed / ticks, 2) if ticks else float("nan"),
        "output_rate_hz": round(ticks / span, 2),
        "output_rate_worst_window_hz": round(min(rates), 2) if rates else float("nan"),
        "skipped_stamps": int(last["skipped"] - first["skipped"]),
        "solver_failures": int(last["failures"]),
        "lag_max_s": round(max(s["lag_s"] for s in meas), 4),
        "callback_exceptions": exceptions,
        "watchdog_reports": _summary(problems),
        "watchdog_would_give_up": dog.fatal or "never",
        "twin_status_end": f"{level}: {message}",
    }


__all__ = ["rss_mb", "run_soak_bench"]
