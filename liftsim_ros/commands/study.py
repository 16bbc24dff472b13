"""``liftsim study <study.yaml>``: lift traffic through storms, policies compared, on Dask.

Runs the storm x policy x traffic grid of the study file (see ``config/study.yaml``) on an
embedded Dask ``LocalCluster`` (``--workers``, loopback only) or a running scheduler
(``--scheduler tcp://HOST:8786``), skips the cases already finished in ``--out``, prints the
table, writes ``<out>/results.parquet`` and the plots (``availability_contacts.png``,
``timeline_<storm>.png``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default="config/study.yaml", help="study file (default config/study.yaml)")
    p.add_argument("--out", default=None, help="result directory (default studies/<study name>[-quick]); "
                   "finished cases there are skipped")  # fmt: skip
    p.add_argument("--quick", action="store_true", help="the study's reduced grid (its 'quick' section)")
    p.add_argument("--workers", type=int, default=2, help="worker processes of the embedded LocalCluster (default 2)")
    p.add_argument("--scheduler", default=None, help="address of a Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--duration", type=float, default=None, help="override every case's duration, s")
    p.add_argument("--only", default=None, help="only cases whose id contains this text")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.study import runner
    from liftsim_ros.study.metrics import format_table

    if args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    if args.duration is not None and not args.duration > 0:
        raise ConfigError("--duration", args.duration, "must be > 0 s")
    spec = runner.load_study(args.config)
    cases = runner.expand(spec, quick=args.quick, duration_s=args.duration)
    if args.only:
        cases = [c for c in cases if args.only in c["id"]]
    if not cases:
        raise ConfigError("--only", args.only, "selects no case")
    out = Path(args.out or f"studies/{spec.name}{'-quick' if args.quick else ''}")
    where = args.scheduler or f"LocalCluster of {args.workers} worker(s) on 127.0.0.1"
    print(f"study {spec.name}: {len(cases)} cases on {where}; results in {out}/", flush=True)
    res = runner.run_study(cases, out, args.workers, args.scheduler, None if args.quiet else sys.stderr)
    ids = {c["id"] for c in cases}
    rows = [r for r in res.rows if r.get("case_id") in ids]
    print(format_table(rows))
    print(
        f"\n{res.ran} case(s) run, {res.skipped} already finished, {len(res.failures)} failed; "
        f"wall {res.wall_s:.0f} s on {res.workers or 0} worker(s)"
    )
    if res.ran and res.wall_s > 0:
        print(f"throughput: {res.ran_sim_s / 3600.0:.2f} simulated h in {res.wall_s / 3600.0:.3f} wall h = "
              f"{res.ran_sim_s / res.wall_s:.1f} simulated h per wall h")  # fmt: skip
    runner.write_parquet(rows, out / "results.parquet")
    print(f"results: {out / 'results.parquet'}")
    if not args.no_plots and rows:
        from liftsim_ros.study import plots

        plots.availability_vs_contacts(rows, out / "availability_contacts.png")
        for storm in sorted({str(r["storm"]) for r in rows}):
            tls = runner.load_timelines(out, [r for r in rows if r["storm"] == storm])
            if tls:
                plots.storm_timeline(storm, tls, out / f"timeline_{storm}.png")
        print(f"plots: {out}/availability_contacts.png, {out}/timeline_<storm>.png")
    for cid, tb in res.failures:
        print(f"FAILED {cid}: {tb.strip().splitlines()[-1]}", file=sys.stderr)
    return 1 if res.failures else 0
