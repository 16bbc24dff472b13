"""Real-time benchmark of the live twin on wall time: output jitter, missed deadlines, latency.

:func:`run_realtime_bench` starts building_sway (harmonic), drive_profile (a scripted
trip) and twin (plus the monitors, when they exist and ``monitors=True``) on wall time,
and a probe on its own executor thread that timestamps arrivals (``time.time_ns``, the
same clock the nodes stamp with):

- jitter: |inter-arrival interval − period| of /twin/rope/modal_state (100 Hz) at the
  probe, p50 / p99 / max in ms; plus the spread of the stamps themselves;
- missed deadlines: the twin's own count (tick overran its period, ticks skipped, or the
  core fell behind by more than a period) and the arrivals gaps > 1.5 periods;
- end-to-end latency sway → twin: for each /building/sway/state sample (stamped when
  produced), the arrival time of the first twin output whose stamp (the core's time)
  covers it, minus the sample's stamp. It includes the twin's deliberate input delay
  (``input_delay_s``, default 20 ms) and up to one tick of alignment;
- latency sway → monitor diagnostic (only with monitors): arrival of the first
  /diagnostics message from a monitor after that twin output arrived, minus the sample
  stamp. Monitors publish at 1 Hz (and on level change), so this is dominated by their
  period, not by computation.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

MONITORS = ("resonance_monitor", "impact_monitor", "ride_quality_monitor")


def _pct(x: Sequence[float] | np.ndarray, q: float) -> float:
    return float(np.percentile(np.asarray(x, dtype=float), q)) if len(x) else float("nan")


def _thread_cpu_s(tid: int | None) -> float | None:
    """CPU seconds (user + system) of one thread of this process, from /proc (None where unavailable)."""
    if tid is None:
        return None
    try:
        fields = Path(f"/proc/self/task/{tid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    import os

    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime (fields 14, 15)


def _covering(stamps: np.ndarray, recv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted output stamps and, for each, the earliest arrival among outputs with stamp >= it."""
    order = np.argsort(stamps, kind="stable")
    return stamps[order], np.minimum.accumulate(recv[order][::-1])[::-1]


def _latency_ms(samples_ns: list[int], stamps: np.ndarray, recv: np.ndarray) -> list[float]:
    """For each sample stamp S: (arrival of the first output with stamp >= S) − S, in ms."""
    if stamps.size == 0:
        return []
    s_sorted, r_first = _covering(stamps, recv)
    k = np.searchsorted(s_sorted, np.asarray(samples_ns, dtype=np.int64), side="left")
    ok = k < s_sorted.size
    return list((r_first[k[ok]] - np.asarray(samples_ns, dtype=np.int64)[ok]) / 1e6)


def run_realtime_bench(
    duration_s: float = 60.0,
    case_path: str | None = None,
    trips: Sequence[float] = (236.0, 0.0),
    monitors: bool = True,
    domain_id: int | None = None,
    warmup_s: float = 3.0,
    params_dir: str | None = None,
    progress: Callable[[str], None] | None = None,
    low_latency: bool = False,
    twin_params: dict[str, object] | None = None,
) -> dict[str, Any]:
    """Run the live twin for ``duration_s`` (after ``warmup_s``) and return the figures (ms, counts).

    Parameters come from ``<params_dir>/<node>.yaml`` (default: the package's ``config/``);
    the drive runs ``trips`` (stop heights, m) starting after the warm-up. ``low_latency``:
    the twin publishes envelopes and frequencies at its output rate (100 Hz) and the
    monitors publish /diagnostics after every input instead of at 1 Hz and on change.
    """
    import importlib.util

    from liftsim_ros.nodes import ros_env

    mons = [n for n in MONITORS if monitors and importlib.util.find_spec(f"liftsim_ros.nodes.{n}") is not None]
    params: dict[str, dict[str, object]] = {
        "drive_profile": {"trips": [float(x) for x in trips], "start_delay_s": warmup_s}
    }
    if low_latency:  # envelopes and frequencies at the output rate; monitors publish on every input
        params["twin"] = {"slow_rate_hz": 100.0}
        params["resonance_monitor"] = {"publish_on_input": True}
        params["impact_monitor"] = {"publish_on_input": True}
    if twin_params:  # overrides of the twin's parameters (e.g. an A/B of forecast_nice or energy_check)
        params["twin"] = {**params.get("twin", {}), **twin_params}
    if case_path:
        params["*"] = {"case": str(case_path)}
    lock = threading.Lock()
    sway: list[int] = []
    modal: list[tuple[int, int]] = []
    diags: list[int] = []
    recording = threading.Event()
    # where the graph's executor thread spends its time: every callback's duration, per node
    callbacks: dict[str, list[float]] = {}
    run_handler = ros_env.run_handler

    def timed_handler(handler: Any, node: Any, entity: object) -> BaseException | None:
        w = time.perf_counter()
        try:
            return run_handler(handler, node, entity)
        finally:
            if recording.is_set():
                callbacks.setdefault(node.get_name() if node is not None else "(none)", []).append(
                    time.perf_counter() - w
                )

    ros_env.run_handler = timed_handler  # the SupervisedExecutor runs every handler through it
    try:
        res = _run_graph(
            duration_s, params, mons, domain_id, warmup_s, params_dir, progress, lock, sway, modal, diags, recording
        )
    finally:
        ros_env.run_handler = run_handler
    wall = res["duration_s"]
    res["callback_share_of_a_core"] = {k: round(sum(v) / wall, 4) for k, v in sorted(callbacks.items())}
    res["callbacks_share_sum"] = round(sum(sum(v) for v in callbacks.values()) / wall, 4)
    res["callback_p99_ms"] = {k: round(1e3 * _pct(v, 99), 3) for k, v in sorted(callbacks.items())}
    res["callbacks_per_s"] = {k: round(len(v) / wall, 1) for k, v in sorted(callbacks.items())}
    return res


def _run_graph(
    duration_s: float,
    params: dict[str, dict[str, object]],
    mons: list[str],
    domain_id: int | None,
    warmup_s: float,
    params_dir: str | None,
    progress: Callable[[str], None] | None,
    lock: threading.Lock,
    sway: list[int],
    modal: list[tuple[int, int]],
    diags: list[int],
    recording: threading.Event,
) -> dict[str, Any]:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from liftsim_ros.commands.run import default_params_dir
    from liftsim_ros.io import messages as m
    from liftsim_ros.nodes import ros_env
    from liftsim_ros.nodes.graph import CORE_NODES, Graph

    nodes = [*CORE_NODES, *mons]
    pdir = default_params_dir() if params_dir is None else Path(params_dir)
    files = [str(pdir / f"{n}.yaml") for n in nodes if (pdir / f"{n}.yaml").is_file()]
    with Graph(nodes, use_sim_time=False, params=params, param_files=files, domain_id=domain_id) as g:
        probe = Node("bench_probe", context=g.context)

        def on_sway(msg: JointState) -> None:
            if recording.is_set():
                with lock:
                    sway.append(m.time_to_ns(msg.header.stamp))

        def on_modal(msg: JointState) -> None:
            now = time.time_ns()
            if recording.is_set():
                with lock:
                    modal.append((m.time_to_ns(msg.header.stamp), now))

        def on_diag(msg: Any) -> None:
            now = time.time_ns()
            if recording.is_set() and any(s.name.startswith(tuple(mons)) for s in msg.status):
                with lock:
                    diags.append(now)

        probe.create_subscription(
            JointState, "/building/sway/state", on_sway, ros_env.topic_qos("/building/sway/state")
        )
        probe.create_subscription(
            JointState, "/twin/rope/modal_state", on_modal, ros_env.topic_qos("/twin/rope/modal_state")
        )
        if mons:
            from diagnostic_msgs.msg import DiagnosticArray

            probe.create_subscription(DiagnosticArray, "/diagnostics", on_diag, ros_env.topic_qos("/diagnostics"))
        ex = SingleThreadedExecutor(context=g.context)
        ex.add_node(probe)
        th = threading.Thread(target=ex.spin, name="bench-probe", daemon=True)
        th.start()
        twin = g["twin"]
        hs: Any = getattr(twin, "health", twin)  # the tick counters live in the twin's TwinHealth
        time.sleep(warmup_s)
        missed0, ticks0, comp0 = hs.missed, hs.ticks, hs.compute_sum_s
        core0 = getattr(twin, "core", None)
        steps0 = core0.stepper.stats.steps if core0 is not None else 0
        hs.compute_max_s = 0.0
        timings = getattr(hs, "timings", {})
        timings.clear()
        graph_tid = next((t.native_id for t in threading.enumerate() if t.name == "liftsim-graph"), None)
        cpu0 = _thread_cpu_s(graph_tid)
        recording.set()
        t0 = time.monotonic()
        while time.monotonic() - t0 < duration_s:
            time.sleep(min(1.0, duration_s - (time.monotonic() - t0)) if duration_s > 0 else 0)
            if progress is not None:
                progress(f"realtime bench: {time.monotonic() - t0:5.1f} / {duration_s:.0f} s")
        recording.clear()
        cpu1 = _thread_cpu_s(graph_tid)
        wall = time.monotonic() - t0
        missed, ticks = hs.missed - missed0, hs.ticks - ticks0
        core1: Any = getattr(twin, "core", None)  # (a restarted core counts from 0: then the figure is None)
        same = core1 is not None and core1 is core0
        steps = int(core1.stepper.stats.steps) - steps0 if same else None
        comp_mean = (hs.compute_sum_s - comp0) / max(ticks, 1)
        comp_max = hs.compute_max_s
        forecasts = hs.forecasts
        pub = np.array(timings.pop("publish_at", []), dtype=float)
        dist = {f"tick_{k}_p{q}_ms": 1e3 * _pct(list(v), q) for k, v in sorted(timings.items()) for q in (50, 99)}
        pub_jitter = np.abs(np.diff(pub) * 1e3 - 10.0) if pub.size > 1 else np.array([])
        dist["publish_jitter_p50_ms"] = _pct(pub_jitter, 50)  # at the twin, before delivery to the probe
        dist["publish_jitter_p99_ms"] = _pct(pub_jitter, 99)
        level, message, _ = twin.report()  # type: ignore[attr-defined]
        ex.shutdown(timeout_sec=5.0)
        th.join(timeout=5.0)
        probe.destroy_node()

    period_ms = 10.0
    with lock:
        recv = np.array([r for _, r in modal], dtype=np.int64)
        stamps = np.array([s for s, _ in modal], dtype=np.int64)
        intervals = np.diff(recv) / 1e6 if recv.size > 1 else np.array([])
        jitter = np.abs(intervals - period_ms)
        stamp_dev = np.abs(np.diff(stamps) / 1e6 - period_ms) if stamps.size > 1 else np.array([])
        lat = _latency_ms(sway, stamps, recv)
        lat_mon: list[float] = []
        if mons and diags and stamps.size:
            d = np.array(sorted(diags), dtype=np.int64)
            s_sorted, r_first = _covering(stamps, recv)
            for s in sway:
                k = int(np.searchsorted(s_sorted, s))
                if k < s_sorted.size:
                    j = int(np.searchsorted(d, r_first[k]))
                    if j < d.size:
                        lat_mon.append((int(d[j]) - s) / 1e6)
    return {
        "duration_s": wall,
        "nodes": [*CORE_NODES, *mons],
        "outputs": int(recv.size),
        "output_rate_hz": float(recv.size / wall) if wall > 0 else 0.0,
        "jitter_p50_ms": _pct(jitter, 50),
        "jitter_p99_ms": _pct(jitter, 99),
        "jitter_max_ms": float(jitter.max()) if jitter.size else float("nan"),
        "stamp_jitter_p99_ms": _pct(stamp_dev, 99),
        "arrival_gaps_over_1.5_periods": int(np.sum(intervals > 1.5 * period_ms)),
        "missed_deadlines": int(missed),
        "ticks": int(ticks),
        "integrator_steps": steps,
        "tick_compute_mean_ms": 1e3 * comp_mean,
        "tick_compute_max_ms": 1e3 * comp_max,
        "latency_sway_to_twin_p50_ms": _pct(lat, 50),
        "latency_sway_to_twin_p99_ms": _pct(lat, 99),
        "latency_sway_to_monitor_p50_ms": _pct(lat_mon, 50) if mons else None,
        "latency_sway_to_monitor_p99_ms": _pct(lat_mon, 99) if mons else None,
        **dist,
        # the executor thread's own CPU time (every node's callbacks and the executor between them)
        "graph_thread_cpu_share": (cpu1 - cpu0) / wall if cpu0 is not None and cpu1 is not None else None,
        "forecasts": int(forecasts),
        "twin_status": f"{m.LEVEL_NAMES[level]}: {message}",
    }
