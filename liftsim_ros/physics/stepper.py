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
step is halved and retried. Non-finite states raise
:class:`~liftsim_ros.errors.NonFiniteStateError`; stepping a failed stepper
raises :class:`~liftsim_ros.errors.SolverFailedError`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy.linalg.lapack import dgetrf as _getrf
from scipy.linalg.lapack import dgetrs as _getrs

from liftsim_ros.errors import NonFiniteStateError, SimulationError, SlackRopeError, SolverFailedError
from liftsim_ros.physics.model import Array, InputFrame, Inputs, RopeCarModel


def check_tension(model: RopeCarModel, fr: InputFrame, q: Array, bnd0: Array) -> tuple[float, list[str]]:
    """Smallest total tension per rope (quasi-static + EA e, before any slack clipping), N, and the slack sections.

    With ``params.slack_clip`` off a slack section raises
    :class:`~liftsim_ros.errors.SlackRopeError` naming it; with it on (default)
    the model holds the section at zero tension and the caller records it.
    """
    if not model.params.nonlinear:
        return float(np.min(np.minimum(fr.tension_top_n, fr.tension_bot_n))), []
    dyn = model.dynamic_tension_per_rope_n(fr, np.concatenate([q, bnd0]))
    total = np.minimum(fr.tension_top_n, fr.tension_bot_n) + dyn
    k = int(np.argmin(total))
    slack = [model.params.section_names[i] for i in np.nonzero(total <= 0.0)[0]]
    if slack and not model.params.slack_clip:
        name = model.params.section_names[k]
        raise SlackRopeError(
            f"rope section {name} went slack at t = {fr.t_s:.3f} s: total tension {total[k]:.1f} N per rope "
            f"(quasi-static {min(fr.tension_top_n[k], fr.tension_bot_n[k]):.1f} N, dynamic {dyn[k]:.1f} N); "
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
    """Counters: accepted steps, rejected (halved) steps, assemblies, fixed-point iterations."""

    steps: int = 0
    rejected: int = 0
    assemblies: int = 0
    iterations: int = 0


class StepperBase:
    """The state, settings and counters every stepper starts with (validated)."""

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
    ):
        if not dt_s > 0.0:
            raise ValueError(f"dt_s = {dt_s!r}: must be > 0")
        n = model.n_dof
        self.model = model
        self.inputs = inputs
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
    ):
        super().__init__(model, inputs, t0_s, q0, v0, dt_s, tol, max_iter, min_dt_s)

    def _fail(self, exc: Exception) -> None:
        self.status = "failed"
        self.message = str(exc)

    def _try_step(self, h: float) -> bool:
        """One implicit-midpoint step; False if the Newton iteration does not converge.

        Solves R(v_m) = (2/h) M (v_m − v_n) + C v_m + K q_m − F − f_nl(q_m) = 0 with
        q_m = q_n + (h/2) v_m by a modified Newton iteration whose matrix
        (2/h) M + C + (h/2)(K − J_nl) is factorised once, J_nl at the predictor.
        """
        model = self.model
        tm = self.t_s + 0.5 * h
        fr = self.inputs.frame(tm)
        mats, bnd = model.matrices(fr)
        self.stats.assemblies += 1
        M, C, K = mats.M, mats.C, mats.K
        bnd0 = bnd[:, 0]
        nonlinear = model.params.nonlinear
        A = (2.0 / h) * M + C + (0.5 * h) * K
        base = (2.0 / h) * (M @ self.v) + mats.F - K @ self.q
        if not nonlinear:
            lu, piv, _ = _getrf(A, overwrite_a=True)
            vm = _getrs(lu, piv, base)[0]
            self.stats.iterations += 1
        else:
            vm = self.v + 0.5 * h * self.last_acc  # predictor: v at the midpoint
            x_ext = np.concatenate([self.q + (0.5 * h) * vm, bnd0])
            J = model.nonlinear_jacobian(fr, x_ext)
            lu, piv, _ = _getrf(A - (0.5 * h) * J, overwrite_a=False)
            for _ in range(self.max_iter):
                self.stats.iterations += 1
                x_ext[: model.n_dof] = self.q + (0.5 * h) * vm
                resid = A @ vm - base - model.nonlinear_force(fr, x_ext)
                dv = _getrs(lu, piv, resid)[0]
                vm = vm - dv
                if np.max(np.abs(dv)) <= self.tol * (1.0 + np.max(np.abs(vm))):
                    break
            else:
                return False
        q_new = self.q + h * vm
        v_new = 2.0 * vm - self.v
        if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(v_new))):
            raise NonFiniteStateError(f"state became non-finite in the step from t = {self.t_s:.6f} s (h = {h:g} s)")
        t_min, slack = check_tension(model, fr, q_new, bnd0)
        self.min_tension_n = min(self.min_tension_n, t_min)
        self.slack.update(self.t_s + h, slack)
        self.last_acc = (v_new - self.v) / h
        self.q, self.v = q_new, v_new
        self.t_s += h
        return True

    def step(self, h: float | None = None) -> None:
        """One step of length h (default ``dt_s``), halving on non-convergence."""
        if self.status != "ok":
            raise SolverFailedError(f"stepper failed earlier ({self.message}); create a new one")
        h = self.dt_s if h is None else h
        target = self.t_s + h
        try:
            while self.t_s < target - 1e-12:
                sub = min(h, target - self.t_s)
                while not self._try_step(sub):
                    self.stats.rejected += 1
                    sub *= 0.5
                    if sub < self.min_dt_s:
                        raise SolverFailedError(
                            f"fixed-point iteration did not converge at t = {self.t_s:.6f} s even with h = {sub:g} s"
                        )
                self.stats.steps += 1
        except SimulationError as exc:
            self._fail(exc)
            raise

    def advance_to(self, t_s: float) -> None:
        """Step until ``t_s`` exactly (the last step is shortened to land on it)."""
        if t_s < self.t_s - 1e-12:
            raise ValueError(f"t_s = {t_s!r}: must not be before the stepper's time {self.t_s!r}")
        while self.t_s < t_s - 1e-12:
            self.step(min(self.dt_s, t_s - self.t_s))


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
) -> Stepper:
    """A stepper by name: 'modal' (default, dt 0.1 s) or 'midpoint' (dt 0.02 s)."""
    if method == "modal":
        from liftsim_ros.physics.modal_stepper import ModalStepper

        return ModalStepper(model, inputs, t0_s, q0, v0, 0.1 if dt_s is None else dt_s)
    if method == "midpoint":
        return MidpointStepper(model, inputs, t0_s, q0, v0, 0.02 if dt_s is None else dt_s)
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
) -> SimResult:
    """Batch run from t0 to t_end, sampling every ``out_dt_s``.

    ``method``: 'modal' (:class:`~liftsim_ros.physics.modal_stepper.ModalStepper`,
    fourth order, default step 0.1 s) or 'midpoint' (:class:`MidpointStepper`,
    second order, default step 0.02 s).
    """
    stepper = make_stepper(model, inputs, method, t0_s, q0, v0, dt_s)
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
