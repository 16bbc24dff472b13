"""``liftsim bench compile``: the kernel's cold compile, as a fresh install pays it, and its warm load.

For each process count asked for (default 1 then 2), a new Python process compiles the kernel
(:func:`liftsim_ros.physics.warm_up.warm_up`) into an empty numba cache directory of its own, as a
fresh clone's ``bash dev.sh`` does; then another new process loads it from that cache, as every
later run does. Reports both times (warm-up seconds inside the process, and the process's wall time
with Python's start and the imports), the ratio to the first row, and the 1-minute load average
before and after each row, since this is a shared machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

from liftsim_ros.physics.warm_up import JOBS_ENV

_CHILD = "from liftsim_ros.physics.warm_up import warm_up\nprint(f'{warm_up():.6f}')\n"


def _child(env: dict[str, str]) -> tuple[float, float]:
    """(warm-up seconds it printed, wall seconds of the whole process)."""
    wall = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - wall
    if out.returncode != 0:
        raise RuntimeError(f"compile bench child failed (exit {out.returncode}):\n{out.stderr[-3000:]}")
    return float(out.stdout.strip().splitlines()[-1]), wall


def run_compile_bench(jobs: tuple[int, ...] = (1, 2), log: Callable[[str], None] = print) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    colds: list[float] = []
    for j in jobs:
        with tempfile.TemporaryDirectory(prefix="liftsim-numba-cache-") as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, OPENBLAS_NUM_THREADS="1")
            env[JOBS_ENV] = str(j)
            load0 = os.getloadavg()[0]
            log(f"compile: {j} process(es), empty cache {cache} ...")
            cold, cold_wall = _child(env)
            log(f"compile: {j} process(es): {cold:.1f} s; loading it in a new process ...")
            warm, warm_wall = _child(env)
            colds.append(cold)
            rows.append({
                "processes": j,
                "cold_compile_s": round(cold, 1),
                "cold_process_wall_s": round(cold_wall, 1),
                "warm_load_s": round(warm, 2),
                "warm_process_wall_s": round(warm_wall, 2),
                "load_avg_1min_start": round(load0, 2),
                "load_avg_1min_end": round(os.getloadavg()[0], 2),
                "cpu_count": os.cpu_count(),
            })  # fmt: skip
    for row, cold in zip(rows, colds, strict=True):
        row["first_row_over_this"] = round(colds[0] / cold, 2) if cold > 0 else None
    return rows
