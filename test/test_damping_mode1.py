"""The configured rope damping ratio ζ is the damping ratio of each section's own first mode.

From the damped eigenproblem of the model's matrices (M, C, K of each section with both
ends held, car parked): λ of the lowest mode gives ζ_1 = −Re λ / |λ|. Checked at three car
heights for every section of the thesis high-rise, and for a case with unequal ratios.
The remaining difference (< 1 %, largest for the compensating rope whose tension varies
by ±25 %) comes from the other sine modes mixed into mode 1, which are damped in proportion
to their mode number.
"""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.damping import FundamentalRatio
from liftsim_ros.physics.modes import FrequencyAnalyser


def _mode1_ratio(an: FrequencyAnalyser, height_m: float, section: int, plane: int = 0) -> float:
    fr = an._frame(height_m, 0.0)
    mats, _ = an.free.matrices(fr)
    nm = an.n_modes
    idx = an.free.lat_base[plane] + section * nm + np.arange(nm)
    ix = np.ix_(idx, idx)
    m, c, k = mats.M[ix], mats.C[ix], mats.K[ix]
    a = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    ev = np.linalg.eigvals(a)
    ev = ev[ev.imag > 0.0]
    lam = ev[np.argmin(np.abs(ev))]
    return float(-lam.real / abs(lam))


@pytest.mark.parametrize("height_m", [10.0, 84.0, 200.0])
def test_configured_zeta_is_mode_one_damping_ratio(highrise_dict, height_m):
    highrise_dict["installation"]["suspension_ropes"]["lateral_damping_ratio"] = 0.01
    highrise_dict["installation"]["compensating_ropes"]["lateral_damping_ratio"] = 0.03
    case = parse_case(highrise_dict, "test")
    assert isinstance(case, LiftCase)
    an = FrequencyAnalyser(case)
    zeta = an.free.params.lateral_damping_ratio
    worst = 0.0
    for i in range(4):
        for plane in (0, 1):
            z = _mode1_ratio(an, height_m, i, plane)
            rel = z / zeta[plane, i] - 1.0
            worst = max(worst, abs(rel))
            assert abs(rel) < 0.01, f"section {i}, plane {plane}, {height_m} m: ζ_1 = {z:.6f} vs {zeta[plane, i]}"
    print(f"car at {height_m} m: worst |ζ_1/ζ - 1| = {worst:.2e}")


def test_fundamental_ratio_table():
    """F_N(0) = 1 (taut string, exact in the sine basis), even in ε, below 1 otherwise, and equal to a
    direct eigen-solution between the table points."""
    import scipy.linalg as sla

    from liftsim_ros.physics.galerkin import basis_integrals

    n = 6
    f = FundamentalRatio(n)
    assert f(np.array([1.0]), np.array([1.0]))[0] == pytest.approx(1.0, abs=1e-12)
    a, b = f(np.array([3.0]), np.array([1.0]))[0], f(np.array([1.0]), np.array([3.0]))[0]
    assert a == b and a < 1.0
    bi = basis_integrals(n)
    s = slice(1, n + 1)
    eps = 0.37
    lam = sla.eigh(bi.A0[s, s] * (1 + eps) - 2 * eps * bi.A1[s, s], bi.P0[s, s], eigvals_only=True)[0]
    tt, tb = 1.0 + eps, 1.0 - eps
    assert f(np.array([tt]), np.array([tb]))[0] == pytest.approx(np.sqrt(lam) / np.pi, rel=1e-6)
