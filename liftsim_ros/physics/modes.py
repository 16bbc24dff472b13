"""Instantaneous natural frequencies and the resonance map.

Frequencies are eigenvalues of the model's own matrices at a frozen instant:

- per section and plane, the sine-mode block with both ends held (the
  "uncoupled" rope frequencies); with the car moving, the gyroscopic and
  centrifugal terms of that instant are kept (a quadratic eigenproblem);
- the coupled car-side system (suspension rope, car on its guides,
  compensating rope) per plane, which shows the curve veering of thesis
  Fig. 4.2 where the uncoupled suspension and compensating curves cross;
- the vertical masses (car, compensating sheave, counterweight).

The resonance map sweeps the car along the travel and finds where a rope
frequency meets a sway frequency: primary (f_n = f_sway), parametric
(2 f_n = f_sway) and the 2:1 autoparametric condition (f_vertical = 2 f_n
with f_vertical = f_sway).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from liftsim_ros.physics.builders import LiftInputs, case_params, case_shaft, case_vertical
from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.model import PLANES, Array, InputFrame, RopeCarModel
from liftsim_ros.physics.sway import CubicModeShape


class _Constant:
    """A car moving through ``pos`` at constant speed (for frozen-instant frequencies)."""

    def __init__(self, pos_m: float, vel_m_s: float):
        self.pos_m, self.vel_m_s = pos_m, vel_m_s

    def sample(self, t_s: float) -> tuple[float, float, float, float]:
        return (self.pos_m, self.vel_m_s, 0.0, 0.0)


class _NoSway:
    def sample(self, t_s: float) -> Array:
        return np.zeros((2, 3))


def _eig_hz(M: Array, C: Array, K: Array, n: int) -> Array:
    """Lowest n damped natural frequencies (Hz) of M x'' + C x' + K x = 0."""
    if not np.any(C):
        lam = sla.eigh(K, M, eigvals_only=True)
        return np.sort(np.sqrt(np.clip(lam, 0.0, None)))[:n] / (2 * np.pi)
    size = M.shape[0]
    A = np.block([[np.zeros((size, size)), np.eye(size)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    ev = np.linalg.eigvals(A)
    w = np.sort(np.abs(ev.imag[ev.imag > 1e-9]))
    return w[:n] / (2 * np.pi)


class FrequencyAnalyser:
    """Eigen-analysis of one lift case at any car position (and speed)."""

    def __init__(self, case: LiftCase):
        self.case = case
        vertical = case_vertical(case)
        self.shaft = case_shaft(case, vertical)
        self.coupled = RopeCarModel(case_params(case, True, vertical))
        self.free = RopeCarModel(case_params(case, False, vertical))
        # the sections the frequencies are given for: the contract's four (the other falls of an n:1
        # sling have their sheave fall's length and tension, so its frequencies to O(m w²/T))
        self.section_names = self.free.params.section_names[:4]
        self.n_modes = case.scenario.model.n_modes
        # parked section frequencies by (height, n): a pure function of the case, asked again for the
        # same heights on every replan (the resonance monitor's planned crossings, whole metres)
        self._parked_hz: dict[tuple[float, int], Array] = {}

    def _frame(self, height_m: float, speed_m_s: float) -> InputFrame:
        self.shaft.check_car_height(height_m, "car_height_m")
        motion = Stationary(height_m) if speed_m_s == 0.0 else _Constant(height_m, speed_m_s)
        # any mode shape will do: the sway is zero here
        inputs = LiftInputs(self.case, self.shaft, motion, _NoSway(), CubicModeShape())
        return inputs.frame(0.0)

    def _block(self, model: RopeCarModel, fr: InputFrame, idx: NDArray[np.int64], n: int) -> Array:
        mats, _ = model.matrices(fr)
        ix = np.ix_(idx, idx)
        C = mats.C[ix].copy()
        # frequencies are those of the undamped system (damping only shifts them by ζ²)
        C = C - _rope_damping_block(model, fr, idx)
        return _eig_hz(mats.M[ix], C, mats.K[ix], n)

    def section_hz(self, height_m: float, speed_m_s: float = 0.0, n: int | None = None) -> Array:
        """Uncoupled rope frequencies, shape ``(2, 4, n)``: plane, section, mode (ends held).
        Parked (``speed_m_s`` 0) results are memoised per height (a copy is returned)."""
        n = n or self.n_modes
        if speed_m_s == 0.0:
            key = (float(height_m), n)
            hit = self._parked_hz.get(key)
            if hit is None:
                hit = self._parked_hz[key] = self._section_hz(height_m, 0.0, n)
            return hit.copy()
        return self._section_hz(height_m, speed_m_s, n)

    def _section_hz(self, height_m: float, speed_m_s: float, n: int) -> Array:
        fr = self._frame(height_m, speed_m_s)
        nm = self.n_modes
        out = np.zeros((2, 4, n))
        for p in range(2):
            for i in range(4):
                idx = self.free.lat_base[p] + i * nm + np.arange(nm)
                out[p, i] = self._block(self.free, fr, idx, n)
        return out

    def car_side_hz(self, height_m: float, n: int = 4) -> Array:
        """Coupled car-side frequencies (suspension falls + car on guides + compensating), ``(2, n)``."""
        fr = self._frame(height_m, 0.0)
        nm = self.n_modes
        n_sec = self.coupled.params.n_sections
        car_side = [0, 1] + [i for i in range(4, n_sec) if self.shaft.side_index[i] == 0]
        out = np.zeros((2, n))
        for p in range(2):
            base = self.coupled.lat_base[p]
            idx = np.concatenate([base + i * nm + np.arange(nm) for i in car_side] + [[base + n_sec * nm]])
            out[p] = self._block(self.coupled, fr, idx.astype(np.int64), n)
        return out

    def vertical_hz(self, height_m: float, n: int = 3) -> Array:
        """Lowest ``n`` undamped vertical natural frequencies (Hz), ``(n,)``: of car, compensating
        sheave and counterweight, or of seed 001's vertical structure when the case couples it."""
        fr = self._frame(height_m, 0.0)
        mats, _ = self.free.matrices(fr)
        vb = self.free.vert_base
        nv = self.free.n_vert
        return _eig_hz(mats.M[vb:, vb:], np.zeros((nv, nv)), mats.K[vb:, vb:], n)


def _rope_damping_block(model: RopeCarModel, fr: InputFrame, idx: NDArray[np.int64]) -> Array:
    """The modal rope-damping part of C on ``idx`` (to be removed for undamped frequencies)."""
    p = model.params
    damp = p.lateral_damping_ratio * model.lateral_damping_per_mode(fr)
    full = np.zeros(model.n_dof)
    nm = p.n_modes
    for pl in range(2):
        for i in range(p.n_sections):
            start = model.lat_base[pl] + i * nm
            full[start : start + nm] = damp[pl, i] * np.arange(1, nm + 1)
    return np.diag(full[idx])


@dataclass(frozen=True)
class Crossing:
    """A car height where a rope frequency condition meets a sway frequency."""

    section: str
    plane: str
    mode: int
    car_height_m: float
    freq_hz: float
    kind: str  # primary | parametric | autoparametric
    sway_freq_hz: float

    def as_dict(self) -> dict[str, object]:
        return {
            "section": self.section,
            "plane": self.plane,
            "mode": self.mode,
            "car_height_m": round(self.car_height_m, 3),
            "freq_hz": round(self.freq_hz, 5),
            "kind": self.kind,
            "sway_freq_hz": self.sway_freq_hz,
        }


@dataclass
class ResonanceMap:
    """Frequencies along the travel: heights ``(n_h,)``, section ``(n_h, 2, 4, n)``,
    car side ``(n_h, 2, 4)``, vertical ``(n_h, 3)``, and the crossings found."""

    heights_m: Array
    section_hz: Array
    car_side_hz: Array
    vertical_hz: Array
    sway_hz: tuple[float, float]
    crossings: list[Crossing]
    speed_m_s: float = 0.0


def _crossings_of(heights: Array, curve: Array, target: float) -> list[tuple[float, float]]:
    """Heights (linearly interpolated) where ``curve - target`` changes sign, with the curve value."""
    d = curve - target
    out = []
    for k in np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0)[0]:
        if d[k] == d[k + 1]:
            continue
        frac = d[k] / (d[k] - d[k + 1])
        out.append((float(heights[k] + frac * (heights[k + 1] - heights[k])), target))
    return out


def resonance_map(
    case: LiftCase,
    n_heights: int = 237,
    speed_m_s: float = 0.0,
    n_freqs: int | None = None,
    sway_hz: tuple[float, float] | None = None,
) -> ResonanceMap:
    """Sweep the car along the travel and find primary, parametric and 2:1 autoparametric crossings.

    ``sway_hz`` are the in-plane and out-of-plane sway frequencies (default:
    the case's sway). The autoparametric condition is reported where a
    vertical frequency crosses 2 f_n of a rope mode while the sway frequency
    lies within 10 % of that vertical frequency.
    """
    an = FrequencyAnalyser(case)
    n = n_freqs or an.n_modes
    travel = case.installation.geometry.travel_m
    heights = np.linspace(0.0, travel, n_heights)
    sec = np.array([an.section_hz(h, speed_m_s, n) for h in heights])
    car = np.array([an.car_side_hz(h, 4) for h in heights])
    vert = np.array([an.vertical_hz(h) for h in heights])
    if sway_hz is None:
        sw = case.scenario.sway
        sway_hz = (sw.in_plane.freq_hz, sw.out_of_plane.freq_hz)
    names = an.section_names
    crossings: list[Crossing] = []
    for p, plane in enumerate(PLANES):
        fs = sway_hz[p]
        for i, name in enumerate(names):
            for k in range(n):
                curve = sec[:, p, i, k]
                for h, _ in _crossings_of(heights, curve, fs):
                    crossings.append(Crossing(name, plane, k + 1, h, fs, "primary", fs))
                for h, _ in _crossings_of(heights, 2.0 * curve, fs):
                    crossings.append(Crossing(name, plane, k + 1, h, fs / 2.0, "parametric", fs))
                for v in range(3):
                    for h, _ in _crossings_of(heights, 2.0 * curve - vert[:, v], 0.0):
                        fv = float(np.interp(h, heights, vert[:, v]))
                        if abs(fv - fs) <= 0.1 * fs:
                            crossings.append(Crossing(name, plane, k + 1, h, fv / 2.0, "autoparametric", fs))
    crossings.sort(key=lambda c: (c.car_height_m, c.section, c.plane, c.mode))
    return ResonanceMap(heights, sec, car, vert, (float(sway_hz[0]), float(sway_hz[1])), crossings, speed_m_s)


def floors_to_avoid(rmap: ResonanceMap, floors_m: tuple[float, ...], band_m: float = 5.0) -> list[float]:
    """Floors within ``band_m`` of a primary or parametric crossing (where a parked car would resonate)."""
    risky = [c.car_height_m for c in rmap.crossings if c.kind in ("primary", "parametric")]
    return [f for f in floors_m if any(abs(f - h) <= band_m for h in risky)]
