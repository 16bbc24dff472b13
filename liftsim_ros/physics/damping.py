"""Rope lateral damping referred to each section's own first mode (docs/model.md, "Damping").

A section with both ends held and the tension varying linearly from T_top to T_bot has,
in the model's own Galerkin basis (N sine modes), the fundamental

    ω_1 = (π / L) √(T_mean / m) · F_N(ε),      ε = (T_top − T_bot) / (T_top + T_bot),

with F_N depending on the tension ratio only (F_N(0) = 1, the taut string; F_N(ε) = F_N(−ε)).
:class:`FundamentalRatio` tabulates F_N once, from the generalised eigenproblem
(A0 (1 + ε) − 2 ε A1) x = λ P0 x of the basis integrals (:mod:`.galerkin`), F_N = √λ_1 / π, and
interpolates it per assembly. The modal damping of sine mode k is then

    c_k = ζ · k · 2 ω_1 (m L / 2),

so the configured ζ is the damping ratio of the section's first mode at the current length and
tension (to the table's interpolation error, < 1e-6), and the higher sine modes keep the taut
string's proportion ζ_k ω_k ∝ k.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from liftsim_ros.physics.galerkin import basis_integrals

Array = NDArray[np.float64]

#: table points in |ε| ∈ [0, 1] (F_N is smooth in ε²; linear interpolation error < 1e-6)
TABLE_POINTS = 401


class FundamentalRatio:
    """F_N(ε): the Galerkin fundamental of a linearly tensioned string over the mean-tension one."""

    def __init__(self, n_modes: int, points: int = TABLE_POINTS):
        if n_modes < 1:
            raise ValueError(f"n_modes = {n_modes!r}: must be >= 1")
        eps, ratio = _table(n_modes, points)
        self.eps, self.ratio = eps.copy(), ratio.copy()

    def __call__(self, tension_top_n: Array, tension_bot_n: Array) -> Array:
        tt = np.asarray(tension_top_n, dtype=float)
        tb = np.asarray(tension_bot_n, dtype=float)
        total = tt + tb
        eps = np.abs(tt - tb) / np.where(total > 0.0, total, 1.0)
        out: Array = np.interp(np.minimum(eps, 1.0), self.eps, self.ratio)
        return out


@functools.lru_cache(maxsize=32)
def _table(n_modes: int, points: int) -> tuple[Array, Array]:
    """F_N's table (ε, F_N(ε)), computed once per process for each (N, points): every model build
    (a forecast's, an ensemble scenario's) needs it, ~0.1 s of eigenproblems. Read-only; users copy."""
    b = basis_integrals(n_modes)
    inner = slice(1, n_modes + 1)  # the sine modes (ends held)
    p0, a0, a1 = b.P0[inner, inner], b.A0[inner, inner], b.A1[inner, inner]
    # uniform in ε² (F is even and smooth in ε), up to |ε| = 1 (a rope slack at one end)
    eps = np.sqrt(np.linspace(0.0, 1.0, points))
    lam = np.array([sla.eigh(a0 * (1.0 + e) - 2.0 * e * a1, p0, eigvals_only=True)[0] for e in eps])
    ratio: Array = np.sqrt(np.maximum(lam, 0.0)) / np.pi
    eps.flags.writeable = False
    ratio.flags.writeable = False
    return eps, ratio


def damping_per_mode(
    ratio: FundamentalRatio, tension_top_n: Array, tension_bot_n: Array, mass_per_length_kg_m: Array, n_ropes: Array
) -> Array:
    """2 ω_1 (n m L / 2) / L-free part: π √(T_mean m) F_N(ε) n, N·s/m per unit ζ and mode number k,
    shape ``(n_sections,)`` (mode k of section i is damped by ζ_i k times this)."""
    t_mean = np.maximum(0.5 * (np.asarray(tension_top_n) + np.asarray(tension_bot_n)), 0.0)
    out: Array = np.pi * np.sqrt(t_mean * mass_per_length_kg_m) * n_ropes * ratio(tension_top_n, tension_bot_n)
    return out
