"""How many sine modes each rope frequency needs: the convergence of the Galerkin frequencies.

The sine basis is the eigenbasis of a uniformly tensioned string only; with the tension varying
linearly along a section (±25 % for the thesis's compensating rope) mode k converges from above
(Rayleigh-Ritz) as N grows, the highest retained modes least. For one section with both ends
held and the car parked the block is (docs/model.md, "Discretisation")

    (T_mean / L) (A0 (1 + ε) − 2 ε A1) a = ω² m L P0 a,      ε = (T_top − T_bot) / (T_top + T_bot),

so ω_k = (π/L) √(T_mean/m) · √λ_k(ε; N) / π depends on N through λ_k alone. :func:`modes_needed`
finds, for every section and mode, the smallest N whose frequency is within ``tol`` of the
converged one (N = ``n_ref``, 40 by default: the change from N = 16 to 40 is below 1e-6 on the
shipped cases), the worst over the car heights given.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from liftsim_ros.physics.builders import case_shaft
from liftsim_ros.physics.config import LiftCase, RigCase
from liftsim_ros.physics.galerkin import basis_integrals
from liftsim_ros.physics.model import Array
from liftsim_ros.physics.tension import quasi_static_tensions

N_REF = 40


@lru_cache(maxsize=64)
def _blocks(n_modes: int) -> tuple[Array, Array, Array]:
    b = basis_integrals(n_modes)
    s = slice(1, n_modes + 1)
    return b.P0[s, s], b.A0[s, s], b.A1[s, s]


def normalised_eigenvalues(n_modes: int, eps: float, n_freqs: int) -> Array:
    """√λ_k / π of the held-ends section block, k = 1..n_freqs (1, 2, 3… for a uniform string)."""
    p0, a0, a1 = _blocks(n_modes)
    lam = sla.eigh(a0 * (1.0 + eps) - 2.0 * eps * a1, p0, eigvals_only=True)[:n_freqs]
    out: Array = np.sqrt(np.maximum(lam, 0.0)) / np.pi
    return out


def modes_needed_for(
    eps_values: Array, n_freqs: int = 4, tol: float = 1e-3, n_max: int = 32, n_ref: int = N_REF
) -> NDArray[np.int64]:
    """Smallest N (≥ n_freqs) putting modes 1..n_freqs within ``tol`` of N = ``n_ref``, for the worst
    of the tension ratios ``eps_values``; shape ``(n_freqs,)``; n_max + 1 where even n_max does not."""
    need = np.full(n_freqs, n_freqs, dtype=np.int64)
    for eps in np.atleast_1d(eps_values):
        ref = normalised_eigenvalues(n_ref, float(eps), n_freqs)
        for k in range(n_freqs):
            n = int(need[k])
            while n <= n_max and abs(normalised_eigenvalues(n, float(eps), k + 1)[k] / ref[k] - 1.0) > tol:
                n += 1
            need[k] = n
    return need


def section_tension_ratios(case: LiftCase, heights_m: Array) -> Array:
    """ε = (T_top − T_bot)/(T_top + T_bot) of the four sections at each car height, ``(n_h, 4)``."""
    inst = case.installation
    shaft = case_shaft(case)
    out = []
    for h in np.atleast_1d(heights_m):
        ten = quasi_static_tensions(inst, shaft.lengths_m(float(h))[:4], 0.0, roping_ratio=shaft.roping_ratio)
        out.append((ten.top_n - ten.bottom_n) / (ten.top_n + ten.bottom_n))
    return np.array(out)


def modes_needed(case: LiftCase, n_freqs: int = 4, tol: float = 1e-3, n_heights: int = 25) -> NDArray[np.int64]:
    """N each section's modes 1..n_freqs need for ``tol`` (relative) along the travel, ``(4, n_freqs)``."""
    heights = np.linspace(0.0, case.installation.geometry.travel_m, n_heights)
    eps = section_tension_ratios(case, heights)
    return np.array([modes_needed_for(eps[:, i], n_freqs, tol) for i in range(4)])


def rig_frequencies_hz(case: RigCase, n_modes: int, n_freqs: int = 4) -> Array:
    """The rig's in-plane frequencies (rope on the end mass and frame spring) with ``n_modes`` sine modes."""
    from liftsim_ros.physics.builders import build_rig
    from liftsim_ros.physics.sway import HarmonicSway

    sc = case.scenario
    model_opts = dataclasses.replace(sc.model, n_modes=n_modes)
    with_n = dataclasses.replace(case, scenario=dataclasses.replace(sc, model=model_opts))
    model, inputs = build_rig(with_n, HarmonicSway(0.0, 0.4, 0.0, 0.4))
    mats, _ = model.matrices(inputs.frame(0.0))
    idx = np.arange(n_modes + 1)  # the in-plane sine modes and the end mass
    ix = np.ix_(idx, idx)
    lam = sla.eigh(mats.K[ix], mats.M[ix], eigvals_only=True)[:n_freqs]
    out: Array = np.sqrt(lam) / (2.0 * np.pi)
    return out


def rig_modes_needed(case: RigCase, n_freqs: int = 4, tol: float = 1e-3, n_max: int = 32) -> NDArray[np.int64]:
    """N the rig's in-plane modes 1..n_freqs need for ``tol`` against N = N_REF, ``(n_freqs,)``."""
    ref = rig_frequencies_hz(case, N_REF, n_freqs)
    need = np.full(n_freqs, n_max + 1, dtype=np.int64)
    for n in range(n_freqs, n_max + 1):
        ok = np.abs(rig_frequencies_hz(case, n, n_freqs) / ref - 1.0) <= tol
        need = np.where(ok & (need > n_max), n, need)
        if np.all(need <= n_max):
            break
    return need
