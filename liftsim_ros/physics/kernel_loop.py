"""The modal stepper's step loop, compiled (numba): many steps per call, up to an output time.

:meth:`ModalStepper.advance_to <liftsim_ros.physics.modal_stepper.ModalStepper.advance_to>`
steps one :func:`~liftsim_ros.physics.kernel_steps.modal_step` at a time from Python, and each
step pays the inputs' sampling, numba's dispatch and the stepper's bookkeeping around it. Here the
same loop runs inside compiled code: the drive profile (:class:`~.kinematics.SCurveTrip`,
:class:`~.kinematics.Stationary`, :class:`~.kinematics.TripSequence`, a forecast's
:class:`~.twin_core.PlanProfile`) and the sway
(:class:`~.sway.HarmonicSway`) are sampled as their Python ``sample`` does, the frames come from
:mod:`.kernel_frames`, and the step-size control is ``StepperBase.step`` with ModalStepper's
``_first_size`` / ``_retry_size`` / ``_after_accept``, line for line. What Python books per step
(the energy-balance monitor, the slack log, the smallest tension) comes back as logs that the
stepper replays in order, so counters, health figures and trajectories are the per-step path's
(``test/test_kernel_loop.py``: bit-identical). Inputs it does not cover keep the per-step path.

The loop calls the step through a function pointer (numba's first-class function type,
:func:`step_type`), not as a linked callee: numba would otherwise link the whole step, with all it
calls, into the loop and optimise and generate its machine code a second time (~10 s of a cold
compile), and could not compile the loop before the step. :func:`advance` compiles the loop for
its arguments' types and calls it with :func:`~liftsim_ros.physics.kernel_steps.modal_step`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np
from numba.core import types
from numpy.typing import NDArray

from liftsim_ros.physics.kernel import ROW_TB, ROW_TT, KernelRef
from liftsim_ros.physics.kernel_frames import FrameData, frame_into
from liftsim_ros.physics.kernel_jit import jit as _jit
from liftsim_ros.physics.kernel_linalg import copy_into
from liftsim_ros.physics.kernel_steps import (
    CODE_ACCEPTED,
    CODE_NON_FINITE,
    CODE_NOT_CONVERGED,
    CODE_NOT_POSITIVE,
    modal_step,
)
from liftsim_ros.physics.kernel_table import TABLE_TYPE, PhysicsTable
from liftsim_ros.physics.sway import TWO_PI

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]

# what ended a call of :func:`modal_advance`
END_REACHED, END_NOT_POSITIVE, END_NON_FINITE, END_STALL, END_SLACK = range(5)
# counters returned (int64): the StepperStats fields in this order
COUNTERS = ("steps", "rejected", "assemblies", "iterations", "force_evaluations", "eigen_updates", "eigen_full")
# attempt log columns: balance [state, residual, energy, work], h, accepted
ATT_COLS = 6


DRIVE_TRIPS, DRIVE_PARKED, DRIVE_PLAN = 0, 1, 2


class DriveData(NamedTuple):
    """Drive profiles as arrays. ``kind`` [DRIVE_*, position]: trips (SCurveTrip, TripSequence) k = 0..
    with phase boundaries ``tb[toff[k]:toff[k+1]]`` (and p, v, a there), jerks ``jk[joff[k]:joff[k+1]]``,
    start and target, ``starts`` their t0 (a TripSequence's bisection); parked (Stationary) at the
    position; a PlanProfile's knots t, p, v, a in tb, p, v, a and its jerks in jk."""

    starts: Array
    toff: IntArray
    joff: IntArray
    tb: Array
    p: Array
    v: Array
    a: Array
    jk: Array
    start: Array
    target: Array
    kind: Array


class SwayData(NamedTuple):
    """A harmonic sway: [amp_v, f_v, phase_v, amp_w, f_w, phase_w, ramp_s]."""

    c: Array


def drive_data(motion: object) -> DriveData | None:
    """The compiled form of a drive profile, or None for one it does not cover."""
    from liftsim_ros.physics.kinematics import SCurveTrip, Stationary, TripSequence
    from liftsim_ros.physics.twin_core import PlanProfile

    z, zi = np.zeros(1), np.zeros(2, dtype=np.int64)
    if type(motion) is Stationary:
        return DriveData(z, zi, zi, z, z, z, z, z, z, z, np.array([float(DRIVE_PARKED), motion._pos]))
    if type(motion) is PlanProfile:
        f64 = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
        jk = f64(motion.j) if motion.j.size else z
        return DriveData(z, zi, zi, f64(motion.t), f64(motion.p), f64(motion.v), f64(motion.a), jk, z, z,
                         np.array([float(DRIVE_PLAN), 0.0]))  # fmt: skip
    if type(motion) is SCurveTrip:
        trips = [motion]
    elif type(motion) is TripSequence:
        trips = list(motion._trips)
        if any(type(tr) is not SCurveTrip for tr in trips):
            return None
    else:
        return None
    toff, joff = [0], [0]
    for tr in trips:
        toff.append(toff[-1] + len(tr._tb))
        joff.append(joff[-1] + len(tr._jk))
    f64 = lambda xs: np.array([x for tr in trips for x in xs(tr)], dtype=np.float64)  # noqa: E731
    return DriveData(
        np.array([tr.t0_s for tr in trips], dtype=np.float64),
        np.array(toff, dtype=np.int64), np.array(joff, dtype=np.int64),
        f64(lambda tr: tr._tb), f64(lambda tr: tr._p), f64(lambda tr: tr._v), f64(lambda tr: tr._a),
        f64(lambda tr: tr._jk), np.array([tr._start for tr in trips], dtype=np.float64),
        np.array([tr._target for tr in trips], dtype=np.float64), np.array([float(DRIVE_TRIPS), 0.0]),
    )  # fmt: skip


def sway_data(sway: object) -> SwayData | None:
    """The compiled form of a sway source, or None for one it does not cover."""
    from liftsim_ros.physics.sway import HarmonicSway

    if type(sway) is not HarmonicSway:
        return None
    return SwayData(
        np.array(
            [sway.amp_v_m, sway.freq_v_hz, sway.phase_v_rad, sway.amp_w_m, sway.freq_w_hz, sway.phase_w_rad,
             sway.ramp_s],
            dtype=np.float64,
        )
    )  # fmt: skip


@_jit
def drive_sample(dd: DriveData, t: float, out: Array) -> None:
    """[pos, v, a, jerk] at t into ``out``, as the profile's ``sample``."""
    kind = int(dd.kind[0])
    if kind == DRIVE_PARKED:
        out[0], out[1], out[2], out[3] = dd.kind[1], 0.0, 0.0, 0.0
        return
    if kind == DRIVE_PLAN:  # PlanProfile.sample
        tl = dd.tb
        if t <= tl[0]:
            out[0], out[1], out[2], out[3] = dd.p[0], 0.0, 0.0, 0.0
            return
        k = int(np.searchsorted(tl, t, side="right")) - 1
        if k >= tl.size - 1:
            out[0], out[1], out[2], out[3] = dd.p[-1], dd.v[-1], dd.a[-1], 0.0
            return
        tau = t - tl[k]
        j = dd.jk[k]
        a0, v0 = dd.a[k], dd.v[k]
        out[0] = dd.p[k] + v0 * tau + 0.5 * a0 * tau * tau + j * tau**3.0 / 6.0
        out[1] = v0 + a0 * tau + 0.5 * j * tau * tau
        out[2] = a0 + j * tau
        out[3] = j
        return
    k = max(int(np.searchsorted(dd.starts, t, side="right")) - 1, 0)
    t0, t1 = dd.toff[k], dd.toff[k + 1]
    tb = dd.tb[t0:t1]
    if t >= tb[-1]:
        out[0], out[1], out[2], out[3] = dd.target[k], 0.0, 0.0, 0.0
        return
    if t < tb[0]:
        out[0], out[1], out[2], out[3] = dd.start[k], 0.0, 0.0, 0.0
        return
    i = int(np.searchsorted(tb, t, side="right")) - 1
    dt = t - tb[i]
    j = dd.jk[dd.joff[k] + i]
    a = dd.a[t0 + i]
    v = dd.v[t0 + i]
    out[0] = dd.p[t0 + i] + dt * (v + dt * (0.5 * a + dt * j / 6.0))
    out[1] = v + dt * (a + 0.5 * dt * j)
    out[2] = a + dt * j
    out[3] = j


@_jit
def sway_sample(sw: SwayData, t_s: float, res: Array) -> None:
    """[[S, Ṡ, S̈] in plane, out of plane] at t_s into ``res`` (2, 3), as ``HarmonicSway.sample``."""
    c = sw.c
    ramp = c[6]
    if ramp > 0.0:
        x = t_s / ramp
        if x <= 0.0:
            r, r1, r2 = 0.0, 0.0, 0.0
        elif x >= 1.0:
            r, r1, r2 = 1.0, 0.0, 0.0
        else:
            x2 = x * x
            r = x2 * x * (10.0 + x * (-15.0 + 6.0 * x))
            r1 = 30.0 * x2 * (1.0 - x) * (1.0 - x)
            r2 = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
        r1 /= ramp
        r2 /= ramp * ramp
    else:
        r, r1, r2 = 1.0, 0.0, 0.0
    for row in range(2):
        amp, f, ph = c[3 * row], c[3 * row + 1], c[3 * row + 2]
        w = TWO_PI * f
        arg = w * t_s + ph
        g = amp * np.sin(arg)
        g1 = amp * w * np.cos(arg)
        g2 = -w * w * g
        res[row, 0] = r * g
        res[row, 1] = r1 * g + r * g1
        res[row, 2] = r2 * g + 2.0 * r1 * g1 + r * g2


@_jit
def _grow(log: Array, n: int | np.int64) -> Array:
    if n < log.shape[0]:
        return log
    bigger = np.empty((2 * log.shape[0], log.shape[1]))
    for r in range(n):
        for c in range(log.shape[1]):
            bigger[r, c] = log[r, c]
    return bigger


@_jit
def interpolate(
    t: float, t0: float, h: float, q0: Array, v0: Array, a0: Array, q1: Array, v1: Array, a1: Array, out: Array
) -> None:
    """``ModalStepper._interpolate``: the quintic Hermite through (q, v, a) at both ends of the last step,
    into ``out`` (3, n) = (q, v, a) at t (same expressions, same order)."""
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
    c10, c20, c11, c21 = h10 * h, h20 * hh, h11 * h, h21 * hh
    for i in range(q0.size):
        out[0, i] = h00 * q0[i] + c10 * v0[i] + c20 * a0[i] + h01 * q1[i] + c11 * v1[i] + c21 * a1[i]
        out[1, i] = d00 * q0[i] + d10 * v0[i] + d20 * a0[i] + d01 * q1[i] + d11 * v1[i] + d21 * a1[i]
        out[2, i] = e00 * q0[i] + e10 * v0[i] + e20 * a0[i] + e01 * q1[i] + e11 * v1[i] + e21 * a1[i]


@_jit
def _emit(
    out_t: Array, k: int | np.int64, t: float, have_prev: bool, prev_t0: float, prev_h: float, prev: Array, q: Array,
    v: Array, a: Array, out: Array, out_time: Array,
) -> int | np.int64:  # fmt: skip
    """Outputs k.. that the state at t has reached (advance_to's loop would not step for them)."""
    while k < out_t.size and not (t < out_t[k] - 1e-12):
        tk = out_t[k]
        if not have_prev or tk >= t:
            copy_into(out[k, 0], q)
            copy_into(out[k, 1], v)
            copy_into(out[k, 2], a)
            out_time[k] = t
        else:
            interpolate(tk, prev_t0, prev_h, prev[0], prev[1], prev[2], q, v, a, out[k])
            out_time[k] = tk
        k += 1
    return k


def step_type(d_type: types.Type) -> types.FunctionType:
    """The numba type of :func:`~liftsim_ros.physics.kernel_steps.modal_step` as the loop calls it, for the
    model data's type ``d_type`` (``test/test_kernel_loop.py`` holds it equal to the compiled step's)."""
    f, i, b = types.float64, types.int64, types.boolean
    a1, a2 = types.Array(f, 1, "C"), types.Array(f, 2, "C")
    mats = types.Tuple((a2, a2, a2, a1, a1))
    args = (
        d_type, TABLE_TYPE, types.Array(f, 3, "C"), types.Array(f, 5, "C"), a1, a2, a1, types.Array(i, 1, "C"), a1,
        a1, a1, f, f, i, f, f, a2, b, f, i, b, i, f, f, mats, b,
    )  # fmt: skip
    ret = types.Tuple((i, f, a1, a1, a1, i, f, a1, a2, i, a1, mats))
    return types.FunctionType(ret(*args))


def compile_step(d: object) -> None:
    """Compile (or load from numba's cache) the modal step for model data ``d`` with the full signature the
    loop declares (:func:`step_type`), if this process has not yet. numba keys a cached function by its
    signature, the return type included when one is declared, so the loop's compilation and a plain call's
    (no return type) would be two; the per-step path calls this first and shares the loop's."""
    sig = step_type(numba.typeof(d)).signature
    if tuple(sig.args) not in modal_step.overloads:
        modal_step.compile(sig)


def arg_types(args: tuple[Any, ...]) -> tuple[types.Type, ...]:
    """The numba types of ``args``; an argument given as a numba type stands for itself."""
    return tuple(a if isinstance(a, types.Type) else numba.typeof(a) for a in args)


def compile_advance(*args: Any) -> Any:
    """:func:`modal_advance` compiled (or loaded from numba's cache) for these arguments' types (its arguments
    after ``step``; an argument may be given as its numba type): its compiled entry point. Needs no compiled
    modal step and no physics table."""
    argtypes = arg_types(args)
    key = (step_type(argtypes[0]), *argtypes)
    cres: Any = modal_advance.overloads.get(key)
    if cres is None:
        modal_advance.compile(key)
        cres = modal_advance.overloads[key]
    return cres.entry_point


def advance(*args: Any) -> tuple[Any, ...]:
    """:func:`modal_advance` (its arguments after ``step``) with the compiled modal step (both compiled or
    loaded from numba's cache on the first call)."""
    out: tuple[Any, ...] = compile_advance(*args)(modal_step, *args)
    return out


@_jit
def modal_advance(
    step: Any,
    d: KernelRef,
    fx: PhysicsTable,
    fd: FrameData,
    dd: DriveData,
    sw: SwayData,
    cv: Array,
    cv_len: Array,
    cv_state: IntArray,
    t: float,
    q: Array,
    v: Array,
    a: Array,
    h_next: float,
    out_t: Array,
    have_prev: bool,
    prev_in: Array,
    prev_t0: float,
    prev_h: float,
    dt_s: float,
    min_dt_s: float,
    time_eps_s: float,
    tol: float,
    max_iter: int,
    atol: float,
    rtol: float,
    U: Array,
    warm_modes: bool,
    have_modes: bool,
    jac_tol: float,
    jac_sweeps: int,
    block_modes: bool,
    energy_mode: int,
    energy_rtol_per_s: float,
    energy_atol_j: float,
    start: tuple[Array, Array, Array, Array, Array],
    have_start: bool,
) -> tuple[
    int, Array, Array, Array, Array, Array, IntArray, Array, Array, Array, Array, Array,
    tuple[Array, Array, Array, Array, Array], bool, Array, Array,
]:  # fmt: skip
    """``ModalStepper.advance_to`` for each output time of ``out_t`` (ascending) in turn, with ``step`` the modal
    step (:func:`step_type`; :func:`advance` passes it), from the internal
    state and the last step (``have_prev``: ``prev_in`` its (q0, v0, a0) stacked, ``prev_t0``, ``prev_h``).

    Returns (end code ``END_*``, floats [t, h_next, prev t0, prev h, smallest tension, info 1, info 2,
    have_prev, outputs made],
    q, v, a, prev (q0, v0, a0) stacked (3, n), counters (``COUNTERS``), attempt log (n_att, ATT_COLS),
    accepted log [t1, slack bit mask] (n_acc, 2), modes U, quasi-static and total tensions of the last
    accepted attempt (a slack report), start assembly, have_start, the outputs (n_out, 3, n) = (q, v,
    a) with their times (n_out,): the dense output ``_interpolate`` gives). Info: lowest ω² and t_m (not
    positive), t0 and h (non-finite), the step size (stall), t1 (slack).
    """
    n = d.n
    counters = np.zeros(len(COUNTERS), dtype=np.int64)
    att = np.empty((64, ATT_COLS))
    acc = np.empty((64, 2))
    n_att, n_acc = np.int64(0), np.int64(0)
    prev = prev_in.copy()
    out = np.empty((out_t.size, 3, n))
    out_time = np.empty(out_t.size)
    t_min = np.inf
    cars = np.empty((3, 4))
    sways = np.empty((3, 2, 3))
    fbs = np.empty((3, 10, d.n_sec))
    xis = np.empty((3, 2, d.n_sec, 2, 3))
    cacc = np.empty(3)
    quasi = np.zeros(d.n_sec)
    totals = np.zeros(d.n_sec)
    info1, info2 = 0.0, 0.0
    err = 0.0
    sub = 0.0
    code = END_REACHED
    # np.int64(0), not 0: numba types a literal argument as its own type (Literal[int](0)) and would compile
    # _emit and _grow a second time for it
    k_out = _emit(out_t, np.int64(0), t, have_prev, prev_t0, prev_h, prev, q, v, a, out, out_time)
    while k_out < out_t.size and code == END_REACHED:
        target = t + dt_s
        while t < target - time_eps_s:
            left = target - t
            sub = min(h_next, left)
            if left - sub < 0.1 * sub:
                sub = left
            while True:
                tm, t1 = t + 0.5 * sub, t + sub
                for m in range(3):
                    tk = t if m == 0 else (tm if m == 1 else t1)
                    drive_sample(dd, tk, cars[m])
                    sway_sample(sw, tk, sways[m])
                    frame_into(fd, cars[m], sways[m], fbs[m], xis[m])
                    cacc[m] = cars[m, 2]
                scode, err, q1, v1, a1, iters, lam0, tens, u, how, bal, end = step(
                    d, fx, fbs, xis, cacc, cv, cv_len, cv_state, q, v, a, sub, tol, max_iter, atol, rtol, U,
                    warm_modes and have_modes, jac_tol, jac_sweeps, block_modes, energy_mode, energy_rtol_per_s,
                    energy_atol_j,
                    start, have_start,
                )  # fmt: skip
                counters[2] += 2 if have_start else 3
                att = _grow(att, n_att)
                for c in range(4):
                    att[n_att, c] = bal[c]
                att[n_att, 4] = sub
                att[n_att, 5] = 0.0
                n_att += 1
                U = u
                have_modes = True
                counters[3] += iters
                counters[4] += 1 + 2 * iters + (1 if scode == CODE_ACCEPTED else 0)
                if how >= 0:
                    counters[5] += 1
                else:
                    counters[6] += 1
                if scode == CODE_NOT_POSITIVE:
                    code, info1, info2 = END_NOT_POSITIVE, lam0, tm
                    break
                if scode == CODE_NON_FINITE:
                    code, info1, info2 = END_NON_FINITE, t, sub
                    break
                if scode == CODE_ACCEPTED:
                    for i in range(d.n_sec):
                        quasi[i] = min(fbs[2, ROW_TT, i], fbs[2, ROW_TB, i])
                        totals[i] = tens[i]
                    # tension_verdict: the smallest tension and the slack sections
                    mask = 0
                    if d.nonlinear:
                        k = 0
                        for i in range(d.n_sec):
                            if totals[i] < totals[k]:
                                k = i
                            if totals[i] <= 0.0:
                                mask |= 1 << i
                        tk_min = totals[k]
                        if mask != 0 and not d.slack_clip:
                            code = END_SLACK
                            info1 = t1
                            break
                    else:
                        tk_min = quasi[0]
                        for i in range(1, d.n_sec):
                            tk_min = min(tk_min, quasi[i])
                    t_min = min(t_min, tk_min)
                    att[n_att - 1, 5] = 1.0
                    acc = _grow(acc, n_acc)
                    acc[n_acc, 0] = t1
                    acc[n_acc, 1] = float(mask)
                    n_acc += 1
                    # _accept
                    prev_t0, prev_h = t, sub
                    copy_into(prev[0], q)
                    copy_into(prev[1], v)
                    copy_into(prev[2], a)
                    have_prev = True
                    t, q, v, a = t + sub, q1, v1, a1
                    start = end
                    have_start = True
                    break
                counters[1] += 1
                have_start = False
                if scode == CODE_NOT_CONVERGED:
                    sub = 0.5 * sub
                else:
                    sub = sub * max(0.2, 0.9 * err ** (-1.0 / 3.0))
                if sub < min_dt_s:
                    code, info1 = END_STALL, sub
                    break
            if code != END_REACHED:
                break
            counters[0] += 1
            # _after_accept
            grow = 2.0 if err == 0.0 else min(2.0, 0.9 * err ** (-1.0 / 3.0))
            if sub >= h_next * 0.999:
                h_next = min(dt_s, sub * grow)
            else:
                h_next = min(dt_s, h_next, sub * grow)
        if code == END_REACHED:
            k_out = _emit(out_t, k_out, t, have_prev, prev_t0, prev_h, prev, q, v, a, out, out_time)
    floats = np.array([t, h_next, prev_t0, prev_h, t_min, info1, info2, 1.0 if have_prev else 0.0, float(k_out)])
    return (
        code, floats, q, v, a, prev, counters, att[:n_att].copy(), acc[:n_acc].copy(), U, quasi, totals, start,
        have_start, out, out_time,
    )  # fmt: skip
