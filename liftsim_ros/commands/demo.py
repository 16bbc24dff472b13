"""``liftsim demo``: the risk, the mitigation and what it cost, on the whole twin graph.

The thesis high-rise case (embedded default) with its harmonic building sway (stated
against typical comfort limits; ``--sway-scale`` reruns at a fraction). The drive
runs a round trip bottom–top–bottom at 4 m/s, twice on the same sway: first without
a controller, then with ``sway_operation`` in the loop (it lowers the speed limit or
parks the car when the monitors say so). Nodes: building_sway, drive_profile, twin,
resonance_monitor, impact_monitor, ride_quality_monitor (+ sway_operation in the
second run), plus the recorder (a real DDS subscriber), in one process on one
executor, on an isolated DDS domain (localhost only). A lock-step clock drives
every node's clock in process, as fast as the graph computes.

Output (``--out``, default ``bags/demo-<stamp>/``): one bag per run
(``1-no-control/``, ``2-sway-operation/``), ``report/index.html`` (verdicts, the
comparison table, every plot of both runs). The console prints the sway, each run's
speed, the findings of both runs (:mod:`liftsim_ros.batch.findings`) and the
comparison table.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from liftsim_ros.commands.argtypes import DOMAIN_ID_MAX, bounded_float, bounded_int, existing_path, new_path
from liftsim_ros.commands.live_options import add_view_arguments, recorder_case, view_nodes, view_params

START_S, DWELL_S, TAIL_S = 1.0, 3.0, 2.0  # the round trip starts at 1 s, dwells 3 s at the top, 2 s after
NODES = ("building_sway", "drive_profile", "twin", "resonance_monitor", "impact_monitor", "ride_quality_monitor")
POLICIES = ("none", "threshold", "sway_operation", "forecast")  # --policy: the study's policies (study/policies.py)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None, type=existing_path,
                   help="installation YAML (default: the embedded thesis case)")
    p.add_argument("--out", type=new_path, default=None, help="bag directory (default bags/demo-<stamp>)")
    p.add_argument("--duration", type=bounded_float(0.0, 3600.0, lo_open=True, unit="s"), default=None,
                   help="sim seconds, at most 3600 (default: the round trip + 2 s)")
    p.add_argument("--speed", type=bounded_float(0.5, 25.0, unit="m/s"), default=4.0,
                   help="rated speed of the round trip, 0.5..25 m/s (default 4; slower trips take hours)")
    p.add_argument("--domain", type=bounded_int(0, DOMAIN_ID_MAX), default=None,
                   help=f"DDS domain, 0..{DOMAIN_ID_MAX} (default: 100 + pid %% 100)")
    p.add_argument("--no-report", action="store_true", help="skip the report plots")
    p.add_argument("--no-sway", action="store_true", help="building at rest (sway amplitudes 0): a control run")
    p.add_argument("--sway-scale", type=bounded_float(0.0, 1.0, unit=""), default=1.0,
                   help="the case's sway amplitudes times this fraction, in [0, 1] (default 1: the design case)")
    p.add_argument("--no-control", action="store_true",
                   help="one run only, without sway_operation (no before/after comparison)")
    p.add_argument("--sequential", action="store_true",
                   help="the two runs one after the other in this process (default: side by side, one process each)")
    p.add_argument("--policy", default=None, choices=POLICIES, metavar="NAME",
                   help=f"the second run with the policy node running this study policy ({' | '.join(POLICIES)}) "
                   "instead of sway_operation; it dispatches the same round trip as trip requests")
    p.add_argument("--policy-params", default="", metavar="YAML",
                   help="with --policy: the policy's parameters as a YAML mapping, e.g. '{slow_m: 0.08, park_m: 0.15}'")
    add_view_arguments(p, record=False)


def config_dir() -> Path:
    """The ROS parameter files: the repo's config/ or the installed share/liftsim_ros/config."""
    repo = Path(__file__).resolve().parents[2] / "config"
    if (repo / "twin.yaml").is_file():
        return repo
    return Path(sys.prefix) / "share" / "liftsim_ros" / "config"


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from liftsim_ros.batch.findings import comparison_rows, format_table, read_findings
    from liftsim_ros.batch.sway_note import sway_statement
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.physics.config import default_case_path, load_lift_case
    from liftsim_ros.physics.kinematics import DriveLimits, TripSequence

    case_path = str(Path(args.config or default_case_path()).resolve())
    case = load_lift_case(case_path)
    if not args.speed > 0.0:
        raise ConfigError("--speed", args.speed, "must be > 0 m/s")
    scale = 0.0 if args.no_sway else float(args.sway_scale)
    if scale != 1.0 and case.scenario.sway.kind != "harmonic":
        rule = f"needs a harmonic case sway (this one is {case.scenario.sway.kind})"
        raise ConfigError("--sway-scale", args.sway_scale, rule)
    drive = case.scenario.drive
    travel = case.installation.geometry.travel_m
    seq = TripSequence.round_trip(
        0.0, travel, DriveLimits(args.speed, drive.a_max_m_s2, drive.j_max_m_s3), dwell_s=DWELL_S, t0_s=START_S
    )
    nominal_s = seq.t_end_s + TAIL_S
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or f"bags/demo-{stamp}")
    if out.exists():
        raise ConfigError("--out", str(out), "already exists; choose a new bag directory")
    out.mkdir(parents=True)
    sp = case.scenario.sway
    scaled = {"amp_in_plane_m": scale * sp.in_plane.amplitude_m}
    scaled["amp_out_of_plane_m"] = scale * sp.out_of_plane.amplitude_m
    params: dict[str, dict[str, Any]] = {
        "building_sway": {"case": case_path, **(scaled if scale != 1.0 else {})},
        "drive_profile": {
            "case": case_path,
            "trips": [travel, 0.0],
            "v_max_m_s": float(args.speed),
            "start_delay_s": START_S,
            "dwell_s": DWELL_S,
        },
        "twin": {"case": case_path},
        "resonance_monitor": {"case": case_path},
        "impact_monitor": {"clearances_file": case_path},
        "sway_operation": {"case": case_path, "normal_speed_m_s": float(args.speed)},
        **view_params(args, case_path),
    }
    domain = args.domain if args.domain is not None else 100 + os.getpid() % 100
    policy = getattr(args, "policy", None)
    runs = [RUNS[0]] if args.no_control else list(RUNS)
    if policy is not None and not args.no_control:
        from liftsim_ros.study.live import parse_policy_params

        parse_policy_params(args.policy_params)  # a bad mapping fails here, naming the option
        runs[1] = (f"with policy {policy}", f"2-policy-{policy}", True)
        params["policy"] = {
            "case": case_path, "policy": policy, "policy_params": args.policy_params, "requests": [travel, 0.0],
            "request_dwell_s": DWELL_S, "request_start_delay_s": START_S,
        }  # fmt: skip
    controller = "sway_operation" if policy is None else f"the policy node ({policy})"
    print(
        f"demo: {case.installation.name}, round trip 0 -> {travel:g} -> 0 m at {args.speed:g} m/s "
        f"({nominal_s:.0f} s of sim time), {'once' if len(runs) == 1 else f'twice: without, then with {controller}'}"
        f", on DDS domain {domain}; recording to {out}"
    )
    print("\n".join(sway_statement(case, scale)))
    if args.no_sway:
        print("  (--no-sway: the building is at rest, a control run)")
    from liftsim_ros.physics.stepper import default_kernel, warm_up_once

    if default_kernel() == "numba":  # compile (or load from the disk cache) before the graph starts
        print(f"physics kernels compiled or loaded in {warm_up_once():.1f} s", flush=True)
    jobs: list[dict[str, Any]] = [
        {
            "bag": out / sub, "params": params, "control": control, "domain": (domain + k) % (DOMAIN_ID_MAX + 1),
            "t_end_s": args.duration if args.duration is not None else nominal_s,
            "until_trip_done": control and args.duration is None, "label": f"run {k + 1}/{len(runs)}",
            "extra_nodes": tuple(view_nodes(args)), "case_path": case_path, "policy": policy if control else None,
        }
        for k, (_, sub, control) in enumerate(runs)
    ]  # fmt: skip
    side_by_side = len(jobs) > 1 and not args.sequential and not view_nodes(args) and (os.cpu_count() or 1) >= 2
    wall0 = time.monotonic()
    if side_by_side:
        print(f"the {len(jobs)} runs go side by side, one process each (--sequential: one after the other)")
        done = run_side_by_side(jobs)
    else:
        done = [run_graph(**job) for job in jobs]
    wall = time.monotonic() - wall0
    results = []
    for k, ((label, sub, _), res) in enumerate(zip(runs, done, strict=True)):
        results.append((label, out / sub, res))
        print(
            f"run {k + 1}/{len(runs)} ({label}): {res.sim_s:.1f} s simulated in {res.wall_s:.1f} s wall "
            f"({res.sim_s / res.wall_s:.2f}x real time, graph set-up {res.setup_s:.1f} s)"
        )
    sim = sum(r.sim_s for _, _, r in results)
    how = "side by side" if side_by_side else "one after the other"
    print(f"demo: {sim:.1f} s simulated in {wall:.1f} s wall, runs {how} ({sim / wall:.2f}x real time overall)")
    found = [(label, bag, read_findings(bag)) for label, bag, _ in results]
    for k, (label, _, f) in enumerate(found):
        print(f"\n=== run {k + 1}: {label} ===")
        print(f.text())
    table = comparison_rows([(label, f.summary()) for label, _, f in found])
    if len(found) > 1:
        print(f"\n=== before and after: what {controller} changed on the same sway ===")
        print(format_table(table))
    if not args.no_report:
        from liftsim_ros.batch.report_html import write_index

        index = write_index(out, found, table, sway_statement(case, scale), case.installation.clearances)
        print(f"\nreport: {index}")
    print(f"bags: {', '.join(str(b) for _, b, _ in results)}")
    return 0


#: (label, bag sub-directory, sway_operation in the loop)
RUNS = (("without control", "1-no-control", False), ("with sway_operation", "2-sway-operation", True))


@dataclass
class RunResult:
    sim_s: float
    wall_s: float  # stepping the clock
    setup_s: float  # creating the graph, finishing the bag


def _child(queue: Any, job: dict[str, Any]) -> None:
    """One run in a spawned process; the result (or the error) goes back through ``queue``."""
    try:
        queue.put((job["label"], run_graph(**job, bar_lines=True), ""))
    except BaseException as exc:
        queue.put((job["label"], None, f"{type(exc).__name__}: {exc}"))
        raise


def run_side_by_side(jobs: list[dict[str, Any]]) -> list[RunResult]:
    """The runs at the same time, one spawned process each (their own DDS domains); results in order."""
    import multiprocessing

    from liftsim_ros.errors import LiftsimError

    ctx = multiprocessing.get_context("spawn")  # rclpy and DDS threads: never fork
    queue = ctx.Queue()
    procs = [ctx.Process(target=_child, args=(queue, job), name=job["label"]) for job in jobs]
    for proc in procs:
        proc.start()
    got: dict[str, RunResult] = {}
    errors = []
    try:
        for _ in procs:
            label, res, err = queue.get()
            if res is None:
                errors.append(f"{label}: {err}")
            else:
                got[label] = res
    finally:
        for proc in procs:
            proc.join(timeout=30.0)
            if proc.is_alive():
                proc.terminate()
    if errors:
        raise LiftsimError("; ".join(errors))
    return [got[job["label"]] for job in jobs]


def run_graph(
    bag: Path,
    params: dict[str, dict[str, Any]],
    control: bool,
    domain: int,
    t_end_s: float,
    until_trip_done: bool = False,
    label: str = "demo",
    extra_nodes: tuple[str, ...] = (),
    case_path: str = "",
    bar_lines: bool = False,
    policy: str | None = None,
) -> RunResult:
    """One lock-step run of the graph into ``bag``; with ``until_trip_done`` it goes on past ``t_end_s``
    until the drive's plan is over (+ the tail), at most ``MAX_STRETCH`` x ``t_end_s``. ``control``: with
    ``sway_operation``, or with ``policy`` (a study policy's name) the policy node, which then dispatches
    the round trip (``params["policy"]["requests"]``; the drive's own script is left out)."""
    from liftsim_ros.batch.progress import ProgressBar
    from liftsim_ros.errors import LiftsimError
    from liftsim_ros.nodes import ros_env  # noqa: F401  (AMENT_PREFIX_PATH before rclpy)
    from liftsim_ros.nodes.graph import Graph, LockstepClock, Watchdog
    from liftsim_ros.nodes.recorder import Recorder

    nodes = NODES + ((("policy",) if policy else ("sway_operation",)) if control else ()) + extra_nodes
    if control and policy:  # the policy node requests the trips; the drive's own script stays at the bottom
        # (a zero-length "trip" to 0 m: the params file's round trip cannot be replaced by an empty list)
        params = {**params, "drive_profile": {**params["drive_profile"], "trips": [0.0]}}
    cfg = config_dir()
    files = [str(cfg / f"{n}.yaml") for n in nodes if (cfg / f"{n}.yaml").is_file()]
    wall0 = time.monotonic()
    bar = ProgressBar(t_end_s, label=label)
    if bar_lines:  # runs side by side share the terminal: a line per 10 %, no redrawing
        bar.tty = False
    with Graph(
        nodes, use_sim_time=True, params={n: params[n] for n in nodes if n in params}, param_files=files,
        domain_id=domain, parameter_services=False, background=False,
    ) as g:  # fmt: skip
        rec = Recorder(
            output=str(bag), context=g.context, parameter_overrides=_sim_time() + recorder_case(case_path),
            start_parameter_services=False,
        )
        g.add_node(rec)
        clock = LockstepClock(g, dt_s=0.01, max_wait_s=MAX_WAIT_S)
        # reports a node silent for 3 s of sim time or a graph stalled; gives up (interrupts this
        # thread, the demo exits 1 with the reason) when that lasts MAX_WAIT_S
        dog = Watchdog(g, silent_s=3.0, give_up_s=MAX_WAIT_S).start()
        setup = time.monotonic() - wall0
        try:
            stats = clock.run_until(t_end_s, progress=bar.update)
            if until_trip_done:
                planner = g["drive_profile"].planner  # type: ignore[attr-defined]
                cap = MAX_STRETCH * t_end_s
                while clock.t_s < cap:
                    done_s = float(planner.plan.t_end_s) + TAIL_S
                    if clock.t_s >= done_s - 1e-9 and not (policy and _requests_open(g["policy"])):
                        break
                    bar.t_end_s = min(cap, max(done_s, clock.t_s + 1.0))
                    stats = clock.run_until(min(cap, clock.t_s + 1.0), progress=bar.update)
        except KeyboardInterrupt:
            if dog.fatal:
                raise LiftsimError(f"the graph cannot recover: {dog.fatal}") from None
            raise
        finally:
            dog.stop()
            bar.close()
            t_fin = time.monotonic()
            rec.finish()
            clock.close()
    setup += time.monotonic() - t_fin
    return RunResult(stats.sim_s, stats.wall_s, setup)


def _requests_open(node: Any) -> bool:
    """The policy node has a scripted trip request still to make, or one not yet served."""
    return bool(node.script.next < len(node.script.targets) or node.host.pending is not None)


MAX_STRETCH = 4.0  # a controlled run may take up to 4x the nominal round trip (slowed or parked car)
MAX_WAIT_S = 600.0  # a lock-step step may wait this long (wall s) for the twin's trip forecast on a loaded machine


def _sim_time() -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter("use_sim_time", value=True), Parameter("start_type_description_service", value=False)]
