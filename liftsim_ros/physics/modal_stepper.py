"""A fourth-order modal exponential stepper: large steps, stiff modes solved exactly.

Method (exponential collocation on frozen modes)
------------------------------------------------
Over a step [t0, t0 + h] the operators are frozen at the midpoint tm:
M̄ = M(tm), K̄ = sym(K(tm) − J_nl) (the tangent stiffness, with the stretching
Jacobian at a predicted midpoint state), and the generalised eigenproblem
K̄ Φ = M̄ Φ Ω² gives modal coordinates q = Φ η. Every mode is then a damped
oscillator

    η̈ + 2 d η̇ + Ω² η = g(t),   d = diag(Φᵀ C(tm) Φ)/2,

solved *exactly* for a forcing g that is quadratic in time. g carries
everything else: the true, time-varying forces R(t, q, q̇) = F − C q̇ − K q + f_nl
and the change of the mass matrix, (M̄ − M(t)) q̈, projected on the modes, plus
the frozen terms put back (2 d η̇ + Ω² η). It is collocated at t0, tm and
t0 + h (Lobatto points; Simpson-exact, fourth order) and found by fixed-point
iteration, which converges quickly because g holds only what the frozen
tangent operator does not: the nonlinear remainder, the slow change of the
coefficients over the step, the gyroscopic and off-diagonal damping terms.

Why: the stiff content (vertical modes to ~9 Hz, upper modes of short
sections at 10–30 Hz) is integrated exactly at any step, so the step is set
by how fast the forcing and the coefficients change (sway at 0.25–0.6 Hz, the
car's motion), not by the stiffest mode; steps of 0.1 s keep the error at
the 1e-3 level where an explicit method needs ~1 ms steps for stability at N = 8.
Modes with ω² ≤ 0 (a tangent stiffness gone negative: a slack or buckling
rope) are not integrated: the step is refused with a typed error.

The basis (``modes``)
---------------------
Nothing above needs Φ to be K̄'s exact eigenvectors: for any M̄-orthonormal Φ
with Ω² = diag(Φᵀ K̄ Φ), η̈ = Φᵀ R holds and g carries whatever the frozen
operator leaves out, so the method and its error estimate are unchanged. The
default, ``modes='block'``, decomposes each block of DOFs the linear model never
couples (one rope section in one plane, and the vertical DOFs:
:mod:`.mode_blocks`), each block's part of K̄ with its own share of the stretching
Jacobian; the blocks' coupling through the stretching stays in g. Eight or nine
N-sized eigenproblems instead of one of size n: the decomposition was 40 % of a
step. ``modes='full'`` decomposes the whole K̄ (the stepper before; the warm
Jacobi start applies to it). Against a 12.5 ms full-basis reference on the speed
trip (N = 4) the block basis's error is 9.3e-5 of max |V − ξ| at 885 steps, the
full basis's 8.4e-4 at 916.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from liftsim_ros.errors import NonFiniteStateError, SimulationError, SolverFailedError
from liftsim_ros.physics.energy_balance import BalanceMonitor, StepBalance
from liftsim_ros.physics.mode_blocks import IntArray, dof_blocks
from liftsim_ros.physics.model import Array, InputFrame, Inputs, Matrices, RopeCarModel
from liftsim_ros.physics.stepper import NOT_CONVERGED, StepOutcome, StepperBase, StepStatus, check_tension

if TYPE_CHECKING:
    from liftsim_ros.physics.kernel_frames import FrameData
    from liftsim_ros.physics.kernel_loop import DriveData, SwayData


#: the modal bases: each uncoupled DOF block's modes, or the whole operator's; the first is the default
MODE_BASES = ("block", "full")
DEFAULT_MODES = MODE_BASES[0]


def _generalized_eigh(K: Array, M: Array) -> tuple[Array, Array]:
    """K Φ = M Φ Λ with Φᵀ M Φ = I, for symmetric K and symmetric positive definite M.

    Reduced to a standard problem by M's Cholesky factor (or its diagonal when M
    is diagonal, the travelling car's case) and solved with LAPACK's syevd.
    """
    off = M - np.diag(np.diagonal(M))
    if not np.any(off):
        s = 1.0 / np.sqrt(np.diagonal(M))
        lam, u = np.linalg.eigh(K * s[:, None] * s[None, :])
        return lam, u * s[:, None]
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    lam, u = np.linalg.eigh(Li @ K @ Li.T)
    return lam, Li.T @ u


def _block_eigh(K: Array, M: Array, starts: IntArray, dofs: IntArray) -> tuple[Array, Array]:
    """:func:`_generalized_eigh` of each DOF block's part of (K, M) (:func:`~.mode_blocks.dof_blocks`): Φ is
    M-orthonormal if M has no entry between blocks; the blocks' modes in block order (not sorted)."""
    n = K.shape[0]
    lam = np.empty(n)
    phi = np.zeros((n, n))
    for b in range(starts.size - 1):
        lo, hi = int(starts[b]), int(starts[b + 1])
        idx = dofs[lo:hi]
        lam[lo:hi], phi[idx, lo:hi] = _generalized_eigh(K[np.ix_(idx, idx)], M[np.ix_(idx, idx)])
    return lam, phi


def _propagators(om2: Array, d: Array, tau: Array) -> tuple[Array, Array]:
    """e^{−dτ} cos(ω_d τ) and e^{−dτ} sin(ω_d τ)/ω_d of η̈ + 2 d η̇ + ω² η = 0, for any damping.

    With y = ec y0 + es (ẏ0 + d y0): underdamped (d < ω) the trigonometric pair,
    overdamped (d > ω, a stiff speed loop or dashpot) the hyperbolic one written
    with decaying exponentials only, critically damped (to 1e-8) e^{−dτ}, τ e^{−dτ}.
    Every mode, however damped, is then integrated exactly at any step.
    """
    disc = om2 - d * d
    ec = np.empty((tau.shape[0], om2.size))
    es = np.empty_like(ec)
    scale = 1e-8 * om2
    under, over = disc > scale, disc < -scale
    crit = ~(under | over)
    if np.any(under):
        w, dd = np.sqrt(disc[under]), d[under]
        ex = np.exp(-dd * tau)
        ec[:, under], es[:, under] = ex * np.cos(w * tau), ex * np.sin(w * tau) / w
    if np.any(over):
        w, dd = np.sqrt(-disc[over]), d[over]
        slow, fast = np.exp((w - dd) * tau), np.exp(-(w + dd) * tau)
        ec[:, over], es[:, over] = 0.5 * (slow + fast), 0.5 * (slow - fast) / w
    if np.any(crit):
        ex = np.exp(-d[crit] * tau)
        ec[:, crit], es[:, crit] = ex, tau * ex
    return ec, es


#: BalanceMonitor modes as the compiled step's codes
ENERGY_MODE_CODES = {"off": 0, "reject": 1, "flag": 2}


class ModalStepper(StepperBase):
    """Same interface as :class:`~liftsim_ros.physics.stepper.MidpointStepper` (``advance_to``, ``q``, ``v``).

    ``kernel``: 'numpy' (reference) or 'numba' (compiled, :mod:`.kernel_steps`). ``warm_modes``
    (compiled kernel; off by default: measured on the speed trip, LAPACK's full decomposition was as
    fast at N = 4 and 1.7× faster at N = 8): find each step's modes by Jacobi rotations from the previous step's
    (:func:`~liftsim_ros.physics.kernel_steps.jacobi_update`, to ``jacobi_tol`` in at most
    ``jacobi_sweeps`` sweeps), falling back to the full decomposition when that does not converge or
    the previous modes are too far off to converge in that many (the warm start pays only when the
    operator changed little over the step: a sweep costs about 3 n³ scalar operations).
    """

    time_eps_s = 1e-9  # (summed sub-steps drift by ~1e-12 s)
    #: advance_to runs the compiled step loop (physics/kernel_loop.py) where the inputs allow it
    #: (per instance or for the class; False: the per-step path, the loop's reference)
    use_compiled_loop = True

    def __init__(
        self,
        model: RopeCarModel,
        inputs: Inputs,
        t0_s: float = 0.0,
        q0: Array | None = None,
        v0: Array | None = None,
        dt_s: float = 0.1,
        tol: float = 1e-7,
        max_iter: int = 12,
        min_dt_s: float = 1e-4,
        atol_m: float = 1e-3,
        rtol: float = 1e-2,
        kernel: str | None = None,
        warm_modes: bool = False,
        jacobi_tol: float = 1e-14,
        jacobi_sweeps: int = 3,
        energy_check: str = "reject",
        energy_rtol_per_s: float = 1e-3,
        energy_atol_j: float = 1e-6,
        modes: str = DEFAULT_MODES,
        a0: Array | None = None,
    ):
        super().__init__(model, inputs, t0_s, q0, v0, dt_s, tol, max_iter, min_dt_s, kernel)
        if modes not in MODE_BASES:
            raise ValueError(f"modes = {modes!r}: must be one of {', '.join(map(repr, MODE_BASES))}")
        if warm_modes and modes != "full":
            raise ValueError(f"warm_modes = True with modes = {modes!r}: the Jacobi warm start updates the full basis "
                             "(modes = 'full')")  # fmt: skip
        self.modes = modes
        self._blocks: tuple[IntArray, IntArray] | None = None
        if modes == "block":  # the compiled model's data already holds them
            c = self._compiled
            self._blocks = (c.constants.blk_start, c.constants.blk_dofs) if c is not None else dof_blocks(model)
        self.atol_m = atol_m
        self.rtol = rtol
        self.warm_modes = warm_modes
        self.jacobi_tol = jacobi_tol
        self.jacobi_sweeps = jacobi_sweeps
        # the energy-balance sentinel (:class:`~liftsim_ros.physics.energy_balance.BalanceMonitor`): its
        # totals are the stepper's health figures (``balance.summary()``); mode 'reject' | 'flag' | 'off'
        self.balance = BalanceMonitor(energy_check, energy_rtol_per_s, energy_atol_j)
        self._h = self.dt_s
        self._start: tuple[InputFrame, Matrices, Array] | None = None
        self._start_frame: InputFrame | None = None
        # compiled path: the assembly (M, C, K, F, boundary) at the start of the next step, and a typed placeholder
        self._start_mats: tuple[Array, Array, Array, Array, Array] | None = None
        n, n_slots = model.n_dof, model.n_ext - model.n_dof
        self._no_start = (np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros(n), np.zeros(n_slots))
        self._modes: Array | None = None  # last reduced eigenvectors (warm start)
        self._eye = np.eye(n)
        self._no_prev = np.zeros((3, n))
        self._loop_key: tuple[int, int] | None = None
        self._step_compiled = False
        self._loop_cache: tuple[DriveData, SwayData] | None = None
        self._loop_refs: tuple[object, object] | None = None
        # the compiled frames' constants (physics/kernel_frames.py) when the inputs allow them
        self._frame_data: FrameData | None = None
        if self._compiled is not None and hasattr(inputs, "frame_data"):
            self._frame_data = inputs.frame_data()
        if a0 is not None:
            self.last_acc = np.array(a0, dtype=np.float64)
        elif self._compiled is not None:
            self.last_acc = self._acceleration_numba(self._frame(self.t_s), self.q, self.v)
        else:
            self.last_acc = self._acceleration(*self._assemble(self.t_s), self.q, self.v)
        # internal (possibly ahead) state; q, v, last_acc, t_s are the output at the requested time
        self._t, self._q, self._v, self._a = self.t_s, self.q, self.v, self.last_acc
        self._prev: tuple[float, float, Array, Array, Array] | None = None  # (t0, h, q0, v0, a0) of last step

    @property
    def internal_t_s(self) -> float:
        return self._t

    # -- helpers -----------------------------------------------------------
    def _assemble(self, t: float) -> tuple[InputFrame, Matrices, Array]:
        fr = self._frame(t)
        mats, bnd = self.model.matrices(fr)
        self.stats.assemblies += 1
        return fr, mats, bnd[:, 0]

    def _force(self, fr: InputFrame, mats: Matrices, bnd0: Array, q: Array, v: Array) -> Array:
        """R(t, q, v) = F − C v − K q + f_nl(q)."""
        self.stats.force_evaluations += 1
        r = mats.F - mats.C @ v - mats.K @ q
        if self.model.params.nonlinear:
            r += self.model.nonlinear_force(fr, np.concatenate([q, bnd0]))
        return r

    def _acceleration(self, fr: InputFrame, mats: Matrices, bnd0: Array, q: Array, v: Array) -> Array:
        return np.asarray(np.linalg.solve(mats.M, self._force(fr, mats, bnd0, q, v)), dtype=float)

    def _acceleration_numba(self, fr: InputFrame, q: Array, v: Array) -> Array:
        from liftsim_ros.physics import kernel_steps as ks
        from liftsim_ros.physics.kernel import frame_block

        cm = self._compiled
        assert cm is not None
        fb, xi, car = frame_block(fr)
        self.stats.assemblies += 1
        self.stats.force_evaluations += 1
        out: Array = ks.acceleration(cm.data, cm.fx, fb, xi, car, cm.cv, cm.cv_len, cm.cv_state, q, v)
        return out

    # -- one step ------------------------------------------------------------
    def _step_impl(self, h_s: float) -> StepOutcome:
        return self._step_numba(h_s) if self._compiled is not None else self._step_numpy(h_s)

    def _retry_size(self, h_s: float, outcome: StepOutcome) -> float:
        self._start = None
        self._start_mats = None
        if outcome.status is StepStatus.NOT_CONVERGED:
            return 0.5 * h_s
        return h_s * max(0.2, 0.9 * outcome.error_ratio ** (-1.0 / 3.0))

    def _first_size(self, left_s: float, h_s: float) -> float:
        sub = min(self._h, left_s)
        if left_s - sub < 0.1 * sub:  # never leave a sliver: its quadratic fit of g is all round-off
            sub = left_s
        return sub

    def _after_accept(self, h_s: float, outcome: StepOutcome) -> None:
        err = outcome.error_ratio
        grow = 2.0 if err == 0.0 else min(2.0, 0.9 * err ** (-1.0 / 3.0))
        self._h = min(self.dt_s, h_s * grow) if h_s >= self._h * 0.999 else min(self.dt_s, self._h, h_s * grow)

    def _accept(self, h: float, q1: Array, v1: Array, a1: Array) -> None:
        t0 = self._t
        self._prev = (t0, h, self._q, self._v, self._a)
        self._t, self._q, self._v, self._a = t0 + h, q1, v1, a1

    def _step_numba(self, h: float) -> StepOutcome:
        from liftsim_ros.physics import kernel_steps as ks
        from liftsim_ros.physics.kernel import ROW_TB, ROW_TT, frame_block
        from liftsim_ros.physics.kernel_frames import frame_blocks, sample_inputs

        cm = self._compiled
        assert cm is not None
        if not self._step_compiled:  # the step loop's compilation of the step, not a second one
            from liftsim_ros.physics.kernel_loop import compile_step

            compile_step(cm.data)
            self._step_compiled = True
        t0, tm, t1 = self._t, self._t + 0.5 * h, self._t + h
        fd = self._frame_data
        if fd is not None:  # compiled frames (kernel_frames): the three instants in one call
            w = time.perf_counter()
            c3, s3 = sample_inputs(self.inputs, (t0, tm, t1))  # type: ignore[arg-type]
            fbs, xis, cars = frame_blocks(fd, c3, s3)
            self.stats.frames_s += time.perf_counter() - w
            quasi1 = np.minimum(fbs[2, ROW_TT], fbs[2, ROW_TB])
        else:
            fr0 = self._start_frame if self._start_frame is not None else self._frame(t0)
            frm, fr1 = self._frame(tm), self._frame(t1)
            blocks = [frame_block(f) for f in (fr0, frm, fr1)]
            fbs = np.stack([b[0] for b in blocks])
            xis = np.stack([b[1] for b in blocks])
            cars = np.array([b[2] for b in blocks])
            quasi1 = np.minimum(fr1.tension_top_n, fr1.tension_bot_n)
        n = self.model.n_dof
        warm = self.warm_modes and self._modes is not None
        u0 = self._modes if warm and self._modes is not None else np.eye(n)
        bm = self.balance
        have_start = self._start_mats is not None
        start = self._start_mats if self._start_mats is not None else self._no_start
        w = time.perf_counter()
        code, err, q1, v1, a1, iters, lam0, totals, u, how, bal, end = ks.modal_step(
            cm.data, cm.fx, fbs, xis, cars, cm.cv, cm.cv_len, cm.cv_state, self._q, self._v, self._a, h, self.tol,
            self.max_iter, self.atol_m, self.rtol, u0, warm, self.jacobi_tol, self.jacobi_sweeps,
            self._blocks is not None, ENERGY_MODE_CODES[bm.mode], bm.rtol_per_s, bm.atol_j, start, have_start,
        )  # fmt: skip
        self.stats.kernel_s += time.perf_counter() - w
        self.stats.assemblies += 2 if have_start else 3
        if bal[0] >= 0.0:  # the balance was computed (1) or skipped for a slack rope (0): book it as check() would
            bm.record(StepBalance(float(bal[1]), float(bal[2]), float(bal[3])) if bal[0] > 0.0 else None, h)
        self._modes = u
        self.stats.iterations += iters
        self.stats.force_evaluations += 1 + 2 * iters + (1 if code == ks.CODE_ACCEPTED else 0)
        if how >= 0:
            self.stats.eigen_updates += 1
        else:
            self.stats.eigen_full += 1
        if code == ks.CODE_NOT_POSITIVE:
            raise SolverFailedError(
                f"tangent stiffness not positive at t = {tm:.6f} s (lowest ω² = {lam0:.3g} 1/s²): "
                "a rope went slack or the step is too large"
            )
        if code == ks.CODE_NON_FINITE:
            raise NonFiniteStateError(f"state became non-finite in the step from t = {t0:.6f} s (h = {h:g} s)")
        if code == ks.CODE_NOT_CONVERGED:
            return NOT_CONVERGED
        if code == ks.CODE_TOO_INACCURATE:
            return StepOutcome(StepStatus.TOO_INACCURATE, float(err))
        self._record_tension(t1, quasi1, totals)
        self._accept(h, q1, v1, a1)
        self.balance.accept()
        self._start_frame = fr1 if fd is None else None
        self._start_mats = end
        return StepOutcome(StepStatus.ACCEPTED, float(err))

    def _step_numpy(self, h: float) -> StepOutcome:
        model = self.model
        t0, tm, t1 = self._t, self._t + 0.5 * h, self._t + h
        start = self._start if self._start is not None else self._assemble(t0)
        fr0, m0, b0 = start
        frm, mm, bm = self._assemble(tm)
        fr1, m1, b1 = self._assemble(t1)
        q0, v0, a0 = self._q, self._v, self._a
        # predictor: Taylor from the start
        qm = q0 + 0.5 * h * v0 + 0.125 * h * h * a0
        q1 = q0 + h * v0 + 0.5 * h * h * a0
        vm, v1 = v0 + 0.5 * h * a0, v0 + h * a0
        am, a1 = a0.copy(), a0.copy()
        # frozen tangent operator at the midpoint
        Mbar = mm.M
        Kbar = mm.K.copy()
        if model.params.nonlinear:
            Kbar -= model.nonlinear_jacobian(frm, np.concatenate([qm, bm]))
        Kbar = 0.5 * (Kbar + Kbar.T)
        try:
            if self._blocks is not None:
                lam, phi = _block_eigh(Kbar, Mbar, *self._blocks)
            else:
                lam, phi = _generalized_eigh(Kbar, Mbar)
        except np.linalg.LinAlgError as exc:
            raise SolverFailedError(f"modal decomposition failed at t = {tm:.6f} s: {exc}") from None
        self.stats.eigen_full += 1
        if np.min(lam) <= 0.0:
            raise SolverFailedError(
                f"tangent stiffness not positive at t = {tm:.6f} s (lowest ω² = {np.min(lam):.3g} 1/s²): "
                "a rope went slack or the step is too large"
            )
        om2 = lam
        d = np.maximum(0.5 * (phi * (mm.C @ phi)).sum(axis=0), 0.0)
        phit_m = phi.T @ Mbar  # η = Φᵀ M̄ q  (Φᵀ M̄ Φ = I)
        # exact homogeneous propagators at τ = h/2 and h, shape (2, n)
        tau = np.array([0.5 * h, h])[:, None]
        ec, es = _propagators(om2, d, tau)
        eta0, deta0 = phit_m @ q0, phit_m @ v0
        dM = (Mbar - mm.M, Mbar - m1.M)
        twod = 2.0 * d

        def g_at(fr: InputFrame, mats: Matrices, bnd0: Array, q: Array, v: Array, a: Array, dm: Array) -> Array:
            r = self._force(fr, mats, bnd0, q, v) + dm @ a
            return phi.T @ r + twod * (phit_m @ v) + om2 * (phit_m @ q)

        g0 = g_at(fr0, m0, b0, q0, v0, a0, Mbar - m0.M)
        eta1 = eta0
        last_change = np.inf
        for it in range(self.max_iter):
            self.stats.iterations += 1
            gm = g_at(frm, mm, bm, qm, vm, am, dM[0])
            g1 = g_at(fr1, m1, b1, q1, v1, a1, dM[1])
            c1 = (-3.0 * g0 + 4.0 * gm - g1) / h
            c2 = 4.0 * (g0 - 2.0 * gm + g1) / (h * h)
            p2 = 0.5 * c2 / om2
            p1 = (c1 - 4.0 * d * p2) / om2
            p0 = (g0 - twod * p1 - 2.0 * p2) / om2
            y0, dy0 = eta0 - p0, deta0 - p1
            y = ec * y0 + es * (dy0 + d * y0)
            dy = ec * dy0 - es * (om2 * y0 + d * dy0)
            eta = y + p0 + p1 * tau + p2 * tau * tau
            deta = dy + p1 + 2.0 * p2 * tau
            ddeta = g0 + c1 * tau + 0.5 * c2 * tau * tau - twod * deta - om2 * eta
            qq, vv, aa = eta @ phi.T, deta @ phi.T, ddeta @ phi.T
            qm, vm, am = qq[0], vv[0], aa[0]
            q1, v1, a1 = qq[1], vv[1], aa[1]
            change = np.max(np.abs(eta[1] - eta1)) if it else np.inf
            eta1 = eta[1]
            if change <= self.tol * (1.0 + np.max(np.abs(eta1))):
                break
            if it >= 2 and not change < 2.0 * last_change:
                return NOT_CONVERGED  # the fixed point diverges at this step size (or went non-finite)
            last_change = change
        else:
            return NOT_CONVERGED
        if not (np.all(np.isfinite(q1)) and np.all(np.isfinite(v1))):
            raise NonFiniteStateError(f"state became non-finite in the step from t = {t0:.6f} s (h = {h:g} s)")
        # local error estimate: the same step with g linear in time (second order)
        c1l = (g1 - g0) / h
        p1l = c1l / om2
        p0l = (g0 - twod * p1l) / om2
        y0l, dy0l = eta0 - p0l, deta0 - p1l
        eta1l = ec[1] * y0l + es[1] * (dy0l + d * y0l) + p0l + p1l * h
        err_q = phi @ (eta1 - eta1l)
        err = float(np.max(np.abs(err_q) / (self.atol_m + self.rtol * np.abs(q1))))
        # growth sentinel: the step's energy balance (physics/energy_balance.py); energy the inputs do not
        # account for counts as error, so an unresolved step that pumps energy is refused
        nodes = [start, (frm, mm, bm), (fr1, m1, b1)]
        err = max(err, self.balance.check(model, nodes, [(q0, v0), (qm, vm), (q1, v1)], h))
        if err > 1.0:
            return StepOutcome(StepStatus.TOO_INACCURATE, err)  # converged, but too inaccurate
        # the end acceleration from the equations themselves (consistent start for the next step)
        a1 = np.asarray(np.linalg.solve(m1.M, self._force(fr1, m1, b1, q1, v1)), dtype=float)
        self._check_tension(fr1, q1, b1)
        self._accept(h, q1, v1, a1)
        self.balance.accept()
        self._start = (fr1, m1, b1)
        return StepOutcome(StepStatus.ACCEPTED, err)

    def _check_tension(self, fr: InputFrame, q: Array, bnd0: Array) -> None:
        t_min, slack = check_tension(self.model, fr, q, bnd0)
        self.min_tension_n = min(self.min_tension_n, t_min)
        self.slack.update(fr.t_s, slack)

    def _interpolate(self, t: float) -> None:
        """Output state at t inside the last step: quintic Hermite through (q, v, a) at both ends."""
        if self._prev is None or t >= self._t:
            self.t_s, self.q, self.v, self.last_acc = self._t, self._q, self._v, self._a
            return
        t0, h, q0, v0, a0 = self._prev
        q1, v1, a1 = self._q, self._v, self._a
        x = (t - t0) / h
        x2, x3 = x * x, x * x * x
        x4, x5 = x3 * x, x3 * x * x
        h00 = 1 - 10 * x3 + 15 * x4 - 6 * x5
        h10 = x - 6 * x3 + 8 * x4 - 3 * x5
        h20 = 0.5 * (x2 - 3 * x3 + 3 * x4 - x5)
        h01 = 10 * x3 - 15 * x4 + 6 * x5
        h11 = -4 * x3 + 7 * x4 - 3 * x5
        h21 = 0.5 * (x3 - 2 * x4 + x5)
        d00 = (-30 * x2 + 60 * x3 - 30 * x4) / h
        d10 = 1 - 18 * x2 + 32 * x3 - 15 * x4
        d20 = 0.5 * h * (2 * x - 9 * x2 + 12 * x3 - 5 * x4)
        d01 = -d00
        d11 = -12 * x2 + 28 * x3 - 15 * x4
        d21 = 0.5 * h * (3 * x2 - 8 * x3 + 5 * x4)
        e00 = (-60 * x + 180 * x2 - 120 * x3) / (h * h)
        e10 = (-36 * x + 96 * x2 - 60 * x3) / h
        e20 = 1 - 9 * x + 18 * x2 - 10 * x3
        e01 = -e00
        e11 = (-24 * x + 84 * x2 - 60 * x3) / h
        e21 = 3 * x - 12 * x2 + 10 * x3
        hh = h * h
        self.q = h00 * q0 + h10 * h * v0 + h20 * hh * a0 + h01 * q1 + h11 * h * v1 + h21 * hh * a1
        self.v = d00 * q0 + d10 * v0 + d20 * a0 + d01 * q1 + d11 * v1 + d21 * a1
        self.last_acc = e00 * q0 + e10 * v0 + e20 * a0 + e01 * q1 + e11 * v1 + e21 * a1
        self.t_s = t

    def resync(self) -> None:
        """Drop the part of the integration that ran ahead of the output time (inputs changed)."""
        if self._t > self.t_s:
            self._t, self._q, self._v, self._a = self.t_s, self.q.copy(), self.v.copy(), self.last_acc.copy()
            self._prev = None
            self._start = None
            self._start_frame = None
            self._start_mats = None

    def advance_to(self, t_s: float) -> None:
        """Make the output state (``q``, ``v``, ``last_acc``, ``t_s``) that at ``t_s``.

        Full steps are taken past ``t_s`` when needed and the output is
        interpolated inside the last one (dense output), so output rates
        above 1/dt cost no extra steps.
        """
        if t_s < self.t_s - 1e-12:
            raise ValueError(f"t_s = {t_s!r}: must not be before the stepper's time {self.t_s!r}")
        if self._t < t_s - 1e-12 and self.status == "ok" and self._loop_data() is not None:
            self._advance_compiled(np.array([float(t_s)]))
        while self._t < t_s - 1e-12:
            self.step()
        self._interpolate(t_s)

    def advance_through(self, times_s: Array, out_times: Array | None = None) -> Array:
        """:meth:`advance_to` each of the ascending ``times_s`` in turn; their outputs (n, 3, n_dof) = (q, v,
        last_acc), and in ``out_times`` (n,) if given the output times ``t_s`` took (the requested time, or
        the step end within 1e-12 s of it). On the compiled loop one call makes them all (the same values
        as the calls one by one)."""
        times = np.ascontiguousarray(times_s, dtype=np.float64)
        if times.ndim != 1 or np.any(np.diff(times) < 0.0):
            raise ValueError("times_s: must be a 1-D ascending array")
        if times.size and times[0] < self.t_s - 1e-12:
            raise ValueError(f"times_s[0] = {times[0]!r}: must not be before the stepper's time {self.t_s!r}")
        out = np.empty((times.size, 3, self.model.n_dof))
        done = 0
        if times.size and self.status == "ok" and self._loop_data() is not None:
            res, res_t = self._advance_compiled(times)
            done = res.shape[0]
            out[:done] = res
            if out_times is not None:
                out_times[:done] = res_t
            if done:
                self.t_s = float(res_t[done - 1])
                last = res[done - 1]
                self.q, self.v, self.last_acc = last[0].copy(), last[1].copy(), last[2].copy()
        for k in range(done, times.size):
            self.advance_to(float(times[k]))
            out[k] = self.q, self.v, self.last_acc
            if out_times is not None:
                out_times[k] = self.t_s
        return out

    # -- the compiled step loop (physics/kernel_loop.py) ------------------------------------------
    def _loop_data(self) -> tuple[DriveData, SwayData] | None:
        """(drive, sway) data of the compiled loop for the current inputs, or None: the per-step path.

        The loop covers the compiled kernel with compiled frames, the drive profiles and sway of
        :mod:`.kernel_loop` and the balance monitor judging each step alone (``window_s`` 0, both signs).
        """
        if not self.use_compiled_loop or self._compiled is None or self._frame_data is None:
            return None
        bm = self.balance
        if getattr(bm, "window_s", 0.0) > 0.0 or getattr(bm, "growth_only", False):
            return None
        motion, sway = getattr(self.inputs, "motion", None), getattr(self.inputs, "sway", None)
        key = (id(motion), id(sway))
        if self._loop_key != key:
            from liftsim_ros.physics.kernel_loop import drive_data, sway_data

            dd, sw = drive_data(motion), sway_data(sway)
            self._loop_cache = None if dd is None or sw is None else (dd, sw)
            self._loop_key = key
            self._loop_refs = (motion, sway)  # keep them alive so their ids stay theirs
        return self._loop_cache

    def loop_args(self, times: Array, table: object = None) -> tuple[object, ...]:
        """The compiled step loop's arguments (``kernel_loop.modal_advance`` after ``step``) from the current
        state to ``times``; the loop must cover the inputs (:meth:`_loop_data`). ``table``: in place of the
        physics table (``kernel_table``), e.g. its numba type, to compile the loop without building it."""
        cm = self._compiled
        loop = self._loop_data()
        assert cm is not None and loop is not None and self._frame_data is not None
        dd, sw = loop
        bm = self.balance
        have_start = self._start_mats is not None
        start = self._start_mats if self._start_mats is not None else self._no_start
        modes = self._modes if self._modes is not None else self._eye
        if self._prev is not None:
            p_t0, p_h, p_q, p_v, p_a = self._prev
            prev_in = np.stack([p_q, p_v, p_a])
        else:
            p_t0, p_h, prev_in = 0.0, 0.0, self._no_prev
        return (
            cm.data, cm.fx if table is None else table, self._frame_data, dd, sw, cm.cv, cm.cv_len, cm.cv_state,
            self._t, self._q, self._v, self._a, self._h, times, self._prev is not None, prev_in, p_t0, p_h, self.dt_s,
            self.min_dt_s, self.time_eps_s, self.tol, self.max_iter, self.atol_m, self.rtol, modes, self.warm_modes,
            self._modes is not None, self.jacobi_tol, self.jacobi_sweeps, self._blocks is not None,
            ENERGY_MODE_CODES[bm.mode], bm.rtol_per_s, bm.atol_j, start, have_start,
        )  # fmt: skip

    def _advance_compiled(self, times: Array) -> tuple[Array, Array]:
        """Step to (past) each of ``times`` in one compiled call; book what the per-step path books, in its
        order. Returns the outputs (k, 3, n) and their times (k,); an error raises as on the per-step path."""
        from liftsim_ros.physics import kernel_loop as kl

        bm = self.balance
        args = self.loop_args(times)
        w = time.perf_counter()
        code, fl, q, v, a, prev, counters, att, acc, u, quasi, totals, end, have_end, out, out_t = kl.advance(*args)
        self.stats.kernel_s += time.perf_counter() - w
        st = self.stats
        for name, k in zip(kl.COUNTERS, counters, strict=True):
            setattr(st, name, getattr(st, name) + int(k))
        self._modes = u
        # replay the bookkeeping: the balance per attempt, the slack log at its changes
        for row in att:
            if row[0] >= 0.0:
                bm.record(StepBalance(float(row[1]), float(row[2]), float(row[3])) if row[0] > 0.0 else None,
                          float(row[4]))  # fmt: skip
            if row[5] > 0.0:
                bm.accept()
        names = self.model.params.section_names
        if acc.shape[0]:
            self.min_tension_n = min(self.min_tension_n, float(fl[4]))
            last = sum(1 << names.index(nm) for nm in self.slack.slack_now)
            for t1, mask in acc:
                m = int(mask)
                if m != last:
                    self.slack.update(float(t1), [names[i] for i in range(len(names)) if m >> i & 1])
                    last = m
            self._prev = (float(fl[2]), float(fl[3]), prev[0], prev[1], prev[2])
            self._t, self._q, self._v, self._a = float(fl[0]), q, v, a
        self._h = float(fl[1])
        self._start = None
        self._start_frame = None
        self._start_mats = end if have_end else None
        made = int(fl[8])
        if code == kl.END_REACHED:
            return out[:made], out_t[:made]
        self.status = "failed"
        try:
            if code == kl.END_NOT_POSITIVE:
                raise SolverFailedError(
                    f"tangent stiffness not positive at t = {fl[6]:.6f} s (lowest ω² = {fl[5]:.3g} 1/s²): "
                    "a rope went slack or the step is too large"
                )
            if code == kl.END_NON_FINITE:
                raise NonFiniteStateError(
                    f"state became non-finite in the step from t = {fl[5]:.6f} s (h = {fl[6]:g} s)"
                )
            if code == kl.END_STALL:
                raise SolverFailedError(self._stall_message(float(fl[5])))
            self.status = "ok"
            self._record_tension(float(fl[5]), quasi, totals)  # raises the slack error
            raise SolverFailedError(f"compiled step loop ended with code {code}")  # not reached
        except SimulationError as exc:
            self.status = "failed"
            self.message = str(exc)
            raise
