"""The mil pump at its own step against a fine-step reference.

On the plant's 20 us mil grid the pump updates its seals every 0.5-1 deg of
shaft (``PumpMil`` with ``own_step``) instead of on every step; the
reference updates them on every step with substeps of at most 0.05 deg.
Tolerances:

* cycle-mean torque (the hydraulic work per radian, the energy balance):
  5e-4; the seal step passes each seal's swept volume to second order in
  the substep angle, measured 1.4e-4 at 380 rad/s;
* RMS of the torque ripple about its mean: 3 %; the ripple (1.5 % of the
  mean torque) is sampled every 0.5-1 deg instead of every step, and its
  port-edge transients are resolved to that angle (measured 2.1 % at 380
  rad/s, 0.8 % at 100 and 250 rad/s);
* every seal stays between the cavitation and the relief pressure.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil.devices.pump import PumpMil, PumpParams
from auxhil.devices.pump.mil import MAX_HOLD_S
from auxhil.plant.base import SHAFT_SPEED

from .pump_helpers import DEFAULT, params

H = 2e-5  # the default runtime.mil_step_s


def _run(p: PumpParams, w: float, own_step: bool, revs: int = 2) -> tuple[np.ndarray, float, float]:
    """Torque samples over ``revs`` revolutions after one of warm-up; lowest and highest seal pressure."""
    model = PumpMil(p, 0.5, own_step=own_step)
    per_rev = round(2 * math.pi / w / H)
    x = model.initial_state()
    u = {SHAFT_SPEED: w, "pump_valve_duty": 0.5, "steering_torque_nm": 2.0}
    torque = []
    lo, hi = math.inf, -math.inf
    for k in range((1 + revs) * per_rev):
        x, y = model.step(k * H, H, x, u)
        if k >= per_rev:
            torque.append(y["pump_torque_nm"])
            lo = min(lo, float(x.seal_pressure_pa.min()))
            hi = max(hi, float(x.seal_pressure_pa.max()))
    return np.array(torque), lo, hi


def _ripple_rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - a.mean()) ** 2)))


@pytest.mark.parametrize("w", [100.0, 250.0, 380.0])
def test_own_step_follows_a_fine_step_reference(w: float) -> None:
    ref, _, _ = _run(params(mil_max_angle_step_deg=0.05), w, own_step=False)
    new, lo, hi = _run(DEFAULT, w, own_step=True)
    assert len(new) == len(ref)
    assert_allclose(new.mean(), ref.mean(), rtol=5e-4)
    assert _ripple_rms(ref) > 0.01 * ref.mean()  # there is a ripple to compare
    assert_allclose(_ripple_rms(new), _ripple_rms(ref), rtol=0.03)
    assert DEFAULT.cavitation_pressure_bar * 1e5 <= lo
    assert hi <= DEFAULT.relief_pressure_bar * 1e5 * 1.05  # the relief caps p_r; a seal's overshoot is its orifice drop


def test_seals_wait_for_half_the_largest_angle() -> None:
    model = PumpMil(DEFAULT, 0.5)
    w = 100.0  # 0.115 deg per 20 us step: the seals are updated every 5th step (0.57 deg)
    x = model.initial_state()
    u = {SHAFT_SPEED: w, "pump_valve_duty": 0.5, "steering_torque_nm": 0.0}
    x, _ = model.step(0.0, H, x, u)  # the first step always updates (nothing held yet)
    updates = []
    for k in range(1, 21):
        before = x.angle_rad
        x, _ = model.step(k * H, H, x, u)
        if x.angle_rad != before:
            updates.append(k)
            assert x.lag_rad == 0.0 and x.lag_s == 0.0
    assert updates == [5, 10, 15, 20]
    # the rotor's angle is the seals' plus the lag: nothing of the shaft's turn is lost
    assert_allclose(math.fmod(x.angle_rad + x.lag_rad, 2 * math.pi), math.fmod(w * 21 * H, 2 * math.pi), rtol=1e-12)


def test_a_standing_pump_updates_its_seals_at_least_every_max_hold() -> None:
    model = PumpMil(DEFAULT, 0.5)
    x = model.initial_state()
    u = {SHAFT_SPEED: 0.0, "pump_valve_duty": 0.5, "steering_torque_nm": 0.0}
    updates = []
    for k in range(40):
        x, _ = model.step(k * H, H, x, u)
        if x.lag_s == 0.0:
            updates.append(k)
    gaps = np.diff(updates)
    assert len(gaps) >= 5 and np.all(gaps * H <= MAX_HOLD_S + H * (1 + 1e-9))
    assert np.all(gaps * H >= MAX_HOLD_S - H * (1 + 1e-9))
