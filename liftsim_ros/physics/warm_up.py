"""Compiling the kernel before it is needed: numba, cached on disk, on two processes when the cache is cold.

numba compiles a function only after every function it calls, one at a time, in one process. The
steps call the rope physics through the physics table (:mod:`.kernel_table`), so the kernel falls
into two halves that do not need each other:

- a helper process compiles the table's entries, the rope physics (assembly, forces, Jacobian,
  tensions, energy balance, eigen-decompositions: :mod:`.kernel`, :mod:`.kernel_steps`), and says so
  on its stdout; the eigen-decompositions go to whichever process gets to them first;
- meanwhile the calling process compiles the steps from the table's type alone: the modal step, the
  step loop (which calls the step through a function pointer too), the midpoint step, the
  acceleration, and the input sampling and frames they use (:mod:`.kernel_steps`, :mod:`.kernel_loop`,
  :mod:`.kernel_frames`); once the helper is done, it runs both steppers, which load everything from
  the cache.

numba loads what the other process cached instead of compiling it again.

With a warm cache (every run after the first) nothing is compiled, so no helper is started: loading
takes a second or two. ``LIFTSIM_COMPILE_JOBS=1`` keeps the compile in one process.
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from liftsim_ros.physics.builders import LiftInputs
    from liftsim_ros.physics.model import RopeCarModel

_log = logging.getLogger(__name__)

#: what the helper prints (one line) once the physics table's entries are compiled and cached
PHYSICS_READY = "liftsim-kernel-physics-ready"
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
            compile_steps(model, inputs, helper.claims_dir)
            _log.debug("compile: steps done at %.1f s", time.perf_counter() - w)
            helper.wait_for(PHYSICS_READY)
            _log.debug("compile: physics table cached at %.1f s", time.perf_counter() - w)
        # (what is cached loads; in one process, the table's entries compile here, then the steps)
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


#: the physics table's entries either process may compile: the eigen-decompositions need none of the rope
#: physics the helper compiles first, so whichever process gets to them first takes them (:func:`claim`)
SHARED_ENTRIES = ("generalized_eigh", "block_eigh")
#: the environment variable naming the directory of the two processes' claims (:func:`claim`)
CLAIMS_ENV = "LIFTSIM_COMPILE_CLAIMS"


def claim(claims_dir: str | None) -> bool:
    """Whether this process takes :data:`SHARED_ENTRIES` (the first to ask does; with no directory, always).
    Which half finishes first depends on the host (this 2-core host's speed wanders ~2x, unevenly)."""
    if not claims_dir:
        return True
    try:
        os.close(os.open(os.path.join(claims_dir, "shared-entries"), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    except OSError:  # (an unusable directory: compile it; at worst both processes do)
        return True
    return True


def compile_physics(claims_dir: str | None = None) -> None:
    """The helper's half: the physics table's entries, for their declared types, and the table's constructor
    (no model needed); :data:`SHARED_ENTRIES` last, if the caller has not claimed them."""
    from liftsim_ros.physics.kernel_table import TABLE_FIELDS, compile_table

    compile_table(tuple(name for name, _ in TABLE_FIELDS if name not in SHARED_ENTRIES))
    if claim(claims_dir):
        compile_table(SHARED_ENTRIES)


def compile_steps(model: RopeCarModel, inputs: LiftInputs, claims_dir: str | None = None) -> None:
    """The caller's half: the steps, each for the argument types its stepper gives it, with the physics
    table's numba type in place of the table (so none of the rope physics compiles here), then the
    table's :data:`SHARED_ENTRIES` if the helper has not claimed them."""
    from liftsim_ros.physics import kernel as k
    from liftsim_ros.physics import kernel_frames as kf
    from liftsim_ros.physics import kernel_loop as kl
    from liftsim_ros.physics import kernel_steps as ks
    from liftsim_ros.physics.kernel_table import TABLE_TYPE, compile_table
    from liftsim_ros.physics.modal_stepper import ModalStepper

    cm = k.CompiledModel(model)
    kl.compile_step(cm.data)  # the modal step, with the signature the loop declares for it
    modal = ModalStepper(model, inputs, kernel="numba", a0=np.zeros(model.n_dof))  # (computing it needs physics)
    kl.compile_advance(*modal.loop_args(np.array([0.3]), table=TABLE_TYPE))
    n = model.n_dof
    fb, xi, car = k.frame_block(inputs.frame(0.0))
    q = np.zeros(n)
    state = (cm.cv, cm.cv_len, cm.cv_state, q, q)
    ks.acceleration.compile(kl.arg_types((cm.data, TABLE_TYPE, fb, xi, car, *state)))
    ks.midpoint_step.compile(kl.arg_types((cm.data, TABLE_TYPE, fb, xi, car, *state, q, 0.01, 1e-10, 8)))
    # the per-step path's frames (the loop samples its own)
    fd = inputs.frame_data()
    if fd is not None:
        kf.frame_blocks(fd, np.zeros((3, 4)), np.zeros((3, 2, 3)))
    if claim(claims_dir):
        _log.debug("compile: the caller takes %s", ", ".join(SHARED_ENTRIES))
        compile_table(SHARED_ENTRIES)


class _Helper:
    """The helper process: compiles the physics table's entries, saying so on its stdout."""

    def __init__(self, proc: subprocess.Popen[str], err_path: Path, claims_dir: str):
        self.proc = proc
        self.err_path = err_path
        #: where the two processes claim :data:`SHARED_ENTRIES` (:func:`claim`)
        self.claims_dir = claims_dir

    @classmethod
    def start(cls, argv: list[str] | None = None) -> _Helper | None:
        """The helper (``argv``: another command, for tests), or None if it could not start."""
        fd, err_name = tempfile.mkstemp(prefix="liftsim-compile-", suffix=".log")
        claims_dir = tempfile.mkdtemp(prefix="liftsim-compile-claims-")
        try:
            with os.fdopen(fd, "w") as err_file:
                proc = subprocess.Popen(
                    argv or [sys.executable, "-m", "liftsim_ros.physics.warm_up"],
                    stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=err_file, text=True,
                    env={**os.environ, CLAIMS_ENV: claims_dir},
                )  # fmt: skip
        except OSError as exc:
            _log.warning("kernel compile helper did not start (%s): compiling in one process", exc)
            Path(err_name).unlink(missing_ok=True)
            shutil.rmtree(claims_dir, ignore_errors=True)
            return None
        return cls(proc, Path(err_name), claims_dir)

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
            shutil.rmtree(self.claims_dir, ignore_errors=True)


def _helper_main() -> int:
    compile_physics(os.environ.get(CLAIMS_ENV))
    print(PHYSICS_READY, flush=True)
    return 0


if __name__ == "__main__":
    _rc = _helper_main()
    sys.stdout.flush()
    sys.stderr.flush()
    # what it compiled is on disk already: leave without the interpreter's teardown (~0.4 s that the
    # caller would wait for)
    os._exit(_rc)
