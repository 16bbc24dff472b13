"""The model's own rope frequencies along the travel, tabulated once and interpolated.

One source of frequencies for the resonance map (:func:`~liftsim_ros.physics.modes.resonance_map`)
and the live twin (``/twin/rope/frequencies``): the eigenfrequencies of every section's
Galerkin block with both ends held, car parked (:meth:`FrequencyAnalyser.section_hz`), at
``n_heights`` car positions from 0 to the travel.

Interpolated is f · L (the section length L(h) is exact at any height from the shaft
geometry): f · L = √(T/m)/2 · (Bessel factor) changes only with the tension along the travel,
so the interpolant (a cubic spline) is smooth where f itself (∝ 1/L, a 12 m rope at the top
of a 236 m travel) is not. With the default 25 heights the table equals a direct
eigen-solution to ~1e-8 (measured: 4.7e-9 with 30 heights, 1.4e-10 with 60;
test/test_frequency_source.py holds it to 1e-6). :func:`section_frequency_table` builds
one per case and process (~0.1 s) and keeps it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline

from liftsim_ros.physics.config import LiftCase
from liftsim_ros.physics.model import Array
from liftsim_ros.physics.modes import FrequencyAnalyser


class SectionFrequencyTable:
    """Section frequencies (Hz) at any car height: ``hz(h)`` has shape ``(2, 4, N)`` (plane, section, mode)."""

    def __init__(self, analyser: FrequencyAnalyser, n_heights: int = 25, n_freqs: int | None = None):
        if n_heights < 4:
            raise ValueError(f"n_heights = {n_heights!r}: must be >= 4")
        self.analyser = analyser
        travel = analyser.case.installation.geometry.travel_m
        self.heights_m = np.linspace(0.0, travel, n_heights)
        self.n_freqs = n_freqs or analyser.n_modes
        hz = np.array([analyser.section_hz(float(h), 0.0, self.n_freqs) for h in self.heights_m])  # (n_h, 2, 4, N)
        self.table_hz: Array = hz
        lengths = self._lengths(self.heights_m)  # (n_h, 4)
        self._spline = CubicSpline(self.heights_m, hz * lengths[:, None, :, None], axis=0)

    def _lengths(self, heights_m: Array) -> Array:
        shaft = self.analyser.shaft
        return np.array([shaft.lengths_m(float(h))[:4] for h in np.atleast_1d(heights_m)])

    def hz(self, height_m: float) -> Array:
        """Frequencies at car height ``height_m`` (inside the travel), shape ``(2, 4, N)``."""
        self.analyser.shaft.check_car_height(height_m, "car_height_m")
        lengths = self._lengths(np.array([height_m]))[0]
        out: Array = np.asarray(self._spline(height_m)) / lengths[None, :, None]
        return out


@lru_cache(maxsize=8)
def section_frequency_table(case: LiftCase) -> SectionFrequencyTable:
    """The (cached) frequency table of a case: what ``/twin/rope/frequencies`` publishes."""
    return SectionFrequencyTable(FrequencyAnalyser(case))
