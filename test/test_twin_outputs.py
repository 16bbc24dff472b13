"""The middleware-free outputs layer (issue 10.1, 10.3): what a tick of the core publishes, and the car
vibration record the ISO 18738-1 weightings need."""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.batch.runner import BatchOptions, case_plan, case_sway
from liftsim_ros.errors import NonFiniteStateError
from liftsim_ros.outputs.twin import TWIN_TOPICS, TwinOutputs, TwinOutputSettings
from liftsim_ros.physics.config import LiftCase, default_case_path, load_lift_case
from liftsim_ros.physics.twin_core import PlanProfile, TwinCore


@pytest.fixture(scope="module")
def case() -> LiftCase:
    return load_lift_case(default_case_path()).with_options(n_modes=2)


def _core(case: LiftCase, method: str, rate_hz: float = 256.0) -> TwinCore:
    plan = PlanProfile.from_profile(case_plan(case, 0.2))
    return TwinCore(case, case_sway(case, BatchOptions(), 10.0), plan, 0.0, 0.02, 11, moving=True, method=method,
                    vibration_rate_hz=rate_hz)  # fmt: skip


@pytest.mark.parametrize("method", ["modal", "midpoint"])
def test_vibration_is_a_uniform_grid_that_agrees_with_the_ticks(case: LiftCase, method: str) -> None:
    """256 Hz samples on the grid k/256 s, none twice, none missing, across 100 Hz ticks; where a grid time
    is a tick time the sample is the car acceleration the tick publishes on /twin/car/imu."""
    core = _core(case, method)
    times, acc = [], []
    at_ticks = {}
    for k in range(1, 201):  # 2 s of 100 Hz ticks
        core.advance_to(k / 100.0)
        snap = core.snapshot()
        t, a = core.take_vibration()
        times += list(t)
        acc += list(a)
        at_ticks[round(k / 100.0, 9)] = snap.car_acc_m_s2
    t = np.array(times)
    assert np.allclose(np.diff(t), 1.0 / 256.0, rtol=0, atol=1e-12)
    assert t[0] == pytest.approx(1.0 / 256.0) and t[-1] == pytest.approx(512 / 256.0)
    a = np.array(acc)
    shared = [(i, at_ticks[round(float(tk), 9)]) for i, tk in enumerate(t) if round(float(tk), 9) in at_ticks]
    assert len(shared) == 8  # 0.25, 0.5, ... 2.0 s
    for i, ref in shared:
        np.testing.assert_allclose(a[i], ref, rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(a)) and np.ptp(a[:, 2]) > 0.1  # the car accelerates away: the record moves


def test_vibration_off_by_default_and_rate_validated(case: LiftCase) -> None:
    core = _core(case, "modal", rate_hz=0.0)
    core.advance_to(0.5)
    core.snapshot()
    t, a = core.take_vibration()
    assert t.size == 0 and a.shape == (0, 3)
    with pytest.raises(ValueError, match="vibration_rate_hz"):
        _core(case, "modal", rate_hz=-1.0)


def test_tick_publishes_the_contract_topics_at_their_rates(case: LiftCase) -> None:
    core = _core(case, "modal")
    out = TwinOutputs(case, TwinOutputSettings(rate_hz=100.0, slow_rate_hz=10.0))
    topics: dict[str, int] = {}
    for k in range(1, 101):
        core.advance_to(k / 100.0)
        for topic, t_ns, _ in out.tick(core):
            topics[topic] = topics.get(topic, 0) + 1
            assert t_ns > 0
    assert set(topics) <= set(TWIN_TOPICS)
    assert topics["/twin/rope/modal_state"] == topics["/twin/car/imu"] == 100
    assert topics["/twin/rope/envelope"] == topics["/twin/rope/frequencies"] == topics["/twin/rope/markers"] == 10
    assert topics["/twin/car/vibration"] == 256
    assert out.health.ticks == 100


def test_non_finite_output_publishes_nothing(case: LiftCase) -> None:
    core = _core(case, "modal")
    core.advance_to(0.1)
    core.stepper.q[0] = np.nan
    with pytest.raises(NonFiniteStateError):
        TwinOutputs(case).tick(core)
