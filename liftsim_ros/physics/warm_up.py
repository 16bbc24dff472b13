"""Compiling the kernel before it is needed: numba, cached on disk, on two processes when the cache is cold.

numba compiles a function only after every function it calls, one at a time, in one process. The
kernel's call graph has parts that do not need each other, so two processes share them:

- a helper process compiles the rope physics both steppers share (forces, assembly:
  :mod:`.kernel`), says so on its stdout, then compiles the modal step (:mod:`.kernel_steps`) and
  says so again;
- meanwhile the calling process compiles the modal stepper's own parts (block eigen-decomposition,
  propagators, modal loads, Jacobian, tensions, energy balance, the step loop's input sampling and dense
  output: :mod:`.kernel_steps`, :mod:`.kernel_loop`, :mod:`.kernel_frames`); once the shared half is
  cached, the step loop (which calls the step through a function pointer, so it compiles without
  it) and the midpoint step; once the modal step is cached, it runs both steppers, which now load
  everything from the cache.

numba loads what the other process cached instead of compiling it again.

With a warm cache (every run after the first) nothing is compiled, so no helper is started: loading
takes a second or two. ``LIFTSIM_COMPILE_JOBS=1`` keeps the compile in one process.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from liftsim_ros.physics.builders import LiftInputs
    from liftsim_ros.physics.kernel import CompiledModel
    from liftsim_ros.physics.model import RopeCarModel

_log = logging.getLogger(__name__)

#: what the helper prints (one line each) once the shared half, then the modal step, are compiled and cached
SHARED_READY = "liftsim-kernel-shared-ready"
STEP_READY = "liftsim-kernel-step-ready"
#: the environment variable that sets the number of compile processes (1 or 2; default 2 on 2+ cores)
JOBS_ENV = "LIFTSIM_COMPILE_JOBS"


def warm_up(parallel: bool | None = None) -> float:
    """Compile (or load from numba's on-disk cache) every compiled function; the seconds it took.

    Runs both steppers on a small lift model (nonlinear, thesis vertical masses); the compiled
    right-hand side, which only the speed bench's scipy integrators use, compiles on its first call.
    Every model gives the compiled functions the same argument types, so this one compilation serves
    them all; call it before a real-time loop starts so no step pays for compilation.

    ``parallel``: compile on two processes (module docstring); default: when the cache is cold, the
    machine has two cores or more and ``LIFTSIM_COMPILE_JOBS`` is not 1.
    """
    w = time.perf_counter()
    # importing the kernel purges a stale cache (physics/kernel_cache.py): before any helper starts
    from liftsim_ros.physics.modal_stepper import ModalStepper
    from liftsim_ros.physics.stepper import MidpointStepper

    if parallel is None:
        parallel = _default_jobs() >= 2 and cache_is_cold()
    helper = _Helper.start() if parallel else None
    try:
        model, inputs = warm_model()
        if helper is not None:
            from liftsim_ros.physics.kernel_loop import compile_advance

            compile_modal_parts(model, inputs)
            _log.debug("compile: modal parts done at %.1f s", time.perf_counter() - w)
            helper.wait_for(SHARED_READY)
            _log.debug("compile: shared half cached at %.1f s", time.perf_counter() - w)
            modal = ModalStepper(model, inputs, kernel="numba")
            compile_advance(*modal.loop_args(np.array([0.3])))
            MidpointStepper(model, inputs, kernel="numba").advance_to(0.06)
            _log.debug("compile: step loop and midpoint step done at %.1f s", time.perf_counter() - w)
            helper.wait_for(STEP_READY)
            _log.debug("compile: modal step cached at %.1f s", time.perf_counter() - w)
            modal.advance_to(0.3)
        else:
            ModalStepper(model, inputs, kernel="numba").advance_to(0.3)
            MidpointStepper(model, inputs, kernel="numba").advance_to(0.06)
    finally:
        if helper is not None:
            helper.finish()
    return time.perf_counter() - w


def _default_jobs() -> int:
    raw = os.environ.get(JOBS_ENV, "")
    if raw.strip():
        try:
            return max(1, int(raw))
        except ValueError:
            _log.warning("%s=%r is not an integer: compiling in one process", JOBS_ENV, raw)
            return 1
    return min(2, os.cpu_count() or 1)


def cache_is_cold(cache_dir: str | Path | None = None) -> bool:
    """Whether numba's cache (default: the kernel's own directory) holds no compiled step loop, the last
    function a warm-up compiles. A stale one is gone already: importing the kernel purges it."""
    if cache_dir is None:
        from liftsim_ros.physics.kernel_loop import modal_advance

        cache_dir = getattr(getattr(modal_advance, "_cache", None), "_cache_path", None)
        if not cache_dir:
            return True
    return not any(Path(cache_dir).glob("kernel_loop.modal_advance-*.nbi"))


def warm_model() -> tuple[RopeCarModel, LiftInputs]:
    """The small moving model every warm-up compiles on (one mode per rope, nonlinear, vertical masses)."""
    from liftsim_ros.physics.builders import build_lift
    from liftsim_ros.physics.config import default_case_path, load_lift_case
    from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
    from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

    case = load_lift_case(default_case_path()).with_options(n_modes=1)
    trip = SCurveTrip.plan(0.0, 10.0, DriveLimits(1.0, 1.0, 1.0))
    return build_lift(case, trip, HarmonicSway(0.1, 0.3, 0.0, 0.25), CubicModeShape(), moving=True)


def compile_shared(model: RopeCarModel, inputs: LiftInputs) -> None:
    """The helper's first half: the rope physics both steppers call (forces, assembly), with the modal step's
    argument types."""
    from liftsim_ros.physics import kernel as k
    from liftsim_ros.physics import kernel_steps as ks

    cm = k.CompiledModel(model)
    fb, xi, car = k.frame_block(inputs.frame(0.0))
    n, n_slots = model.n_dof, cm.constants.slot_pl.size
    q, v, nn = np.zeros(n), np.zeros(n), np.zeros((n, n))
    # the forces first: the caller's own half needs their strain parts (nonlinear_jacobian, step_balance)
    b = np.zeros(n_slots)
    k.residual_force(cm.data, fb, nn, nn, nn, q, b, q, v)
    ks.acceleration(cm.data, fb, xi, car, cm.cv, cm.cv_len, cm.cv_state, q, v)  # the assembly, LU


def compile_modal_parts(model: RopeCarModel, inputs: LiftInputs) -> None:
    """The caller's first half: the modal stepper's functions that need none of the shared physics, each
    called once with the argument types the modal step and its loop give it."""
    from liftsim_ros.physics import kernel as k
    from liftsim_ros.physics import kernel_frames as kf
    from liftsim_ros.physics import kernel_linalg as la
    from liftsim_ros.physics import kernel_loop as kl
    from liftsim_ros.physics import kernel_steps as ks

    n = model.n_dof
    cm = k.CompiledModel(model)
    eye, x = np.eye(n), np.ones(n)
    # (with the generalised eigh, the Jacobi update and the matrix products they call)
    ks.block_eigh(eye, eye, cm.constants.blk_start, cm.constants.blk_dofs)
    ks.propagators(x, 0.1 * x, np.array([0.05, 0.1]))
    ks.modal_damping(eye, eye)
    ks.modal_load(eye, eye, x, x, x, x, x)
    ks.quad_form(eye, x, x)
    ks.dot(x, x)
    la.matvec(eye, x)
    la.vlin2(1.0, x, 0.5, x)
    la.vlin3(1.0, x, 0.5, x, 0.25, x)
    la.lin2(1.0, eye, -1.0, eye)
    la.symmetric_part(eye)
    la.transpose(eye)
    la.vmin(x)
    la.max_abs(x)
    la.max_abs_diff(x, x)
    la.all_finite(x)
    la.add_into(x.copy(), x)
    _modal_physics(cm, inputs)
    fd = inputs.frame_data()
    dd, sw = kl.drive_data(inputs.motion), kl.sway_data(inputs.sway)
    if fd is None or dd is None or sw is None:  # (the warm model's inputs always compile; be safe anyway)
        return
    cars, sways = np.zeros((3, 4)), np.zeros((3, 2, 3))
    for m in range(3):
        kl.drive_sample(dd, 0.1 * m, cars[m])
        kl.sway_sample(sw, 0.1 * m, sways[m])
    kf.frame_blocks(fd, cars, sways)
    prev, out = np.zeros((3, n)), np.zeros((2, 3, n))
    kl._emit(np.array([0.0, 0.1]), 0, 0.1, True, 0.0, 0.1, prev, x, x, x, out, np.zeros(2))
    kl._grow(np.zeros((64, kl.ATT_COLS)), 0)


def _modal_physics(cm: CompiledModel, inputs: LiftInputs) -> None:
    """The rope physics only the steps call (Jacobian, tensions, energy balance): last, so the helper has
    cached the strain parts they share with its forces by then."""
    from liftsim_ros.physics import kernel as k
    from liftsim_ros.physics import kernel_steps as ks

    fb = k.frame_block(inputs.frame(0.0))[0]
    n = cm.model.n_dof
    q, b, nn = np.zeros(n), np.zeros(cm.constants.slot_pl.size), np.zeros((n, n))
    k.nonlinear_jacobian(cm.data, fb, q, b)
    k.tension_totals(cm.data, fb, q, b)
    three = np.stack([fb, fb, fb])
    ks.step_balance(cm.data, three, (nn, nn, nn), (nn, nn, nn), (nn, nn, nn), (q, q, q), (b, b, b), (q, q, q),
                    (q, q, q), 0.1)  # fmt: skip


class _Helper:
    """The helper process: compiles the shared half and the modal step, saying so on its stdout after each."""

    def __init__(self, proc: subprocess.Popen[str], err_path: Path):
        self.proc = proc
        self.err_path = err_path

    @classmethod
    def start(cls, argv: list[str] | None = None) -> _Helper | None:
        """The helper (``argv``: another command, for tests), or None if it could not start."""
        fd, err_name = tempfile.mkstemp(prefix="liftsim-compile-", suffix=".log")
        try:
            with os.fdopen(fd, "w") as err_file:
                proc = subprocess.Popen(
                    argv or [sys.executable, "-m", "liftsim_ros.physics.warm_up"],
                    stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=err_file, text=True,
                )  # fmt: skip
        except OSError as exc:
            _log.warning("kernel compile helper did not start (%s): compiling in one process", exc)
            Path(err_name).unlink(missing_ok=True)
            return None
        return cls(proc, Path(err_name))

    def wait_for(self, ready: str) -> None:
        """Until the helper prints ``ready`` (its part is cached) or ends (then numba compiles what is missing)."""
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.strip() == ready:
                return

    def finish(self) -> None:
        """Wait for the helper's end; a failed helper is reported (the caller compiled what it missed)."""
        try:
            rc = self.proc.wait()
            if rc != 0:
                tail = self.err_path.read_text(errors="replace")[-2000:]
                _log.warning("kernel compile helper failed (exit %d); the kernel compiled in one process\n%s", rc, tail)
        finally:
            if self.proc.stdout is not None:
                self.proc.stdout.close()
            self.err_path.unlink(missing_ok=True)


def compile_step(model: RopeCarModel) -> None:
    """The helper's second half: the modal step, with the signature the step loop declares for it (which the
    per-step path uses too: ``kernel_loop.compile_step``)."""
    from liftsim_ros.physics import kernel as k
    from liftsim_ros.physics import kernel_loop as kl

    kl.compile_step(k.CompiledModel(model).data)


def _helper_main() -> int:
    model, inputs = warm_model()
    compile_shared(model, inputs)
    print(SHARED_READY, flush=True)
    compile_step(model)
    print(STEP_READY, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(_helper_main())
