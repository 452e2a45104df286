"""The mil compressor at its own step (set by its speed) against stepping it every 20 us tick.

``mil_max_step_s`` (20 us) is the step at the top speed of 5250 rpm: 0.63 deg
of shaft.  At its own step the compressor runs every ``k`` ticks of the 20 us
mil grid, ``k`` the ticks that angle takes at its shaft speed (at most 0.1 ms).
Its torque is the instantaneous one at each step's start and its masses follow
the polytropes exactly over any sweep, so what changes is where the torque is
sampled, and the explicit blow-by and clutch steps.  Tolerances, over whole
revolutions at engine speeds where ``k`` is 2 to 5:

* mean pulley torque, mean mass flow, mean indicated power (the cycle's work):
  2e-3; each is an average of samples spaced ``k`` times wider over a cycle
  whose instantaneous torque swings by half its mean (measured 2.5e-4 at
  800 rpm, 9e-5 at 1500 rpm);
* the torque's range (the in-cycle swing): 1 %, the peaks sampled every
  0.5-0.63 deg instead of every 0.13-0.25 deg (measured 0.3 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil.config import load_config
from auxhil.devices.compressor import Compressor
from auxhil.devices.compressor.model import MIL_MAX_HOLD_S, MIL_TOP_SPEED_RPM
from auxhil.plant.base import MultiRate
from auxhil.plant.plant import Plant
from auxhil.signals import RPM_TO_RAD_S

from .compressor_helpers import RATIO, params

H = 2e-5
NAMES = ("ac_torque_nm", "ac_mass_flow_kg_s", "ac_indicated_power_w")


def _plant(own_step: bool) -> Plant:
    model = Compressor(params(losses=True), "mil")
    if not own_step:  # the reference: every tick, the step the top speed needs
        model.max_step_angle_rad = math.inf
        model.max_step_s = H
    return Plant(load_config(), [model], H, "mil")


def _run(plant: Plant, engine_rpm: float, revs: int = 4) -> dict[str, np.ndarray]:
    """Outputs over ``revs`` compressor revolutions after 0.3 s of engaging and settling."""
    u = {"engine_speed_rpm": engine_rpm, "ac_clutch": 1.0, "ac_duty": 0.8}
    for _ in range(round(0.3 / H)):
        plant.step(u)
    w = engine_rpm * RATIO * RPM_TO_RAD_S
    n = round(revs * 2 * math.pi / w / H)
    rows = [plant.step(u) for _ in range(n)]
    return {name: np.array([r[name] for r in rows]) for name in NAMES}


@pytest.mark.parametrize("engine_rpm", [800.0, 1500.0])
def test_own_step_follows_every_tick(engine_rpm: float) -> None:
    w = engine_rpm * RATIO * RPM_TO_RAD_S
    own = _plant(True)
    k = own.schedules[0].divider_at(w, H)
    assert 2 <= k <= 5  # the test runs where the step is longer than the tick
    new = _run(own, engine_rpm)
    ref = _run(_plant(False), engine_rpm)
    for name in NAMES:
        assert_allclose(new[name].mean(), ref[name].mean(), rtol=2e-3, err_msg=name)
    assert_allclose(np.ptp(new["ac_torque_nm"]), np.ptp(ref["ac_torque_nm"]), rtol=0.01)


def test_the_angle_bound_is_the_top_speed_step() -> None:
    model = Compressor(params(), "mil")
    assert_allclose(math.degrees(model.max_step_angle_rad), 0.63, atol=0.005)
    sched = MultiRate.for_model(model, H)
    top = MIL_TOP_SPEED_RPM * RPM_TO_RAD_S
    assert sched.divider_at(top, H) == 1
    assert sched.divider_at(0.0, H) == round(MIL_MAX_HOLD_S / H)
    for w in (50.0, 150.0, 300.0, 500.0):
        k = sched.divider_at(w, H)
        assert w * k * H <= model.max_step_angle_rad * (1 + 1e-12)  # never more than the angle bound
        assert k == sched.max_divider or w * (k + 1) * H > model.max_step_angle_rad  # and as long as it allows
    assert Compressor(params(), "hil").max_step_angle_rad == math.inf  # hil: the frame, unchanged
