"""The mil pump's written-out seal step equals its readable numpy step.

Tolerance: the outputs rtol 1e-12 (atol 1e-12), the seal pressures of the state rtol 1e-11 (atol 1e-6 Pa).
numpy's log/cos/sin and ``np.interp`` round differently from ``math`` in the last bit and ``np.dot`` sums
pairwise; the implicit seal step contracts, so those bits do not grow: over these 1500 steps the outputs
differ by at most 2e-15 and the seal pressures by 1.7e-12, relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil.devices.pump import PumpMil
from auxhil.plant.base import SHAFT_SPEED

from .pump_helpers import DEFAULT, params, zero_lap


@pytest.mark.parametrize("vanes", [9, 10, 12])  # odd: all seals; even: one chamber, copied (milscalar doc)
def test_the_written_out_step_follows_the_numpy_step(vanes: int) -> None:
    p = params(**zero_lap(vanes)) if vanes != DEFAULT.vanes else DEFAULT
    fast = PumpMil(p, 0.5)
    slow = PumpMil(p, 0.5, written_out=False)
    assert fast._scalar is not None and slow._scalar is None
    xf, xs = fast.initial_state(), slow.initial_state()
    h = 2e-5
    for k in range(1500):
        t = k * h
        u = {SHAFT_SPEED: 150.0 + 500.0 * math.sin(3.0 * t) ** 2,  # 1 to 3 substeps per step
             "pump_valve_duty": 0.5 + 0.5 * math.sin(20.0 * t), "steering_torque_nm": 8.0 * math.sin(7.0 * t)}
        if k == 700:
            u[SHAFT_SPEED] = 0.0  # a standing step
        xf, yf = fast.step(t, h if k % 7 else 1e-3, xf, u)  # now and then a long step of many substeps
        xs, ys = slow.step(t, h if k % 7 else 1e-3, xs, u)
        assert_allclose(xf.seal_pressure_pa, xs.seal_pressure_pa, rtol=1e-11, atol=1e-6)
        assert_allclose(xf.angle_rad, xs.angle_rad, rtol=1e-12, atol=1e-12)
        for name in yf:
            assert_allclose(yf[name], ys[name], rtol=1e-12, atol=1e-12, err_msg=f"{name} step {k}")
    assert not xf.seal_pressure_pa.flags.writeable
    assert np.ptp(xf.seal_pressure_pa) > 1e5  # the seals carry different pressures: the test saw the ports
