"""The compiled kernel (physics/kernel.py, kernel_steps.py) against the numpy reference (physics/model.py).

Right-hand side, assembly, stretching forces and Jacobian equal to relative 1e-12 on random
states for every model variant: 1:1 and 2:1 (every fall a section), vertical model off / thesis /
seed 001, linear and nonlinear, small states and large ones that slacken ropes (the clip branch).
The warm-started Jacobi eigen update against the full decomposition; both steppers' compiled
steps against their numpy reference on a trip.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from liftsim_ros.physics import kernel_steps as ks
from liftsim_ros.physics.builders import build_lift, build_rig
from liftsim_ros.physics.config import load_case, load_lift_case
from liftsim_ros.physics.kernel import CompiledModel
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip
from liftsim_ros.physics.modal_stepper import ModalStepper, _generalized_eigh
from liftsim_ros.physics.model import CV_REFRESH_REL_LENGTH
from liftsim_ros.physics.stepper import MidpointStepper
from liftsim_ros.physics.sway import CubicModeShape, HarmonicSway

ROOT = Path(__file__).resolve().parent.parent
RTOL = 1e-12

VARIANTS = {
    "1to1_vertical_off": ("highrise.yaml", {"vertical": False}),
    "1to1_thesis": ("highrise.yaml", {}),
    "1to1_seed001": ("highrise.yaml", {"vertical_model": "seed001", "vertical_config": "vertical_1to1.yaml"}),
    "2to1_seed001_all_falls": ("midrise_2to1.yaml", {"lateral_falls": "all"}),
    "2to1_seed001_speed_loop": ("midrise_2to1.yaml", {"vertical_drive": "speed_controller"}),
}


def _build(name: str, nonlinear: bool, n_modes: int = 3):
    cfg, opts = VARIANTS[name]
    opts = dict(opts)
    if "vertical_config" in opts:
        opts["vertical_config"] = str(ROOT / "config" / opts["vertical_config"])
    case = load_lift_case(ROOT / "config" / cfg).with_options(n_modes=n_modes, nonlinear=nonlinear, **opts)
    travel = case.installation.geometry.travel_m
    trip = SCurveTrip.plan(0.0, travel, DriveLimits(2.5, 1.0, 1.2), t0_s=1.0)
    return build_lift(case, trip, HarmonicSway(0.5, 0.3, 0.3, 0.25), CubicModeShape(), moving=True)


def _close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(b))), 1e-300)
    err = float(np.max(np.abs(a - b))) / scale
    assert err <= RTOL, f"{what}: compiled vs numpy relative difference {err:.2e} > {RTOL:g}"


@pytest.mark.parametrize("nonlinear", [True, False], ids=["nonlinear", "linear"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiled_model_equals_reference(variant, nonlinear):
    model, inputs = _build(variant, nonlinear)
    cm = CompiledModel(model)
    rng = np.random.default_rng(14)
    n = model.n_dof
    slack_seen = False
    for t in (0.3, 4.7, 11.1, 23.9):
        fr = inputs.frame(t)
        for amp in (1e-3, 0.3):  # 0.3 m: large enough to slacken some sections (the clipped branch)
            x = rng.normal(size=2 * n) * amp
            q = x[:n]
            model.reset_damping_cache()
            cm.reset_damping_cache()
            M, C, K, F, b0 = cm.matrices(fr)
            mats, bnd = model.matrices(fr)
            for got, ref, what in ((M, mats.M, "M"), (C, mats.C, "C"), (K, mats.K, "K"), (F, mats.F, "F")):
                _close(got, ref, f"{variant} t={t} {what}")
            np.testing.assert_array_equal(b0, bnd[:, 0])
            xe = model.extended(q, bnd)
            _close(cm.nonlinear_force(fr, q, b0), model.nonlinear_force(fr, xe), f"{variant} t={t} f_nl")
            _close(cm.nonlinear_jacobian(fr, q, b0), model.nonlinear_jacobian(fr, xe), f"{variant} t={t} J_nl")
            model.reset_damping_cache()
            cm.reset_damping_cache()
            _close(cm.rhs(t, x, inputs), model.rhs(t, x, inputs), f"{variant} t={t} rhs")
            if nonlinear:
                e, _ = model.strains(fr, xe)
                slack_seen |= bool(np.any(e < model.strain_floor(fr)))
    if nonlinear and model.n_vert:  # (without vertical DOFs the lateral slopes only ever stretch a rope)
        assert slack_seen, "no random state slackened a rope: the clipped branch went untested"


def test_compiled_rig_equals_reference():
    """The Ch. 3 rig (one section, its end mass on a frame spring to the ground): rhs and Jacobian."""
    case = load_case(ROOT / "config" / "rig.yaml")
    model, inputs = build_rig(case, HarmonicSway(0.02, 0.4, 0.01, 0.4))
    cm = CompiledModel(model)
    rng = np.random.default_rng(7)
    for t in (0.2, 3.3):
        x = rng.normal(size=2 * model.n_dof) * 0.05
        fr = inputs.frame(t)
        M, _, _, _, b0 = cm.matrices(fr)
        mats, bnd = model.matrices(fr)
        _close(M, mats.M, "rig M")
        _close(cm.rhs(t, x, inputs), model.rhs(t, x, inputs), "rig rhs")
        q = x[: model.n_dof]
        _close(cm.nonlinear_jacobian(fr, q, b0), model.nonlinear_jacobian(fr, model.extended(q, bnd)), "rig J")


def test_vertical_damping_refresh_criterion():
    """The vertical modal damping is reused until a section length moves by CV_REFRESH_REL_LENGTH: just
    before the refresh it is within half of that of the exact one (both kernels), and over a trip it is
    recomputed less often than the matrices are assembled (measured: 447 of 1180 at 20 Hz)."""
    model, inputs = _build("1to1_thesis", True)
    cm = CompiledModel(model)
    vb = model.vert_base
    worst, refreshes, assemblies = 0.0, 0, 0
    for t in np.arange(1.0, 60.0, 0.05):
        fr = inputs.frame(float(t))
        before = cm.cv_state[1]
        C = cm.matrices(fr)[1][vb:, vb:]
        assemblies += 1
        refreshes += int(cm.cv_state[1] > before)
        fresh = CompiledModel(model)
        C_exact = fresh.matrices(fr)[1][vb:, vb:]
        worst = max(worst, float(np.max(np.abs(C - C_exact)) / np.max(np.abs(C_exact))))
        model.reset_damping_cache()
        np.testing.assert_allclose(model.matrices(fr)[0].C[vb:, vb:], C_exact, rtol=1e-12, atol=1e-9)
    print(f"vertical damping: worst stale {worst:.2e}, {refreshes} refreshes in {assemblies} assemblies")
    assert 0.0 < worst <= 0.5 * CV_REFRESH_REL_LENGTH * 1.05
    assert refreshes < assemblies / 2  # (the shortest section sets the rate: a 5 m rope moves 0.5 % in 6 mm)


def test_jacobi_update_equals_full_decomposition():
    """The modes of a step found from the previous step's by Jacobi rotations equal the full
    decomposition's: eigenvalues to 1e-12 relative, and the same invariant subspaces (the projector
    onto each well-separated mode). Matrices 20 ms apart (the car at full speed): most updates
    converge in the three sweeps allowed; the rest fall back to the full decomposition, also equal."""
    model, inputs = _build("1to1_thesis", True, n_modes=4)
    cm = CompiledModel(model)
    n = model.n_dof
    q = np.random.default_rng(3).normal(size=n) * 0.05
    u_prev = None
    warm = 0
    times = np.arange(8.0, 10.0, 0.02)
    for t in times:
        fr = inputs.frame(float(t))
        M, _, K, _, b0 = cm.matrices(fr)
        Kb = K - cm.nonlinear_jacobian(fr, q, b0)
        Kb = 0.5 * (Kb + Kb.T)
        lam_ref, phi_ref = _generalized_eigh(Kb, M)
        if u_prev is not None:
            lam, phi, _, how = ks.generalized_eigh(Kb, M, u_prev, True, 1e-14, 3)
            warm += how >= 0
            np.testing.assert_allclose(lam, lam_ref, rtol=1e-12, atol=1e-12 * lam_ref[-1])
            gaps = np.diff(lam_ref) / lam_ref[1:]
            for k in range(n):
                lo = gaps[k - 1] if k else np.inf
                hi = gaps[k] if k < n - 1 else np.inf
                if min(lo, hi) > 1e-3:  # a well-separated mode: its M-orthogonal projector is unique
                    P, P_ref = np.outer(phi[:, k], phi[:, k]), np.outer(phi_ref[:, k], phi_ref[:, k])
                    np.testing.assert_allclose(P @ M, P_ref @ M, atol=1e-8)
        _, _, u_prev, _ = ks.generalized_eigh(Kb, M, np.eye(n), False, 1e-14, 2)
    print(f"{warm} of {times.size - 1} warm-started updates converged in <= 3 sweeps")
    assert warm >= (times.size - 1) // 2


def test_jacobi_falls_back_when_not_converged():
    """From an unrelated start and one sweep the update cannot converge: sweeps = −1 and the caller's
    full decomposition is used (generalized_eigh then reports −1 and gives the right eigenvalues)."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(12, 12))
    A = A @ A.T + np.eye(12)
    _, _, sweeps = ks.jacobi_update(A, np.eye(12), 1e-14, 1)
    assert sweeps == -1
    lam, _, _, how = ks.generalized_eigh(A, np.eye(12), np.eye(12), True, 1e-14, 1)
    assert how == -1
    np.testing.assert_allclose(lam, np.linalg.eigvalsh(A), rtol=1e-12)


@pytest.mark.parametrize("variant", ["1to1_thesis", "2to1_seed001_all_falls"])
def test_compiled_steppers_follow_the_reference(variant):
    """Both steppers, compiled and numpy, over 8 s of a trip. Without the energy sentinel: the same
    steps and rejections and states equal to well inside the error control (the warm-started modes
    differ from LAPACK's by round-off). With it (default 'reject'), whose accept/reject decisions
    near its threshold follow round-off, the states still agree to a tenth of the stepper's rtol."""
    model, inputs = _build(variant, True)
    cases = (
        (ModalStepper, {"energy_check": "off"}, True, 1e-7),
        (ModalStepper, {"energy_check": "off", "modes": "full"}, True, 1e-7),
        (MidpointStepper, {"dt_s": 0.02}, True, 1e-7),
        (ModalStepper, {}, False, 1e-3),
    )
    for cls, kw, same_steps, rel in cases:
        a = cls(model, inputs, kernel="numpy", **kw)
        b = cls(model, inputs, kernel="numba", **kw)
        worst, scale = 0.0, 0.0
        for t in np.arange(0.5, 8.0 + 1e-9, 0.5):
            a.advance_to(float(t))
            b.advance_to(float(t))
            worst = max(worst, float(np.max(np.abs(a.q - b.q))))
            scale = max(scale, float(np.max(np.abs(a.q))))
        if same_steps:
            assert a.stats.steps == b.stats.steps and a.stats.rejected == b.stats.rejected, (a.stats, b.stats)
            assert a.min_tension_n == pytest.approx(b.min_tension_n, rel=1e-6)
            assert a.slack.episodes == b.slack.episodes
        assert scale > 1e-3
        assert worst <= rel * scale, f"{cls.__name__} {kw}: compiled vs numpy {worst:.2e} of {scale:.2e}"


def test_kernel_ref_names_a_field_of_the_wrong_type():
    """The compiled functions take the model data as one structref (kernel_ref); data whose field has another
    numba type than the structref's is refused with the field's name, not compiled into a second variant."""
    from liftsim_ros.physics.kernel import KERNEL_REF_FIELDS, kernel_ref

    model, _ = _build("1to1_thesis", True)
    data = CompiledModel(model).constants
    assert [name for name, _ in KERNEL_REF_FIELDS] == list(data._fields)
    kernel_ref(data)  # a built model's data has the structref's types
    with pytest.raises(TypeError, match=r"KernelData\.nz_row: array\(int32, 1d, C\)"):
        kernel_ref(data._replace(nz_row=data.nz_row.astype(np.int32)))
    with pytest.raises(TypeError, match=r"KernelData\.M0: array\(float64, 2d, F\)"):
        kernel_ref(data._replace(M0=np.asfortranarray(data.M0)))


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_dof_blocks_are_never_coupled_by_the_linear_model(variant):
    """The block basis's premise (physics/mode_blocks.py): M, C and K have no entry between two DOF blocks in
    any frame of a trip, the blocks partition the DOFs, and only the stretching Jacobian couples them."""
    from liftsim_ros.physics.mode_blocks import dof_blocks

    model, inputs = _build(variant, True)
    starts, dofs = dof_blocks(model)
    n = model.n_dof
    assert np.array_equal(np.sort(dofs), np.arange(n)) and starts[0] == 0 and starts[-1] == n
    assert starts.size - 1 >= 3  # rope sections in both planes, and the vertical DOFs
    label = np.empty(n, dtype=int)
    for b in range(starts.size - 1):
        label[dofs[starts[b] : starts[b + 1]]] = b
    across = label[:, None] != label[None, :]
    rng = np.random.default_rng(3)
    coupled = 0.0
    for t in np.linspace(0.0, inputs.motion.t_end_s, 7):
        fr = inputs.frame(float(t))
        mats, bnd = model.matrices(fr)
        for name in ("M", "C", "K"):
            a = getattr(mats, name)
            assert np.all(a[across] == 0.0), f"{name} couples two blocks at t = {t:.1f} s"
        q = rng.normal(scale=0.05, size=n)
        J = model.nonlinear_jacobian(fr, np.concatenate([q, bnd[:, 0]]))
        coupled = max(coupled, float(np.max(np.abs(J[across]))))
    assert coupled > 0.0  # the stretching does couple them: it stays in the modal load


def test_block_eigh_compiled_equals_numpy_and_is_m_orthonormal():
    """The block decomposition: compiled equal to the numpy reference, Φᵀ M Φ = I, and Φᵀ K Φ diagonal
    on the blocks (its off-block part is the coupling the modal load carries)."""
    from liftsim_ros.physics.modal_stepper import _block_eigh

    starts = np.array([0, 3, 7, 8], dtype=np.int64)
    dofs = np.array([0, 4, 5, 1, 2, 3, 7, 6], dtype=np.int64)
    n = 8
    rng = np.random.default_rng(5)
    K = rng.normal(size=(n, n))
    K = K @ K.T + n * np.eye(n)
    M = np.diag(rng.uniform(1.0, 3.0, size=n))
    lam, phi = _block_eigh(K, M, starts, dofs)
    lam_c, phi_c = ks.block_eigh(K, M, starts, dofs)
    np.testing.assert_allclose(lam_c, lam, rtol=1e-12)
    for k in range(n):  # eigenvectors up to sign
        np.testing.assert_allclose(phi_c[:, k] * np.sign(phi_c[:, k] @ phi[:, k]), phi[:, k], atol=1e-12)
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(n), atol=1e-12)
    reduced = phi.T @ K @ phi
    for b in range(starts.size - 1):
        sl = slice(starts[b], starts[b + 1])
        np.testing.assert_allclose(reduced[sl, sl], np.diag(lam[sl]), atol=1e-10 * lam.max())


def test_block_and_full_basis_agree_on_a_trip_and_bad_modes_are_refused():
    model, inputs = _build("1to1_thesis", True, n_modes=4)
    runs = {}
    for modes in ("block", "full"):
        st = ModalStepper(model, inputs, kernel="numba", modes=modes)
        qs = []
        for t in np.arange(1.0, 30.0, 1.0):
            st.advance_to(float(t))
            qs.append(st.q.copy())
        runs[modes] = np.array(qs)
    scale = float(np.max(np.abs(runs["full"])))
    worst = float(np.max(np.abs(runs["block"] - runs["full"])))
    assert scale > 1e-3 and worst <= 2e-3 * scale, f"block vs full basis {worst:.2e} of {scale:.2e}"
    with pytest.raises(ValueError, match=r"modes = 'exact': must be one of 'block', 'full'"):
        ModalStepper(model, inputs, modes="exact")
    with pytest.raises(ValueError, match=r"warm_modes = True with modes = 'block'"):
        ModalStepper(model, inputs, warm_modes=True)
