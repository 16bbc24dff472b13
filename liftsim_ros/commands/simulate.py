"""``liftsim simulate <config>``: the twin faster than real time, written to a bag, summarised.

A lift case (``kind: lift``) runs the whole twin (sway, drive, rope model, forecast) and
writes every contract topic; a vertical-model file (top-level ``vertical_model``) runs the
seed-001 vertical n:1 model over one trip and prints the ISO 18738-1 ride-quality table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from liftsim_ros.commands.argtypes import bounded_float, bounded_int, existing_path, new_path

if TYPE_CHECKING:
    from liftsim_ros.batch.bus import MonitorOptions

#: longest batch run, sim s, and highest output rate, Hz: the bounds that keep a command finite
MAX_DURATION_S = 3600.0
MAX_RATE_HZ = 2000.0
#: most output frames (sim duration x rate) one batch run writes: the product is bounded too,
#: so no combination of --duration, --rate and a slow trip runs for hours
MAX_FRAMES = 1_000_000
#: slowest drive limits of a vertical-model trip (a slower trip would take hours of sim time)
MIN_DRIVE = 0.05
#: Galerkin modes per section a batch run takes
MAX_MODES = 16
DURATION = bounded_float(0.0, MAX_DURATION_S, lo_open=True, unit="s")
RATE = bounded_float(1.0, MAX_RATE_HZ, unit="Hz")
MODES = bounded_int(1, MAX_MODES)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "config",
        nargs="?",
        default=None,
        type=existing_path,
        help="lift case or vertical-model YAML (default: the embedded thesis high-rise case)",
    )
    p.add_argument("--out", type=new_path, default=None,
                   help="bag directory to create (default bags/sim-<YYYYmmdd-HHMMSS>)")
    p.add_argument(
        "--duration",
        type=DURATION,
        default=None,
        help=f"sim seconds, at most {MAX_DURATION_S:g} (default: the case's duration_s, else the trip's end "
        "+ 10 s; parked car 60 s)",
    )
    p.add_argument("--modes", type=MODES, default=None,
                   help=f"Galerkin modes per section, 1..{MAX_MODES} (default: the case's n_modes)")
    p.add_argument(
        "--rate",
        type=RATE,
        default=None,
        help=f"rate of /clock, /drive/state, modal state and car IMU, 1..{MAX_RATE_HZ:g} Hz (default 100 as the "
        "contract; vertical model 500, since ISO 18738-1 weighting needs > 200 Hz)",
    )
    p.add_argument("--no-forecast", action="store_true", help="do not run the forecast on the plan")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_monitor_arguments(p)
    g = p.add_argument_group("vertical-model trip (config with vertical_model)")
    g.add_argument("--speed", type=bounded_float(MIN_DRIVE, 25.0, unit="m/s"), default=1.0,
                   help=f"rated speed, {MIN_DRIVE:g}..25 m/s (default 1.0)")
    g.add_argument("--accel", type=bounded_float(MIN_DRIVE, 5.0, unit="m/s^2"), default=0.8,
                   help=f"acceleration limit, {MIN_DRIVE:g}..5 m/s^2 (default 0.8)")
    g.add_argument("--jerk", type=bounded_float(MIN_DRIVE, 20.0, unit="m/s^3"), default=1.0,
                   help=f"jerk limit, {MIN_DRIVE:g}..20 m/s^3 (default 1.0)")


def add_monitor_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-monitors", action="store_true",
                   help="do not run the resonance, impact and ride-quality monitors "
                   "(no /twin/risk/*, /twin/ride_quality)")
    p.add_argument("--sway-operation", action="store_true",
                   help="also run the sway_operation controller prototype: its speed limits and park commands "
                   "replan the drive (resim: recorded only, the recorded drive is replayed)")  # fmt: skip


def monitor_options(args: argparse.Namespace) -> MonitorOptions:
    """The batch runner's monitor options from --no-monitors / --sway-operation."""
    from liftsim_ros.batch.bus import MonitorOptions

    on = not args.no_monitors
    return MonitorOptions(resonance=on, impact=on, ride_quality=on, sway_operation=bool(args.sway_operation))


def default_out(prefix: str) -> str:
    return f"bags/{prefix}-{time.strftime('%Y%m%d-%H%M%S')}"


def check_out(out: str) -> None:
    from liftsim_ros.errors import BagError

    if Path(out).exists():
        raise BagError(f"--out {out}: already exists; choose another directory (bags are never overwritten)")


def case_custom_data(case: object, magnify: float) -> dict[str, str]:
    """Strings for the bag's metadata: what the report and resim need to know about the case."""
    from liftsim_ros.batch import bagio
    from liftsim_ros.physics.config import LiftCase

    assert isinstance(case, LiftCase)
    b = case.installation.building
    sp = case.scenario.sway
    data = {
        bagio.KEY_KIND: "lift",
        bagio.KEY_CASE_SOURCE: str(case.source or ""),
        bagio.KEY_BUILDING_HEIGHT: repr(b.height_m),
        bagio.KEY_MODE_SHAPE: b.mode_shape,
        bagio.KEY_MAGNIFY: repr(magnify),
        bagio.KEY_N_MODES: str(case.scenario.model.n_modes),
        bagio.KEY_SWAY_HZ: f"{sp.in_plane.freq_hz!r} {sp.out_of_plane.freq_hz!r}",
        bagio.KEY_GRAVITY: repr(case.installation.gravity_m_s2),
    }
    if case.source and Path(case.source).is_file():
        data[bagio.KEY_CASE_YAML] = Path(case.source).read_text(encoding="utf-8")
    return data


def check_frames(duration_s: float, rate_hz: float) -> None:
    """ConfigError when a run would write more than :data:`MAX_FRAMES` frames (it would take hours)."""
    from liftsim_ros.errors import ConfigError

    frames = duration_s * rate_hz
    if frames > MAX_FRAMES:
        raise ConfigError(
            "--rate x --duration",
            f"{duration_s:g} s x {rate_hz:g} Hz",
            f"{frames:.3g} frames; at most {MAX_FRAMES:g} per run (lower --rate or --duration)",
        )


def load_case_with_modes(path: str, modes: int | None) -> object:
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.physics.config import load_lift_case

    case = load_lift_case(path)
    if modes is not None:
        if modes < 1 or modes > MAX_MODES:
            raise ConfigError("--modes", modes, f"must be an integer in [1, {MAX_MODES}]")
        case = case.with_options(n_modes=modes)
    return case


def run(args: argparse.Namespace) -> int:
    from liftsim_ros.batch.bagio import ContractBag
    from liftsim_ros.batch.progress import ProgressBar
    from liftsim_ros.batch.runner import BatchOptions, case_plan, run_duration_s, simulate
    from liftsim_ros.batch.vertical import is_vertical_config
    from liftsim_ros.physics.config import LiftCase, default_case_path

    path = str(args.config or default_case_path())
    out = args.out or default_out("sim")
    check_out(out)
    if is_vertical_config(path):
        return run_vertical(args, path, out)
    case = load_case_with_modes(path, args.modes)
    assert isinstance(case, LiftCase)
    opts = BatchOptions(duration_s=args.duration, rate_hz=args.rate or 100.0, forecast=not args.no_forecast,
                        monitors=monitor_options(args))  # fmt: skip
    duration = run_duration_s(case, opts, case_plan(case, opts.start_delay_s))
    check_frames(duration, opts.rate_hz)
    bar = ProgressBar(duration, "simulate", stream=None if args.quiet else sys.stderr)
    with ContractBag(out, case_custom_data(case, opts.marker_magnify)) as bag:
        summary = simulate(case, opts, bag.write, bar.update)
        bar.close()
    summary.counts = dict(bag.counts)
    summary.out = out
    print(
        f"case: {path} ({case.installation.name}, N = {case.scenario.model.n_modes} modes, "
        f"trip {case.scenario.trip.kind})"
    )
    print(summary.format())
    return 0


def run_vertical(args: argparse.Namespace, path: str, out: str) -> int:
    from liftsim_ros.batch import bagio
    from liftsim_ros.batch.bagio import ContractBag
    from liftsim_ros.batch.progress import ProgressBar
    from liftsim_ros.batch.vertical import VerticalRunOptions, simulate_vertical
    from liftsim_ros.physics.vertical_nroping import load_vertical_params

    params = load_vertical_params(path)
    opts = VerticalRunOptions(
        v_max_m_s=args.speed,
        a_max_m_s2=args.accel,
        j_max_m_s3=args.jerk,
        duration_s=args.duration,
        rate_hz=args.rate or 500.0,
    )
    from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip

    trip = SCurveTrip.plan(
        0.0,
        params.installation.travel_m,
        DriveLimits(opts.v_max_m_s, opts.a_max_m_s2, opts.j_max_m_s3),
        opts.start_delay_s,
    )
    check_frames(opts.duration_s or trip.t_end_s + opts.settle_s, opts.rate_hz)
    bar = ProgressBar(1.0, "simulate (vertical)", stream=None if args.quiet else sys.stderr)
    custom = {
        bagio.KEY_KIND: "vertical",
        bagio.KEY_CASE_SOURCE: path,
        bagio.KEY_GRAVITY: repr(params.gravity_m_s2),
        bagio.KEY_CASE_YAML: Path(path).read_text(encoding="utf-8"),
    }
    with ContractBag(out, custom) as bag:
        first = True

        def progress(t: float) -> None:
            nonlocal first
            if first:
                bar.t_end_s = max(bar.t_end_s, t + 1e-9)
                first = False
            bar.update(min(t, bar.t_end_s))

        bar.t_end_s = opts.duration_s or trip.t_end_s + opts.settle_s
        summary = simulate_vertical(params, opts, bag.write, progress)
        bar.close()
    summary.out = out
    print(f"config: {path} (vertical model, {params.roping.ratio}:1 roping, travel {params.installation.travel_m:g} m)")
    print(summary.format())
    print("(x, y: the vertical model has no lateral motion, so no lateral vibration figures)")
    return 0
