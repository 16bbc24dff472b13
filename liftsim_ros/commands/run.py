"""``liftsim run [config]``: the live twin on wall time (building_sway, drive_profile, twin [+ monitors]).

Runs until Ctrl-C (or ``--duration``), printing the twin's health every few seconds.
A watchdog reports a dead executor thread or a node silent for ``--silent-s`` (3 s);
the command exits 1 with the reason on a dead thread or a silence lasting
``--give-up-s`` (10 s). Callback exceptions never end the run: they are caught at the
node boundary and reported as ERROR on /diagnostics (see ``nodes/ros_env.py``).
ROS parameters come from ``<params-dir>/<node>.yaml`` when present; the case file given
on the command line overrides every node's ``case`` parameter.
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
    add_view_arguments(p)


def build_params(args: argparse.Namespace) -> dict[str, dict[str, object]]:
    params: dict[str, dict[str, object]] = {"*": {}}
    if args.config:
        params["*"]["case"] = str(Path(args.config).resolve())
    if args.sway_source:
        params["building_sway"] = {"source": args.sway_source}
    if args.trips:
        params["drive_profile"] = {"trips": [float(x) for x in args.trips]}
    params.update(view_params(args))
    return params


def run(args: argparse.Namespace) -> int:
    import sys

    discovery = apply_discovery(getattr(args, "discovery", "localhost"))  # before rclpy loads

    from liftsim_ros.levels import LEVEL_NAMES
    from liftsim_ros.nodes.graph import CORE_NODES, Graph, Watchdog

    nodes = list(CORE_NODES) + ([] if args.no_monitors else [n for n in MONITORS if available(n)]) + view_nodes(args)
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
        except KeyboardInterrupt:
            print("liftsim run: stopping", flush=True)
        finally:
            dog.stop()
    return 0
