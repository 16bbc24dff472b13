"""physics/ensemble.py: one call runs many sway scenarios on worker processes; each equals its single run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from liftsim_ros.physics.config import load_lift_case
from liftsim_ros.physics.ensemble import EnsembleSpec, random_scenarios, run_ensemble, run_scenario

ROOT = Path(__file__).resolve().parent.parent


def test_random_scenarios_in_range_and_reproducible():
    a = random_scenarios(20, seed=3, amp_m=(0.1, 0.5), freq_hz=(0.2, 0.4))
    assert a == random_scenarios(20, seed=3, amp_m=(0.1, 0.5), freq_hz=(0.2, 0.4))
    amps = np.array([[s.amp_in_plane_m, s.amp_out_of_plane_m] for s in a])
    freqs = np.array([[s.freq_in_plane_hz, s.freq_out_of_plane_hz] for s in a])
    assert np.all((amps >= 0.1) & (amps <= 0.5)) and np.all((freqs >= 0.2) & (freqs <= 0.4))
    assert len({s.amp_in_plane_m for s in a}) == 20
    with pytest.raises(ValueError, match="n = 0"):
        random_scenarios(0)
    with pytest.raises(ValueError, match="amp_m"):
        random_scenarios(3, amp_m=(0.5, 0.1))


@pytest.mark.slow
def test_ensemble_on_two_processes_equals_single_runs():
    """Three scenarios (N = 2) on 2 worker processes: every trajectory equal to the same scenario run on
    its own in this process, and different scenarios give different trajectories."""
    spec = EnsembleSpec(load_lift_case(ROOT / "config" / "highrise.yaml"), n_modes=2)
    scenarios = random_scenarios(3, seed=1)
    runs = run_ensemble(spec, scenarios, workers=2)
    assert [r.scenario for r in runs] == scenarios
    for sc, r in zip(scenarios, runs, strict=True):
        single = run_scenario(spec, sc)
        np.testing.assert_array_equal(r.q, single.q)
        assert r.steps == single.steps and r.sim_s == pytest.approx(single.sim_s)
    assert np.max(np.abs(runs[0].q - runs[1].q)) > 1e-3
    with pytest.raises(ValueError, match="workers = 0"):
        run_ensemble(spec, scenarios, workers=0)


def test_scenarios_sharing_one_model_build_equal_fresh_builds():
    """run_ensemble's chunks reuse one model build for their scenarios (the sway swapped in, the damping
    cache reset): each trajectory equal to the scenario run on a fresh build, in the scenarios' order."""
    spec = EnsembleSpec(load_lift_case(ROOT / "config" / "highrise.yaml"), n_modes=1)
    scenarios = random_scenarios(3, seed=5)
    runs = run_ensemble(spec, scenarios, workers=1)
    assert [r.scenario for r in runs] == scenarios
    for sc, r in zip(scenarios, runs, strict=True):
        np.testing.assert_array_equal(r.q, run_scenario(spec, sc).q)
