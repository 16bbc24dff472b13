"""The energy balance of one step: a runtime check on growth the inputs cannot explain.

For M(t) q̈ + C(t) q̇ + K(t) q = F(t) + f_nl(t, q) with f_nl = −∂U/∂q (the stretching
potential U of the ropes; M symmetric) the quantity

    E(t, q, v) = ½ vᵀ M v + ½ qᵀ K_s q + U(t, q),      K_s = (K + Kᵀ)/2,

obeys, along every exact solution,

    dE/dt = P = vᵀ (F − C v − K_a q) + ∂E/∂t |_(q, v fixed),      K_a = (K − Kᵀ)/2:

the work of the prescribed motions and the moving basis, minus the damping. The
residual of a step, ΔE − ∫ P dt (∫ P by Simpson's rule on the step's start, midpoint
and end, ∂E/∂t by the three-point derivative over the same three instants), is the
energy the integrator created (> 0) or destroyed (< 0) that the inputs do not
account for. It is O(h⁵) for a smooth, well-resolved step and large when the step
pumps energy into an unresolved oscillation. While a rope is slack (clipped) f_nl is
not a gradient and the balance does not apply.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from liftsim_ros.physics.model import Array, InputFrame, Matrices, RopeCarModel


def stretching_energy_j(model: RopeCarModel, fr: InputFrame, x_ext: Array) -> float:
    """U: the ropes' stretching energy beyond the linear vertical springs K already holds, J.

    Σ over slings of ½ (n EA e)² / k (k the sling's axial stiffness, n EA e = k δ) minus the
    part ½ (n EA e_u)² / k of the end displacements alone, which is in ``K``.
    """
    p = model.params
    if not p.nonlinear:
        return 0.0
    e, slope = model.strains(fr, x_ext)
    k = model.axial_stiffness_n_m(fr)
    nea = p.n_ropes * p.ea_one_rope_n
    eu = e - slope
    per = 0.5 * ((nea * e) ** 2 - (nea * eu) ** 2) / k
    if p.strain_group is not None:  # one tension per group: count each sling once (its lead)
        _, lead = np.unique(p.strain_group, return_index=True)
        return float(per[lead].sum())
    return float(per.sum())


def energy_j(model: RopeCarModel, fr: InputFrame, mats: Matrices, bnd0: Array, q: Array, v: Array) -> float:
    """E(t, q, v) = ½ vᵀ M v + ½ qᵀ K_s q + U, J (see the module docstring)."""
    return float(0.5 * v @ (mats.M @ v) + 0.5 * q @ (mats.K @ q)) + stretching_energy_j(
        model, fr, np.concatenate([q, bnd0])
    )


@dataclass(frozen=True)
class StepBalance:
    """One step's balance: ``residual_j`` = ΔE − ∫P dt; ``energy_j`` = max(|E0|, |E1|); ``work_j`` = ∫|P| dt."""

    residual_j: float
    energy_j: float
    work_j: float


def step_balance(
    model: RopeCarModel,
    nodes: Sequence[tuple[InputFrame, Matrices, Array]],
    states: Sequence[tuple[Array, Array]],
    h_s: float,
) -> StepBalance:
    """The energy balance over one step from its three nodes t0, t0 + h/2, t0 + h.

    ``nodes``: (frame, matrices, prescribed end displacements) at the three instants;
    ``states``: (q, v) of the step's solution there.
    """
    # E of every node's state on every node's frame: rows state, columns frame
    e = np.array([[energy_j(model, fr, m, b, q, v) for fr, m, b in nodes] for q, v in states])
    d_dt = np.array([[-3.0, 4.0, -1.0], [-1.0, 0.0, 1.0], [1.0, -4.0, 3.0]]) / h_s  # d/dt at t0, tm, t1
    p = np.empty(3)
    for i, ((_, m, _), (q, v)) in enumerate(zip(nodes, states, strict=True)):
        k_a = 0.5 * (m.K - m.K.T)
        p[i] = float(v @ (m.F - m.C @ v - k_a @ q)) + float(d_dt[i] @ e[i])
    work = h_s / 6.0 * (p[0] + 4.0 * p[1] + p[2])
    return StepBalance(
        float(e[2, 2] - e[0, 0] - work),
        float(max(abs(e[0, 0]), abs(e[2, 2]))),
        float(h_s / 6.0 * (abs(p[0]) + 4.0 * abs(p[1]) + abs(p[2]))),
    )


ENERGY_CHECK_MODES: tuple[str, ...] = ("reject", "flag", "off")


class BalanceMonitor:
    """The growth sentinel of a stepper: checks every step's energy balance and keeps the totals.

    A step may leave ``energy_rtol_per_s · h · max(E, ∫|P| dt, energy_atol_j)`` of energy unaccounted
    for (relative energy error per second of simulated time, so the drift over a run is bounded
    by ``energy_rtol_per_s`` per second). :meth:`check` returns the residual over that allowance
    (> 1: too much). ``mode`` 'reject': the stepper counts that as error and retries smaller;
    'flag': the step is kept and counted in ``flagged``; 'off': no check (returns 0).

    ``window_s`` > 0 judges the residual summed over the accepted steps of the last ``window_s``
    (with the tried one) against their summed allowance: a fixed-step integrator's per-step
    residual of an oscillation it resolves coarsely alternates in sign and cancels over a few
    periods, while growth the inputs do not explain keeps one sign and adds up. A step with a slack
    rope (no balance) empties the window; a window shorter than ``window_s`` (after a start or a
    slack rope) is allowed at least what a full one would be at the current energy, so a few
    steps of a start-up transient are not judged as a whole window. ``growth_only``: only an
    unexplained gain counts (a loss does not drive a blow-up). The defaults (0, False) judge each
    step alone, both signs.

    Health figures: ``checked``, ``skipped_slack`` (steps with a clipped rope, where the balance
    does not apply), ``flagged``, ``worst_ratio`` (largest ratio of an accepted step),
    ``unexplained_j`` (sum of the accepted steps' residuals, J) and ``growth_j`` (their positive part).
    """

    def __init__(
        self,
        mode: str = "reject",
        rtol_per_s: float = 1e-3,
        atol_j: float = 1e-6,
        window_s: float = 0.0,
        growth_only: bool = False,
    ):
        if mode not in ENERGY_CHECK_MODES:
            raise ValueError(f"energy_check = {mode!r}: must be one of {', '.join(ENERGY_CHECK_MODES)}")
        if not rtol_per_s > 0.0:
            raise ValueError(f"energy_rtol_per_s = {rtol_per_s!r}: must be > 0")
        if not atol_j > 0.0:
            raise ValueError(f"energy_atol_j = {atol_j!r}: must be > 0")
        if not window_s >= 0.0:
            raise ValueError(f"energy_window_s = {window_s!r}: must be >= 0")
        self.mode = mode
        self.rtol_per_s = rtol_per_s
        self.atol_j = atol_j
        self.window_s = float(window_s)
        self.growth_only = bool(growth_only)
        # the window: (h, residual, allowance) of the accepted steps, and their sums
        self._win: deque[tuple[float, float, float]] = deque()
        self._win_sums = [0.0, 0.0, 0.0]
        self._allowed = 0.0
        self._h_s = 0.0
        self.checked = 0
        self.skipped_slack = 0
        self.flagged = 0
        self.worst_ratio = 0.0
        self.unexplained_j = 0.0
        self.growth_j = 0.0
        self.last: StepBalance | None = None
        self._ratio = 0.0

    def check(
        self,
        model: RopeCarModel,
        nodes: Sequence[tuple[InputFrame, Matrices, Array]],
        states: Sequence[tuple[Array, Array]],
        h_s: float,
    ) -> float:
        """The balance of a tried step over its allowance (0 with mode 'off' or a slack rope)."""
        self.last, self._ratio = None, 0.0
        if self.mode == "off":
            return 0.0
        if model.params.nonlinear and model.params.slack_clip and _any_slack(model, nodes, states):
            return 0.0
        return self.record(step_balance(model, nodes, states, h_s), h_s)

    def record(self, b: StepBalance | None, h_s: float) -> float:
        """:meth:`check` from a balance computed elsewhere (the compiled step's; None: a slack rope)."""
        self.last, self._ratio, self._h_s = b, 0.0, h_s
        if self.mode == "off" or b is None:
            return 0.0
        allowed = self.rtol_per_s * h_s * max(b.energy_j, b.work_j, self.atol_j)
        self._allowed = allowed
        res = b.residual_j
        if self.window_s > 0.0:  # a window not yet full (a fresh start) is allowed what a full one is
            full = self.rtol_per_s * self.window_s * max(b.energy_j, self.atol_j)
            res, allowed = res + self._win_sums[1], max(allowed + self._win_sums[2], full)
        self._ratio = (max(res, 0.0) if self.growth_only else abs(res)) / allowed
        return self._ratio if self.mode == "reject" else 0.0

    def accept(self) -> None:
        """Book the last checked step (call when the stepper keeps it)."""
        if self.mode == "off":
            return
        if self.last is None:
            self.skipped_slack += 1
            self._win.clear()
            self._win_sums = [0.0, 0.0, 0.0]
            return
        self.checked += 1
        self.worst_ratio = max(self.worst_ratio, self._ratio)
        self.unexplained_j += self.last.residual_j
        self.growth_j += max(self.last.residual_j, 0.0)
        if self._ratio > 1.0:
            self.flagged += 1
        if self.window_s > 0.0:
            item = (self._h_s, self.last.residual_j, self._allowed)
            self._win.append(item)
            sums = self._win_sums
            for k in range(3):
                sums[k] += item[k]
            while len(self._win) > 1 and sums[0] - self._win[0][0] >= self.window_s * (1.0 - 1e-9):
                old = self._win.popleft()
                for k in range(3):
                    sums[k] -= old[k]

    @property
    def ok(self) -> bool:
        """No accepted step left more energy unexplained than allowed."""
        return self.flagged == 0

    def summary(self) -> dict[str, float | int | str]:
        """The health figures as a flat dict (for status messages and reports)."""
        return {
            "energy_check": self.mode,
            "steps_checked": self.checked,
            "steps_skipped_slack": self.skipped_slack,
            "steps_flagged": self.flagged,
            "worst_ratio": self.worst_ratio,
            "unexplained_energy_j": self.unexplained_j,
            "unexplained_growth_j": self.growth_j,
        }


def _any_slack(
    model: RopeCarModel, nodes: Sequence[tuple[InputFrame, Matrices, Array]], states: Sequence[tuple[Array, Array]]
) -> bool:
    for (fr, _, b), (q, _) in zip(nodes, states, strict=True):
        e, _ = model.strains(fr, np.concatenate([q, b]))
        if np.any(e < model.strain_floor(fr)):
            return True
    return False
