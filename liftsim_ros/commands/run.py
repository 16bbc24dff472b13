"""``liftsim run [config]``: the live twin on wall time (building_sway, drive_profile, twin [+ monitors]).

Runs until Ctrl-C (or ``--duration``), printing the twin's health every few seconds.
A watchdog reports a dead executor thread or a node silent for ``--silent-s`` (3 s);
the command exits 1 with the reason on a dead thread or a silence lasting
``--give-up-s`` (10 s). Callback exceptions never end the run: they are caught at the
node boundary and reported as ERROR on /diagnostics (see ``nodes/ros_env.py``).
ROS parameters come from ``<params-dir>/<node>.yaml`` when present; the case file given
on the command line overrides every node's ``case`` parameter.

``--policy NAME`` (``--policy-params YAML``) adds the ``policy`` node: a study policy live
(``none``, ``threshold``, ``sway_operation``, ``forecast``); ``--trips`` then become its scripted
trip requests (each approved or held by the policy) instead of the drive's own script.

``--controller example_controller | policy | external`` runs the graph on sim time instead, on
the gated lock-step clock (:class:`~liftsim_ros.nodes.controller_gate.ControllerGate`): the clock
stands at every ``--control-period-s`` until the controller has answered ``/controller/step``.
``example_controller`` and ``policy`` (``--policy NAME``, gated) are created in the graph;
``external`` waits for your own controller node(s) on the same ROS domain (``--controllers N``).
It runs ``--duration`` simulated seconds (default 60).
"""

from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

from liftsim_ros.commands.argtypes import (
    DOMAIN_ID_MAX,
    bounded_float,
    bounded_int,
    existing_dir,
    existing_path,
    float_list,
)
from liftsim_ros.commands.live_options import add_view_arguments, start_recording, view_nodes, view_params

NAME = "run"
HELP = "the live twin on wall time"

MONITORS = ("resonance_monitor", "impact_monitor", "ride_quality_monitor")
POLICIES = ("none", "threshold", "sway_operation", "forecast")
CONTROLLERS = ("example_controller", "policy", "external")
GATED_DURATION_S = 60.0  # --controller without --duration: this many simulated seconds
MAX_WAIT_S = 600.0  # gated clock: a step may wait this long (wall s) for the graph (the twin's trip forecast)
#: --discovery -> ROS_AUTOMATIC_DISCOVERY_RANGE (None: leave the environment as it is)
DISCOVERY: dict[str, str | None] = {"localhost": "LOCALHOST", "subnet": "SUBNET", "env": None}


def apply_discovery(choice: str) -> str:
    """Set ROS_AUTOMATIC_DISCOVERY_RANGE for ``--discovery`` (before any rclpy context); returns it."""
    import os

    value = DISCOVERY[choice]
    if value is not None:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = value
    return os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "(rmw default)")


def default_params_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "config"


def available(name: str) -> bool:
    return importlib.util.find_spec(f"liftsim_ros.nodes.{name}") is not None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None, type=existing_path,
                   help="installation YAML (default: the embedded thesis case)")
    p.add_argument("--params-dir", type=existing_dir, default=str(default_params_dir()),
                   help="directory of <node>.yaml ROS params files")
    p.add_argument("--duration", type=bounded_float(0.0, 1e7, unit="s"), default=0.0,
                   help="stop after this many seconds (0: until Ctrl-C)")
    p.add_argument("--sway-source", default="", choices=("", "harmonic", "stochastic", "live", "replay"),
                   metavar="SOURCE", help="building_sway source: harmonic | stochastic | live | replay")
    p.add_argument("--trips", type=float_list(0.0, 10_000.0, unit="m"), default=None,
                   help="comma-separated stop heights in m, e.g. 236,0 (default: params file)")
    p.add_argument("--no-monitors", action="store_true", help="run only building_sway, drive_profile and twin")
    p.add_argument("--domain-id", type=bounded_int(0, DOMAIN_ID_MAX), default=None,
                   help=f"ROS domain id, 0..{DOMAIN_ID_MAX} (default: ROS_DOMAIN_ID)")
    p.add_argument("--discovery", choices=tuple(DISCOVERY), default="localhost",
                   help="DDS discovery range: localhost (default: nothing leaves this host), subnet (the "
                   "LAN may see and drive the twin), env (keep ROS_AUTOMATIC_DISCOVERY_RANGE as set)")
    p.add_argument("--silent-s", type=bounded_float(0.5, 600.0, unit="s"), default=3.0,
                   help="report a node with no callback for this long, or a dead executor thread (default 3)")
    p.add_argument("--give-up-s", type=bounded_float(0.5, 3600.0, unit="s"), default=10.0,
                   help="exit 1 when a node stays silent this long (a dead executor thread: at once; default 10)")
    p.add_argument("--status-every", type=bounded_float(0.1, 3600.0, unit="s"), default=5.0,
                   help="seconds between status lines")
    p.add_argument("--policy", default=None, choices=POLICIES, metavar="NAME",
                   help=f"add the policy node with this study policy ({' | '.join(POLICIES)}); --trips become "
                   "its trip requests")
    p.add_argument("--policy-params", default="", metavar="YAML",
                   help="the policy's parameters as a YAML mapping, e.g. '{slow_m: 0.08, park_m: 0.15}'")
    p.add_argument("--controller", default=None, choices=CONTROLLERS,
                   help="run on sim time, the lock-step clock gated by this controller: example_controller, "
                   "policy (the policy node, gated) or external (your own node on this ROS domain)")
    p.add_argument("--control-period-s", type=bounded_float(0.01, 3600.0, unit="s"), default=1.0,
                   help="gated clock: sim seconds between /controller/step requests (a multiple of 0.01; default 1)")
    p.add_argument("--controllers", type=bounded_int(1, 64), default=1,
                   help="gated clock: how many distinct controllers must answer each step (default 1)")
    p.add_argument("--answer-timeout-s", type=bounded_float(0.1, 86400.0, unit="s"), default=60.0,
                   help="gated clock: wall seconds to wait for the answers before giving up (exit 1; default 60)")
    add_view_arguments(p)


def build_params(args: argparse.Namespace) -> dict[str, dict[str, object]]:
    params: dict[str, dict[str, object]] = {"*": {}}
    if args.config:
        params["*"]["case"] = str(Path(args.config).resolve())
    if args.sway_source:
        params["building_sway"] = {"source": args.sway_source}
    policy = getattr(args, "policy", None) or ("none" if getattr(args, "controller", None) == "policy" else None)
    if args.trips and policy is None:
        params["drive_profile"] = {"trips": [float(x) for x in args.trips]}
    if policy is not None:
        from liftsim_ros.study.live import parse_policy_params

        parse_policy_params(args.policy_params)  # a bad mapping fails here, naming the option
        params["policy"] = {"policy": policy, "policy_params": args.policy_params,
                            "gated": getattr(args, "controller", None) == "policy",
                            # the graph has the twin: the forecast starts from its rope state, as in the study
                            "use_modal_state": policy == "forecast"}  # fmt: skip
        if args.trips:
            params["policy"]["requests"] = [float(x) for x in args.trips]
            # the policy dispatches the trips: the drive's own script is one zero-length leg at the start
            # (a leg far in the future would be replanned by every speed limit and forecast by the twin)
            from liftsim_ros.physics.config import default_case_path, load_lift_case

            start = load_lift_case(args.config or default_case_path()).scenario.trip.start_m
            params["drive_profile"] = {"start_m": start, "trips": [start], "start_delay_s": 0.0}
    params.update(view_params(args))
    return params


def graph_nodes(args: argparse.Namespace) -> list[str]:
    from liftsim_ros.nodes.graph import CORE_NODES

    nodes = list(CORE_NODES) + ([] if args.no_monitors else [n for n in MONITORS if available(n)])
    if args.policy is not None or args.controller == "policy":
        nodes.append("policy")
    if args.controller == "example_controller":
        nodes.append("example_controller")
    return nodes + view_nodes(args)


def run(args: argparse.Namespace) -> int:
    import sys

    discovery = apply_discovery(getattr(args, "discovery", "localhost"))  # before rclpy loads

    from liftsim_ros.levels import LEVEL_NAMES
    from liftsim_ros.nodes.graph import Graph, Watchdog

    if args.controller is not None:
        return run_gated(args, discovery)
    nodes = graph_nodes(args)
    pdir = Path(args.params_dir)
    files = [str(pdir / f"{n}.yaml") for n in nodes if (pdir / f"{n}.yaml").is_file()]
    print(f"liftsim run: nodes {', '.join(nodes)}; params {', '.join(Path(f).name for f in files) or '-'}; "
          f"DDS discovery {discovery}", flush=True)
    t_start = time.monotonic()
    with Graph(nodes, use_sim_time=False, params=build_params(args), param_files=files, domain_id=args.domain_id) as g:
        twin = g["twin"]
        start_recording(g, args, str(Path(args.config).resolve()) if args.config else "")  # finished by the graph
        # the watchdog reports a dead executor thread or a node silent for silent_s; it gives up
        # (this command exits 1 with the reason) on a dead thread or a silence lasting give_up_s
        dog = Watchdog(g, silent_s=args.silent_s, give_up_s=args.give_up_s, on_fatal=lambda reason: None).start()
        next_status = t_start + args.status_every
        try:
            while args.duration <= 0 or time.monotonic() - t_start < args.duration:
                time.sleep(0.1)
                if dog.fatal:
                    print(f"liftsim run: stopping, the graph cannot recover: {dog.fatal}", file=sys.stderr, flush=True)
                    return 1
                if time.monotonic() >= next_status:
                    next_status += args.status_every
                    level, message, v = twin.status.current()  # type: ignore[attr-defined]
                    print(
                        f"[{time.monotonic() - t_start:7.1f} s] twin {LEVEL_NAMES[level]}: {message}; "
                        f"lag {1e3 * float(v.get('lag_s', 0.0)):.1f} ms, missed {v.get('missed_deadlines')}, "
                        f"ticks {v.get('ticks')}, forecasts {v.get('forecasts')}",
                        flush=True,
                    )
                    if "policy" in g.nodes:
                        print(f"    {policy_line(g['policy'])}", flush=True)
        except KeyboardInterrupt:
            print("liftsim run: stopping", flush=True)
        finally:
            dog.stop()
    return 0


def policy_line(node: object) -> str:
    """One status line of the policy node."""
    from liftsim_ros.levels import LEVEL_NAMES

    level, message, v = node.status.current()  # type: ignore[attr-defined]
    return (f"policy {LEVEL_NAMES[level]}: {message}; requests {v.get('requests')}, approved {v.get('approved')}, "
            f"held {v.get('held')} (+{v.get('held_out_of_service')} out of service), sway level "
            f"{float(v.get('sway_level_m', 0.0)):.3f} m")  # fmt: skip


def run_gated(args: argparse.Namespace, discovery: str) -> int:
    """``--controller``: the graph on sim time, the lock-step clock gated by the controller(s)."""
    import sys

    from rclpy.parameter import Parameter

    from liftsim_ros.errors import LiftsimError
    from liftsim_ros.nodes.controller_gate import ControllerGate
    from liftsim_ros.nodes.graph import Graph

    nodes = graph_nodes(args)
    pdir = Path(args.params_dir)
    files = [str(pdir / f"{n}.yaml") for n in nodes if (pdir / f"{n}.yaml").is_file()]
    duration = args.duration if args.duration > 0 else GATED_DURATION_S
    print(f"liftsim run: gated lock-step on sim time ({duration:g} s, control period {args.control_period_s:g} s, "
          f"controller {args.controller}); nodes {', '.join(nodes)}; DDS discovery {discovery}",
          flush=True)  # fmt: skip
    with Graph(nodes, use_sim_time=True, params=build_params(args), param_files=files, domain_id=args.domain_id,
               parameter_services=False, background=False) as g:  # fmt: skip
        rec = None
        if args.record is not None:
            from liftsim_ros.commands.live_options import recorder_case
            from liftsim_ros.nodes.recorder import Recorder, default_output

            case_path = str(Path(args.config).resolve()) if args.config else ""
            overrides = [Parameter("use_sim_time", value=True), *recorder_case(case_path)]
            rec = Recorder(output=args.record or default_output(), context=g.context, start_parameter_services=False,
                           parameter_overrides=overrides)  # fmt: skip
            g.add_node(rec)
            print(f"recording to {rec.output}", flush=True)
        n = args.controllers if args.controller == "external" else 1
        gate = ControllerGate(g, control_period_s=args.control_period_s, controllers=n,
                              answer_timeout_s=args.answer_timeout_s, dt_s=0.01, max_wait_s=MAX_WAIT_S)  # fmt: skip
        if args.controller == "external":
            print(f"waiting for {n} controller(s) to answer /controller/step on ROS domain "
                  f"{g.domain_id if g.domain_id is not None else '(ROS_DOMAIN_ID)'}, e.g. "
                  "`example_controller` in another shell", flush=True)  # fmt: skip
        next_status = [args.status_every]

        def progress(t_s: float) -> None:
            if t_s + 1e-9 >= next_status[0]:
                next_status[0] += args.status_every
                line = f"[sim {t_s:7.1f} s] {gate.periods} control periods answered, {gate.wait_wall_s:.1f} s waiting"
                print(line, flush=True)
                if "policy" in g.nodes:
                    print(f"    {policy_line(g['policy'])}", flush=True)

        try:
            stats = gate.run_until(duration, progress=progress)
        except LiftsimError as exc:
            print(f"liftsim run: {exc}", file=sys.stderr, flush=True)
            return 1
        except KeyboardInterrupt:
            print("liftsim run: stopping", flush=True)
            return 0
        finally:
            if rec is not None:
                rec.finish()
            gate.close()
        print(f"liftsim run: {stats.sim_s:.1f} s simulated in {stats.wall_s:.1f} s wall ({gate.periods} control "
              f"periods, {gate.requests} step requests, {gate.wait_wall_s:.1f} s waiting for answers)",
              flush=True)  # fmt: skip
    return 0
