"""The model's compiled inner loop (numba): assembly, stretching forces and Jacobian, tension check.

Same algorithm as :class:`~liftsim_ros.physics.model.RopeCarModel` (the numpy
reference, which stays the definition; ``test/test_kernel.py`` holds the two
equal to 1e-12), with the constant patterns stored as coordinate lists so an
assembly touches only their non-zeros. The steppers' compiled steps are in
:mod:`.kernel_steps`.

Data passed to the compiled functions:

- :class:`KernelData`: everything constant about one model (built once by
  :func:`kernel_data`), handed to the compiled code as one reference, a
  :class:`KernelRef` (:func:`kernel_ref`; parameters named ``d``);
- a *frame block* ``fb`` of shape ``(N_FRAME_ROWS, n_sections)``: the rows
  ``ROW_*`` of :class:`~liftsim_ros.physics.model.InputFrame`, plus ``xi``
  (its ``end_xi``, ``(2, n_sections, 2, 3)``) and the car's acceleration;
- the vertical modal-damping cache ``cv`` (n_vert, n_vert), ``cv_len``
  (n_sections,), ``cv_state`` ([valid, refreshes]) updated in place, refreshed
  on the same criterion as the reference (:data:`~liftsim_ros.physics.model.CV_REFRESH_REL_LENGTH`).

The first call compiles (cached on disk by numba, ``cache=True``);
:func:`~liftsim_ros.physics.kernel_steps.warm_up` does it ahead of a real-time loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple, TypeAlias

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref
from numpy.typing import NDArray

from liftsim_ros.physics.kernel_cache import set_opt_level
from liftsim_ros.physics.kernel_jit import jit as _jit
from liftsim_ros.physics.kernel_jit import jit_constructor
from liftsim_ros.physics.kernel_jit import jit_entry as _jit_entry
from liftsim_ros.physics.kernel_jit import jit_sum as _jit_sum
from liftsim_ros.physics.kernel_linalg import (
    add_block,
    add_into,
    add_scaled,
    matmul,
    matmul_nt,
    matmul_tn,
    matvec,
    matvec_t,
)
from liftsim_ros.physics.mode_blocks import dof_blocks
from liftsim_ros.physics.model import CSlot, InputFrame, KSlot, MSlot, RopeCarModel

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

set_opt_level()  # before anything compiles (physics/kernel_cache.py)

ROW_L, ROW_LD, ROW_LDD, ROW_ZT, ROW_ZTD, ROW_ZTDD, ROW_W, ROW_WD, ROW_TT, ROW_TB = range(10)
N_FRAME_ROWS = 10


class KernelData(NamedTuple):
    """A model's constants as plain arrays for the compiled functions (see :func:`kernel_data`)."""

    n: int
    ne: int
    n_sec: int
    nv: int
    vb: int
    nonlinear: int
    slack_clip: int
    # pattern non-zeros: target 0 = M, 1 = C, 2 = K; coefficient index into [cm, cc, ck]
    nz_target: IntArray
    nz_row: IntArray
    nz_col: IntArray
    nz_coef: IntArray
    nz_val: Array
    # the TENSION_TOP pattern of each section on the DOF columns (Jacobian)
    ga0_sec: IntArray
    ga0_row: IntArray
    ga0_col: IntArray
    ga0_val: Array
    M0: Array
    C0: Array
    K0: Array
    slot_pl: IntArray
    slot_sec: IntArray
    slot_end: IntArray
    slot_ground: IntArray
    j_dof: IntArray
    j_pl: IntArray
    j_sec: IntArray
    j_end: IntArray
    j_k: Array
    j_c: Array
    j_to_building: IntArray
    nm_total: Array  # n m per section
    n_ropes: Array
    mpl: Array
    zeta_lat: Array  # (2, n_sec)
    nEA: Array
    ea_one: Array
    ratio: Array
    k_series: Array
    has_series: int
    ext: IntArray  # (2, n_sec, N + 2)
    A0: Array
    grouped: int
    G: Array
    lead: IntArray
    inc: Array
    KV: Array
    MV: Array
    lump: int
    rigid: Array
    has_rigid: int
    ff_dof: int
    sd: Array
    has_sd: int
    general_vertical: int
    kv_extra: Array
    mv_sqrt: Array
    zeta_v: float
    cv_threshold: float
    f1_eps: Array  # the damping's fundamental-ratio table F_N(ε) (physics/damping.py)
    f1_ratio: Array
    blk_start: IntArray  # the uncoupled DOF blocks (physics/mode_blocks.py): block b is blk_dofs[blk_start[b]:…]
    blk_dofs: IntArray


def kernel_data(model: RopeCarModel) -> KernelData:
    """Pack a model's constants (patterns as coordinate lists) for the compiled functions."""
    from liftsim_ros.physics.model import CV_REFRESH_REL_LENGTH

    p = model.params
    n, ne, n_sec, nv = model.n_dof, model.n_ext, p.n_sections, model.n_vert
    n_m, n_c, n_k = len(MSlot), len(CSlot), len(KSlot)
    offsets = (0, n_sec * n_m, n_sec * (n_m + n_c))
    tg, rr, cc, co, vv = [], [], [], [], []
    for target, pat, n_slots in ((0, model.pattern_M, n_m), (1, model.pattern_C, n_c), (2, model.pattern_K, n_k)):
        for i in range(n_sec):
            for s in range(n_slots):
                mat = pat[i, s].reshape(n, ne)
                r, c = np.nonzero(mat)
                tg.append(np.full(r.size, target))
                rr.append(r)
                cc.append(c)
                co.append(np.full(r.size, offsets[target] + i * n_slots + s))
                vv.append(mat[r, c])
    a_sec, a_row, a_col, a_val = [], [], [], []
    for i in range(n_sec):
        mat = model.pattern_K[i, KSlot.TENSION_TOP].reshape(n, ne)[:, :n]
        r, c = np.nonzero(mat)
        a_sec.append(np.full(r.size, i))
        a_row.append(r)
        a_col.append(c)
        a_val.append(mat[r, c])
    junc = model._junc_idx
    ints = lambda xs: np.ascontiguousarray(np.concatenate(xs) if xs else np.zeros(0), dtype=np.int64)  # noqa: E731
    flts = lambda xs: np.ascontiguousarray(np.concatenate(xs) if xs else np.zeros(0), dtype=np.float64)  # noqa: E731
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    rigid = p.vertical_rigid_mode
    sd = p.vertical_section_damping
    blocks = dof_blocks(model)
    return KernelData(
        n=n, ne=ne, n_sec=n_sec, nv=nv, vb=model.vert_base,
        nonlinear=int(p.nonlinear), slack_clip=int(p.slack_clip),
        nz_target=ints(tg), nz_row=ints(rr), nz_col=ints(cc), nz_coef=ints(co), nz_val=flts(vv),
        ga0_sec=ints(a_sec), ga0_row=ints(a_row), ga0_col=ints(a_col), ga0_val=flts(a_val),
        M0=f64(model._M0), C0=f64(model._C0), K0=f64(model._K0),
        slot_pl=i64(model._slot_pl), slot_sec=i64(model._slot_sec), slot_end=i64(model._slot_end),
        slot_ground=i64(model._slot_ground),
        j_dof=i64([j[1] for j in junc]), j_pl=i64([j[0] for j in junc]), j_sec=i64([j[3] for j in junc]),
        j_end=i64([j[4] for j in junc]), j_k=f64([j[2].stiffness_n_m for j in junc]),
        j_c=f64([j[2].damping_n_s_m for j in junc]), j_to_building=i64([int(j[2].to_building) for j in junc]),
        nm_total=f64(model._nm), n_ropes=f64(p.n_ropes), mpl=f64(p.mass_per_length_kg_m),
        zeta_lat=f64(p.lateral_damping_ratio), nEA=f64(model._nEA), ea_one=f64(p.ea_one_rope_n),
        ratio=f64(model._ratio), k_series=f64(model._k_series), has_series=int(model._has_series),
        ext=i64(model.ext), A0=f64(model.basis.A0), grouped=int(model._grouped), G=f64(model._G),
        lead=i64(model._lead), inc=f64(model._inc), KV=f64(model._KV), MV=f64(model._MV),
        lump=int(p.vertical_lump_rope_mass),
        rigid=f64(np.zeros(nv) if rigid is None else rigid), has_rigid=int(rigid is not None),
        ff_dof=int(p.vertical_feedforward_dof),
        sd=f64(np.zeros((2, n_sec)) if sd is None else sd), has_sd=int(sd is not None),
        general_vertical=int(model._general_vertical), kv_extra=f64(model._kv_extra), mv_sqrt=f64(model._mv_sqrt),
        zeta_v=float(p.vertical_damping_ratio), cv_threshold=float(CV_REFRESH_REL_LENGTH),
        f1_eps=f64(model._f1_ratio.eps), f1_ratio=f64(model._f1_ratio.ratio),
        blk_start=i64(blocks[0]), blk_dofs=i64(blocks[1]),
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# the model data as one reference for the compiled code
# ---------------------------------------------------------------------------------------------
# A NamedTuple of ~60 arrays is passed to a compiled function as ~420 scalar arguments, with a
# reference-count update per array: about 1 us per call between compiled functions (a hundred calls a
# step) and most of the compile time (every call site lowers the whole list). A numba structref is
# one pointer. :class:`KernelData` stays the Python-side record (tests, readable fields); the
# compiled functions take the :class:`KernelRef` that :func:`kernel_ref` builds from it.
@structref.register
class KernelRefType(types.StructRef):
    """The numba type of :class:`KernelRef` (fields as :data:`KERNEL_REF_FIELDS`)."""

    def preprocess_fields(self, fields: tuple[tuple[str, types.Type], ...]) -> tuple[tuple[str, types.Type], ...]:
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class _KernelRefProxy(structref.StructRefProxy):
    """A model's :class:`KernelData` as one numba structref (what the compiled functions take)."""


if TYPE_CHECKING:
    from liftsim_ros.physics.kernel_table import PhysicsTable

    #: for the type checker the handle reads as the data it holds (the compiled code reads its fields)
    KernelRef: TypeAlias = KernelData
else:
    KernelRef = _KernelRefProxy


_I, _F = types.int64, types.float64


def _ai(ndim: int) -> types.Array:
    return types.Array(types.int64, ndim, "C")


def _af(ndim: int) -> types.Array:
    return types.Array(types.float64, ndim, "C")


#: name and numba type of every field, in :class:`KernelData` order (``test_kernel`` holds them equal
#: to the types of a built model's data)
KERNEL_REF_FIELDS: tuple[tuple[str, types.Type], ...] = (
    ("n", _I),
    ("ne", _I),
    ("n_sec", _I),
    ("nv", _I),
    ("vb", _I),
    ("nonlinear", _I),
    ("slack_clip", _I),
    ("nz_target", _ai(1)),
    ("nz_row", _ai(1)),
    ("nz_col", _ai(1)),
    ("nz_coef", _ai(1)),
    ("nz_val", _af(1)),
    ("ga0_sec", _ai(1)),
    ("ga0_row", _ai(1)),
    ("ga0_col", _ai(1)),
    ("ga0_val", _af(1)),
    ("M0", _af(2)),
    ("C0", _af(2)),
    ("K0", _af(2)),
    ("slot_pl", _ai(1)),
    ("slot_sec", _ai(1)),
    ("slot_end", _ai(1)),
    ("slot_ground", _ai(1)),
    ("j_dof", _ai(1)),
    ("j_pl", _ai(1)),
    ("j_sec", _ai(1)),
    ("j_end", _ai(1)),
    ("j_k", _af(1)),
    ("j_c", _af(1)),
    ("j_to_building", _ai(1)),
    ("nm_total", _af(1)),
    ("n_ropes", _af(1)),
    ("mpl", _af(1)),
    ("zeta_lat", _af(2)),
    ("nEA", _af(1)),
    ("ea_one", _af(1)),
    ("ratio", _af(1)),
    ("k_series", _af(1)),
    ("has_series", _I),
    ("ext", _ai(3)),
    ("A0", _af(2)),
    ("grouped", _I),
    ("G", _af(2)),
    ("lead", _ai(1)),
    ("inc", _af(2)),
    ("KV", _af(3)),
    ("MV", _af(3)),
    ("lump", _I),
    ("rigid", _af(1)),
    ("has_rigid", _I),
    ("ff_dof", _I),
    ("sd", _af(2)),
    ("has_sd", _I),
    ("general_vertical", _I),
    ("kv_extra", _af(2)),
    ("mv_sqrt", _af(1)),
    ("zeta_v", _F),
    ("cv_threshold", _F),
    ("f1_eps", _af(1)),
    ("f1_ratio", _af(1)),
    ("blk_start", _ai(1)),
    ("blk_dofs", _ai(1)),
)
structref.define_boxing(KernelRefType, _KernelRefProxy)
KERNEL_REF_TYPE = KernelRefType(list(KERNEL_REF_FIELDS))


@jit_constructor
def _new_ref(d: KernelData) -> KernelRef:
    r = structref.new(KERNEL_REF_TYPE)  # type: ignore[call-arg,var-annotated]  # (a numba intrinsic)
    r.n = d.n
    r.ne = d.ne
    r.n_sec = d.n_sec
    r.nv = d.nv
    r.vb = d.vb
    r.nonlinear = d.nonlinear
    r.slack_clip = d.slack_clip
    r.nz_target = d.nz_target
    r.nz_row = d.nz_row
    r.nz_col = d.nz_col
    r.nz_coef = d.nz_coef
    r.nz_val = d.nz_val
    r.ga0_sec = d.ga0_sec
    r.ga0_row = d.ga0_row
    r.ga0_col = d.ga0_col
    r.ga0_val = d.ga0_val
    r.M0 = d.M0
    r.C0 = d.C0
    r.K0 = d.K0
    r.slot_pl = d.slot_pl
    r.slot_sec = d.slot_sec
    r.slot_end = d.slot_end
    r.slot_ground = d.slot_ground
    r.j_dof = d.j_dof
    r.j_pl = d.j_pl
    r.j_sec = d.j_sec
    r.j_end = d.j_end
    r.j_k = d.j_k
    r.j_c = d.j_c
    r.j_to_building = d.j_to_building
    r.nm_total = d.nm_total
    r.n_ropes = d.n_ropes
    r.mpl = d.mpl
    r.zeta_lat = d.zeta_lat
    r.nEA = d.nEA
    r.ea_one = d.ea_one
    r.ratio = d.ratio
    r.k_series = d.k_series
    r.has_series = d.has_series
    r.ext = d.ext
    r.A0 = d.A0
    r.grouped = d.grouped
    r.G = d.G
    r.lead = d.lead
    r.inc = d.inc
    r.KV = d.KV
    r.MV = d.MV
    r.lump = d.lump
    r.rigid = d.rigid
    r.has_rigid = d.has_rigid
    r.ff_dof = d.ff_dof
    r.sd = d.sd
    r.has_sd = d.has_sd
    r.general_vertical = d.general_vertical
    r.kv_extra = d.kv_extra
    r.mv_sqrt = d.mv_sqrt
    r.zeta_v = d.zeta_v
    r.cv_threshold = d.cv_threshold
    r.f1_eps = d.f1_eps
    r.f1_ratio = d.f1_ratio
    r.blk_start = d.blk_start
    r.blk_dofs = d.blk_dofs
    return r


def kernel_ref(data: KernelData) -> KernelRef:
    """The compiled functions' handle on ``data`` (a :class:`KernelRef`; checks every field's type)."""
    for (name, want), value in zip(KERNEL_REF_FIELDS, data, strict=True):
        got = numba.typeof(value)
        if got != want:
            raise TypeError(f"KernelData.{name}: {got}, the compiled kernel needs {want}")
    ref: KernelRef = _new_ref(data)
    return ref


def frame_block(fr: InputFrame) -> tuple[Array, Array, float]:
    """An input frame as (frame block ``(N_FRAME_ROWS, n_sections)``, end_xi, car acceleration)."""
    fb = np.array(
        [
            fr.length_m, fr.length_rate_m_s, fr.length_acc_m_s2, fr.z_top_m, fr.z_top_rate_m_s,
            fr.z_top_acc_m_s2, fr.w_m_s, fr.w_rate_m_s2, fr.tension_top_n, fr.tension_bot_n,
        ],
        dtype=np.float64,
    )  # fmt: skip
    return fb, np.ascontiguousarray(fr.end_xi, dtype=np.float64), float(fr.car[2])


# ---------------------------------------------------------------------------------------------
# compiled pieces
# ---------------------------------------------------------------------------------------------


@_jit_sum
def affine_force(F: Array, C: Array, K: Array, q: Array, v: Array) -> Array:
    """F − C v − K q in one pass over C and K."""
    n = F.size
    out = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += C[i, j] * v[j] + K[i, j] * q[j]
        out[i] = F[i] - s
    return out


@_jit
def lu_factor(A: Array) -> tuple[Array, IntArray]:
    """LU with partial pivoting (Doolittle, in a copy): (LU, pivots)."""
    n = A.shape[0]
    lu = A.copy()
    piv = np.arange(n)
    for k in range(n):
        p = k
        big = abs(lu[k, k])
        for i in range(k + 1, n):
            if abs(lu[i, k]) > big:
                big, p = abs(lu[i, k]), i
        if p != k:
            for j in range(n):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
            piv[k], piv[p] = piv[p], piv[k]
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, n):
            lu[i, k] *= inv
            f = lu[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    lu[i, j] -= f * lu[k, j]
    return lu, piv


@_jit
def lu_solve(lu: Array, piv: IntArray, b: Array) -> Array:
    """x with A x = b from :func:`lu_factor`'s result."""
    n = b.size
    x = np.empty(n)
    for i in range(n):
        x[i] = b[piv[i]]
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= lu[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]
    return x


@_jit
def table_interp(x: float, xp: Array, fp: Array) -> float:
    """np.interp(x, xp, fp) for a scalar x and ascending xp, by bisection (numba's np.interp costs ~6 s
    of compilation for this one table lookup)."""
    last = xp.size - 1
    if x <= xp[0]:
        return float(fp[0])
    if x >= xp[last]:
        return float(fp[last])
    lo, hi = 0, last
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    slope = (fp[hi] - fp[lo]) / (xp[hi] - xp[lo])
    return float(slope * (x - xp[lo]) + fp[lo])


@_jit
def coefficients(d: KernelRef, fb: Array) -> Array:
    """[cm, cc, ck] flat, as :meth:`RopeCarModel.coefficients`."""
    n_sec = d.n_sec
    out = np.empty(n_sec * 12)
    oc, ok = n_sec, n_sec * 5
    for i in range(n_sec):
        L, Ld, Ldd = fb[ROW_L, i], fb[ROW_LD, i], fb[ROW_LDD, i]
        nm = d.nm_total[i]
        alpha = fb[ROW_ZTD, i] - fb[ROW_W, i]
        c0 = alpha / L
        c1 = -Ld / L
        c0dot = (fb[ROW_ZTDD, i] - fb[ROW_WD, i]) / L - alpha * Ld / L**2
        c1dot = -Ldd / L + Ld**2 / L**2
        d0 = c0dot + c0 * c1
        d1 = c1dot + c1 * c1
        mL = nm * L
        # rope damping per unit ζ and mode number, referred to the section's own mode 1
        # (liftsim_ros.physics.damping.damping_per_mode)
        tt, tb = fb[ROW_TT, i], fb[ROW_TB, i]
        t_mean = max(0.5 * (tt + tb), 0.0)
        total = tt + tb
        eps = min(abs(tt - tb) / (total if total > 0.0 else 1.0), 1.0)
        f1 = table_interp(eps, d.f1_eps, d.f1_ratio)
        base = np.pi * np.sqrt(t_mean * d.mpl[i]) * d.n_ropes[i] * f1
        out[i] = mL
        out[oc + 4 * i + 0] = 2 * mL * c0
        out[oc + 4 * i + 1] = 2 * mL * c1
        out[oc + 4 * i + 2] = d.zeta_lat[0, i] * base
        out[oc + 4 * i + 3] = d.zeta_lat[1, i] * base
        out[ok + 7 * i + 0] = mL * c0**2
        out[ok + 7 * i + 1] = 2 * mL * c0 * c1
        out[ok + 7 * i + 2] = mL * c1**2
        out[ok + 7 * i + 3] = mL * d0
        out[ok + 7 * i + 4] = mL * d1
        out[ok + 7 * i + 5] = d.n_ropes[i] * fb[ROW_TT, i] / L
        out[ok + 7 * i + 6] = d.n_ropes[i] * (fb[ROW_TB, i] - fb[ROW_TT, i]) / L
    return out


@_jit
def boundary_motion(d: KernelRef, xi: Array) -> Array:
    """Prescribed end motion per slot, ``(n_slots, 3)``."""
    ns = d.slot_pl.size
    out = np.zeros((ns, 3))
    for s in range(ns):
        if d.slot_ground[s] == 0:
            for k in range(3):
                out[s, k] = xi[d.slot_pl[s], d.slot_sec[s], d.slot_end[s], k]
    return out


@_jit
def axial_stiffness(d: KernelRef, fb: Array) -> Array:
    out = np.empty(d.n_sec)
    for i in range(d.n_sec):
        rope = d.nEA[i] / (d.ratio[i] * fb[ROW_L, i])
        out[i] = rope / (1.0 + rope / d.k_series[i]) if d.has_series else rope
    return out


@_jit
def jacobi_rotate(B: Array, V: Array, p: int, q: int) -> None:
    """One Jacobi rotation zeroing B[p, q] of symmetric B (B ← Jᵀ B J, V ← V J; needs B[p, q] ≠ 0)."""
    n = B.shape[0]
    bpq = B[p, q]
    theta = (B[q, q] - B[p, p]) / (2.0 * bpq)
    t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
    c = 1.0 / np.sqrt(t * t + 1.0)
    s = t * c
    for k in range(n):
        bkp, bkq = B[k, p], B[k, q]
        B[k, p] = c * bkp - s * bkq
        B[k, q] = s * bkp + c * bkq
    for k in range(n):
        bpk, bqk = B[p, k], B[q, k]
        B[p, k] = c * bpk - s * bqk
        B[q, k] = s * bpk + c * bqk
    for k in range(n):
        vkp, vkq = V[k, p], V[k, q]
        V[k, p] = c * vkp - s * vkq
        V[k, q] = s * vkp + c * vkq


@_jit
def _sym_eig(A: Array) -> tuple[Array, Array]:
    """Eigenvalues and orthonormal eigenvectors of a small symmetric matrix (cyclic Jacobi to round-off)."""
    n = A.shape[0]
    B = A.copy()
    V = np.eye(n)
    for _sweep in range(60):
        off = 0.0
        diag = 0.0
        for i in range(n):
            diag += B[i, i] * B[i, i]
            for j in range(i + 1, n):
                off += B[i, j] * B[i, j]
        if off <= 1e-32 * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if B[p, q] == 0.0:
                    continue
                jacobi_rotate(B, V, p, q)
    lam = np.empty(n)
    for i in range(n):
        lam[i] = B[i, i]
    return lam, V


@_jit
def _cholesky_inverse(M: Array) -> Array:
    """L⁻¹ of the Cholesky factor M = L Lᵀ (small symmetric positive definite M)."""
    n = M.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    Li = np.zeros((n, n))
    for j in range(n):
        Li[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * Li[k, j]
            Li[i, j] = s / L[i, i]
    return Li


@_jit
def _vertical_damping(d: KernelRef, kv: Array, mv: Array) -> Array:
    """As :meth:`RopeCarModel.vertical_damping` (modal ratio ζ_long on the vertical modes)."""
    nv = d.nv
    if d.zeta_v == 0.0:
        return np.zeros((nv, nv))
    if d.general_vertical:
        # eigh(kv, mv) reduced by the Cholesky factor of mv; C = (mv Φ) diag(2 ζ ω) (mv Φ)ᵀ
        Li = _cholesky_inverse(mv)
        lam, u = _sym_eig(matmul_nt(matmul(Li, kv), Li))
        mp = matmul(mv, matmul_tn(Li, u))
        pw = np.empty((nv, nv))
        for k in range(nv):
            w = 2.0 * d.zeta_v * np.sqrt(max(lam[k], 0.0))
            for r in range(nv):
                pw[r, k] = mp[r, k] * w
        return matmul_nt(pw, mp)
    s = d.mv_sqrt
    kt = np.empty((nv, nv))
    for r in range(nv):
        for c in range(nv):
            kt[r, c] = kv[r, c] / (s[r] * s[c])
    lam, phi = _sym_eig(kt)
    pw = np.empty((nv, nv))
    for k in range(nv):
        w = 2.0 * d.zeta_v * np.sqrt(max(lam[k], 0.0))
        for r in range(nv):
            pw[r, k] = phi[r, k] * w
    ct = matmul_nt(pw, phi)
    for r in range(nv):
        for c in range(nv):
            ct[r, c] *= s[r] * s[c]
    return ct


@_jit_entry
def assemble(
    d: KernelRef, fb: Array, xi: Array, car_acc: float, cv: Array, cv_len: Array, cv_state: IntArray
) -> tuple[Array, Array, Array, Array, Array]:
    """M, C, K, F and the boundary displacements (n_slots,), as :meth:`RopeCarModel.matrices`."""
    n = d.n
    coef = coefficients(d, fb)
    bnd = boundary_motion(d, xi)
    M = d.M0.copy()
    C = d.C0.copy()
    K = d.K0.copy()
    F = np.zeros(n)
    for k in range(d.nz_val.size):
        r, c, t = d.nz_row[k], d.nz_col[k], d.nz_target[k]
        val = coef[d.nz_coef[k]] * d.nz_val[k]
        if c < n:
            if t == 0:
                M[r, c] += val
            elif t == 1:
                C[r, c] += val
            else:
                K[r, c] += val
        else:
            F[r] -= val * bnd[c - n, 2 - t]
    for j in range(d.j_dof.size):
        if d.j_to_building[j]:
            pl, i, e = d.j_pl[j], d.j_sec[j], d.j_end[j]
            F[d.j_dof[j]] += d.j_k[j] * xi[pl, i, e, 0] + d.j_c[j] * xi[pl, i, e, 1]
    nv, vb = d.nv, d.vb
    if nv:
        k_ax = axial_stiffness(d, fb)
        kv = np.zeros((nv, nv))
        for i in range(d.n_sec):
            add_scaled(kv, k_ax[i], d.KV[i])
        add_block(K, vb, vb, kv)
        if d.lump:
            lm = np.zeros((nv, nv))
            for i in range(d.n_sec):
                add_scaled(lm, d.nm_total[i] * d.ratio[i] * fb[ROW_L, i], d.MV[i])
            add_block(M, vb, vb, lm)
        if d.has_rigid:
            rr = d.rigid
            mr = np.zeros(nv)
            for r in range(nv):
                for c in range(nv):
                    mr[r] += M[vb + r, vb + c] * rr[c]
            for r in range(nv):
                F[vb + r] -= mr[r] * car_acc
            dd = d.ff_dof
            if dd >= 0:
                rm = 0.0
                for r in range(nv):
                    rm += rr[r] * mr[r]
                F[vb + dd] += rm / rr[dd] * car_acc
        if d.has_sd:
            cs = np.zeros((nv, nv))
            for i in range(d.n_sec):
                add_scaled(cs, 2.0 * d.sd[0, i] * np.sqrt(k_ax[i] * d.sd[1, i]), d.KV[i])
            add_block(C, vb, vb, cs)
        else:
            refresh = cv_state[0] == 0
            if not refresh:
                for i in range(d.n_sec):
                    if abs(fb[ROW_L, i] / cv_len[i] - 1.0) > d.cv_threshold:
                        refresh = True
                        break
            if refresh:
                mv = np.empty((nv, nv))
                for r in range(nv):
                    for c in range(nv):
                        mv[r, c] = M[vb + r, vb + c]
                if d.general_vertical:
                    add_scaled(kv, 1.0, d.kv_extra)
                cvn = _vertical_damping(d, kv, mv)
                for r in range(nv):
                    for c in range(nv):
                        cv[r, c] = cvn[r, c]
                for i in range(d.n_sec):
                    cv_len[i] = fb[ROW_L, i]
                cv_state[0] = 1
                cv_state[1] += 1
            add_block(C, vb, vb, cv)
    b0 = np.empty(bnd.shape[0])
    for s in range(bnd.shape[0]):
        b0[s] = bnd[s, 0]
    return M, C, K, F, b0


@_jit
def _clipped(d: KernelRef, fb: Array, e: Array) -> tuple[Array, NDArray[np.bool_]]:
    n_sec = d.n_sec
    slack = np.zeros(n_sec, dtype=np.bool_)
    if not d.slack_clip:
        return e.copy(), slack
    floor = np.empty(n_sec)
    for i in range(n_sec):
        floor[i] = -min(fb[ROW_TT, i], fb[ROW_TB, i]) / d.ea_one[i]
    if d.grouped:
        ng = d.G.shape[0]
        gmax = np.full(ng, -np.inf)
        for g in range(ng):
            for i in range(n_sec):
                if d.G[g, i] > 0.0 and floor[i] > gmax[g]:
                    gmax[g] = floor[i]
        floor = matvec_t(d.G, gmax)
    ec = e.copy()
    for i in range(n_sec):
        if e[i] < floor[i]:
            slack[i] = True
            ec[i] = floor[i]
    return ec, slack


@_jit
def strain_parts(d: KernelRef, fb: Array, q: Array, bnd0: Array) -> tuple[Array, Array, Array]:
    """(e, slope, A0 a) as ``RopeCarModel._strain_parts`` (A0 a of shape (2, n_sec, N + 2))."""
    n, n_sec = d.n, d.n_sec
    nb = d.ext.shape[2]
    a0a = np.zeros((2, n_sec, nb))
    quad = np.zeros(n_sec)
    a = np.empty(nb)
    for pl in range(2):
        for i in range(n_sec):
            for j in range(nb):
                idx = d.ext[pl, i, j]
                a[j] = q[idx] if idx < n else bnd0[idx - n]
            for k in range(nb):
                s = 0.0
                for j in range(nb):
                    s += a[j] * d.A0[j, k]
                a0a[pl, i, k] = s
            s = 0.0
            for k in range(nb):
                s += a[k] * a0a[pl, i, k]
            quad[i] += s
    k_ax = axial_stiffness(d, fb)
    flex = np.empty(n_sec)
    stretch = np.empty(n_sec)
    elong = np.zeros(n_sec)
    for i in range(n_sec):
        flex[i] = k_ax[i] / d.nEA[i]
        stretch[i] = quad[i] / (2.0 * fb[ROW_L, i])
        if d.nv:
            s = 0.0
            for v in range(d.nv):
                s += q[d.vb + v] * d.inc[v, i]
            elong[i] = -s
    if d.grouped:
        ng = d.lead.size
        s_g = matvec(d.G, stretch)
        u_g = matvec(d.G, elong)
        fs = np.empty(ng)
        fe = np.empty(ng)
        for g in range(ng):
            f_lead = flex[d.lead[g]]
            fs[g] = f_lead * s_g[g]
            fe[g] = f_lead * (s_g[g] + u_g[g])
        return matvec_t(d.G, fe), matvec_t(d.G, fs), a0a
    slope = np.empty(n_sec)
    e = np.empty(n_sec)
    for i in range(n_sec):
        slope[i] = stretch[i] * flex[i]
        e[i] = slope[i] + elong[i] * flex[i]
    return e, slope, a0a


@_jit_entry
def nonlinear_force(d: KernelRef, fb: Array, q: Array, bnd0: Array) -> Array:
    n = d.n
    out = np.zeros(n)
    if not d.nonlinear:
        return out
    e, slope, a0a = strain_parts(d, fb, q, bnd0)
    e_c, _ = _clipped(d, fb, e)
    nb = d.ext.shape[2]
    for pl in range(2):
        for i in range(d.n_sec):
            f = -(d.nEA[i] * e_c[i] / fb[ROW_L, i])
            for k in range(nb):
                idx = d.ext[pl, i, k]
                if idx < n:
                    out[idx] += f * a0a[pl, i, k]
    if d.nv:
        for v in range(d.nv):
            s = 0.0
            for i in range(d.n_sec):
                s += d.inc[v, i] * (d.nEA[i] * (slope[i] + e_c[i] - e[i]))
            out[d.vb + v] += s
    return out


@_jit_entry
def nonlinear_jacobian(d: KernelRef, fb: Array, q: Array, bnd0: Array) -> Array:
    n, n_sec = d.n, d.n_sec
    J = np.zeros((n, n))
    if not d.nonlinear:
        return J
    e, _, a0a = strain_parts(d, fb, q, bnd0)
    e_c, slack = _clipped(d, fb, e)
    k_ax = axial_stiffness(d, fb)
    nb = d.ext.shape[2]
    grad = np.zeros((n_sec, d.ne))
    for pl in range(2):
        for i in range(n_sec):
            for k in range(nb):
                grad[i, d.ext[pl, i, k]] = a0a[pl, i, k] / fb[ROW_L, i]
    for v in range(d.nv):
        for i in range(n_sec):
            grad[i, d.vb + v] = -d.inc[v, i]
    gd = np.empty((n_sec, n))
    for i in range(n_sec):
        for c in range(n):
            gd[i, c] = grad[i, c]
    w = np.empty(n_sec)
    for i in range(n_sec):
        w[i] = 0.0 if slack[i] else k_ax[i]
    if d.grouped:
        gd = matmul(d.G, gd)
        wg = np.empty(d.lead.size)
        for g in range(d.lead.size):
            wg[g] = w[d.lead[g]]
        w = wg
    # J = −gdᵀ diag(w) gd (rank n_groups), as loops: an n×n result with an inner dimension of 2–6
    ng = gd.shape[0]
    J = np.zeros((n, n))
    for g in range(ng):
        wg = w[g]
        for r in range(n):
            a = gd[g, r] * wg
            if a != 0.0:
                for c in range(n):
                    J[r, c] -= a * gd[g, c]
    if d.nv:
        vb = d.vb
        kvs = np.zeros((d.nv, d.nv))
        for i in range(n_sec):
            if slack[i]:
                add_scaled(kvs, k_ax[i], d.KV[i])
        for r in range(d.nv):
            for c in range(d.nv):
                J[vb + r, vb + c] = kvs[r, c]
    cf = np.empty(n_sec)
    for i in range(n_sec):
        cf[i] = d.nEA[i] * e_c[i] / fb[ROW_L, i]
    for k in range(d.ga0_val.size):
        J[d.ga0_row[k], d.ga0_col[k]] -= cf[d.ga0_sec[k]] * d.ga0_val[k]
    return J


@_jit_entry
def residual_force(
    d: KernelRef, fb: Array, M: Array, C: Array, K: Array, F: Array, bnd0: Array, q: Array, v: Array
) -> Array:
    """R(t, q, v) = F − C v − K q + f_nl(q)."""
    r = affine_force(F, C, K, q, v)
    if d.nonlinear:
        add_into(r, nonlinear_force(d, fb, q, bnd0))
    return r


@_jit
def rhs(
    d: KernelRef, fb: Array, xi: Array, car_acc: float, x: Array, cv: Array, cv_len: Array, cv_state: IntArray
) -> Array:
    """ẋ = f(t, x) for x = [q, q̇], as :meth:`RopeCarModel.rhs`."""
    n = d.n
    M, C, K, F, bnd0 = assemble(d, fb, xi, car_acc, cv, cv_len, cv_state)
    q, v = np.empty(n), np.empty(n)
    for i in range(n):
        q[i], v[i] = x[i], x[n + i]
    f = affine_force(F, C, K, q, v)
    add_into(f, nonlinear_force(d, fb, q, bnd0))
    lu, piv = lu_factor(M)
    acc = lu_solve(lu, piv, f)
    out = np.empty(2 * n)
    for i in range(n):
        out[i], out[n + i] = v[i], acc[i]
    return out


@_jit_entry
def tension_totals(d: KernelRef, fb: Array, q: Array, bnd0: Array) -> Array:
    """Total tension per rope of each section (quasi-static minimum + EA e, before clipping), N."""
    out = np.empty(d.n_sec)
    for i in range(d.n_sec):
        out[i] = min(fb[ROW_TT, i], fb[ROW_TB, i])
    if d.nonlinear:
        e, _, _ = strain_parts(d, fb, q, bnd0)
        for i in range(d.n_sec):
            out[i] += d.ea_one[i] * e[i]
    return out


# ---------------------------------------------------------------------------------------------
# Python-side handle
# ---------------------------------------------------------------------------------------------
class CompiledModel:
    """A model's compiled twin: the same ``matrices`` / ``nonlinear_force`` / ``nonlinear_jacobian`` /
    ``rhs`` on raw arrays, with its own vertical-damping cache (refreshed like the reference's)."""

    def __init__(self, model: RopeCarModel):
        self.model = model
        self.constants = kernel_data(model)
        self.data = kernel_ref(self.constants)
        nv, n_sec = model.n_vert, model.params.n_sections
        self.cv = np.zeros((nv, nv))
        self.cv_len = np.ones(n_sec)
        self.cv_state = np.zeros(2, dtype=np.int64)
        self.n_rhs = 0

    @property
    def fx(self) -> PhysicsTable:
        """The physics table the compiled steps call through (:mod:`.kernel_table`; one per process, built on
        first use)."""
        from liftsim_ros.physics.kernel_table import physics_table

        return physics_table()

    def reset_damping_cache(self) -> None:
        self.cv_state[0] = 0

    def frame(self, fr: InputFrame) -> tuple[Array, Array, float]:
        return frame_block(fr)

    def matrices(self, fr: InputFrame) -> tuple[Array, Array, Array, Array, Array]:
        """(M, C, K, F, boundary displacements) at one frame."""
        fb, xi, ca = frame_block(fr)
        return assemble(self.data, fb, xi, ca, self.cv, self.cv_len, self.cv_state)

    def nonlinear_force(self, fr: InputFrame, q: Array, bnd0: Array) -> Array:
        return nonlinear_force(self.data, frame_block(fr)[0], q, bnd0)

    def nonlinear_jacobian(self, fr: InputFrame, q: Array, bnd0: Array) -> Array:
        return nonlinear_jacobian(self.data, frame_block(fr)[0], q, bnd0)

    def rhs(self, t: float, x: Array, inputs: object) -> Array:
        fb, xi, ca = frame_block(inputs.frame(t))  # type: ignore[attr-defined]
        self.n_rhs += 1
        out = rhs(self.data, fb, xi, ca, np.ascontiguousarray(x, dtype=np.float64), self.cv, self.cv_len, self.cv_state)
        return out


def _purge_stale_cache() -> None:
    """Cached kernel entries compiled from other sources go before anything loads them (:mod:`.kernel_cache`)."""
    from pathlib import Path

    from liftsim_ros.physics.kernel_cache import purge_if_sources_changed

    cache = getattr(rhs, "_cache", None)
    path = getattr(cache, "_cache_path", None)
    if path:
        purge_if_sources_changed(path, Path(__file__).resolve().parent)


_purge_stale_cache()
