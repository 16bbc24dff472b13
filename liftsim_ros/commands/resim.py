"""``liftsim resim <bag> --config <case.yaml>``: a bag's recorded inputs through another twin.

The recorded sway (``/building/sway/state``, else ``/building/sway/displacement``) and drive
(``/drive/plan``, else ``/drive/state``) drive a twin built from ``--config``; every input
topic is copied to the new bag byte for byte (same CDR, same log times), the twin's outputs
and its ``/diagnostics`` status are new.
"""

from __future__ import annotations

import argparse
import sys

from liftsim_ros.commands.argtypes import existing_path, new_path
from liftsim_ros.commands.simulate import (
    DURATION,
    MAX_DURATION_S,
    MAX_MODES,
    MAX_RATE_HZ,
    MODES,
    RATE,
    add_monitor_arguments,
    monitor_options,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=existing_path, help="recorded bag directory (or one .mcap file)")
    p.add_argument(
        "--config",
        default=None,
        type=existing_path,
        help="lift case for the new twin (default: the case stored in the bag, else the embedded one)",
    )
    p.add_argument("--out", type=new_path, default=None,
                   help="bag directory to create (default bags/resim-<YYYYmmdd-HHMMSS>)")
    p.add_argument(
        "--duration", type=DURATION, default=None,
        help=f"stop after this many sim seconds, at most {MAX_DURATION_S:g} (default: the bag's end)"
    )
    p.add_argument("--modes", type=MODES, default=None,
                   help=f"Galerkin modes per section, 1..{MAX_MODES} (default: the case's n_modes)")
    p.add_argument("--rate", type=RATE, default=100.0, help=f"twin output rate, 1..{MAX_RATE_HZ:g} Hz (default 100)")
    p.add_argument("--no-forecast", action="store_true", help="do not forecast the recorded plans")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_monitor_arguments(p)


def run(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from liftsim_ros.batch import bagio
    from liftsim_ros.batch.progress import ProgressBar
    from liftsim_ros.batch.runner import BatchOptions, resimulate
    from liftsim_ros.commands.simulate import (
        case_custom_data,
        check_frames,
        check_out,
        default_out,
        load_case_with_modes,
    )
    from liftsim_ros.physics.config import LiftCase, default_case_path
    from liftsim_ros.timeunits import NS_PER_S

    out = args.out or default_out("resim")
    check_out(out)
    rec = bagio.read_inputs(args.bag)
    if args.config:
        case = load_case_with_modes(args.config, args.modes)
    elif bagio.KEY_CASE_YAML in rec.custom_data and rec.custom_data.get(bagio.KEY_KIND) == "lift":
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / "case.yaml"
            f.write_text(rec.custom_data[bagio.KEY_CASE_YAML], encoding="utf-8")
            case = load_case_with_modes(str(f), args.modes)
    else:
        case = load_case_with_modes(str(default_case_path()), args.modes)
    assert isinstance(case, LiftCase)
    case_label = args.config or (
        f"the case stored in the bag ({rec.custom_data.get(bagio.KEY_CASE_SOURCE, '?')})"
        if bagio.KEY_CASE_YAML in rec.custom_data
        else "embedded"
    )
    opts = BatchOptions(duration_s=args.duration, rate_hz=args.rate, forecast=not args.no_forecast,
                        monitors=monitor_options(args))  # fmt: skip
    t_end = rec.end_ns / NS_PER_S if args.duration is None else min(args.duration, rec.end_ns / NS_PER_S)
    check_frames(t_end, args.rate)
    bar = ProgressBar(t_end, "resim", stream=None if args.quiet else sys.stderr)
    custom = case_custom_data(case, opts.marker_magnify)
    custom["liftsim.resim_of"] = str(args.bag)
    with bagio.ContractBag(out, custom) as bag:
        for name in dict.fromkeys(msg.topic for msg in rec.raw):
            bag.add_raw_topic(rec.topics[name])
        summary = resimulate(case, rec, opts, bag.write, bag.write_raw, bar.update)
        bar.close()
    summary.counts = dict(bag.counts)
    summary.out = out
    copied = sorted(dict.fromkeys(msg.topic for msg in rec.raw))
    print(
        f"inputs from {args.bag}: sway from {rec.sway_topic} ({rec.sway_t_s.size} samples), "
        f"drive from {'/drive/plan (' + str(len(rec.plans)) + ' plans)' if rec.plans else '/drive/state samples'}"
    )
    print(f"copied unchanged: {', '.join(copied)}")
    print(f"case: {case_label} ({case.installation.name}, N = {case.scenario.model.n_modes} modes)")
    print(summary.format())
    return 0
