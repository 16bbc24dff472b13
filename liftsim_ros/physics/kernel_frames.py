"""The lift's input frames, compiled (numba): section motions, quasi-static tensions, building motion.

The same arithmetic as :meth:`~liftsim_ros.physics.builders.LiftInputs.frame` (the
Python reference, which stays the definition; ``test/test_kernel_frames.py`` holds
the two equal to 1e-12), written straight into the frame blocks the compiled steps
take (:func:`~liftsim_ros.physics.kernel.frame_block`'s layout). The drive profile
and the sway source are sampled in Python (any profile and any source: a few µs
each); the rest (the shaft's affine kinematics, the tensions of 1:1 or n:1 roping,
ψ, ψ', ψ'' of the building's mode shape at every rope end, ξ and its total time
derivatives) is compiled for the mode shapes :class:`~.sway.CubicModeShape` and
:class:`~.sway.EulerBernoulliModeShape`. :func:`frame_spec` returns None for any
other inputs (another mode shape, the rig), and the caller keeps the Python frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from liftsim_ros.physics.kernel import (
    N_FRAME_ROWS,
    ROW_L,
    ROW_LD,
    ROW_LDD,
    ROW_TB,
    ROW_TT,
    ROW_W,
    ROW_WD,
    ROW_ZT,
    ROW_ZTD,
    ROW_ZTDD,
)
from liftsim_ros.physics.kernel_jit import jit as _jit
from liftsim_ros.physics.model import InputFrame

if TYPE_CHECKING:
    from liftsim_ros.physics.builders import LiftInputs

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

SHAPE_CUBIC, SHAPE_EULER_BERNOULLI = 0, 1


class FrameData(NamedTuple):
    """The constants of a lift's frames (see :func:`frame_spec`)."""

    l0: Array  # section length at ht = 0, m
    dl: Array  # d(length)/d(ht)
    z0: Array  # top-end height at ht = 0, m
    dz_top: Array  # d(z_top)/d(ht)
    w_sign: Array  # material velocity per unit car speed
    side: IntArray  # each section's first-four section (tensions)
    height_m: float  # building height H, m
    shape_kind: int  # SHAPE_*
    eb: Array  # Euler-Bernoulli: [β, σ, β⁰/φ(1), β¹/φ(1), β²/φ(1)]
    # [g, n1 (suspension ropes x roping ratio), n2, m1, m2, comp sheave kg, car kg, counterweight kg]
    ten: Array
    inertial: int  # the tensions carry the rigid-body inertia of the profile


def frame_spec(inputs: object) -> FrameData | None:
    """The compiled frame's constants for ``inputs``, or None where only the Python frame applies."""
    from liftsim_ros.physics.builders import LiftInputs
    from liftsim_ros.physics.sway import CubicModeShape, EulerBernoulliModeShape

    if type(inputs) is not LiftInputs:
        return None
    shape = inputs.shape
    eb = np.zeros(5)
    if type(shape) is CubicModeShape:
        kind = SHAPE_CUBIC
    elif type(shape) is EulerBernoulliModeShape:
        kind = SHAPE_EULER_BERNOULLI
        b, sg, nrm = shape.beta, shape._sigma, shape._norm
        eb[:] = [b, sg, b**0 / nrm, b**1 / nrm, b**2 / nrm]
    else:
        return None
    sh = inputs.shaft
    inst = inputs.case.installation
    ten = np.array(
        [
            inst.gravity_m_s2,
            inst.suspension.count * sh.roping_ratio,
            inst.compensating.count,
            inst.suspension.mass_per_length_kg_m,
            inst.compensating.mass_per_length_kg_m,
            inst.comp_sheave_kg,
            inst.car_kg,
            inst.counterweight_kg,
        ],
        dtype=np.float64,
    )
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return FrameData(
        f64(sh._l0), f64(sh._dl), f64(sh._z0), f64(sh._dz_top), f64(sh._w_sign),
        np.ascontiguousarray(sh.side_index, dtype=np.int64), float(inst.building.height_m), kind, eb, ten,
        int(not inputs.static_tension),
    )  # fmt: skip


@_jit
def _shape(fd: FrameData, s: float) -> tuple[float, float, float]:
    """ψ, ψ', ψ'' at s = z/H (0 at and below the ground), as the Python mode shapes."""
    if not s > 0.0:
        return 0.0, 0.0, 0.0
    if fd.shape_kind == SHAPE_CUBIC:
        return 0.5 * s * s * (3.0 - s), 1.5 * s * (2.0 - s), 3.0 * (1.0 - s)
    b, sg = fd.eb[0], fd.eb[1]
    x = b * s
    ch, c, sh, sn = np.cosh(x), np.cos(x), np.sinh(x), np.sin(x)
    return (
        fd.eb[2] * (ch - c - sg * (sh - sn)),
        fd.eb[3] * (sh + sn - sg * (ch - c)),
        fd.eb[4] * (ch + c - sg * (sh + sn)),
    )


@_jit
def frame_into(fd: FrameData, car: Array, sway: Array, fb: Array, xi: Array) -> None:
    """One frame: drive state ``car`` [pos, v, a, j] and sway (2, 3) -> frame block ``fb`` and end_xi ``xi``."""
    ht, v, a = car[0], car[1], car[2]
    n_sec = fd.l0.size
    for i in range(n_sec):
        fb[ROW_L, i] = fd.l0[i] + fd.dl[i] * ht
        fb[ROW_LD, i] = fd.dl[i] * v
        fb[ROW_LDD, i] = fd.dl[i] * a
        fb[ROW_ZT, i] = fd.z0[i] + fd.dz_top[i] * ht
        fb[ROW_ZTD, i] = fd.dz_top[i] * v
        fb[ROW_ZTDD, i] = fd.dz_top[i] * a
        fb[ROW_W, i] = fd.w_sign[i] * v
        fb[ROW_WD, i] = fd.w_sign[i] * a
    # quasi-static tensions of the four first sections (tension.quasi_static_tensions)
    g, n1, n2, m1, m2 = fd.ten[0], fd.ten[1], fd.ten[2], fd.ten[3], fd.ten[4]
    aa = a if fd.inertial else 0.0
    l1 = fd.l0[0] + fd.dl[0] * ht
    l2 = fd.l0[1] + fd.dl[1] * ht
    l3 = fd.l0[2] + fd.dl[2] * ht
    l4 = fd.l0[3] + fd.dl[3] * ht
    a_cw = -aa
    t2_bot = fd.ten[5] * (g + 0.0) / (2 * n2)
    t2_top = t2_bot + m2 * (g + aa) * l2
    t1_bot = (fd.ten[6] * (g + aa) + n2 * t2_top) / n1
    t1_top = t1_bot + m1 * (g + aa) * l1
    t3_bot = t2_bot
    t3_top = t3_bot + m2 * (g + a_cw) * l3
    t4_bot = (fd.ten[7] * (g + a_cw) + n2 * t3_top) / n1
    t4_top = t4_bot + m1 * (g + a_cw) * l4
    tops = (t1_top, t2_top, t3_top, t4_top)
    bots = (t1_bot, t2_bot, t3_bot, t4_bot)
    for i in range(n_sec):
        k = fd.side[i]
        fb[ROW_TT, i] = tops[k]
        fb[ROW_TB, i] = bots[k]
    # building motion at both ends of every section (sway.xi_at_moving_point)
    H = fd.height_m
    for i in range(n_sec):
        for e in range(2):
            if e == 0:
                z, zd, zdd = fb[ROW_ZT, i], fb[ROW_ZTD, i], fb[ROW_ZTDD, i]
            else:
                z = fb[ROW_ZT, i] - fb[ROW_L, i]
                zd = fb[ROW_ZTD, i] - fb[ROW_LD, i]
                zdd = fb[ROW_ZTDD, i] - fb[ROW_LDD, i]
            p0, p1, p2 = _shape(fd, z / H)
            u = zd / H
            for pl in range(2):
                sv, sd, sdd = sway[pl, 0], sway[pl, 1], sway[pl, 2]
                xi[pl, i, e, 0] = p0 * sv
                xi[pl, i, e, 1] = p0 * sd + (p1 * u) * sv
                xi[pl, i, e, 2] = p0 * sdd + (2.0 * p1 * u) * sd + (p2 * u * u + p1 * zdd / H) * sv


@_jit
def frame_blocks(fd: FrameData, cars: Array, sways: Array) -> tuple[Array, Array, Array]:
    """Frames at k instants: ``cars`` (k, 4) drive states, ``sways`` (k, 2, 3) -> (fbs (k, rows, n_sec),
    xis (k, 2, n_sec, 2, 3), car accelerations (k,))."""
    k, n_sec = cars.shape[0], fd.l0.size
    fbs = np.empty((k, N_FRAME_ROWS, n_sec))
    xis = np.empty((k, 2, n_sec, 2, 3))
    acc = np.empty(k)
    for m in range(k):
        frame_into(fd, cars[m], sways[m], fbs[m], xis[m])
        acc[m] = cars[m, 2]
    return fbs, xis, acc


def sample_inputs(inputs: LiftInputs, times: tuple[float, ...]) -> tuple[Array, Array]:
    """The drive states (k, 4) and sway samples (k, 2, 3) at ``times``: the Python half of a compiled frame."""
    k = len(times)
    cars = np.empty((k, 4))
    sways = np.empty((k, 2, 3))
    for m, t in enumerate(times):
        cars[m] = inputs.motion.sample(t)
        sways[m] = inputs.sway.sample(t)
    return cars, sways


def input_frame(t_s: float, fb: Array, xi: Array, car: Array, sway: Array) -> InputFrame:
    """An :class:`~liftsim_ros.physics.model.InputFrame` from a compiled frame block (views of its rows)."""
    return InputFrame(
        t_s, fb[ROW_L], fb[ROW_LD], fb[ROW_LDD], fb[ROW_ZT], fb[ROW_ZTD], fb[ROW_ZTDD], fb[ROW_W], fb[ROW_WD],
        fb[ROW_TT], fb[ROW_TB], xi, (float(car[0]), float(car[1]), float(car[2]), float(car[3])), sway,
    )  # fmt: skip
