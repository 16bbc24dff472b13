"""``liftsim bench ensemble``: random sway scenarios of the speed trip through one library call.

64 scenarios (default) of harmonic sway with random amplitudes (0.1–0.9 m) and frequencies
(0.15–0.45 Hz) in both planes, the thesis high-rise trip at 4 m/s, N = 4, through
:func:`liftsim_ros.physics.ensemble.run_ensemble` on ``workers`` processes. Reports the
scenario-seconds simulated per wall-second and each scenario's agreement with its single run
(the same scenario through :func:`~liftsim_ros.physics.ensemble.run_scenario` in this process):
the largest |Δq| over the largest |q|.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.ensemble import EnsembleSpec, random_scenarios, run_ensemble, run_scenario


def run_ensemble_bench(
    config: str,
    n_scenarios: int = 64,
    workers: int = 2,
    n_modes: int = 4,
    seed: int = 14,
    log: Callable[[str], None] = print,
) -> dict[str, object]:
    from liftsim_ros.physics.kernel_steps import warm_up

    log(f"compiled kernel ready in {warm_up():.2f} s")
    spec = EnsembleSpec(load_lift_case(config), n_modes=n_modes)
    scenarios = random_scenarios(n_scenarios, seed)
    log(f"ensemble: {n_scenarios} scenarios on {workers} worker processes ...")
    wall = time.perf_counter()
    runs = run_ensemble(spec, scenarios, workers)
    wall = time.perf_counter() - wall
    sim = float(sum(r.sim_s for r in runs))
    log(f"ensemble: {sim:.0f} scenario-seconds in {wall:.1f} s; now each scenario on its own ...")
    agreement = []
    for k, (sc, r) in enumerate(zip(scenarios, runs, strict=True)):
        single = run_scenario(spec, sc)
        agreement.append(float(np.max(np.abs(single.q - r.q)) / max(float(np.max(np.abs(single.q))), 1e-300)))
        if k % 16 == 15:
            log(f"  {k + 1} of {n_scenarios} checked")
    steps = np.array([r.steps for r in runs])
    return {
        "scenarios": n_scenarios,
        "workers": workers,
        "n_modes": n_modes,
        "scenario_s": round(sim, 1),
        "wall_s": round(wall, 2),
        "scenario_s_per_wall_s": round(sim / wall, 1),
        "per_worker_rtf": round(sim / wall / workers, 1),
        "steps_min_median_max": [int(steps.min()), int(np.median(steps)), int(steps.max())],
        "rejected_total": int(sum(r.rejected for r in runs)),
        "agreement_with_single_run_worst": float(f"{max(agreement):.3g}"),
        "agreement_with_single_run_all_zero": bool(max(agreement) == 0.0),
    }
