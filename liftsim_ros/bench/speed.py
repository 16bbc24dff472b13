"""Real-time factor of the full moving model against ``solve_ivp`` baselines at equal error.

The case: the thesis high-rise lift, a 236 m trip at 4 m/s (a = j = 1.8), the
harmonic thesis sway, nonlinear stretching and the vertical masses on. For
each mode count N:

- a reference: the fourth-order modal stepper at an eighth of its step
  (12.5 ms), itself checked against ``solve_ivp(DOP853, rtol=1e-10)`` over
  the first ``check_s`` seconds (an explicit method at that tolerance needs
  ~30 000 right-hand sides per simulated second here, so not the whole trip);
- ours: :class:`~liftsim_ros.physics.modal_stepper.ModalStepper` at its
  default step (0.1 s) on the compiled kernel (``kernel="numba"``), and the
  same on the numpy reference kernel;
- the baseline a researcher would write: ``solve_ivp(RK45)`` of the numpy
  ``rhs``, at the loosest of rtol = 1e-3 … 1e-8 whose error is no larger
  than ours (equal accuracy);
- each scipy integrator (RK45, DOP853, LSODA, BDF) driving the *compiled*
  right-hand side (:class:`~liftsim_ros.physics.kernel.CompiledModel`), at
  equal error the same way.

Error: the largest difference of the rope displacement relative to the
walls, V − ξ, at s = 1/4, 1/2, 3/4 of every section and both planes, sampled
every 0.1 s, divided by the largest |V − ξ| of the reference.
The real-time factor is simulated seconds per wall second on one core (ours: the median of
:data:`OUR_RUNS` runs of the trip); ``*_cpu`` the same per second of
this process's CPU time (what a busy shared machine distorts least: the wall figures then include the
waits for a core).

Phase split of our run (seconds). The whole trip runs in the compiled step loop
(:mod:`~liftsim_ros.physics.kernel_loop`, one call for all outputs), so ``frames`` (the inputs'
kinematics, tensions and sway: three per attempted step), ``assembly`` (the run's assemblies) and
``eigen`` (its decompositions) are timed by replaying those compiled functions on frames along the
trip, many per call (no dispatch from Python in the figure), times the run's counts;
``collocation`` is the rest of the compiled call (Jacobian, propagators, fixed-point sweeps, error
and energy checks, tension check, step control, dense output) and ``other`` the Python around it.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.integrate import solve_ivp

from liftsim_ros.physics.builders import LiftInputs, build_lift
from liftsim_ros.physics.config import LiftCase, load_lift_case
from liftsim_ros.physics.galerkin import shape_matrix
from liftsim_ros.physics.kernel import IntArray, KernelRef, assemble
from liftsim_ros.physics.kernel_steps import block_eigh, generalized_eigh
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.modal_stepper import DEFAULT_MODES, ModalStepper
from liftsim_ros.physics.model import Array, RopeCarModel
from liftsim_ros.physics.stepper import StepperStats
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

S_POINTS = np.array([0.25, 0.5, 0.75])
_CPU = [0.0]  # CPU seconds of the last timed run (_ivp, _run_stepper_stats)
SCIPY_METHODS: tuple[str, ...] = ("RK45", "DOP853", "LSODA", "BDF")
RTOLS: tuple[float, ...] = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)


def _sig(v: float, digits: int = 4) -> float:
    """v to ``digits`` significant digits (JSON: 4.2e-9 stays 4.2e-9, not 0.0)."""
    return float(f"{v:.{digits}g}")


@dataclass(frozen=True)
class IvpResult:
    """One scipy integrator at equal error: its rtol, error, right-hand-side count and real-time factor."""

    method: str
    rhs: str  # "numpy" or "compiled"
    rtol: float
    rel_error: float
    nfev: int
    rtf: float
    equal_error: bool  # False: even rtol = 1e-8 was less accurate than ours
    rtf_cpu: float = 0.0  # per CPU second of this process


@dataclass(frozen=True)
class SpeedResult:
    n_modes: int
    sim_s: float
    rtf: float  # ours, compiled kernel
    rtf_numpy: float  # ours, numpy reference kernel
    baseline_rtf: float  # solve_ivp(RK45) on the numpy rhs at equal error
    speedup: float  # rtf / baseline_rtf
    max_rel_error: float
    baseline_rel_error: float
    baseline_rtol: float
    steps: int
    rejected: int
    force_evaluations: int
    eigen_updates: int
    eigen_full: int
    baseline_nfev: int
    reference_check_error: float
    phases_s: dict[str, float] = field(default_factory=dict)
    scipy_compiled: tuple[IvpResult, ...] = ()
    rtf_cpu: float = 0.0  # ours per CPU second of this process
    baseline_rtf_cpu: float = 0.0
    speedup_cpu: float = 0.0
    basis: str = DEFAULT_MODES  # the modal stepper's basis (ModalStepper.modes; the bench runs the default)

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {}
        for k, v in self.__dict__.items():
            if isinstance(v, float):
                out[k] = _sig(v)
            elif isinstance(v, dict):
                out[k] = {kk: _sig(vv) for kk, vv in v.items()}
            elif k == "scipy_compiled":
                out[k] = [{kk: (_sig(vv) if isinstance(vv, float) else vv) for kk, vv in r.__dict__.items()} for r in v]
            else:
                out[k] = v
        return out


def _observe(model: RopeCarModel, inputs: LiftInputs, t: Array, q: Array) -> Array:
    """V − ξ at the sample points for each time: shape (n_t, 2, n_sections, 3)."""
    out = np.empty((t.size, 2, model.params.n_sections, S_POINTS.size))
    phi = shape_matrix(model.params.n_modes, S_POINTS)
    shape = inputs.shape
    for k, tk in enumerate(t):
        fr = inputs.frame(float(tk))
        a = model.section_coeffs(model.extended(q[k], model.boundary_motion(fr)))
        z = fr.z_top_m[:, None] - np.outer(fr.length_m, S_POINTS)
        psi = np.asarray(shape.value((z / model.params.building_height_m).reshape(-1))).reshape(z.shape)
        out[k] = a @ phi.T - psi[None] * fr.sway[:, 0][:, None, None]
    return out


def _build(case: LiftCase, n_modes: int) -> tuple[RopeCarModel, LiftInputs, float]:
    c = case.with_options(n_modes=n_modes)
    drive = c.scenario.drive
    trip = SCurveTrip.plan(0.0, c.installation.geometry.travel_m, DriveLimits(4.0, drive.a_max_m_s2, drive.j_max_m_s3))
    sway = HarmonicSway(0.90, 0.30, 0.35, 0.25)
    model, inputs = build_lift(c, trip, sway, CubicModeShape(), moving=True)
    return model, inputs, trip.t_end_s


def _ivp(
    f: Callable[[float, Array], Array], n: int, t_end: float, t_eval: Array, method: str, rtol: float, atol: float
) -> tuple[Array, int, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    sol = solve_ivp(f, (0.0, t_end), np.zeros(2 * n), method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if not sol.success:
        raise RuntimeError(f"solve_ivp({method}, rtol={rtol}) failed: {sol.message}")
    _CPU[0] = cpu
    return sol.y[:n].T, int(sol.nfev), wall


def _run_stepper(
    model: RopeCarModel, inputs: LiftInputs, t_eval: Array, t_end: float, dt_s: float, kernel: str | None = None
) -> tuple[Array, float, int]:
    q, wall, stats = _run_stepper_stats(model, inputs, t_eval, t_end, dt_s, kernel)
    return q, wall, stats.steps


def _run_stepper_stats(
    model: RopeCarModel, inputs: LiftInputs, t_eval: Array, t_end: float, dt_s: float, kernel: str | None = None
) -> tuple[Array, float, StepperStats]:
    stepper = ModalStepper(model, inputs, dt_s=dt_s, kernel=kernel)
    wall, cpu = time.perf_counter(), time.process_time()
    out = stepper.advance_through(np.append(t_eval, t_end))  # = advance_to each time in turn
    _CPU[0] = time.process_time() - cpu
    return out[:-1, 0], time.perf_counter() - wall, stepper.stats


_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
#: runs of our stepper per case; the bench reports their median
OUR_RUNS = 5


@_jit
def _replay_assembly(d: KernelRef, fbs: Array, xis: Array, cars: Array, cv: Array, cvl: Array, cvs: IntArray) -> float:
    s = 0.0
    for k in range(fbs.shape[0]):
        M, _, K, _, _ = assemble(d, fbs[k], xis[k], cars[k], cv, cvl, cvs)
        s += M[0, 0] + K[0, 0]
    return s


@_jit
def _replay_eigen(Ks: Array, Ms: Array, block: bool, starts: IntArray, dofs: IntArray) -> float:
    s = 0.0
    n = Ks.shape[1]
    for k in range(Ks.shape[0]):
        if block:
            lam, _ = block_eigh(Ks[k], Ms[k], starts, dofs)
        else:
            lam, _, _, _ = generalized_eigh(Ks[k], Ms[k], np.eye(n), False, 1e-14, 3)
        s += lam[0]
    return s


def _phase_split(
    model: RopeCarModel, inputs: LiftInputs, t_end: float, stats: StepperStats, wall_s: float
) -> dict[str, float]:
    """Our run's wall time by phase (see the module docstring): replays of the compiled frames, assembly
    and decomposition along the trip, many per call, times the run's counts."""
    from liftsim_ros.physics.kernel import CompiledModel
    from liftsim_ros.physics.kernel_frames import frame_blocks, sample_inputs

    cm = CompiledModel(model)
    fd = inputs.frame_data()
    reps = 300
    times = tuple(float(t) for t in np.linspace(1.0, 0.9 * t_end, reps))
    cars, sways = sample_inputs(inputs, times)
    if fd is None:
        raise RuntimeError("the speed trip's inputs should have compiled frames")
    frame_blocks(fd, cars[:2], sways[:2])  # untimed first calls (load from the cache)
    w = time.perf_counter()
    fbs, xis, acc = frame_blocks(fd, cars, sways)
    t_frame = (time.perf_counter() - w) / reps
    _replay_assembly(cm.data, fbs[:2], xis[:2], acc[:2], cm.cv, cm.cv_len, cm.cv_state)
    w = time.perf_counter()
    _replay_assembly(cm.data, fbs, xis, acc, cm.cv, cm.cv_len, cm.cv_state)
    t_asm = (time.perf_counter() - w) / reps
    mats = [assemble(cm.data, fbs[k], xis[k], acc[k], cm.cv, cm.cv_len, cm.cv_state) for k in range(reps)]
    Ks = np.ascontiguousarray(np.stack([0.5 * (m[2] + m[2].T) for m in mats]))
    Ms = np.ascontiguousarray(np.stack([m[0] for m in mats]))
    # the decomposition the run made: each DOF block's (the default basis) or the whole operator's
    blk = (DEFAULT_MODES == "block", cm.constants.blk_start, cm.constants.blk_dofs)
    _replay_eigen(Ks[:2], Ms[:2], *blk)
    w = time.perf_counter()
    _replay_eigen(Ks, Ms, *blk)
    t_eig = (time.perf_counter() - w) / reps
    frames = t_frame * 3 * (stats.steps + stats.rejected)
    assembly = t_asm * stats.assemblies
    eigen = t_eig * (stats.eigen_updates + stats.eigen_full)
    colloc = max(stats.kernel_s - frames - assembly - eigen, 0.0)
    other = max(wall_s - stats.kernel_s - stats.frames_s, 0.0)
    return {
        "frames": frames + stats.frames_s,
        "assembly": assembly,
        "eigen": eigen,
        "collocation": colloc,
        "other": other,
    }


def _equal_error(
    run: Callable[[str, float], tuple[Array, int, float]],
    err: Callable[[Array], float],
    target: float,
    method: str,
    rhs: str,
    t_end: float,
    log: Callable[[str], None],
) -> IvpResult:
    last: IvpResult | None = None
    for rtol in RTOLS:
        log(f"  solve_ivp({method}, {rhs} rhs, rtol={rtol:g}) ...")
        try:
            q, nfev, wall = run(method, rtol)
        except RuntimeError as exc:
            log(f"  {exc}")
            continue
        e = err(q)
        last = IvpResult(method, rhs, rtol, e, nfev, t_end / wall, e <= target, t_end / _CPU[0])
        if e <= target:
            return last
    if last is None:
        raise RuntimeError(f"solve_ivp({method}) failed at every rtol")
    return last


def run_speed_case(
    case: LiftCase,
    n_modes: int,
    log: Callable[[str], None] = print,
    check_s: float = 2.0,
    scipy_methods: tuple[str, ...] = SCIPY_METHODS,
) -> SpeedResult:
    from liftsim_ros.physics.kernel import CompiledModel
    from liftsim_ros.physics.kernel_steps import warm_up

    log(f"compiled kernel ready in {warm_up():.2f} s (numba cache)")
    model, inputs, t_end = _build(case, n_modes)
    n = model.n_dof
    t_eval = np.arange(0.0, t_end, 0.1)
    log(f"N={n_modes}: reference (modal stepper, h = 12.5 ms) over {t_end:.1f} s ...")
    q_ref, _, _ = _run_stepper(model, inputs, t_eval, t_end, 0.0125, "numba")
    y_ref = _observe(model, inputs, t_eval, q_ref)
    scale = float(np.max(np.abs(y_ref)))

    def err(q: Array, upto: int | None = None) -> float:
        sl = slice(0, upto)
        return float(np.max(np.abs(_observe(model, inputs, t_eval[sl], q[sl]) - y_ref[sl])) / scale)

    def numpy_rhs(t: float, x: Array) -> Array:
        return model.rhs(t, x, inputs)

    log(f"N={n_modes}: checking the reference against solve_ivp(DOP853, rtol=1e-10) over {check_s:g} s ...")
    n_chk = round(check_s / 0.1) + 1
    q_chk, _, _ = _ivp(numpy_rhs, n, float(t_eval[n_chk - 1]) + 1e-9, t_eval[:n_chk], "DOP853", 1e-10, 1e-12)
    chk = err(np.vstack([q_chk, q_ref[n_chk:]]), n_chk)
    log(f"N={n_modes}: ours (modal stepper, h = 0.1 s, compiled) ...")
    # ours takes ~0.1-0.2 s a trip, short enough for a shared machine's slow spells to halve one run's
    # figure: the median of OUR_RUNS runs (every run takes the same steps; the baseline's runs take seconds)
    walls, cpus = [], []
    for _ in range(OUR_RUNS):
        q_ours, wall_k, stats = _run_stepper_stats(model, inputs, t_eval, t_end, 0.1, "numba")
        walls.append(wall_k)
        cpus.append(_CPU[0])
    wall, cpu_ours = float(np.median(walls)), float(np.median(cpus))
    log(f"N={n_modes}: ours {', '.join(f'{t_end / w:.0f}x' for w in walls)} real time (median {t_end / wall:.0f}x)")
    ours_err = err(q_ours)
    phases = _phase_split(model, inputs, t_end, stats, wall)
    log(f"N={n_modes}: ours on the numpy reference kernel (Python frames) ...")
    inputs_py = dataclasses.replace(inputs, compiled_frames=False)
    _, wall_np, _ = _run_stepper_stats(model, inputs_py, t_eval, t_end, 0.1, "numpy")
    log(f"N={n_modes}: baseline solve_ivp(RK45) on the numpy rhs at equal error ...")
    base = _equal_error(
        lambda m, r: _ivp(numpy_rhs, n, t_end, t_eval, m, r, r * 1e-3), err, ours_err, "RK45", "numpy", t_end, log
    )
    cm = CompiledModel(model)
    w = time.perf_counter()
    cm.rhs(0.0, np.zeros(2 * n), inputs)  # compiled (or loaded from the cache) before any timing
    log(f"N={n_modes}: compiled right-hand side ready in {time.perf_counter() - w:.2f} s")

    def compiled_rhs(t: float, x: Array) -> Array:
        return cm.rhs(t, x, inputs)

    scipy_rows = tuple(
        _equal_error(
            lambda m, r: _ivp(compiled_rhs, n, t_end, t_eval, m, r, r * 1e-3), err, ours_err, meth, "compiled",
            t_end, log,
        )
        for meth in scipy_methods
    )  # fmt: skip
    rtf = t_end / wall
    rtf_cpu = t_end / cpu_ours
    return SpeedResult(
        n_modes, t_end, rtf, t_end / wall_np, base.rtf, rtf / base.rtf, ours_err, base.rel_error, base.rtol,
        stats.steps, stats.rejected, stats.force_evaluations, stats.eigen_updates, stats.eigen_full, base.nfev, chk,
        phases, scipy_rows, rtf_cpu, base.rtf_cpu, rtf_cpu / base.rtf_cpu,
    )  # fmt: skip


def run_speed_bench(
    config: str,
    modes: tuple[int, ...],
    log: Callable[[str], None] = print,
    scipy_methods: tuple[str, ...] = SCIPY_METHODS,
) -> list[SpeedResult]:
    case = load_lift_case(config)
    return [run_speed_case(case, n, log, scipy_methods=scipy_methods) for n in modes]


def forecast_timing(config: str, kernels: tuple[str, ...] = ("numba", "numpy")) -> dict[str, float]:
    """Wall seconds of one whole-trip forecast (:func:`~liftsim_ros.physics.twin_core.forecast_trip`: the
    236 m trip at the case's drive limits plus 5 s, the thesis sway, 0.1 s output steps) per kernel."""
    import os

    from liftsim_ros.physics.twin_core import forecast_trip

    case = load_lift_case(config)
    drive = case.scenario.drive
    trip = SCurveTrip.plan(
        0.0, case.installation.geometry.travel_m, DriveLimits(drive.v_max_m_s, drive.a_max_m_s2, drive.j_max_m_s3)
    )
    sway = HarmonicSway(0.90, 0.30, 0.35, 0.25)
    out: dict[str, float] = {"forecast_sim_s": round(trip.t_end_s + 5.0, 1)}
    old = os.environ.get("LIFTSIM_KERNEL")
    try:
        for kernel in kernels:
            os.environ["LIFTSIM_KERNEL"] = kernel
            res = forecast_trip(case, sway, trip, 0.0, trip.t_end_s + 5.0, None, None, 21, True)
            out[f"forecast_wall_s_{kernel}"] = round(res.wall_s, 3)
    finally:
        if old is None:
            os.environ.pop("LIFTSIM_KERNEL", None)
        else:
            os.environ["LIFTSIM_KERNEL"] = old
    return out
