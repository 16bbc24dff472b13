"""What a case's building sway means: amplitude, frequency, peak acceleration, against comfort criteria.

Occupant-comfort criteria for wind-induced motion of tall buildings are stated as
peak horizontal accelerations at the building's sway frequencies (0.1–1 Hz):

- ISO 10137:2007, *Bases for design of structures — Serviceability of buildings and
  walkways against vibration*, Annex D (curves for a 1-year return period, offices
  above residences), and its predecessor ISO 6897:1984;
- the criteria widely used in North American practice for a 10-year return period,
  about 10–15 milli-g (0.10–0.15 m/s²) for residences and 20–25 milli-g
  (0.20–0.25 m/s²) for offices (Isyumov 1993; summarised in the CTBUH monograph
  *Wind-Induced Motion of Tall Buildings: Designing for Habitability*, and by
  Burton, Kwok and Abdelrazaq, Int. J. High-Rise Buildings 4(1), 2015).

This module takes the band 0.05–0.25 m/s² (5–25 milli-g) as "typical comfort
limits": the low end is where most people begin to perceive the motion, the high end
the office limit of the 10-year criteria. It is a yardstick for the size of the
sway, not a design check (the return periods and the rms/peak conventions differ
between the documents).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from liftsim_ros.physics.config import LiftCase

#: typical comfort limits on peak horizontal acceleration (m/s²): perception .. office, 10-year (see module doc)
COMFORT_LOW_M_S2 = 0.05
COMFORT_HIGH_M_S2 = 0.25
G_M_S2 = 9.80665


@dataclass(frozen=True)
class PlaneSway:
    plane: str
    amplitude_m: float
    freq_hz: float

    @property
    def peak_acc_m_s2(self) -> float:
        """Peak acceleration of a harmonic sway, (2 pi f)^2 A."""
        return (2.0 * math.pi * self.freq_hz) ** 2 * self.amplitude_m

    def amplitude_at(self, acc_m_s2: float) -> float:
        """The amplitude (m) whose peak acceleration at this frequency is ``acc_m_s2``."""
        w2 = (2.0 * math.pi * self.freq_hz) ** 2
        return acc_m_s2 / w2 if w2 > 0 else math.inf


def case_sway(case: LiftCase, scale: float = 1.0) -> list[PlaneSway]:
    """The case's machine-room sway per plane, amplitudes times ``scale`` (harmonic amplitudes, or
    for a stochastic sway its rms times the sqrt(2) of a sine with the same rms)."""
    sp = case.scenario.sway
    out = []
    for plane, h, rms in (
        ("in-plane", sp.in_plane, sp.rms_in_plane_m),
        ("out-of-plane", sp.out_of_plane, sp.rms_out_of_plane_m),
    ):
        amp = h.amplitude_m if sp.kind == "harmonic" else math.sqrt(2.0) * rms
        out.append(PlaneSway(plane, scale * amp, h.freq_hz))
    return out


def sway_statement(case: LiftCase, scale: float = 1.0) -> list[str]:
    """Console lines: the sway, its peak acceleration against the comfort band, and a scale that meets it."""
    planes = case_sway(case, scale)
    sp = case.scenario.sway
    height = case.installation.geometry.sheave_height_m
    name = case.installation.name
    what = "the thesis's design case" if name == "thesis-highrise" else f"case {name}"
    scaled = f" x {scale:g} (--sway-scale)" if scale != 1.0 else ""
    lines = [
        f"sway: {sp.kind} machine-room motion of {what}{scaled}, at {height:.0f} m: "
        + "; ".join(f"{p.plane} {p.amplitude_m:.3f} m at {p.freq_hz:.2f} Hz" for p in planes)
    ]
    worst = max(planes, key=lambda p: p.peak_acc_m_s2)
    a = worst.peak_acc_m_s2
    if a <= 0.0:
        lines.append("  the building is at rest: no sway")
        return lines
    ratio = a / COMFORT_HIGH_M_S2
    if ratio >= 2.0:
        judgement = f"{ratio:.0f}x the upper limit, far beyond what occupants accept: a storm case"
    elif ratio > 1.0:
        judgement = f"{ratio:.1f}x the upper limit: beyond what occupants accept"
    elif a >= COMFORT_LOW_M_S2:
        judgement = "inside the band: perceptible, within office limits"
    else:
        judgement = "below the band: hardly perceptible"
    lines.append(
        f"  peak acceleration {a:.3f} m/s^2 ({1000 * a / G_M_S2:.0f} milli-g, {worst.plane}); typical comfort limits "
        f"for building sway are {COMFORT_LOW_M_S2:.2f}-{COMFORT_HIGH_M_S2:.2f} m/s^2 (perception to the office limit;"
        f" ISO 10137:2007 Annex D, the 10-year criteria of North American practice): {judgement}"
    )
    if a > COMFORT_HIGH_M_S2:
        s = scale * COMFORT_HIGH_M_S2 / a
        lines.append(
            f"  the upper comfort limit is {worst.amplitude_at(COMFORT_HIGH_M_S2):.3f} m at {worst.freq_hz:.2f} Hz: "
            f"rerun with --sway-scale {s:.3g} to see the ropes in a building at that limit"
        )
    return lines


__all__ = ["COMFORT_HIGH_M_S2", "COMFORT_LOW_M_S2", "PlaneSway", "case_sway", "sway_statement"]
