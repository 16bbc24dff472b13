"""``liftsim demo``: the whole twin graph on sim time, recorded, summarised and plotted.

The thesis high-rise case (embedded default) with its harmonic building sway;
the drive runs a round trip bottom–top–bottom at 4 m/s. Nodes: building_sway,
drive_profile, twin, resonance_monitor, impact_monitor, ride_quality_monitor,
plus the recorder, in one process on one executor, on an isolated DDS domain
(localhost only). A lock-step clock drives sim time as fast as the graph
computes. Afterwards the bag is read back: the monitors' findings (which
ropes, where, when, how close to the walls) are printed and the report plots
are written into the bag folder.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from liftsim_ros.commands.argtypes import DOMAIN_ID_MAX, bounded_float, bounded_int, existing_path, new_path
from liftsim_ros.commands.live_options import add_view_arguments, recorder_case, view_nodes, view_params

START_S, DWELL_S, TAIL_S = 1.0, 3.0, 2.0  # the round trip starts at 1 s, dwells 3 s at the top, 2 s after
NODES = ("building_sway", "drive_profile", "twin", "resonance_monitor", "impact_monitor", "ride_quality_monitor")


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
    add_view_arguments(p, record=False)


def config_dir() -> Path:
    """The ROS parameter files: the repo's config/ or the installed share/liftsim_ros/config."""
    repo = Path(__file__).resolve().parents[2] / "config"
    if (repo / "twin.yaml").is_file():
        return repo
    return Path(sys.prefix) / "share" / "liftsim_ros" / "config"


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from liftsim_ros.batch.progress import ProgressBar
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.nodes import ros_env  # noqa: F401  (AMENT_PREFIX_PATH before rclpy)
    from liftsim_ros.nodes.graph import Graph, LockstepClock
    from liftsim_ros.nodes.recorder import Recorder
    from liftsim_ros.physics.config import default_case_path, load_lift_case
    from liftsim_ros.physics.kinematics import DriveLimits, TripSequence

    case_path = str(Path(args.config or default_case_path()).resolve())
    case = load_lift_case(case_path)
    if not args.speed > 0.0:
        raise ConfigError("--speed", args.speed, "must be > 0 m/s")
    drive = case.scenario.drive
    travel = case.installation.geometry.travel_m
    seq = TripSequence.round_trip(
        0.0, travel, DriveLimits(args.speed, drive.a_max_m_s2, drive.j_max_m_s3), dwell_s=DWELL_S, t0_s=START_S
    )
    t_end = args.duration if args.duration is not None else seq.t_end_s + TAIL_S
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or f"bags/demo-{stamp}")
    if out.exists():
        raise ConfigError("--out", str(out), "already exists; choose a new bag directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    cfg = config_dir()
    files = [str(cfg / f"{n}.yaml") for n in NODES if (cfg / f"{n}.yaml").is_file()]
    params: dict[str, dict[str, Any]] = {
        "building_sway": {
            "case": case_path,
            **({"amp_in_plane_m": 0.0, "amp_out_of_plane_m": 0.0} if args.no_sway else {}),
        },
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
        **view_params(args, case_path),
    }
    domain = args.domain if args.domain is not None else 100 + os.getpid() % 100
    print(
        f"demo: {case.installation.name}, round trip 0 -> {travel:g} -> 0 m at {args.speed:g} m/s, "
        f"{t_end:.0f} s of sim time on DDS domain {domain}; recording to {out}",
        file=sys.stderr,
    )
    wall0 = time.monotonic()
    bar = ProgressBar(t_end, label="demo")
    rec_overrides = _sim_time() + recorder_case(case_path)  # the recorder's /tf heights come from the case
    with Graph((*NODES, *view_nodes(args)), use_sim_time=True, params=params, param_files=files, domain_id=domain) as g:
        rec = Recorder(output=str(out), context=g.context, parameter_overrides=rec_overrides)
        g.add_node(rec)
        clock = LockstepClock(g, dt_s=0.01)
        try:
            stats = clock.run_until(t_end, progress=bar.update)
        finally:
            bar.close()
            rec.finish()
            clock.close()
    wall = time.monotonic() - wall0
    print(f"demo: {stats.sim_s:.1f} s simulated in {wall:.1f} s wall ({stats.sim_s / wall:.1f}x real time)")
    print(findings(out))
    if not args.no_report:
        from liftsim_ros.batch.report import make_report

        rep = make_report(out, out / "report")
        print(f"report plots: {out / 'report'}")
        del rep
    print(f"bag: {out}")
    return 0


def _sim_time() -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter("use_sim_time", value=True)]


def findings(bag: Path) -> str:
    """The monitors' WARN/ERROR episodes from the recorded /diagnostics, as a table."""
    episodes = collect_episodes(bag)
    names = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
    if not episodes:
        return "monitor findings: every rope stayed clear of resonance and of the walls (all OK)"
    rows = [f"{'monitor: rope':<40} {'level':<6} {'from s':>7} {'to s':>7} {'worst s':>7} {'car m':>6}  at the worst"]
    for ep in episodes:
        rows.append(
            f"{ep['name']:<40} {names[ep['level']]:<6} {ep['t0']:7.1f} {ep['t1']:7.1f} {ep['t_worst']:7.1f} "
            f"{ep['car_m']:6.1f}  {ep['detail']}"
        )
    return f"monitor findings ({len(episodes)} WARN/ERROR episodes):\n" + "\n".join(rows)


def collect_episodes(bag: Path) -> list[dict[str, Any]]:
    """WARN/ERROR episodes of the resonance and impact monitors in a bag, sorted by monitor and time.

    Each: name (``<monitor>: <rope>``), level (worst), t0/t1 (s), t_worst and
    car_m (car height then), detail (the status message and key-values at the worst).
    """
    from liftsim_ros.io import BagReader
    from liftsim_ros.io.cdr import deserialize

    reader = BagReader(bag)
    heights: list[tuple[float, float]] = []
    episodes: dict[str, dict[str, Any]] = {}
    open_: dict[str, dict[str, Any]] = {}
    for msg in reader.messages(topics=["/diagnostics", "/drive/state"]):
        t = msg.log_time_ns * 1e-9
        obj = deserialize(msg.data, msg.type_name)
        if msg.topic == "/drive/state":
            if obj.points:
                heights.append((t, float(obj.points[0].positions[0])))
            continue
        for st in obj.status:
            if not (st.name.startswith("resonance_monitor: ") or st.name.startswith("impact_monitor: ")):
                continue
            level = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
            kv = {k.key: k.value for k in st.values}
            cur = open_.get(st.name)
            if level in (1, 2):
                if cur is None:
                    cur = {
                        "name": st.name,
                        "t0": t,
                        "t1": t,
                        "level": level,
                        "msg": st.message,
                        "kv": kv,
                        "worst": float("inf"),
                        "t_worst": t,
                    }
                    open_[st.name] = cur
                    episodes.setdefault(st.name, {"count": 0, "items": []})["items"].append(cur)
                cur["t1"] = t
                cur["level"] = max(cur["level"], level)
                try:  # impact: smallest margin; resonance: smallest detuning
                    badness = float(kv.get("margin_m", kv.get("detuning", "inf")))
                except ValueError:
                    badness = float("inf")
                if badness < cur["worst"]:
                    cur["worst"], cur["kv"], cur["msg"], cur["t_worst"] = badness, kv, st.message, t
            elif cur is not None:
                open_.pop(st.name)

    def height_at(t: float) -> float:
        best = min(heights, key=lambda p: abs(p[0] - t)) if heights else (t, float("nan"))
        return best[1]

    out = []
    for name in sorted(episodes):
        for ep in episodes[name]["items"]:
            kv = ep["kv"]
            if name.startswith("impact"):
                detail = (
                    f"{ep['msg']}; closest {kv.get('displacement_m', '?')} m vs clearance "
                    f"{kv.get('clearance_m', '?')} m ({kv.get('direction', '')}) at z {kv.get('worst_z_m', '?')} m"
                )
            else:
                detail = ep["msg"]
                if "rope_freq_hz" in kv:
                    detail += f" (rope {kv['rope_freq_hz']} Hz, sway {kv.get('sway_freq_hz', '?')} Hz)"
            out.append({**ep, "car_m": height_at(ep["t_worst"]), "detail": detail})
    return out
