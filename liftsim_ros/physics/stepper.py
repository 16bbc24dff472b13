"""Time integration: an implicit-midpoint stepper that owns the state.

Why implicit midpoint
---------------------
The model mixes ~0.1–0.4 Hz rope modes that matter with stiff content that
does not: the vertical modes (up to ~9 Hz with the thesis's stiffness, ~21 Hz
per-rope), and the upper sine modes of short sections (the compensating rope
with the car at the bottom, the counterweight-side suspension rope with the
counterweight at the top) at 10–30 Hz. An explicit method is held to steps of
a few ms by those; the implicit midpoint rule is A-stable, second order and
symplectic, so its step is set by the accuracy wanted on the slow modes
(default 20 ms: phase error (ωh)²/24 ≈ 6e-5 at 0.3 Hz), stiff modes stay
bounded rather than blowing up, and in the undamped stationary linear model
it conserves the energy exactly (a quadratic invariant). The linear part is
solved exactly each step with coefficients evaluated at the step midpoint;
the stretching nonlinearity is resolved by a fixed-point iteration with the
factorised linear operator (it is weak against the linear stiffness, so two
to four iterations converge to 1e-10). If the iteration does not converge the
step is halved and retried.

Growth sentinel: every step's energy balance (:mod:`.energy_balance`, the same check
the modal stepper makes) over the step's start, midpoint and end, with the midpoint
rule's own midpoint state (q_m, v_m) = the mean of the ends. The midpoint rule keeps
the energy of a step with frozen coefficients exactly, so what the balance finds is
the step's misreading of the time-varying inputs, the stretching force's quadrature,
or a force that is not in the model (a bug, a corrupted state). A symplectic rule's
energy error stays bounded and oscillates (in issue 14.5's regime, parked on a 12 m
rope at 10 ms steps: ±0.5 % with beats seconds long, while the solution is right),
whereas a growth keeps its sign and adds up: so the sentinel judges the unexplained
*gain* summed over the last ``energy_window_s`` (10 s) against the allowance of those
steps (0.1 %/s of the energy by default). ``energy_check`` 'flag' (default: the
live twin's fixed step is kept, the step is counted in ``balance.flagged`` and the
twin reports it), 'reject' (the step is retried at half the size, as for a failed
iteration) or 'off'. In 'flag' mode a step is checked when the next one starts (or
at :meth:`MidpointStepper.settle_balance`), so a real-time caller publishes the state
first; the check costs one input frame (shared with the caller through
:meth:`MidpointStepper.frame_at`), two assemblies and the balance. Non-finite states raise
:class:`~liftsim_ros.errors.NonFiniteStateError`; stepping a failed stepper
raises :class:`~liftsim_ros.errors.SolverFailedError`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from scipy.linalg.lapack import dgetrf as _getrf
from scipy.linalg.lapack import dgetrs as _getrs

from liftsim_ros.errors import NonFiniteStateError, SimulationError, SlackRopeError, SolverFailedError
from liftsim_ros.physics.energy_balance import BalanceMonitor, StepBalance
from liftsim_ros.physics.model import Array, InputFrame, Inputs, Matrices, RopeCarModel

if TYPE_CHECKING:
    from liftsim_ros.physics.kernel import CompiledModel


def check_tension(model: RopeCarModel, fr: InputFrame, q: Array, bnd0: Array) -> tuple[float, list[str]]:
    """Smallest total tension per rope (quasi-static + EA e, before any slack clipping), N, and the slack sections.

    With ``params.slack_clip`` off a slack section raises
    :class:`~liftsim_ros.errors.SlackRopeError` naming it; with it on (default)
    the model holds the section at zero tension and the caller records it.
    """
    quasi = np.minimum(fr.tension_top_n, fr.tension_bot_n)
    if not model.params.nonlinear:
        return float(np.min(quasi)), []
    dyn = model.dynamic_tension_per_rope_n(fr, np.concatenate([q, bnd0]))
    return tension_verdict(model, fr.t_s, quasi, quasi + dyn)


def tension_verdict(model: RopeCarModel, t_s: float, quasi: Array, total: Array) -> tuple[float, list[str]]:
    """:func:`check_tension` from the per-section quasi-static and total tensions (also the compiled path's)."""
    if not model.params.nonlinear:
        return float(np.min(quasi)), []
    k = int(np.argmin(total))
    slack = [model.params.section_names[i] for i in np.nonzero(total <= 0.0)[0]]
    if slack and not model.params.slack_clip:
        name = model.params.section_names[k]
        raise SlackRopeError(
            f"rope section {name} went slack at t = {t_s:.3f} s: total tension {total[k]:.1f} N per rope "
            f"(quasi-static {quasi[k]:.1f} N, dynamic {total[k] - quasi[k]:.1f} N); "
            "the taut-string model does not hold past this point"
        )
    return float(total[k]), slack


class SlackLog:
    """Slack episodes per section: (section, t_start_s, t_end_s or None while slack)."""

    def __init__(self) -> None:
        self.episodes: list[list[object]] = []
        self._open: dict[str, list[object]] = {}

    def update(self, t_s: float, slack: list[str]) -> None:
        for name in slack:
            if name not in self._open:
                ep: list[object] = [name, t_s, None]
                self._open[name] = ep
                self.episodes.append(ep)
        for name in [n for n in self._open if n not in slack]:
            self._open.pop(name)[2] = t_s

    @property
    def slack_now(self) -> list[str]:
        return sorted(self._open)

    def summary(self) -> str:
        if not self.episodes:
            return "no rope went slack"
        parts = [f"{ep[0]} {ep[1]:.2f}-{'…' if ep[2] is None else f'{ep[2]:.2f}'} s" for ep in self.episodes]
        return "slack ropes: " + ", ".join(parts)


@dataclass
class StepperStats:
    """Counters: accepted steps, rejected (retried) steps, assemblies, fixed-point iterations, force
    evaluations R(t, q, v) (each one assembly-free residual, the stepper's unit of work), and for the modal
    stepper how its modes were found (full decompositions, warm-started Jacobi updates). ``kernel_s``: wall
    time inside the compiled step calls (0 on the numpy kernel); ``frames_s``: in the inputs' frames (both for
    the bench's phase split)."""

    steps: int = 0
    rejected: int = 0
    assemblies: int = 0
    iterations: int = 0
    force_evaluations: int = 0
    eigen_full: int = 0
    eigen_updates: int = 0
    kernel_s: float = 0.0
    frames_s: float = 0.0


class StepStatus(Enum):
    """What one attempted step came to."""

    ACCEPTED = "accepted"
    TOO_INACCURATE = "too_inaccurate"  # converged, but the error estimate exceeds the tolerance
    NOT_CONVERGED = "not_converged"  # the implicit / fixed-point iteration did not converge at this size


@dataclass(frozen=True)
class StepOutcome:
    """The typed result of :meth:`StepperBase._step_impl`: status and the error estimate over its tolerance
    (1.0 = at tolerance; 0.0 where the method has no estimate)."""

    status: StepStatus
    error_ratio: float = 0.0


ACCEPTED = StepOutcome(StepStatus.ACCEPTED)
NOT_CONVERGED = StepOutcome(StepStatus.NOT_CONVERGED)

KERNELS: tuple[str, ...] = ("numpy", "numba")


def default_kernel() -> str:
    """The step kernel used when none is given: ``$LIFTSIM_KERNEL`` if set, else 'numba' (compiled) when
    numba is installed, else 'numpy'."""
    import importlib.util

    name = os.environ.get("LIFTSIM_KERNEL") or ("numba" if importlib.util.find_spec("numba") else "numpy")
    if name not in KERNELS:
        raise ValueError(f"LIFTSIM_KERNEL = {name!r}: must be one of {', '.join(KERNELS)}")
    return name


class StepperBase:
    """State, settings, counters and the step loop every stepper shares (after scipy's ``OdeSolver``).

    :meth:`step` owns ``status`` and the counters: it asks :meth:`_step_impl` for one attempt of a
    given size, which returns a :class:`StepOutcome`; a rejected attempt is retried at the size
    :meth:`_retry_size` gives until ``min_dt_s``; errors raised inside mark the stepper failed.
    ``kernel``: 'numpy' (the reference implementation) or 'numba' (the compiled one, :mod:`.kernel`).
    """

    #: sub-steps closer than this to the target end the step (summed sub-steps drift by round-off)
    time_eps_s = 1e-12

    def __init__(
        self,
        model: RopeCarModel,
        inputs: Inputs,
        t0_s: float,
        q0: Array | None,
        v0: Array | None,
        dt_s: float,
        tol: float,
        max_iter: int,
        min_dt_s: float,
        kernel: str | None = None,
    ):
        if not dt_s > 0.0:
            raise ValueError(f"dt_s = {dt_s!r}: must be > 0")
        explicit = kernel is not None
        kernel = default_kernel() if kernel is None else kernel
        if kernel not in KERNELS:
            raise ValueError(f"kernel = {kernel!r}: must be one of {', '.join(KERNELS)}")
        if kernel == "numba" and model.params.lateral_viscous_damping_n_s_m2 is not None:
            # the compiled kernel does not carry the viscous rope damping (docs/model.md §10) yet
            if explicit:
                raise ValueError("kernel = 'numba': the compiled kernel has no viscous rope damping; use 'numpy'")
            kernel = "numpy"
        n = model.n_dof
        self.model = model
        self.inputs = inputs
        self.kernel = kernel
        self.t_s = float(t0_s)
        self.q = np.zeros(n) if q0 is None else np.array(q0, dtype=float)
        self.v = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
        if self.q.shape != (n,) or self.v.shape != (n,):
            raise ValueError(f"q0, v0: must have shape ({n},)")
        self.dt_s = float(dt_s)
        self.tol = tol
        self.max_iter = max_iter
        self.min_dt_s = min_dt_s
        self.stats = StepperStats()
        self.status = "ok"
        self.message = ""
        self.last_acc: Array = np.zeros(n)
        self.min_tension_n = np.inf
        self.slack = SlackLog()
        self._compiled: CompiledModel | None = None
        if kernel == "numba":
            from liftsim_ros.physics.kernel import CompiledModel

            self._compiled = CompiledModel(model)

    # -- the loop ------------------------------------------------------------------------------
    @property
    def internal_t_s(self) -> float:
        """Time of the integrated state (ahead of ``t_s`` for a stepper with dense output)."""
        return self.t_s

    def step(self, h: float | None = None) -> None:
        """Advance the integrated state by h (default ``dt_s``) in accepted sub-steps."""
        if self.status != "ok":
            raise SolverFailedError(f"stepper failed earlier ({self.message}); create a new one")
        h = self.dt_s if h is None else h
        target = self.internal_t_s + h
        try:
            while self.internal_t_s < target - self.time_eps_s:
                sub = self._first_size(target - self.internal_t_s, h)
                while True:
                    outcome = self._step_impl(sub)
                    if outcome.status is StepStatus.ACCEPTED:
                        break
                    self.stats.rejected += 1
                    sub = self._retry_size(sub, outcome)
                    if sub < self.min_dt_s:
                        raise SolverFailedError(self._stall_message(sub))
                self.stats.steps += 1
                self._after_accept(sub, outcome)
        except SimulationError as exc:
            self.status = "failed"
            self.message = str(exc)
            raise

    def _first_size(self, left_s: float, h_s: float) -> float:
        return min(h_s, left_s)

    def _retry_size(self, h_s: float, outcome: StepOutcome) -> float:
        return 0.5 * h_s

    def _after_accept(self, h_s: float, outcome: StepOutcome) -> None:
        return None

    def _stall_message(self, h_s: float) -> str:
        return f"no convergence at t = {self.internal_t_s:.6f} s even with h = {h_s:g} s"

    def _step_impl(self, h_s: float) -> StepOutcome:
        raise NotImplementedError

    # -- shared helpers --------------------------------------------------------------------------
    def _frame(self, t_s: float) -> InputFrame:
        w = time.perf_counter()
        fr = self.inputs.frame(t_s)
        self.stats.frames_s += time.perf_counter() - w
        return fr

    def _record_tension(self, t_s: float, quasi: Array, total: Array) -> None:
        t_min, slack = tension_verdict(self.model, t_s, quasi, total)
        self.min_tension_n = min(self.min_tension_n, t_min)
        self.slack.update(t_s, slack)


class _Compiled:
    """The compiled functions the midpoint stepper's balance calls, imported once (not per step)."""

    fns: Any = None

    @classmethod
    def get(cls) -> Any:
        if cls.fns is None:
            from liftsim_ros.physics.kernel import assemble, frame_block
            from liftsim_ros.physics.kernel_steps import step_balance

            cls.fns = (frame_block, assemble, step_balance)
        return cls.fns


class MidpointStepper(StepperBase):
    """Advance ``M q̈ + C q̇ + K q = F + f_nl`` with the implicit midpoint rule.

    Parameters
    ----------
    model, inputs : the assembled model and its time-dependent inputs.
    t0_s : start time.
    q0, v0 : initial coordinates and velocities, shape ``(n_dof,)``; zero
        (static equilibrium, straight ropes) by default.
    dt_s : nominal step.
    tol : relative convergence tolerance of the fixed-point iteration.
    kernel : 'numpy' (reference) or 'numba' (compiled; default :func:`default_kernel`).
    energy_check, energy_rtol_per_s, energy_atol_j : the growth sentinel
        (:class:`~liftsim_ros.physics.energy_balance.BalanceMonitor`, ``self.balance``):
        'flag' (default), 'reject' or 'off' (module docstring).
    """

    def __init__(
        self,
        model: RopeCarModel,
        inputs: Inputs,
        t0_s: float = 0.0,
        q0: Array | None = None,
        v0: Array | None = None,
        dt_s: float = 0.02,
        tol: float = 1e-8,
        max_iter: int = 10,
        min_dt_s: float = 1e-5,
        kernel: str | None = None,
        energy_check: str = "flag",
        energy_rtol_per_s: float = 1e-3,
        energy_atol_j: float = 1e-6,
        energy_window_s: float = 10.0,
    ):
        super().__init__(model, inputs, t0_s, q0, v0, dt_s, tol, max_iter, min_dt_s, kernel)
        #: the growth sentinel; its totals are the stepper's health figures (``balance.summary()``).
        #: Judged over ``energy_window_s`` of steps, gains only (module docstring)
        self.balance = BalanceMonitor(
            energy_check, energy_rtol_per_s, energy_atol_j, window_s=energy_window_s, growth_only=True
        )
        # mode 'flag': the last step's check waits here (step start t, q, v; midpoint frame, numpy midpoint
        # assembly; h; end q, v) until :meth:`settle_balance` (called by the next step, or by a caller
        # that published first); the input frame at the end, once made (:meth:`frame_at`)
        self._pending: tuple[float, Array, Array, InputFrame, tuple[Matrices, Array] | None, float, Array, Array] | None
        self._pending = None
        self._end_frame: InputFrame | None = None
        # the balance's node at the step start (the previous step's end), numpy (frame, Matrices, bnd0)
        self._bal_start: tuple[float, tuple[InputFrame, Matrices, Array]] | None = None
        self._mid_mats: tuple[Matrices, Array] | None = None  # the numpy step's midpoint assembly
        # compiled: the three nodes' frame blocks, M, C, K, F, bnd0 and states in place (slot 0 the
        # start, 1 the midpoint, 2 the end), the start valid at _bal_t0; and the balance's own
        # vertical-damping cache, so the check never changes the steps
        nv, n_sec = model.n_vert, model.params.n_sections
        self._bal_t0: float | None = None
        self._bal_cv = (np.zeros((nv, nv)), np.ones(n_sec), np.zeros(2, dtype=np.int64))
        self._bufs: list[Array] | None = None

    def _stall_message(self, h_s: float) -> str:
        return f"fixed-point iteration did not converge at t = {self.t_s:.6f} s even with h = {h_s:g} s"

    def _step_impl(self, h_s: float) -> StepOutcome:
        """One implicit-midpoint step.

        Solves R(v_m) = (2/h) M (v_m − v_n) + C v_m + K q_m − F − f_nl(q_m) = 0 with
        q_m = q_n + (h/2) v_m by a modified Newton iteration whose matrix
        (2/h) M + C + (h/2)(K − J_nl) is factorised once, J_nl at the predictor.
        """
        fr = self._frame(self.t_s + 0.5 * h_s)
        self.stats.assemblies += 1
        self._mid_mats = None
        self.settle_balance()
        result = self._step_numba(fr, h_s) if self._compiled is not None else self._step_numpy(fr, h_s)
        if result is None:
            return NOT_CONVERGED
        q_new, v_new, totals = result
        if self.balance.mode == "reject":
            ratio = self._check_balance(self.t_s, self.q, self.v, fr, self._mid_mats, h_s, q_new, v_new)
            if ratio > 1.0:  # the step's energy is not accounted for: retried smaller
                return StepOutcome(StepStatus.TOO_INACCURATE, ratio)
            self.balance.accept()
        elif self.balance.mode == "flag":
            self._pending = (self.t_s, self.q, self.v, fr, self._mid_mats, h_s, q_new, v_new)
        self._record_tension(self.t_s + h_s, np.minimum(fr.tension_top_n, fr.tension_bot_n), totals)
        self.last_acc = (v_new - self.v) / h_s
        self.q, self.v = q_new, v_new
        self.t_s += h_s
        return ACCEPTED

    def settle_balance(self) -> None:
        """Check and book the step whose energy balance is still pending (mode 'flag': a step's check
        runs when the next step starts or when this is called, so a real-time caller can publish the
        step's state first and check after). Call it before the inputs change."""
        pending, self._pending = self._pending, None
        if pending is not None:
            self._check_balance(*pending)
            self.balance.accept()

    def frame_at(self, t_s: float) -> InputFrame:
        """The input frame at ``t_s``; the one the stepper made for its state's time, if it is that time
        (the check needs the frame at every step's end, a caller such as the twin's snapshot too)."""
        fr = self._end_frame
        if fr is not None and fr.t_s == t_s:
            return fr
        fr = self._frame(t_s)
        self._end_frame = fr
        return fr

    def resync(self) -> None:
        """The inputs changed (a new drive plan or sway source): forget the frame kept for :meth:`frame_at`
        and the balance's start node (made from the old inputs; the next check assembles it anew)."""
        self._end_frame = None
        self._bal_start = None
        self._bal_t0 = None

    def _check_balance(
        self, t0: float, q0: Array, v0: Array, frm: InputFrame, mid: tuple[Matrices, Array] | None, h: float,
        q1: Array, v1: Array,
    ) -> float:  # fmt: skip
        """The step's energy balance over its allowance (> 1 counts in mode 'reject'; see
        :meth:`BalanceMonitor.check`); keeps the end node for the next step's start."""
        t1 = t0 + h
        fr1 = self.frame_at(t1)
        qm, vm = 0.5 * (q0 + q1), 0.5 * (v0 + v1)
        if self._compiled is None:
            model = self.model
            start = self._bal_start[1] if self._bal_start is not None and self._bal_start[0] == t0 else None
            node0 = start if start is not None else self._numpy_node(self.frame_at(t0))
            assert mid is not None
            node_m = (frm, mid[0], mid[1][:, 0])
            node1 = self._numpy_node(fr1)
            self._bal_start = (t1, node1)
            return self.balance.check(model, [node0, node_m, node1], [(q0, v0), (qm, vm), (q1, v1)], h)
        cm = self._compiled
        assert cm is not None
        step_balance = _Compiled.get()[2]
        w = time.perf_counter()
        bufs = self._node_bufs(frm)
        if self._bal_t0 != t0:
            self._compiled_node(bufs, 0, self.frame_at(t0))
        self._compiled_node(bufs, 1, frm)
        self._compiled_node(bufs, 2, fr1)
        fbs, Ms, Cs, Ks, Fs, bs, qs, vs = bufs
        qs[0], qs[1], qs[2] = q0, qm, q1
        vs[0], vs[1], vs[2] = v0, vm, v1
        nodes = [(a[0], a[1], a[2]) for a in (Ms, Cs, Ks, Fs, bs, qs, vs)]
        slack, res, en, work = step_balance(cm.data, fbs, *nodes, h)
        for buf in bufs[:6]:  # the end is the next step's start
            buf[0] = buf[2]
        self._bal_t0 = t1
        self.stats.kernel_s += time.perf_counter() - w
        return self.balance.record(None if slack else StepBalance(float(res), float(en), float(work)), h)

    def _numpy_node(self, fr: InputFrame) -> tuple[InputFrame, Matrices, Array]:
        model = self.model
        cache = (model._cv, model._cv_lengths)  # the vertical-damping cache: the check never changes the steps
        mats, bnd = model.matrices(fr)
        model._cv, model._cv_lengths = cache
        return fr, mats, bnd[:, 0]

    def _node_bufs(self, fr: InputFrame) -> list[Array]:
        """The compiled balance's node buffers (allocated at the first step, sized from ``fr``)."""
        if self._bufs is None:
            frame_block, assemble, _ = _Compiled.get()
            cm = self._compiled
            assert cm is not None
            fb, xi, car = frame_block(fr)
            n = self.model.n_dof
            nb = assemble(cm.data, fb, xi, car, *self._bal_cv)[4].size
            self._bufs = [np.zeros((3, *fb.shape)), np.zeros((3, n, n)), np.zeros((3, n, n)), np.zeros((3, n, n)),
                          np.zeros((3, n)), np.zeros((3, nb)), np.zeros((3, n)), np.zeros((3, n))]  # fmt: skip
        return self._bufs

    def _compiled_node(self, bufs: list[Array], slot: int, fr: InputFrame) -> None:
        """Assemble the compiled node ``slot`` (0 start, 1 midpoint, 2 end) at ``fr`` into the buffers."""
        frame_block, assemble, _ = _Compiled.get()
        cm = self._compiled
        assert cm is not None
        fb, xi, car = frame_block(fr)
        bufs[0][slot] = fb
        for k, arr in enumerate(assemble(cm.data, fb, xi, car, *self._bal_cv)):
            bufs[1 + k][slot] = arr

    def _non_finite(self, h_s: float) -> NonFiniteStateError:
        return NonFiniteStateError(f"state became non-finite in the step from t = {self.t_s:.6f} s (h = {h_s:g} s)")

    def _step_numba(self, fr: InputFrame, h: float) -> tuple[Array, Array, Array] | None:
        from liftsim_ros.physics import kernel_steps as ks
        from liftsim_ros.physics.kernel import frame_block

        cm = self._compiled
        assert cm is not None
        fb, xi, car = frame_block(fr)
        w = time.perf_counter()
        code, q_new, v_new, iters, totals = ks.midpoint_step(
            cm.data, cm.fx, fb, xi, car, cm.cv, cm.cv_len, cm.cv_state, self.q, self.v, self.last_acc, h, self.tol,
            self.max_iter,
        )  # fmt: skip
        self.stats.kernel_s += time.perf_counter() - w
        self.stats.iterations += iters
        self.stats.force_evaluations += iters
        if code == ks.CODE_NOT_CONVERGED:
            return None
        if code == ks.CODE_NON_FINITE:
            raise self._non_finite(h)
        return q_new, v_new, totals

    def _step_numpy(self, fr: InputFrame, h: float) -> tuple[Array, Array, Array] | None:
        model = self.model
        mats, bnd = model.matrices(fr)
        self._mid_mats = (mats, bnd)
        M, C, K = mats.M, mats.C, mats.K
        bnd0 = bnd[:, 0]
        A = (2.0 / h) * M + C + (0.5 * h) * K
        base = (2.0 / h) * (M @ self.v) + mats.F - K @ self.q
        if not model.params.nonlinear:
            lu, piv, _ = _getrf(A, overwrite_a=True)
            vm = _getrs(lu, piv, base)[0]
            self.stats.iterations += 1
            self.stats.force_evaluations += 1
        else:
            vm = self.v + 0.5 * h * self.last_acc  # predictor: v at the midpoint
            x_ext = np.concatenate([self.q + (0.5 * h) * vm, bnd0])
            J = model.nonlinear_jacobian(fr, x_ext)
            lu, piv, _ = _getrf(A - (0.5 * h) * J, overwrite_a=False)
            for _ in range(self.max_iter):
                self.stats.iterations += 1
                self.stats.force_evaluations += 1
                x_ext[: model.n_dof] = self.q + (0.5 * h) * vm
                resid = A @ vm - base - model.nonlinear_force(fr, x_ext)
                dv = _getrs(lu, piv, resid)[0]
                vm = vm - dv
                if np.max(np.abs(dv)) <= self.tol * (1.0 + np.max(np.abs(vm))):
                    break
            else:
                return None
        q_new = self.q + h * vm
        v_new = 2.0 * vm - self.v
        if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(v_new))):
            raise self._non_finite(h)
        quasi = np.minimum(fr.tension_top_n, fr.tension_bot_n)
        if model.params.nonlinear:
            totals = quasi + model.dynamic_tension_per_rope_n(fr, np.concatenate([q_new, bnd0]))
        else:
            totals = quasi
        return q_new, v_new, totals

    def advance_to(self, t_s: float) -> None:
        """Step until ``t_s`` exactly (the last step is shortened to land on it)."""
        if t_s < self.t_s - 1e-12:
            raise ValueError(f"t_s = {t_s!r}: must not be before the stepper's time {self.t_s!r}")
        while self.t_s < t_s - 1e-12:
            self.step(min(self.dt_s, t_s - self.t_s))


_WARM: list[float] = []


def warm_up_once() -> float:
    """Compile (or load from numba's disk cache) the compiled kernel once per process; seconds it took."""
    if not _WARM:
        from liftsim_ros.physics.kernel_steps import warm_up

        _WARM.append(warm_up())
    return _WARM[0]


class Stepper(Protocol):
    """What every stepper offers: the output state at ``t_s`` and ``advance_to``."""

    t_s: float
    q: Array
    v: Array
    last_acc: Array
    dt_s: float
    stats: StepperStats
    status: str
    min_tension_n: float
    slack: SlackLog

    def advance_to(self, t_s: float) -> None: ...


def make_stepper(
    model: RopeCarModel,
    inputs: Inputs,
    method: str = "modal",
    t0_s: float = 0.0,
    q0: Array | None = None,
    v0: Array | None = None,
    dt_s: float | None = None,
    kernel: str | None = None,
    energy_check: str | None = None,
) -> Stepper:
    """A stepper by name: 'modal' (default, dt 0.1 s) or 'midpoint' (dt 0.02 s); ``kernel`` 'numpy' | 'numba'
    (default :func:`default_kernel`). The compiled kernel is warmed up (:func:`warm_up_once`) here, so a
    twin or forecast that builds its stepper before its loop starts never compiles inside it. ``energy_check``:
    the growth sentinel's mode ('reject' | 'flag' | 'off'; default the stepper's own: modal 'reject',
    midpoint 'flag')."""
    opts: dict[str, Any] = {} if energy_check is None else {"energy_check": energy_check}
    if (default_kernel() if kernel is None else kernel) == "numba":
        warm_up_once()
    if method == "modal":
        from liftsim_ros.physics.modal_stepper import ModalStepper

        return ModalStepper(model, inputs, t0_s, q0, v0, 0.1 if dt_s is None else dt_s, kernel=kernel, **opts)
    if method == "midpoint":
        return MidpointStepper(model, inputs, t0_s, q0, v0, 0.02 if dt_s is None else dt_s, kernel=kernel, **opts)
    raise ValueError(f"method = {method!r}: must be 'modal' or 'midpoint'")


@dataclass
class SimResult:
    """Sampled trajectory: ``t_s`` shape ``(n,)``, ``q`` and ``v`` shape ``(n, n_dof)``."""

    t_s: Array
    q: Array
    v: Array
    acc: Array
    stats: StepperStats = field(default_factory=StepperStats)
    slack: SlackLog = field(default_factory=SlackLog)


def simulate(
    model: RopeCarModel,
    inputs: Inputs,
    t_end_s: float,
    out_dt_s: float = 0.05,
    dt_s: float | None = None,
    t0_s: float = 0.0,
    q0: Array | None = None,
    v0: Array | None = None,
    progress: Callable[[float], None] | None = None,
    method: str = "modal",
    kernel: str | None = None,
) -> SimResult:
    """Batch run from t0 to t_end, sampling every ``out_dt_s``.

    ``method``: 'modal' (:class:`~liftsim_ros.physics.modal_stepper.ModalStepper`,
    fourth order, default step 0.1 s) or 'midpoint' (:class:`MidpointStepper`,
    second order, default step 0.02 s).
    """
    stepper = make_stepper(model, inputs, method, t0_s, q0, v0, dt_s, kernel)
    times = np.arange(t0_s, t_end_s + 0.5 * out_dt_s, out_dt_s)
    times[-1] = min(times[-1], t_end_s)
    q = np.empty((times.size, model.n_dof))
    v = np.empty_like(q)
    acc = np.empty_like(q)
    for k, t in enumerate(times):
        stepper.advance_to(float(t))
        q[k], v[k], acc[k] = stepper.q, stepper.v, stepper.last_acc
        if progress is not None:
            progress(float(t))
    return SimResult(times, q, v, acc, stepper.stats, stepper.slack)
