"""``liftsim report <bag>``: PNG plots and a summary table of a twin bag."""

from __future__ import annotations

import argparse

from liftsim_ros.commands.argtypes import existing_path, output_dir


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=existing_path, help="bag directory (or one .mcap file)")
    p.add_argument("--out", type=output_dir, default=None, help="directory for the PNGs (default <bag>/report)")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from liftsim_ros.batch.report import make_report

    bag = Path(args.bag)
    out = Path(args.out) if args.out else (bag if bag.is_dir() else bag.parent) / "report"
    rep = make_report(bag, out)
    print(rep.text())
    return 0
