"""``liftsim bench``: speed and timing figures, measured (never asserted in tests).

Benchmarks:

- ``speed``: real-time factor of the full moving model for N = 2, 4, 8 (compiled kernel) against
  a plain ``solve_ivp`` baseline at equal accuracy and every scipy integrator on the compiled
  right-hand side, with the per-phase time split;
- ``recorder``: small messages at 10 000 msg/s through the recorder node (drops, lag);
- ``realtime``: the live twin on wall time (output jitter, missed deadlines,
  latency from a sway sample to the monitor's diagnostic);
- ``bridge``: messages per second and latency through the Zenoh bridge, both ways;
- ``vertical``: real-time factor of the full moving model with the vertical
  model off, the thesis's three masses and the seed-001 coupled structure;
- ``soak``: the live twin left running on wall time (``--duration``, default 600 s):
  RSS growth, missed deadlines, output rate, caught exceptions, watchdog problems;
- ``ensemble``: random sway scenarios of the speed trip through one library call
  (:func:`liftsim_ros.physics.ensemble.run_ensemble`) on worker processes (default 64 on 2):
  scenario-seconds per wall-second and each scenario's agreement with its single run;
- ``compile``: the kernel's cold compile into an empty numba cache, in a new process as a fresh install
  pays it, on one and on two processes (``--jobs``), and the warm load after it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from typing import Any

from liftsim_ros.commands.argtypes import bounded_float, bounded_int, existing_path, int_list

BENCHES = ("speed", "recorder", "realtime", "bridge", "vertical", "soak", "ensemble", "compile")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", nargs="*", default=["speed"], help=f"benchmarks: {', '.join(BENCHES)} (default speed)")
    p.add_argument("--config", default=None, type=existing_path,
                   help="installation YAML (default: the embedded thesis case)")
    p.add_argument("--modes", type=int_list(1, 16), default=None,
                   help="mode counts for the speed bench, each 1..16 (default 2,4,8)")
    p.add_argument("--duration", type=bounded_float(0.0, 86_400.0, lo_open=True, unit="s"), default=None,
                   help="seconds for recorder (10), realtime (60), bridge (10) and soak (600)")
    p.add_argument("--rate", type=bounded_float(1.0, 1e6, unit="msg/s"), default=None,
                   help="messages per second for the recorder bench (10000)")
    p.add_argument("--low-latency", action="store_true",
                   help="realtime: envelopes at 100 Hz and monitors publishing on every input")
    p.add_argument("--load", action="store_true",
                   help="realtime: keep one core busy with another process during the run (and the forecast timing)")
    p.add_argument("--scipy", default="RK45,DOP853,LSODA,BDF",
                   help="speed: scipy integrators driving the compiled rhs at equal error ('' for none)")
    p.add_argument("--scenarios", type=bounded_int(1, 4096), default=64,
                   help="ensemble: number of random sway scenarios (64)")
    p.add_argument("--workers", type=bounded_int(1, 64), default=2, help="ensemble: worker processes (2)")
    p.add_argument("--jobs", type=int_list(1, 2), default=None,
                   help="compile: process counts to compile with, each 1 or 2 (default 1,2)")
    p.add_argument("--json", action="store_true", help="one JSON object per case on stdout")


def run(args: argparse.Namespace) -> int:
    # one core: keep BLAS single-threaded (set before numpy loads its BLAS)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    from liftsim_ros.bench.speed import run_speed_bench
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.physics.config import default_case_path

    unknown = [w for w in args.what if w not in BENCHES]
    if unknown:
        raise ConfigError("what", unknown[0], f"unknown benchmark (known: {', '.join(BENCHES)})")
    config = args.config or str(default_case_path())

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    if "speed" in args.what:
        modes = tuple(args.modes or (2, 4, 8))
        methods = tuple(m for m in args.scipy.split(",") if m) if args.scipy else ()
        results = run_speed_bench(config, modes, log, scipy_methods=methods)
        if args.json:
            for r in results:
                print(json.dumps(r.as_dict()))
        else:
            _print_speed(results)
    if "recorder" in args.what:
        from liftsim_ros.bench.recorder import run_recorder_bench

        res = run_recorder_bench(args.rate or 10_000, args.duration or 10.0, log=log)
        _print_dict("recorder", res, args.json)
    if "realtime" in args.what:
        from liftsim_ros.bench.speed import forecast_timing
        from liftsim_ros.commands.bench_realtime import run_realtime_bench
        from liftsim_ros.physics.stepper import warm_up_once

        log(f"compiled kernel ready in {warm_up_once():.2f} s")
        busy = _busy_process() if args.load else None
        try:
            res = run_realtime_bench(args.duration or 60.0, progress=log, low_latency=args.low_latency)
            res["load"] = "one busy process (a spinning Python loop) on one core" if busy else "none added"
            res["load_avg_1min_end"] = round(os.getloadavg()[0], 2)
            log("whole-trip forecast timing ...")
            res.update(forecast_timing(config))
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
        _print_dict("realtime", res, args.json)
    if "bridge" in args.what:
        from liftsim_ros.bridge.bench import run_bridge_bench

        res = run_bridge_bench(args.duration or 10.0)
        _print_dict("bridge", res, args.json)
    if "vertical" in args.what:
        from liftsim_ros.bench.vertical import run_vertical_bench

        n_vert_modes = args.modes[0] if args.modes else 4
        for row in run_vertical_bench(config, n_vert_modes, log=log):
            _print_dict(f"vertical/{row['vertical']}", row, args.json)
    if "ensemble" in args.what:
        from liftsim_ros.bench.ensemble import run_ensemble_bench

        n_ens_modes = args.modes[0] if args.modes else 4
        res = run_ensemble_bench(config, args.scenarios, args.workers, n_ens_modes, log=log)
        _print_dict("ensemble", res, args.json)
    if "compile" in args.what:
        from liftsim_ros.bench.compile import run_compile_bench

        for row in run_compile_bench(tuple(args.jobs or (1, 2)), log=log):
            _print_dict(f"compile/{row['processes']}", row, args.json)
    if "soak" in args.what:
        from liftsim_ros.bench.soak import run_soak_bench

        res = run_soak_bench(args.duration or 600.0, args.config, progress=log)
        _print_dict("soak", res, args.json)
    return 0


def _busy_process() -> subprocess.Popen[bytes]:
    """Another process that keeps one core busy (ended by the caller, by its own handle)."""
    return subprocess.Popen([sys.executable, "-c", "while True:\n    pass"])


def _print_speed(results: list[Any]) -> None:
    print(f"{'N':>3} {'sim s':>6} {'RTF':>8} {'numpy RTF':>9} {'baseline RTF':>13} {'speedup':>8} {'our err':>9} "
          f"{'base err':>9} {'base rtol':>9} {'steps':>6} {'rejected':>8} {'evals':>6} {'base nfev':>9} "
          f"{'ref check':>9}")
    for r in results:
        print(f"{r.n_modes:3d} {r.sim_s:6.1f} {r.rtf:8.1f} {r.rtf_numpy:9.1f} {r.baseline_rtf:13.2f} {r.speedup:8.1f} "
              f"{r.max_rel_error:9.2e} {r.baseline_rel_error:9.2e} {r.baseline_rtol:9.0e} {r.steps:6d} "
              f"{r.rejected:8d} {r.force_evaluations:6d} {r.baseline_nfev:9d} {r.reference_check_error:9.1e}")
    for r in results:
        ph = r.phases_s
        total = sum(ph.values()) or 1.0
        split = ", ".join(f"{k} {v:.3f} s ({100 * v / total:.0f} %)" for k, v in ph.items())
        print(f"N={r.n_modes} phases: {split}; modes ({r.basis} basis): {r.eigen_full} decompositions, "
              f"{r.eigen_updates} Jacobi updates")
        for s in r.scipy_compiled:
            note = "" if s.equal_error else " (never reached our error)"
            print(f"N={r.n_modes} solve_ivp({s.method}) on the compiled rhs: RTF {s.rtf:.1f} at rtol {s.rtol:.0e}, "
                  f"err {s.rel_error:.2e}, nfev {s.nfev}{note}")


def _print_dict(name: str, res: dict[str, object], as_json: bool) -> None:
    if as_json:
        print(json.dumps({"bench": name, **res}, default=str))
        return
    print(f"{name}:")
    for key, value in res.items():
        print(f"  {key}: {value}")
