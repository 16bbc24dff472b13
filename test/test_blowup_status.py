"""The growth sentinel on the twin's status (issue 14.5): a flagged energy balance is a WARN in
``/diagnostics`` (``liftsim/twin``) with the sentinel's figures as key-values."""

from __future__ import annotations

from liftsim_ros.levels import WARN
from liftsim_ros.outputs.twin import TwinHealth
from liftsim_ros.physics.config import LiftCase, parse_case
from liftsim_ros.physics.kinematics import Stationary
from liftsim_ros.physics.sway import HarmonicSway
from liftsim_ros.physics.twin_core import TwinCore


def test_flagged_balance_is_a_warning(highrise_dict):
    case = parse_case(highrise_dict, "test")
    assert isinstance(case, LiftCase)
    core = TwinCore(case, HarmonicSway(0.1, 0.3, 0.0, 0.25), Stationary(84.0), moving=False, method="modal")
    core.advance_to(1.0)
    health = TwinHealth(mode="batch")
    level, message, values = health.status(core, 0.0)
    assert values["energy_balance_steps_checked"] > 0
    assert values["energy_balance_steps_flagged"] == 0
    assert "energy balance" not in message
    core.stepper.balance.flagged = 3  # what 'flag' mode books for steps it kept above the allowance
    level, message, values = health.status(core, 0.0)
    assert level == WARN and "energy balance: 3 steps" in message
    assert values["energy_balance_steps_flagged"] == 3
