"""The mil pump as a device model: friction, purity, substeps, standstill, the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.config import load_config
from auxhil.devices.pump import PumpHil, PumpMil
from auxhil.plant.base import SHAFT_SPEED
from auxhil.plant.plant import build_plant

from .pump_helpers import fixed_pressure, run_mil


def _u(w: float, duty: float = 1.0, steer: float = 0.0) -> dict[str, float]:
    return {SHAFT_SPEED: w, "pump_valve_duty": duty, "steering_torque_nm": steer}


def test_friction_torque_grows_with_speed_squared_and_matches_the_hil_mean() -> None:
    p = fixed_pressure(20.0, pressure_model="profile", friction_coefficient=0.08)
    means = []
    for w in (150.0, 300.0, 600.0):
        run = run_mil(p, w, revs=1)
        means.append(run.friction_nm.mean())
        np.testing.assert_allclose(run.friction_nm.mean(), PumpHil(p, 1.0).friction_k * w * w, rtol=1e-3)
    np.testing.assert_allclose([means[1] / means[0], means[2] / means[1]], [4.0, 4.0], rtol=1e-3)


def test_friction_adds_to_the_shaft_torque() -> None:
    on = fixed_pressure(20.0, pressure_model="profile", friction_coefficient=0.08)
    off = fixed_pressure(20.0, pressure_model="profile", friction_coefficient=0.0)
    w = 500.0
    run_on, run_off = run_mil(on, w, revs=1), run_mil(off, w, revs=1)
    np.testing.assert_allclose(run_on.torque_nm - run_off.torque_nm, run_on.friction_nm, rtol=1e-9, atol=1e-12)
    assert run_on.friction_nm.min() > 0.0


def test_step_is_pure() -> None:
    model = PumpMil(fixed_pressure(30.0), 1.0)
    x0 = model.initial_state()
    h = 2e-5
    for k in range(50):
        x0, _ = model.step(k * h, h, x0, _u(300.0))
    before = x0.seal_pressure_pa.copy()
    xa, ya = model.step(0.0, h, x0, _u(300.0))
    xb, yb = model.step(0.0, h, x0, _u(300.0))
    np.testing.assert_array_equal(x0.seal_pressure_pa, before)
    assert ya == yb
    np.testing.assert_array_equal(xa.seal_pressure_pa, xb.seal_pressure_pa)


def test_one_long_step_equals_its_internal_substeps() -> None:
    # 1.6 ms at 600 rad/s = 55 deg: substepped at <= 1 deg inside the model
    model = PumpMil(fixed_pressure(30.0), 1.0)
    x = model.initial_state()
    w, h = 600.0, 0.0016
    n = math.ceil(w * h / math.radians(model.params.mil_max_angle_step_deg))
    x_long, y_long = model.step(0.0, h, x, _u(w))
    x_short = x
    for k in range(n):
        x_short, y_short = model.step(k * h / n, h / n, x_short, _u(w))
    np.testing.assert_allclose(x_long.seal_pressure_pa, x_short.seal_pressure_pa, rtol=1e-9, atol=1e-3)
    np.testing.assert_allclose(x_long.angle_rad, x_short.angle_rad, rtol=1e-12)
    np.testing.assert_allclose(y_long["pump_torque_nm"], y_short["pump_torque_nm"], rtol=1e-9)


@pytest.mark.parametrize("w", [0.0, -3.0, float("nan")])
def test_standing_pump_is_finite_and_relaxes_to_no_torque(w: float) -> None:
    model = PumpMil(fixed_pressure(30.0), 1.0)
    x = model.initial_state()
    for k in range(200):  # spin up and pressurise
        x, _ = model.step(k * 2e-5, 2e-5, x, _u(300.0))
    for k in range(50):
        x, y = model.step(k * 1e-3, 1e-3, x, _u(w))
        assert all(math.isfinite(v) for v in y.values())
    assert abs(y["pump_torque_nm"]) < 1e-6
    assert y["pump_pressure_bar"] == 0.0


def test_mil_plant_runs_the_default_config() -> None:
    config = load_config()
    plant = build_plant(config, "mil")
    assert any(isinstance(d, PumpMil) for d in plant.devices)
    torques = []
    for _ in range(1000):  # 20 ms at the 20 us mil step
        out = plant.step({"engine_speed_rpm": 1000.0, "pump_valve_duty": 1.0, "steering_torque_nm": 4.0})
        assert all(math.isfinite(v) for v in out.values())
        torques.append(out["pump_torque_nm"])
    assert min(torques[-200:]) > 0.0


@pytest.mark.parametrize("w", [5e4, 1e7, float("inf")])
def test_absurd_speed_neither_hangs_nor_crashes(w: float) -> None:
    # bounded work per step, finite results; an infinite speed is no valid speed (standing)
    model = PumpMil(fixed_pressure(30.0), 1.0)
    x, y = model.step(0.0, 0.0016, model.initial_state(), _u(w))
    assert all(math.isfinite(v) for v in y.values())
    assert np.all(x.seal_pressure_pa >= model.cavitation_pa)
