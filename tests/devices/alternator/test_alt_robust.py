"""Any input within the physical ranges, however it jumps, gives finite, in-range outputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED, is_finite_state
from auxhil.signals import INPUTS, OUTPUTS, RPM_TO_RAD_S

from .alt_helpers import model


@pytest.mark.parametrize(("fidelity", "h"), [("hil", 1.6e-3), ("mil", 1.6e-4)])
@pytest.mark.parametrize("seed", [1, 2])
def test_random_jumping_inputs_stay_finite(fidelity: str, h: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = model(fidelity)
    x = m.initial_state()
    u: dict[str, float] = {}
    for tick in range(3000):
        if tick % 50 == 0:  # a new random input set every 50 steps
            u = {name: float(rng.uniform(INPUTS[name].minimum, min(INPUTS[name].maximum, 1e3)))
                 for name in m.inputs}
            if rng.random() < 0.2:
                u["alternator_lin_age_s"] = math.inf  # the master has gone for good
            u[SHAFT_SPEED] = float(rng.choice([0.0, rng.uniform(0.0, 24000.0)])) * RPM_TO_RAD_S
            u[SHAFT_ACCEL] = 0.0
        x, y = m.step(tick * h, h, x, u)
        assert is_finite_state(x)
        assert all(math.isfinite(v) for v in y.values()), y
        assert 0.0 <= y["alt_duty"] <= 1.0
        assert 0.0 <= y["battery_soc"] <= 1.0
        assert y["alt_exc_current_a"] >= 0.0
    assert set(y) >= {n for n in OUTPUTS if n.startswith(("alt_", "battery_"))}
