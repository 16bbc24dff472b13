"""Many scenarios of one lift case at once: one library call, parallel over worker processes.

:func:`run_ensemble` runs every :class:`SwayScenario` (harmonic building sway of its own
amplitudes and frequencies, the case's trip) through the modal stepper on the compiled kernel,
spread over ``workers`` processes (each scenario is independent and deterministic, so a scenario
gives the same trajectory in the ensemble as on its own: :func:`run_scenario`). The result of
each scenario is its sampled state and the stepper's counters.
"""

from __future__ import annotations

import dataclasses
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.physics.builders import LiftInputs, build_lift
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.modal_stepper import ModalStepper
from liftsim_ros.physics.model import RopeCarModel
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SwayScenario:
    """Harmonic sway at the building top: in-plane and out-of-plane amplitude (m) and frequency (Hz)."""

    amp_in_plane_m: float
    freq_in_plane_hz: float
    amp_out_of_plane_m: float
    freq_out_of_plane_hz: float

    def sway(self) -> HarmonicSway:
        return HarmonicSway(self.amp_in_plane_m, self.freq_in_plane_hz, self.amp_out_of_plane_m,
                            self.freq_out_of_plane_hz)  # fmt: skip


def random_scenarios(
    n: int,
    seed: int = 0,
    amp_m: tuple[float, float] = (0.1, 0.9),
    freq_hz: tuple[float, float] = (0.15, 0.45),
) -> list[SwayScenario]:
    """``n`` scenarios with amplitudes and frequencies uniform in the given ranges (both planes)."""
    if n < 1:
        raise ValueError(f"n = {n!r}: must be >= 1")
    for name, (lo, hi) in (("amp_m", amp_m), ("freq_hz", freq_hz)):
        if not 0.0 <= lo <= hi:
            raise ValueError(f"{name} = {(lo, hi)!r}: must be 0 <= low <= high")
    rng = np.random.default_rng(seed)
    a = rng.uniform(*amp_m, size=(n, 2))
    f = rng.uniform(*freq_hz, size=(n, 2))
    return [SwayScenario(float(a[k, 0]), float(f[k, 0]), float(a[k, 1]), float(f[k, 1])) for k in range(n)]


@dataclass(frozen=True)
class ScenarioRun:
    """One scenario's result: samples ``t_s`` (n_t,), coordinates ``q`` (n_t, n_dof), counters, wall time."""

    scenario: SwayScenario
    t_s: Array
    q: Array
    steps: int
    rejected: int
    sim_s: float
    wall_s: float


@dataclass(frozen=True)
class EnsembleSpec:
    """What every scenario shares: the case, the mode count, the trip's speed, output interval, kernel."""

    case: LiftCase
    n_modes: int = 4
    speed_m_s: float = 4.0
    out_dt_s: float = 0.1
    kernel: str = "numba"


def trip_of(spec: EnsembleSpec) -> SCurveTrip:
    """The shared trip: the full travel at ``speed_m_s`` with the case's acceleration and jerk."""
    drive = spec.case.scenario.drive
    limits = DriveLimits(spec.speed_m_s, drive.a_max_m_s2, drive.j_max_m_s3)
    return SCurveTrip.plan(0.0, spec.case.installation.geometry.travel_m, limits)


def run_scenario(spec: EnsembleSpec, scenario: SwayScenario, built: tuple[RopeCarModel, LiftInputs] | None = None
                 ) -> ScenarioRun:  # fmt: skip
    """One scenario on its own (also what each ensemble worker runs). ``built``: the spec's model and
    inputs from :func:`build_spec` to reuse (building them costs ~0.1 s); the scenario's sway replaces
    the inputs' and the model's vertical-damping cache is reset, so the run is the same as without."""
    if built is None:
        built = build_spec(spec)
    model, base = built
    model.reset_damping_cache()
    inputs = dataclasses.replace(base, sway=scenario.sway())
    trip = base.motion
    assert isinstance(trip, SCurveTrip)
    stepper = ModalStepper(model, inputs, kernel=spec.kernel)
    t = np.arange(0.0, trip.t_end_s, spec.out_dt_s)
    wall = time.perf_counter()
    q = stepper.advance_through(np.append(t, trip.t_end_s))[:-1, 0]  # = advance_to each time in turn
    wall = time.perf_counter() - wall
    return ScenarioRun(scenario, t, q, stepper.stats.steps, stepper.stats.rejected, trip.t_end_s, wall)


def build_spec(spec: EnsembleSpec) -> tuple[RopeCarModel, LiftInputs]:
    """The model and inputs every scenario of ``spec`` shares (the inputs with a placeholder sway)."""
    case = spec.case.with_options(n_modes=spec.n_modes)
    return build_lift(case, trip_of(spec), HarmonicSway(0.0, 1.0, 0.0, 1.0), CubicModeShape(), moving=True)


def _worker_init() -> None:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from liftsim_ros.physics.kernel_steps import warm_up

    warm_up(parallel=False)  # (the workers are the parallelism)


def _run_chunk(args: tuple[EnsembleSpec, list[SwayScenario]]) -> list[ScenarioRun]:
    spec, chunk = args
    built = build_spec(spec)
    return [run_scenario(spec, sc, built) for sc in chunk]


def run_ensemble(spec: EnsembleSpec, scenarios: list[SwayScenario], workers: int = 2) -> list[ScenarioRun]:
    """Every scenario, in order, on ``workers`` processes (1: in this process)."""
    if workers < 1:
        raise ValueError(f"workers = {workers!r}: must be >= 1")
    if workers == 1:
        return _run_chunk((spec, scenarios))
    # chunks of scenarios, each sharing one model build; four chunks per worker balance the load
    n_chunks = min(len(scenarios), 4 * workers)
    chunks = [scenarios[k::n_chunks] for k in range(n_chunks)]
    with ProcessPoolExecutor(max_workers=workers, initializer=_worker_init) as pool:
        done = list(pool.map(_run_chunk, [(spec, c) for c in chunks], chunksize=1))
    out: list[ScenarioRun | None] = [None] * len(scenarios)
    for k, runs in enumerate(done):
        out[k::n_chunks] = runs
    return [r for r in out if r is not None]
