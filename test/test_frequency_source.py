"""One source of frequencies (issue 14.6): /twin/rope/frequencies publishes the model's own
eigenfrequencies, the resonance map's computation, at the car's current height.

- the table (physics/frequency_table.py) equals a direct eigen-solution at heights between its
  nodes (random, and the 12 m rope at the top of the travel) to 1e-6;
- the twin's snapshot (what the live node and the batch runner both publish) equals the
  resonance map at the same height to 1e-4, parked at a map height and during a trip;
- a batch run's /twin/rope/frequencies messages equal the map's frequencies at the car height of
  their stamp to 1e-4 (batch and live publish through the same outputs component).
"""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.batch.runner import BatchOptions, case_plan, simulate
from liftsim_ros.io.twin_msgs import frequencies_from_msg
from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.frequency_table import SectionFrequencyTable, section_frequency_table
from liftsim_ros.physics.kinematics import DriveLimits, SCurveTrip, Stationary
from liftsim_ros.physics.modes import FrequencyAnalyser, resonance_map
from liftsim_ros.physics.sway import HarmonicSway
from liftsim_ros.physics.twin_core import TwinCore


def _case(d: dict) -> LiftCase:
    case = parse_case(d, "test")
    assert isinstance(case, LiftCase)
    return case


def test_table_equals_direct_eigen_solution(highrise_dict):
    an = FrequencyAnalyser(_case(highrise_dict))
    table = SectionFrequencyTable(an)
    heights = np.concatenate([np.random.default_rng(7).uniform(0.0, 236.0, 12), [0.4, 235.6, 236.0]])
    worst = max(float(np.abs(table.hz(h) / an.section_hz(h) - 1.0).max()) for h in heights)
    print(f"frequency table vs direct eigen-solution: worst relative {worst:.1e}")
    assert worst < 1e-6


def test_parked_twin_publishes_the_map(highrise_dict):
    """Car parked at 84 m, a node of the map's default grid (237 heights, 1 m apart)."""
    case = _case(highrise_dict)
    rmap = resonance_map(case)
    k = int(np.argmin(np.abs(rmap.heights_m - 84.0)))
    assert rmap.heights_m[k] == pytest.approx(84.0)
    core = TwinCore(case, HarmonicSway(0.1, 0.3, 0.0, 0.25), Stationary(84.0), moving=False)
    core.advance_to(0.5)
    snap = core.snapshot()
    rel = np.abs(snap.freq_hz / rmap.section_hz[k] - 1.0).max()
    print(f"parked at 84 m: twin vs map max relative {rel:.1e}")
    assert rel < 1e-4


def test_travelling_twin_publishes_the_map_at_its_height(highrise_dict):
    case = _case(highrise_dict)
    an = FrequencyAnalyser(case)
    trip = SCurveTrip.plan(10.0, 230.0, DriveLimits(6.0, 1.0, 1.5), t0_s=1.0)
    core = TwinCore(case, HarmonicSway(0.1, 0.3, 0.0, 0.25), trip, moving=True)
    worst = 0.0
    for t in (5.0, 20.0, 38.0, trip.t_end_s):
        core.advance_to(t)
        snap = core.snapshot()
        h = float(snap.car[0])
        worst = max(worst, float(np.abs(snap.freq_hz / an.section_hz(h) - 1.0).max()))
    print(f"travelling: twin vs map at the car height, max relative {worst:.1e}")
    assert worst < 1e-4


@pytest.mark.slow
def test_batch_frequencies_equal_the_map(highrise_dict):
    highrise_dict["scenario"]["trip"].update({"kind": "trip", "start_m": 20.0, "target_m": 220.0})
    case = _case(highrise_dict)
    opts = BatchOptions(duration_s=12.0, forecast=False)
    got: list[tuple[int, object]] = []

    def emit(topic: str, t_ns: int, msg: object) -> None:
        if topic == "/twin/rope/frequencies":
            got.append((t_ns, msg))

    simulate(case, opts, emit)
    assert len(got) > 10
    plan = case_plan(case, opts.start_delay_s)
    an = FrequencyAnalyser(case)
    table = section_frequency_table(case)
    worst = 0.0
    for t_ns, msg in got[:: max(1, len(got) // 8)]:
        vals = frequencies_from_msg(msg)  # type: ignore[arg-type]
        h = float(plan.sample(t_ns * 1e-9)[0])
        direct = an.section_hz(h)
        worst = max(worst, float(np.nanmax(np.abs(np.asarray(vals.rope_hz) / direct - 1.0))))
        assert np.allclose(table.hz(h), direct, rtol=1e-6)
    print(f"batch /twin/rope/frequencies vs map at the car height: max relative {worst:.1e}")
    assert worst < 1e-4
