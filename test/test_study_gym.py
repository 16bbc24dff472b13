"""The gym-style API: reset/step over the contract's observations and the drive's actions."""

from __future__ import annotations

import numpy as np
import pytest

from liftsim_ros.errors import ConfigError
from liftsim_ros.study.gym_api import LiftSwayEnv

STORM = {"freq_hz": [0.2, 0.18], "damping_ratio": 0.015, "seed": 1, "response": {"rms_ref_m": [0.01, 0.01]}}


def test_reset_step_hold_then_serve():
    env = LiftSwayEnv.from_files("config/highrise.yaml", STORM, {"period": "up_peak", "arrival_rate_per_h": 3600.0},
                                 duration_s=14.0, control_period_s=2.0)  # fmt: skip
    obs, _info = env.reset(seed=5)
    assert set(obs) >= {"car", "sway_estimate", "rope_worst_m", "impact_margin_m", "impact_level", "resonance_level"}
    assert obs["rope_worst_m"].shape == (2, 4) and obs["sway_estimate"].shape == (5,)
    for _ in range(3):  # hold: the car stays at the lobby whatever the calls
        obs, _reward, terminated, _truncated, _info = env.step({"hold": True})
        assert obs["car"][0] == 0.0 and not terminated
    assert obs["t_s"][0] == pytest.approx(6.0)
    total = 0.0
    while not terminated:
        obs, reward, terminated, _truncated, _info = env.step({"speed_limit_m_s": 4.0})
        total += reward
    assert obs["t_s"][0] == pytest.approx(14.0)
    res = env.result()
    assert res.passengers and any(np.isfinite(p.t_board_s) for p in res.passengers)
    assert np.all(np.isfinite(obs["rope_worst_m"]))
    with pytest.raises(ConfigError, match=r"the case has ended"):
        env.step({})


def test_bad_actions_name_the_field():
    env = LiftSwayEnv.from_files("config/highrise.yaml", STORM, {}, duration_s=5.0)
    env.reset()
    with pytest.raises(ConfigError, match=r"action\.speed_limit_m_s"):
        env.step({"speed_limit_m_s": -1.0})
    with pytest.raises(ConfigError, match=r"action\.park_floor_m"):
        env.step({"park_floor_m": 13.0})
    with pytest.raises(ConfigError, match=r"action\.brake"):
        env.step({"brake": True})
