"""The steppers' compiled steps (numba): one modal exponential-collocation step, one implicit-midpoint step.

Each mirrors its numpy reference line for line (``ModalStepper._step_numpy``,
``MidpointStepper._step_numpy``) on the compiled assembly of :mod:`.kernel`,
and returns an outcome code (``CODE_*``) with the new state; the Python
stepper turns the code into its typed :class:`~liftsim_ros.physics.stepper.StepOutcome`
or error. Eigen-decompositions may be warm-started from the previous step's
modes (:func:`jacobi_update`), with the full decomposition as the fallback.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.physics.kernel import (
    ROW_TB,
    ROW_TT,
    KernelRef,
    _cholesky_inverse,
    axial_stiffness,
    jacobi_rotate,
    lu_factor,
    lu_solve,
    strain_parts,
)
from liftsim_ros.physics.kernel_jit import jit as _jit
from liftsim_ros.physics.kernel_jit import jit_entry as _jit_entry
from liftsim_ros.physics.kernel_jit import jit_sum as _jit_sum
from liftsim_ros.physics.kernel_linalg import (
    add_into,
    all_finite,
    lin2,
    matmul,
    matmul_nt,
    matmul_tn,
    matvec,
    max_abs,
    max_abs_diff,
    symmetric_part,
    transpose,
    vlin2,
    vlin3,
    vmin,
)

if TYPE_CHECKING:
    from liftsim_ros.physics.kernel_table import PhysicsTable

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: the three nodes' arrays of a step (start, midpoint, end)
Nodes = tuple[Array, Array, Array]

CODE_ACCEPTED, CODE_TOO_INACCURATE, CODE_NOT_CONVERGED, CODE_NON_FINITE, CODE_NOT_POSITIVE = range(5)


# ---- eigen-decomposition, warm-started -----------------------------------------------------
@_jit
def jacobi_update(A: Array, U0: Array, tol: float, max_sweeps: int | np.int64) -> tuple[Array, Array, int]:
    """Eigen-decomposition of symmetric A warm-started from an orthonormal U0 of a nearby matrix.

    B = U0ᵀ A U0 is nearly diagonal; cyclic Jacobi rotations diagonalise it
    (quadratic convergence once the off-diagonal part is small). Returns
    (eigenvalues ascending, eigenvectors, sweeps) or sweeps = −1 if
    ``max_sweeps`` were not enough for off(B) ≤ tol · ‖B‖ (caller falls back).
    """
    n = A.shape[0]
    B = matmul_tn(U0, matmul(A, U0))
    V = U0.copy()
    scale = 0.0
    for i in range(n):
        scale += B[i, i] * B[i, i]
    scale = np.sqrt(scale)
    sweeps = -1
    # rotations on entries below this cannot matter: together they are under the tolerance
    skip = tol * scale / n
    # Jacobi converges quadratically (off → off² per sweep, relative to the spectrum's scale): a start
    # farther off than tol^(1/2^max_sweeps) will not make it, so do not try (the caller decomposes in full)
    off0 = 0.0
    for i in range(n):
        for j in range(i + 1, n):
            off0 += B[i, j] * B[i, j]
    if np.sqrt(2.0 * off0) > scale * tol ** (1.0 / 2.0**max_sweeps):
        return np.zeros(n), V, -1
    for sweep in range(max_sweeps + 1):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += B[i, j] * B[i, j]
        if np.sqrt(2.0 * off) <= tol * scale:
            sweeps = sweep
            break
        if sweep == max_sweeps:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if abs(B[p, q]) <= skip:
                    continue
                jacobi_rotate(B, V, p, q)
    lam = np.empty(n)
    for i in range(n):
        lam[i] = B[i, i]
    # ascending order by insertion (n is small; numba's argsort costs seconds of compilation)
    order = np.arange(n)
    for i in range(1, n):
        k = order[i]
        j = i - 1
        while j >= 0 and lam[order[j]] > lam[k]:
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    lam_sorted = np.empty(n)
    V_sorted = np.empty((n, n))
    for c in range(n):
        lam_sorted[c] = lam[order[c]]
        for r in range(n):
            V_sorted[r, c] = V[r, order[c]]
    return lam_sorted, V_sorted, sweeps


@_jit_entry
def generalized_eigh(
    K: Array, M: Array, U0: Array, warm: bool | np.bool_, jac_tol: float, jac_sweeps: int | np.int64
) -> tuple[Array, Array, Array, int]:
    """K Φ = M Φ Λ, Φᵀ M Φ = I; also the orthonormal vectors of the reduced problem (next warm start) and
    how it was solved (sweeps ≥ 0: Jacobi update, −1: full decomposition)."""
    n = K.shape[0]
    diagonal = True
    for i in range(n):
        for j in range(n):
            if i != j and M[i, j] != 0.0:
                diagonal = False
                break
        if not diagonal:
            break
    s = np.ones(n)
    Li = np.eye(n)
    if diagonal:
        for i in range(n):
            s[i] = 1.0 / np.sqrt(M[i, i])
        A = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                A[i, j] = K[i, j] * s[i] * s[j]
    else:
        Li = _cholesky_inverse(M)
        A = matmul_nt(matmul(Li, K), Li)
    A = symmetric_part(A)
    how = -1
    if warm:
        lam, u, how = jacobi_update(A, U0, jac_tol, jac_sweeps)
    if how < 0:
        lam, u = np.linalg.eigh(A)
        u = np.ascontiguousarray(u)
    if diagonal:
        phi = np.empty((n, n))
        for i in range(n):
            for j in range(n):
                phi[i, j] = u[i, j] * s[i]
    else:
        phi = matmul_tn(Li, u)
    return lam, phi, u, how


@_jit_entry
def block_eigh(K: Array, M: Array, starts: IntArray, dofs: IntArray) -> tuple[Array, Array]:
    """``modal_stepper._block_eigh``: each DOF block's generalised eigenproblem (:func:`generalized_eigh`),
    the modes in block order."""
    n = K.shape[0]
    lam = np.empty(n)
    phi = np.zeros((n, n))
    for b in range(starts.size - 1):
        lo, hi = starts[b], starts[b + 1]
        m = hi - lo
        Kb = np.empty((m, m))
        Mb = np.empty((m, m))
        for i in range(m):
            for j in range(m):
                Kb[i, j] = K[dofs[lo + i], dofs[lo + j]]
                Mb[i, j] = M[dofs[lo + i], dofs[lo + j]]
        # np.bool_ and np.int64, not the literals False and 0: numba would compile generalized_eigh a
        # second time for literal arguments (~5 s of a cold compile)
        lb, pb, _, _ = generalized_eigh(Kb, Mb, Kb, np.bool_(False), 0.0, np.int64(0))
        for i in range(m):
            lam[lo + i] = lb[i]
            for j in range(m):
                phi[dofs[lo + i], lo + j] = pb[i, j]
    return lam, phi


@_jit
def propagators(om2: Array, dmp: Array, tau: Array) -> tuple[Array, Array]:
    """e^{−dτ} cos(ω_d τ) and e^{−dτ} sin(ω_d τ)/ω_d for every mode and τ (under-, over-, critically damped)."""
    nt, n = tau.size, om2.size
    ec = np.empty((nt, n))
    es = np.empty((nt, n))
    for k in range(n):
        disc = om2[k] - dmp[k] * dmp[k]
        scale = 1e-8 * om2[k]
        for m in range(nt):
            t = tau[m]
            if disc > scale:
                w = np.sqrt(disc)
                ex = np.exp(-dmp[k] * t)
                ec[m, k] = ex * np.cos(w * t)
                es[m, k] = ex * np.sin(w * t) / w
            elif disc < -scale:
                w = np.sqrt(-disc)
                slow, fast = np.exp((w - dmp[k]) * t), np.exp(-(w + dmp[k]) * t)
                ec[m, k] = 0.5 * (slow + fast)
                es[m, k] = 0.5 * (slow - fast) / w
            else:
                ex = np.exp(-dmp[k] * t)
                ec[m, k] = ex
                es[m, k] = t * ex
    return ec, es


# ---- the energy balance (liftsim_ros.physics.energy_balance, compiled) ---------------------------
@_jit
def stretching_energy(d: KernelRef, fb: Array, q: Array, bnd0: Array) -> float:
    """U beyond the linear vertical springs, J (``energy_balance.stretching_energy_j``)."""
    if not d.nonlinear:
        return 0.0
    e, slope, _ = strain_parts(d, fb, q, bnd0)
    k = axial_stiffness(d, fb)
    per = np.empty(d.n_sec)
    for i in range(d.n_sec):
        eu = e[i] - slope[i]
        per[i] = 0.5 * ((d.nEA[i] * e[i]) ** 2 - (d.nEA[i] * eu) ** 2) / k[i]
    total = 0.0
    if d.grouped:
        for g in range(d.lead.size):
            total += per[d.lead[g]]
    else:
        for i in range(d.n_sec):
            total += per[i]
    return total


@_jit_sum
def quad_form(A: Array, x: Array, y: Array) -> float:
    """xᵀ A y (A C-contiguous)."""
    total = 0.0
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * y[j]
        total += x[i] * s
    return total


@_jit_sum
def dot(x: Array, y: Array) -> float:
    s = 0.0
    for i in range(x.size):
        s += x[i] * y[i]
    return s


@_jit
def _any_slack(d: KernelRef, fb: Array, q: Array, b: Array) -> bool:
    e, _, _ = strain_parts(d, fb, q, b)
    for i in range(d.n_sec):
        if e[i] < -min(fb[ROW_TT, i], fb[ROW_TB, i]) / d.ea_one[i]:
            return True
    return False


@_jit_entry
def step_balance(
    d: KernelRef, fbs: Array, Ms: Nodes, Cs: Nodes, Ks: Nodes, Fs: Nodes, bs: Nodes, qs: Nodes, vs: Nodes, h: float
) -> tuple[bool, float, float, float]:
    """(slack, residual ΔE − ∫P dt, max |E|, ∫|P| dt) over a step's three nodes (``energy_balance.step_balance``).

    ``Ms`` … ``vs``: each a tuple of the three nodes' arrays (start, midpoint, end); ``fbs`` their frame blocks.
    """
    if d.nonlinear and d.slack_clip:
        for i in range(3):
            if _any_slack(d, fbs[i], qs[i], bs[i]):
                return True, 0.0, 0.0, 0.0
    # e[i, j]: the energy of state i with node j's matrices (the explicit time derivative at fixed state)
    e = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            e[i, j] = (
                0.5 * quad_form(Ms[j], vs[i], vs[i])
                + 0.5 * quad_form(Ks[j], qs[i], qs[i])
                + stretching_energy(d, fbs[j], qs[i], bs[j])
            )
    d_dt = np.array([[-3.0, 4.0, -1.0], [-1.0, 0.0, 1.0], [1.0, -4.0, 3.0]]) / h
    p = np.empty(3)
    for i in range(3):
        v, q, K = vs[i], qs[i], Ks[i]
        # v · (F − C v − K_a q), K_a = (K − Kᵀ)/2 the circulatory part
        power = dot(v, Fs[i]) - quad_form(Cs[i], v, v) - 0.5 * (quad_form(K, v, q) - quad_form(K, q, v))
        p[i] = power + d_dt[i, 0] * e[i, 0] + d_dt[i, 1] * e[i, 1] + d_dt[i, 2] * e[i, 2]
    work = h / 6.0 * (p[0] + 4.0 * p[1] + p[2])
    return (
        False,
        e[2, 2] - e[0, 0] - work,
        max(abs(e[0, 0]), abs(e[2, 2])),
        h / 6.0 * (abs(p[0]) + 4.0 * abs(p[1]) + abs(p[2])),
    )


@_jit_sum
def modal_load(phit: Array, phit_m: Array, r: Array, v: Array, q: Array, twod: Array, om2: Array) -> Array:
    """The modal load g = Φᵀ r + 2D Φᵀ M̄ v + Ω² Φᵀ M̄ q (the residual plus the modal part the propagator
    takes out), one pass over Φᵀ and Φᵀ M̄."""
    n = phit.shape[0]
    g = np.empty(n)
    for k in range(n):
        sr, sv, sq = 0.0, 0.0, 0.0
        for j in range(phit.shape[1]):
            sr += phit[k, j] * r[j]
            sv += phit_m[k, j] * v[j]
            sq += phit_m[k, j] * q[j]
        g[k] = sr + twod[k] * sv + om2[k] * sq
    return g


@_jit_sum
def modal_damping(C: Array, phi: Array) -> Array:
    """max(φ_kᵀ C φ_k / 2, 0) of every mode k, over C's non-zeros only (C is ~10 % filled)."""
    n = phi.shape[1]
    s = np.zeros(n)
    for r in range(C.shape[0]):
        for c in range(C.shape[1]):
            crc = C[r, c]
            if crc != 0.0:
                for k in range(n):
                    s[k] += phi[r, k] * crc * phi[c, k]
    for k in range(n):
        s[k] = max(0.5 * s[k], 0.0)
    return s


# ---- the modal step --------------------------------------------------------------------------
@_jit_entry
def modal_step(
    d: KernelRef,
    fx: PhysicsTable,
    fbs: Array,
    xis: Array,
    cars: Array,
    cv: Array,
    cv_len: Array,
    cv_state: NDArray[np.int64],
    q0: Array,
    v0: Array,
    a0: Array,
    h: float,
    tol: float,
    max_iter: int,
    atol: float,
    rtol: float,
    U0: Array,
    warm: bool,
    jac_tol: float,
    jac_sweeps: int,
    block_modes: bool,
    energy_mode: int,
    energy_rtol_per_s: float,
    energy_atol_j: float,
    start: tuple[Array, Array, Array, Array, Array],
    have_start: bool,
) -> tuple[
    int, float, Array, Array, Array, int, float, Array, Array, int, Array, tuple[Array, Array, Array, Array, Array]
]:
    """One step of ``ModalStepper`` from (q0, v0, a0) over h, frames at t0, t0 + h/2, t0 + h; the rope physics
    through the table ``fx`` (:mod:`.kernel_table`).

    ``energy_mode`` 0 off, 1 reject (the balance ratio counts as error), 2 flag: the energy-balance
    sentinel of ``energy_balance.BalanceMonitor``.

    Returns (code, error ratio, q1, v1, a1, iterations, lowest ω², tension totals at t1,
    reduced eigenvectors, eigen method (Jacobi sweeps or −1), balance [computed (1) / slack (0) / off (−1),
    residual J, energy J, work J], the assembly (M, C, K, F, boundary) at t1). ``start``: the assembly at
    t0 when ``have_start`` (the previous step's end, as the reference reuses it), else it is assembled.
    """
    n = d.n
    if have_start:
        M0, C0, K0, F0, b0 = start
    else:
        M0, C0, K0, F0, b0 = fx.assemble(d, fbs[0], xis[0], cars[0], cv, cv_len, cv_state)
    Mm, Cm, Km, Fm, bm = fx.assemble(d, fbs[1], xis[1], cars[1], cv, cv_len, cv_state)
    M1, C1, K1, F1, b1 = fx.assemble(d, fbs[2], xis[2], cars[2], cv, cv_len, cv_state)
    qm = vlin3(1.0, q0, 0.5 * h, v0, 0.125 * h * h, a0)
    q1 = vlin3(1.0, q0, h, v0, 0.5 * h * h, a0)
    vm, v1 = vlin2(1.0, v0, 0.5 * h, a0), vlin2(1.0, v0, h, a0)
    a1 = a0.copy()
    if d.nonlinear:
        Kbar = symmetric_part(lin2(1.0, Km, -1.0, fx.nonlinear_jacobian(d, fbs[1], qm, bm)))
    else:
        Kbar = symmetric_part(Km)
    if block_modes:
        lam, phi = fx.block_eigh(Kbar, Mm, d.blk_start, d.blk_dofs)
        u, how = U0, -1
    else:
        lam, phi, u, how = fx.generalized_eigh(Kbar, Mm, U0, warm, jac_tol, jac_sweeps)
    lam_min = vmin(lam)
    empty = np.array([-1.0, 0.0, 0.0, 0.0])
    tens = np.zeros(d.n_sec)
    if lam_min <= 0.0:
        return CODE_NOT_POSITIVE, 0.0, q0, v0, a0, 0, lam_min, tens, u, how, empty, (M1, C1, K1, F1, b1)
    om2 = lam
    dmp = modal_damping(Cm, phi)
    phit = transpose(phi)
    # η = Φᵀ M̄ q; M̄ diagonal (the travelling car): Φᵀ M̄ by columns, the product's only non-zero terms
    m_diagonal = True
    for i in range(n):
        for j in range(n):
            if i != j and Mm[i, j] != 0.0:
                m_diagonal = False
    if m_diagonal:
        phit_m = np.empty((n, n))
        for k in range(n):
            for c in range(n):
                phit_m[k, c] = phit[k, c] * Mm[c, c]
    else:
        phit_m = matmul_tn(phi, Mm)
    tau = np.array([0.5 * h, h])
    ec, es = propagators(om2, dmp, tau)
    eta0, deta0 = matvec(phit_m, q0), matvec(phit_m, v0)
    twod = np.empty(n)
    for k in range(n):
        twod[k] = 2.0 * dmp[k]
    dM0, dM1 = lin2(1.0, Mm, -1.0, M0), lin2(1.0, Mm, -1.0, M1)  # (and M̄ − M(tm) = 0)

    r0 = fx.residual_force(d, fbs[0], M0, C0, K0, F0, b0, q0, v0)
    add_into(r0, matvec(dM0, a0))
    g0 = modal_load(phit, phit_m, r0, v0, q0, twod, om2)
    eta1 = eta0.copy()
    last_change = np.inf
    iters = 0
    converged = False
    eta = np.empty((2, n))
    deta = np.empty((2, n))
    ddeta = np.empty((2, n))
    for it in range(max_iter):
        iters += 1
        rm = fx.residual_force(d, fbs[1], Mm, Cm, Km, Fm, bm, qm, vm)
        gm = modal_load(phit, phit_m, rm, vm, qm, twod, om2)
        r1 = fx.residual_force(d, fbs[2], M1, C1, K1, F1, b1, q1, v1)
        add_into(r1, matvec(dM1, a1))
        g1 = modal_load(phit, phit_m, r1, v1, q1, twod, om2)
        # g quadratic through (g0, gm, g1): the particular solution p0 + p1 t + p2 t² and the free motion
        for k in range(n):
            c1 = (-3.0 * g0[k] + 4.0 * gm[k] - g1[k]) / h
            c2 = 4.0 * (g0[k] - 2.0 * gm[k] + g1[k]) / (h * h)
            p2 = 0.5 * c2 / om2[k]
            p1 = (c1 - 4.0 * dmp[k] * p2) / om2[k]
            p0 = (g0[k] - twod[k] * p1 - 2.0 * p2) / om2[k]
            y0, dy0 = eta0[k] - p0, deta0[k] - p1
            for m in range(2):
                t = tau[m]
                y = ec[m, k] * y0 + es[m, k] * (dy0 + dmp[k] * y0)
                dy = ec[m, k] * dy0 - es[m, k] * (om2[k] * y0 + dmp[k] * dy0)
                eta[m, k] = y + p0 + p1 * t + p2 * t * t
                deta[m, k] = dy + p1 + 2.0 * p2 * t
                ddeta[m, k] = g0[k] + c1 * t + 0.5 * c2 * t * t - twod[k] * deta[m, k] - om2[k] * eta[m, k]
        # back to the DOFs (q = Φ η) at the midpoint and the end (the midpoint acceleration is not needed)
        qm, vm = matvec(phi, eta[0]), matvec(phi, deta[0])
        q1, v1, a1 = matvec(phi, eta[1]), matvec(phi, deta[1]), matvec(phi, ddeta[1])
        change = np.inf
        if it:
            change = max_abs_diff(eta[1], eta1)
        eta1 = eta[1].copy()
        if change <= tol * (1.0 + max_abs(eta1)):
            converged = True
            break
        if it >= 2 and not change < 2.0 * last_change:
            return CODE_NOT_CONVERGED, 0.0, q0, v0, a0, iters, lam_min, tens, u, how, empty, (M1, C1, K1, F1, b1)
        last_change = change
    if not converged:
        return CODE_NOT_CONVERGED, 0.0, q0, v0, a0, iters, lam_min, tens, u, how, empty, (M1, C1, K1, F1, b1)
    if not (all_finite(q1) and all_finite(v1)):
        return CODE_NON_FINITE, 0.0, q0, v0, a0, iters, lam_min, tens, u, how, empty, (M1, C1, K1, F1, b1)
    # local error estimate: the same step with g linear in time (second order)
    d_eta = np.empty(n)
    for k in range(n):
        p1l = (g1[k] - g0[k]) / h / om2[k]
        p0l = (g0[k] - twod[k] * p1l) / om2[k]
        y0l, dy0l = eta0[k] - p0l, deta0[k] - p1l
        d_eta[k] = eta1[k] - (ec[1, k] * y0l + es[1, k] * (dy0l + dmp[k] * y0l) + p0l + p1l * h)
    err_q = matvec(phi, d_eta)
    err = 0.0
    for k in range(n):
        e = abs(err_q[k]) / (atol + rtol * abs(q1[k]))
        if e > err:
            err = e
    bal = empty.copy()
    if energy_mode != 0:
        slack, res, en, work = fx.step_balance(
            d, fbs, (M0, Mm, M1), (C0, Cm, C1), (K0, Km, K1), (F0, Fm, F1), (b0, bm, b1), (q0, qm, q1),
            (v0, vm, v1), h,
        )  # fmt: skip
        if slack:
            bal[0] = 0.0
        else:
            bal[0], bal[1], bal[2], bal[3] = 1.0, res, en, work
            if energy_mode == 1:
                allowed = energy_rtol_per_s * h * max(en, work, energy_atol_j)
                err = max(err, abs(res) / allowed)
    if err > 1.0:
        return CODE_TOO_INACCURATE, err, q0, v0, a0, iters, lam_min, tens, u, how, bal, (M1, C1, K1, F1, b1)
    r_end = fx.residual_force(d, fbs[2], M1, C1, K1, F1, b1, q1, v1)
    lu, piv = lu_factor(M1)
    a1 = lu_solve(lu, piv, r_end)
    tens = fx.tension_totals(d, fbs[2], q1, b1)
    return CODE_ACCEPTED, err, q1, v1, a1, iters, lam_min, tens, u, how, bal, (M1, C1, K1, F1, b1)


@_jit
def acceleration(
    d: KernelRef, fx: PhysicsTable, fb: Array, xi: Array, car: float, cv: Array, cv_len: Array,
    cv_state: NDArray[np.int64], q: Array, v: Array,
) -> Array:  # fmt: skip
    """M⁻¹ R(t, q, v) at one frame (the assembly and forces through the table ``fx``)."""
    M, C, K, F, b = fx.assemble(d, fb, xi, car, cv, cv_len, cv_state)
    r = fx.residual_force(d, fb, M, C, K, F, b, q, v)
    lu, piv = lu_factor(M)
    return lu_solve(lu, piv, r)


# ---- the implicit-midpoint step ----------------------------------------------------------------
@_jit
def midpoint_step(
    d: KernelRef,
    fx: PhysicsTable,
    fb: Array,
    xi: Array,
    car: float,
    cv: Array,
    cv_len: Array,
    cv_state: NDArray[np.int64],
    q: Array,
    v: Array,
    last_acc: Array,
    h: float,
    tol: float,
    max_iter: int,
) -> tuple[int, Array, Array, int, Array]:
    """One implicit-midpoint step (modified Newton on v_m, matrix factorised once, J_nl at the predictor).

    Returns (code, q_new, v_new, iterations, tension totals at the midpoint frame).
    """
    M, C, K, F, b = fx.assemble(d, fb, xi, car, cv, cv_len, cv_state)
    n = d.n
    A = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            A[i, j] = (2.0 / h) * M[i, j] + C[i, j] + (0.5 * h) * K[i, j]
    base = vlin3(2.0 / h, matvec(M, v), 1.0, F, -1.0, matvec(K, q))
    iters = 0
    tens = np.zeros(d.n_sec)
    if not d.nonlinear:
        lu, piv = lu_factor(A)
        vm = lu_solve(lu, piv, base)
        iters = 1
    else:
        vm = vlin2(1.0, v, 0.5 * h, last_acc)
        qm = vlin2(1.0, q, 0.5 * h, vm)
        J = fx.nonlinear_jacobian(d, fb, qm, b)
        lu, piv = lu_factor(lin2(1.0, A, -0.5 * h, J))
        ok = False
        for _ in range(max_iter):
            iters += 1
            qm = vlin2(1.0, q, 0.5 * h, vm)
            resid = vlin3(1.0, matvec(A, vm), -1.0, base, -1.0, fx.nonlinear_force(d, fb, qm, b))
            dv = lu_solve(lu, piv, resid)
            vm = vlin2(1.0, vm, -1.0, dv)
            if max_abs(dv) <= tol * (1.0 + max_abs(vm)):
                ok = True
                break
        if not ok:
            return CODE_NOT_CONVERGED, q, v, iters, tens
    q_new = vlin2(1.0, q, h, vm)
    v_new = vlin2(2.0, vm, -1.0, v)
    if not (all_finite(q_new) and all_finite(v_new)):
        return CODE_NON_FINITE, q, v, iters, tens
    tens = fx.tension_totals(d, fb, q_new, b)
    return CODE_ACCEPTED, q_new, v_new, iters, tens


def warm_up(parallel: bool | None = None) -> float:
    """Compile (or load from numba's on-disk cache) every compiled function; the seconds it took
    (:func:`liftsim_ros.physics.warm_up.warm_up`, on two processes when the cache is cold)."""
    from liftsim_ros.physics.warm_up import warm_up as _warm_up

    return _warm_up(parallel)
