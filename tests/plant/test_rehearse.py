"""Plant.rehearse (the loop's warm-up) runs the device code and changes nothing."""

from __future__ import annotations

import pytest

from auxhil.config import load_config
from auxhil.plant.plant import build_plant


def _inputs(k: int) -> dict[str, float]:
    return {
        "engine_speed_rpm": 800.0 + 5.0 * k,  # a ramp: the belt's acceleration is not zero
        "ac_clutch": 1.0 if k > 20 else 0.0,
        "ac_duty": 0.2 + 0.004 * k,
        "electrical_load_w": 600.0 if k < 100 else 1800.0,
        "pump_valve_duty": 0.5,
        "steering_torque_nm": 3.0,
        "alternator_setpoint_v": 99.0,  # out of range: clamped and counted by step, not by rehearse
    }


@pytest.mark.parametrize("rehearsals", [1, 3])
def test_rehearsing_before_every_step_leaves_outputs_states_and_counters_unchanged(rehearsals: int) -> None:
    config = load_config()
    plain = build_plant(config, "hil")
    warmed = build_plant(config, "hil")
    warmed.rehearse()  # before the first step: nothing to run on
    for k in range(200):
        for _ in range(rehearsals):
            warmed.rehearse()
        assert warmed.step(_inputs(k)) == plain.step(_inputs(k)), k
    assert warmed.states == plain.states
    assert warmed.tick == plain.tick == 200
    assert warmed.counters == plain.counters
    assert plain.counters.clamped["alternator_setpoint_v"] == 200
