r"""Independent finite-difference oracle for the moving-string (lift rope) PDE.

This module is deliberately written without reference to the Galerkin model in
``liftsim_ros.physics``; it is used by the test-suite as an independent check.
Everything is SI; frequencies are returned in Hz.

Governing equation
==================
One rope, one lateral plane, vertical coordinate ``z`` (up positive).  The rope
occupies ``z_bot(t) <= z <= z_top(t)``, ``L(t) = z_top - z_bot``, its material
moves axially with speed ``w(t)`` (up positive).  With the material derivative
``D = d/dt|_z + w d/dz`` (``w`` depends on ``t`` only) the lateral equation

    m (V_tt + 2 w V_zt + w^2 V_zz + wdot V_z) - (T V_z)_z + c (V_t + w V_z) = f

is simply ``m D^2 V - (T V_z)_z + c D V = f``.  Optionally (``stretch_ea_n`` = EA > 0) the rope
is stretched by its own lateral motion: ``T`` then gains the uniform dynamic part ``EA e``,
``e = (1/2L) int V_z^2 dz`` (the Kirchhoff-Carrier string)  (``f`` = optional lateral load per
unit length, zero in the physical problem, used for manufactured solutions).

Fixed-domain coordinate and derivation of the convective terms
--------------------------------------------------------------
Map the moving interval to ``s in [0, 1]`` measured from the top::

    s = (z_top(t) - z) / L(t),      z = z_top(t) - s L(t),      U(s, t) = V(z, t).

Chain rule (subscript ``t`` on ``U`` means at fixed ``s``)::

    d/dz  = s_z d/ds = -(1/L) d/ds
    d/dt|_z = d/dt|_s + s_t|_z d/ds,   s_t|_z = (zdot_top - s Ldot) / L

hence the material derivative becomes a transport operator in ``s``::

    D = d/dt|_s + beta(s, t) d/ds,     beta = (zdot_top - s Ldot - w) / L.

Applying it twice (``beta_s = -Ldot/L``)::

    D^2 U = U_tt + 2 beta U_st + beta^2 U_ss + (beta_t + beta beta_s) U_s
    beta_t = (zddot_top - s Lddot - wdot) / L - beta Ldot / L

and ``(T V_z)_z = (T U_s)_s / L^2``.  The equation solved is therefore::

    U_tt = (T U_s)_s / (m L^2) - beta^2 U_ss - 2 beta U_st
           - (beta_t + beta beta_s) U_s - (c/m) (U_t + beta U_s) + f/m.

Checks of the transform: for the lift geometry (sheave fixed, rope end fixed to
the car: ``zdot_top = 0``, ``zdot_bot = w`` so ``Ldot = -w``) one gets
``beta = -w (1 - s)/L`` which vanishes at the car (a material point), as it must.
For fixed supports and constant ``w`` (axially moving string)
``beta = -w/L`` and the equation reduces to
``U_tt - (2w/L) U_st + (w^2 - T/m) U_ss / L^2 = 0``.

Discretisation (method of lines)
--------------------------------
Uniform grid ``s_j = j h``, ``j = 0..n+1``, ``h = 1/(n+1)`` with ``n`` interior
points.  Second-order central differences: the tension term is written in
conservative (flux) form with the tension sampled at the half points
``s_{j+1/2}``; ``U_s``, ``U_ss`` and the gyroscopic ``U_st`` (central
difference of the velocity field) are standard 3-point stencils.  The
prescribed end values enter through ``U_0 = V_top(t)``, ``U_{n+1} = V_bot(t)``
and, because the ``U_st`` stencil at the first/last interior node needs the end
velocity, through ``d/dt V_top`` and ``d/dt V_bot`` as well (note ``U_t(0,t)`` is
the *total* time derivative of the end displacement, since ``s = 0`` always is
the end).  The end accelerations are not needed.

End mass: the end node becomes an unknown with the ODE
``M U_tt = -k (U - xi) - c_end (U_t - xi_dot) + F_rope`` with
``F_rope = +T V_z = -T U_s / L`` at the bottom end and ``-T V_z = +T U_s / L`` at
the top end, ``U_s`` from the second-order one-sided 3-point formula.
``U_tt`` at ``s = 1`` (or ``0``) is the acceleration of the mass because the end
is always at that ``s``.

Time integration: ``scipy.integrate.solve_ivp`` (default DOP853, tight
``rtol``/``atol``) on the first-order system ``(U, U_t)`` at the unknown nodes.
Output at arbitrary ``sample_s`` is obtained by a cubic spline through the
nodal values (interpolation error O(h^4), below the O(h^2) scheme error).

Derivatives of the prescribed functions: if ``*_derivs_fn`` callables returning
``(f, fdot, fddot)`` are supplied they are used, otherwise the derivatives are
obtained by 4th-order central differences of the plain callables with step
``_FD_STEP_S`` = 1 ms (the callables must then accept slightly negative ``t``).

Initial condition: straight chord between the ends at ``t = 0``,
``U(s,0) = (1-s) V_top(0) + s V_bot(0)`` and ``U_t(s,0) = (1-s) Vdot_top(0) +
s Vdot_bot(0)`` (velocity at fixed ``s`` linearly interpolated, i.e. the chord
moving rigidly with the end motion).  With an end mass the mass starts at
``xi(0)`` with velocity ``xi_dot(0)`` (spring relaxed) and the chord runs to it.

Eigenproblems (stationary string)
---------------------------------
``string_frequencies_fd`` and ``junction_frequencies_fd`` use the symmetric
conservative (finite-volume) form of the same stencil: nodal masses ``m dx``,
link stiffnesses ``T_{j+1/2}/dx``; an end/junction node carries the point mass
plus half a cell of rope (``M + m dx/2``) and the lateral spring.  This is the
ghost-node elimination of the central-difference end condition and is
second-order accurate.  The generalised problem ``K x = w^2 M x`` with diagonal
``M`` is reduced to a symmetric tridiagonal standard problem
(``scipy.linalg.eigh_tridiagonal``).  ``moving_string_frequencies_fd`` instead
linearises exactly the semi-discrete operator used by the time simulator
(constant ``L``, ``w``) and takes the eigenvalues of its first-order state
matrix, so it tests the simulator's convective discretisation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.linalg import eig, eigh_tridiagonal
from scipy.optimize import brentq
from scipy.special import j0, j1, y0, y1

__all__ = [
    "junction_frequencies_fd",
    "moving_string_frequencies_fd",
    "simulate_moving_string_fd",
    "string_frequencies_fd",
]

_FD_STEP_S = 1e-3  # step for numerical differentiation of prescribed callables (s)

Fn = Callable[[float], float]
DerivsFn = Callable[[float], Sequence[float]]


# --------------------------------------------------------------------------
# Stationary eigenproblems (symmetric finite-volume chain)
# --------------------------------------------------------------------------
def _rope_chain(length_m, m, t_top, t_bot, n_points, n_ropes=1):
    """Link stiffnesses (n+1,), interior node masses (n,) and cell size of one rope set."""
    if length_m <= 0 or m <= 0 or n_points < 1:
        raise ValueError("length, mass per length and n_points must be positive")
    n_cells = n_points + 1
    dx = length_m / n_cells
    s_half = (np.arange(n_cells) + 0.5) / n_cells  # from the top
    t_half = t_top + (t_bot - t_top) * s_half
    if np.any(t_half <= 0):
        raise ValueError("tension must be positive")
    links = n_ropes * t_half / dx
    masses = np.full(n_points, n_ropes * m * dx)
    return links, masses, dx


def _chain_frequencies(node_mass, links, ground, n_freqs):
    """Frequencies (Hz) of a spring-mass chain.

    ``links[i]`` joins node ``i-1`` and node ``i`` (``links[0]`` the top support,
    ``links[-1]`` the bottom support; 0 means free).
    """
    node_mass = np.asarray(node_mass, float)
    n = node_mass.size
    if not 1 <= n_freqs <= n:
        raise ValueError("n_freqs must be between 1 and the number of unknowns")
    diag = (links[:-1] + links[1:] + ground) / node_mass
    off = -links[1:-1] / np.sqrt(node_mass[:-1] * node_mass[1:])
    lam = eigh_tridiagonal(
        diag, off, eigvals_only=True, select="i", select_range=(0, n_freqs - 1)
    )
    return np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi)


def string_frequencies_fd(
    length_m: float,
    mass_per_length_kg_m: float,
    tension_top_n: float,
    tension_bottom_n: float,
    n_points: int = 400,
    n_freqs: int = 4,
    end_mass_kg: float | None = None,
    end_spring_n_m: float | None = None,
) -> np.ndarray:
    """Natural frequencies (Hz) of a stationary string fixed at the top.

    Tension varies linearly from ``tension_bottom_n`` (bottom) to ``tension_top_n``
    (top).  Bottom end fixed if both ``end_mass_kg`` and ``end_spring_n_m`` are
    None; otherwise the bottom end carries a point mass ``end_mass_kg`` (None -> 0)
    on a lateral spring ``end_spring_n_m`` (None -> 0) to ground.  An infinite
    spring is the fixed end.  ``n_points`` interior grid points.
    """
    links, masses, dx = _rope_chain(
        length_m, mass_per_length_kg_m, tension_top_n, tension_bottom_n, n_points
    )
    k_end = 0.0 if end_spring_n_m is None else float(end_spring_n_m)
    if (end_mass_kg is None and end_spring_n_m is None) or np.isinf(k_end):
        return _chain_frequencies(masses, links, np.zeros(n_points), n_freqs)
    m_end = (0.0 if end_mass_kg is None else float(end_mass_kg)) + 0.5 * mass_per_length_kg_m * dx
    node_mass = np.append(masses, m_end)
    links = np.append(links, 0.0)
    ground = np.zeros(n_points + 1)
    ground[-1] = k_end
    return _chain_frequencies(node_mass, links, ground, n_freqs)


def junction_frequencies_fd(
    L_a: float,
    m_a: float,
    T_a_top: float,
    T_a_bot: float,
    n_a_ropes: int,
    L_b: float,
    m_b: float,
    T_b_top: float,
    T_b_bot: float,
    n_b_ropes: int,
    mass_kg: float,
    spring_n_m: float,
    n_points: int = 300,
    n_freqs: int = 4,
) -> np.ndarray:
    """Frequencies (Hz) of rope set A above a point mass and rope set B below it.

    Far ends (top of A, bottom of B) fixed; the mass has a lateral spring to
    ground.  ``n_*_ropes`` identical ropes per set move in phase (their mass and
    stiffness are multiplied by the count); the out-of-phase modes of ropes
    within one set, which leave the mass at rest and coincide with the
    fixed-fixed single-rope modes, are NOT included.  ``n_points`` interior
    points per rope.  A set with 0 ropes is omitted.
    """
    if np.isinf(spring_n_m):
        parts = []
        if n_a_ropes > 0:
            parts.append(string_frequencies_fd(L_a, m_a, T_a_top, T_a_bot, n_points, n_freqs))
        if n_b_ropes > 0:
            parts.append(string_frequencies_fd(L_b, m_b, T_b_top, T_b_bot, n_points, n_freqs))
        return np.sort(np.concatenate(parts))[:n_freqs]
    m_j = float(mass_kg)
    link_parts, mass_parts = [], []
    if n_a_ropes > 0:
        la, ma, dxa = _rope_chain(L_a, m_a, T_a_top, T_a_bot, n_points, n_a_ropes)
        link_parts.append(la)
        mass_parts.append(ma)
        m_j += 0.5 * n_a_ropes * m_a * dxa
    else:
        link_parts.append(np.zeros(1))
    mass_parts.append(np.array([0.0]))  # junction placeholder
    j_index = sum(p.size for p in mass_parts) - 1
    if n_b_ropes > 0:
        lb, mb, dxb = _rope_chain(L_b, m_b, T_b_top, T_b_bot, n_points, n_b_ropes)
        link_parts.append(lb)
        mass_parts.append(mb)
        m_j += 0.5 * n_b_ropes * m_b * dxb
    else:
        link_parts.append(np.zeros(1))
    node_mass = np.concatenate(mass_parts)
    node_mass[j_index] = m_j
    if m_j <= 0:
        raise ValueError("junction needs mass")
    links = np.concatenate(link_parts)
    ground = np.zeros(node_mass.size)
    ground[j_index] = float(spring_n_m)
    return _chain_frequencies(node_mass, links, ground, n_freqs)


# --------------------------------------------------------------------------
# Time-domain moving-string model
# --------------------------------------------------------------------------
def _triple(fn: Fn | None, derivs_fn: DerivsFn | None) -> Callable[[float], tuple]:
    """Callable t -> (f, fdot, fddot) from an explicit derivative function or by FD."""
    if derivs_fn is not None:

        def from_derivs(t):
            d = derivs_fn(t)
            return float(d[0]), float(d[1]), float(d[2]) if len(d) > 2 else 0.0

        return from_derivs
    if fn is None:
        return lambda t: (0.0, 0.0, 0.0)
    h = _FD_STEP_S

    def numeric(t):
        fm2, fm1, f0, fp1, fp2 = (float(fn(t + k * h)) for k in (-2, -1, 0, 1, 2))
        d1 = (fm2 - 8.0 * fm1 + 8.0 * fp1 - fp2) / (12.0 * h)
        d2 = (-fm2 + 16.0 * fm1 - 30.0 * f0 + 16.0 * fp1 - fp2) / (12.0 * h * h)
        return f0, d1, d2

    return numeric


def _col(a, ndim):
    return np.reshape(a, np.shape(a) + (1,) * (ndim - 1))


class _MovingStringFD:
    """Semi-discrete moving-string model on the fixed domain s in [0, 1]."""

    def __init__(
        self,
        n_points,
        m,
        c,
        tension_fn,
        z_top,
        z_bot,
        w_fn,
        wdot_fn,
        v_top,
        v_bot,
        forcing_fn=None,
        end=None,
        stretch_ea_n=0.0,
    ):
        if n_points < 3:
            raise ValueError("n_points must be >= 3")
        if m <= 0:
            raise ValueError("mass per length must be positive")
        self.n = n_points
        self.h = 1.0 / (n_points + 1)
        self.s = np.linspace(0.0, 1.0, n_points + 2)
        self.s_int = self.s[1:-1]
        self.s_half = (np.arange(n_points + 1) + 0.5) * self.h
        self.s_tension = np.concatenate([self.s_half, [0.0, 1.0]])
        self.m, self.c = float(m), float(c)
        self.tension_fn = tension_fn
        self.z_top, self.z_bot = z_top, z_bot
        self.w_fn, self.wdot_fn = w_fn, wdot_fn
        self.v_top, self.v_bot = v_top, v_bot
        self.forcing_fn = forcing_fn
        self.end = end
        if stretch_ea_n < 0:
            raise ValueError("stretch_ea_n must be >= 0")
        self.stretch_ea = float(stretch_ea_n)
        if end is None:
            self.idx = np.arange(1, n_points + 1)
        elif end["at"] == "bottom":
            self.idx = np.arange(1, n_points + 2)
        elif end["at"] == "top":
            self.idx = np.arange(0, n_points + 1)
        else:
            raise ValueError("end_mass_at must be 'top' or 'bottom'")

    def fill_boundaries(self, t, u, ut):
        """Insert prescribed end displacement/velocity (not at a mass end)."""
        at = None if self.end is None else self.end["at"]
        if at != "top":
            vt = self.v_top(t)
            u[0], ut[0] = vt[0], vt[1]
        if at != "bottom":
            vb = self.v_bot(t)
            u[-1], ut[-1] = vb[0], vb[1]

    def accel(self, t, u, ut):
        """U_tt at the unknown nodes from full nodal arrays u, ut (shape (n+2, ...))."""
        nd = u.ndim
        zt, ztd, ztdd = self.z_top(t)
        zb, zbd, zbdd = self.z_bot(t)
        length, ld, ldd = zt - zb, ztd - zbd, ztdd - zbdd
        if length <= 0:
            raise ValueError(f"non-positive rope length at t={t}")
        w = float(self.w_fn(t))
        wd = float(self.wdot_fn(t))
        s = self.s_int
        beta = (ztd - s * ld - w) / length
        beta_s = -ld / length
        beta_t = (ztdd - s * ldd - wd) / length - beta * ld / length
        tens = np.broadcast_to(
            np.asarray(self.tension_fn(self.s_tension, t), float), self.s_tension.shape
        )
        if self.stretch_ea > 0.0:
            # uniform dynamic strain of the stretched rope: e = (1/2L) int V_z^2 dz = (1/2L^2) int U_s^2 ds,
            # the integral over the grid cells (midpoint rule on the cell slopes)
            du = (u[1:] - u[:-1]) / self.h
            strain = 0.5 * (du * du).sum(axis=0) * self.h / length**2
            tens = tens + self.stretch_ea * strain
        t_half = tens[:-2]
        h, m, c = self.h, self.m, self.c
        um, u0, up = u[:-2], u[1:-1], u[2:]
        us = (up - um) / (2.0 * h)
        uss = (up - 2.0 * u0 + um) / (h * h)
        ust = (ut[2:] - ut[:-2]) / (2.0 * h)
        flux = _col(t_half, nd) * (u[1:] - u[:-1]) / h
        div = (flux[1:] - flux[:-1]) / h
        b = _col(beta, nd)
        acc = (
            div / (m * length**2)
            - b**2 * uss
            - 2.0 * b * ust
            - _col(beta_t + beta * beta_s, nd) * us
            - (c / m) * (ut[1:-1] + b * us)
        )
        if self.forcing_fn is not None:
            f = np.broadcast_to(np.asarray(self.forcing_fn(s, t), float), s.shape)
            acc = acc + _col(f, nd) / m
        end = self.end
        if end is None:
            return acc
        xi, xid, _ = end["xi"](t)
        if end["at"] == "bottom":
            us_e = (3.0 * u[-1] - 4.0 * u[-2] + u[-3]) / (2.0 * h)
            f_rope = -tens[-1] * us_e / length
            ue, ute = u[-1], ut[-1]
        else:
            us_e = (-3.0 * u[0] + 4.0 * u[1] - u[2]) / (2.0 * h)
            f_rope = tens[-2] * us_e / length
            ue, ute = u[0], ut[0]
        acc_e = (-end["k"] * (ue - xi) - end["ce"] * (ute - xid) + f_rope) / end["M"]
        acc_e = np.asarray(acc_e)[np.newaxis, ...]
        if end["at"] == "bottom":
            return np.concatenate((acc, acc_e), axis=0)
        return np.concatenate((acc_e, acc), axis=0)

    def rhs(self, t, y):
        k = self.idx.size
        u = np.zeros(self.n + 2)
        ut = np.zeros(self.n + 2)
        u[self.idx] = y[:k]
        ut[self.idx] = y[k:]
        self.fill_boundaries(t, u, ut)
        return np.concatenate((ut[self.idx], self.accel(t, u, ut)))

    def initial_state(self):
        at = None if self.end is None else self.end["at"]
        top = self.end["xi"](0.0) if at == "top" else self.v_top(0.0)
        bot = self.end["xi"](0.0) if at == "bottom" else self.v_bot(0.0)
        u = (1.0 - self.s) * top[0] + self.s * bot[0]
        ut = (1.0 - self.s) * top[1] + self.s * bot[1]
        return np.concatenate((u[self.idx], ut[self.idx]))


def simulate_moving_string_fd(
    z_top_fn: Fn,
    z_bot_fn: Fn,
    w_fn: Fn,
    wdot_fn: Fn,
    tension_fn: Callable[[np.ndarray, float], np.ndarray],
    mass_per_length_kg_m: float,
    damping_n_s_m2: float,
    v_top_fn: Fn | None,
    v_bot_fn: Fn | None,
    t_end_s: float,
    sample_times_s,
    sample_s,
    n_points: int = 200,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    *,
    v_top_derivs_fn: DerivsFn | None = None,
    v_bot_derivs_fn: DerivsFn | None = None,
    z_top_derivs_fn: DerivsFn | None = None,
    z_bot_derivs_fn: DerivsFn | None = None,
    forcing_fn: Callable[[np.ndarray, float], np.ndarray] | None = None,
    end_mass_kg: float | None = None,
    end_mass_at: str = "bottom",
    end_spring_n_m: float = 0.0,
    end_damper_n_s_m: float = 0.0,
    end_base_fn: Fn | None = None,
    end_base_derivs_fn: DerivsFn | None = None,
    method: str = "DOP853",
    stretch_ea_n: float = 0.0,
) -> np.ndarray:
    """Lateral response V of a moving string, shape (len(sample_times_s), len(sample_s)).

    ``sample_s`` are relative positions measured from the top (0 = top end,
    1 = bottom end).  ``tension_fn(s, t)`` gives the tension at relative
    positions ``s`` (array) and time ``t``.  Start at ``t = 0`` from the straight
    chord moving rigidly with the ends (see module docstring).

    Optional keyword-only arguments:

    * ``*_derivs_fn(t) -> (f, fdot, fddot)``: exact derivatives of the
      corresponding prescribed function (otherwise 4th-order finite differences
      with a 1 ms step are used; only ``fdot`` of the end displacements and
      ``fdot``, ``fddot`` of ``z_top``/``z_bot`` are needed).
    * ``forcing_fn(s, t)``: lateral load per unit length on the right-hand side.
    * ``end_mass_kg``: if given, the end ``end_mass_at`` ('bottom' or 'top')
      carries this point mass on a lateral spring ``end_spring_n_m`` and dashpot
      ``end_damper_n_s_m`` to the base motion ``end_base_fn`` (default 0); the
      prescribed displacement of that end (``v_bot_fn``/``v_top_fn``) is ignored.
    * ``stretch_ea_n``: axial stiffness EA of the rope (N). When > 0 the rope is
      stretched by its own lateral motion (Kirchhoff-Carrier string): the tension
      gains the uniform dynamic part EA e, e = (1/2L) int_0^L V_z^2 dz, with V
      the absolute lateral displacement (chord included). Zero (default): linear.
    """
    zt = _triple(z_top_fn, z_top_derivs_fn)
    zb = _triple(z_bot_fn, z_bot_derivs_fn)
    vt = _triple(v_top_fn, v_top_derivs_fn)
    vb = _triple(v_bot_fn, v_bot_derivs_fn)
    end = None
    if end_mass_kg is not None:
        if end_mass_kg <= 0:
            raise ValueError("end_mass_kg must be positive")
        end = {
            "at": end_mass_at,
            "M": float(end_mass_kg),
            "k": float(end_spring_n_m),
            "ce": float(end_damper_n_s_m),
            "xi": _triple(end_base_fn, end_base_derivs_fn),
        }
    model = _MovingStringFD(
        n_points,
        mass_per_length_kg_m,
        damping_n_s_m2,
        tension_fn,
        zt,
        zb,
        w_fn,
        wdot_fn,
        vt,
        vb,
        forcing_fn,
        end,
        stretch_ea_n,
    )
    times = np.atleast_1d(np.asarray(sample_times_s, float))
    s_out = np.atleast_1d(np.asarray(sample_s, float))
    if np.any(s_out < 0) or np.any(s_out > 1):
        raise ValueError("sample_s must lie in [0, 1]")
    if np.any(times < 0) or np.any(times > t_end_s):
        raise ValueError("sample_times_s must lie in [0, t_end_s]")
    order = np.argsort(times)
    sol = solve_ivp(
        model.rhs,
        (0.0, float(t_end_s)),
        model.initial_state(),
        method=method,
        t_eval=times[order],
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    k = model.idx.size
    nodal = np.zeros((n_points + 2, times.size))
    for col, t in enumerate(sol.t):
        u = np.zeros(n_points + 2)
        ut = np.zeros(n_points + 2)
        u[model.idx] = sol.y[:k, col]
        model.fill_boundaries(t, u, ut)
        nodal[:, col] = u
    values = CubicSpline(model.s, nodal, axis=0)(s_out)  # (n_s, n_t) in sorted order
    out = np.empty((times.size, s_out.size))
    out[order, :] = values.T
    return out


def moving_string_frequencies_fd(
    length_m: float,
    mass_per_length_kg_m: float,
    tension_top_n: float,
    tension_bottom_n: float,
    speed_m_s: float,
    n_points: int = 200,
    n_freqs: int = 4,
) -> np.ndarray:
    """Frequencies (Hz) of an axially moving string between fixed supports.

    Constant length and axial speed, linear tension.  Uses exactly the
    semi-discrete operator of :func:`simulate_moving_string_fd` (linearised by
    applying it to unit vectors) and the eigenvalues of the first-order state
    matrix (gyroscopic, undamped: purely imaginary pairs).
    """
    t_top, t_bot = float(tension_top_n), float(tension_bottom_n)
    zero = lambda t: (0.0, 0.0, 0.0)  # noqa: E731
    model = _MovingStringFD(
        n_points,
        mass_per_length_kg_m,
        0.0,
        lambda s, t: t_top + (t_bot - t_top) * s,
        lambda t: (float(length_m), 0.0, 0.0),
        zero,
        lambda t: float(speed_m_s),
        lambda t: 0.0,
        zero,
        zero,
    )
    n = n_points
    eye_full = np.zeros((n + 2, n))
    eye_full[1:-1] = np.eye(n)
    a_k = model.accel(0.0, eye_full, np.zeros_like(eye_full))
    a_g = model.accel(0.0, np.zeros_like(eye_full), eye_full)
    state = np.block([[np.zeros((n, n)), np.eye(n)], [a_k, a_g]])
    lam = eig(state, right=False)
    omega = np.sort(lam.imag[lam.imag > 0])
    return omega[:n_freqs] / (2.0 * np.pi)


def bessel_string_frequencies_hz(
    length_m: float,
    mass_per_length_kg_m: float,
    tension_top_n: float,
    tension_bot_n: float,
    n_freqs: int,
    end_mass_kg: float | None = None,
    end_spring_n_m: float = 0.0,
) -> np.ndarray:
    """Exact natural frequencies (Hz) of a string whose tension varies linearly along it.

    With x up from the bottom, T = T_bot + alpha x, alpha = (T_top - T_bot)/L, the lateral
    equation (T Y')' + m omega^2 Y = 0 has Y = a J0(xi) + b Y0(xi), xi = 2 omega sqrt(m T)/alpha.
    Top end fixed; bottom end fixed, or (``end_mass_kg``) a point mass on a spring to ground:
    (k - M omega^2) Y + T Y' = 0 there. A uniform tension (alpha = 0) gives n/(2L) sqrt(T/m).
    Roots are bracketed on a fine frequency grid and refined by brentq to 1e-14.
    """
    m, t_top, t_bot, length = float(mass_per_length_kg_m), float(tension_top_n), float(tension_bot_n), float(length_m)
    alpha = (t_top - t_bot) / length
    if abs(alpha) < 1e-12 * t_top and end_mass_kg is None:
        return np.arange(1, n_freqs + 1) / (2.0 * length) * np.sqrt(t_top / m)

    def det(f: float) -> float:
        om = 2.0 * np.pi * f
        if end_mass_kg is None:  # symmetric in the direction of the gradient
            xt = 2.0 * om * np.sqrt(m * t_top) / abs(alpha)
            xb = 2.0 * om * np.sqrt(m * t_bot) / abs(alpha)
            return float(j0(xb) * y0(xt) - j0(xt) * y0(xb))
        if alpha <= 0.0:
            raise ValueError("end mass: the tension must grow upwards (T_top > T_bot)")
        xt = 2.0 * om * np.sqrt(m * t_top) / alpha
        xb = 2.0 * om * np.sqrt(m * t_bot) / alpha
        kk = end_spring_n_m - end_mass_kg * om**2
        rb_j = kk * j0(xb) + 0.5 * alpha * xb * j1(xb)
        rb_y = kk * y0(xb) + 0.5 * alpha * xb * y1(xb)
        return float(j0(xt) * rb_y - y0(xt) * rb_j)

    f_top = (n_freqs + 1.5) / (2.0 * length) * np.sqrt(max(t_top, t_bot) / m)
    grid = np.linspace(1e-4 * f_top, f_top, 4000 * (n_freqs + 1))
    vals = np.array([det(f) for f in grid])
    roots = []
    for i in np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0]:
        roots.append(brentq(det, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-14))
        if len(roots) == n_freqs:
            break
    if len(roots) < n_freqs:
        raise RuntimeError(f"found {len(roots)} of {n_freqs} frequencies below {f_top:.3f} Hz")
    return np.array(roots)
