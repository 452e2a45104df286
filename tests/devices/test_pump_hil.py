"""The real-time pump: the simple model (4.36)-(4.39) on the configured geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auxhil.config import load_config
from auxhil.devices.pump import PumpHil
from auxhil.devices.pump.geometry import displacement_m3_rad
from auxhil.plant.base import SHAFT_SPEED
from auxhil.plant.plant import build_plant
from auxhil.signals import INPUTS, RPM_TO_RAD_S

from .pump_helpers import DEFAULT, params

#: the fastest pump shaft the belt can produce with the shipped ratio, rad/s
W_MAX = INPUTS["engine_speed_rpm"].maximum * RPM_TO_RAD_S * load_config().belt.pump_speed_ratio


def _u(w: float, duty: float = 1.0, steer: float = 0.0) -> dict[str, float]:
    return {SHAFT_SPEED: w, "pump_valve_duty": duty, "steering_torque_nm": steer}


@settings(max_examples=300, deadline=None)
@given(
    w=st.one_of(st.just(0.0), st.floats(0.0, W_MAX), st.floats(-100.0, 2 * W_MAX)),
    duty=st.floats(0.0, 1.0),
    steer=st.floats(INPUTS["steering_torque_nm"].minimum, INPUTS["steering_torque_nm"].maximum),
    valve=st.floats(0.0, 1.0),
    h=st.sampled_from([1e-5, 0.0016, 0.1]),
    friction=st.sampled_from([0.0, 0.1]),
)
def test_torque_is_finite_and_non_negative_over_the_whole_input_range(
    w: float, duty: float, steer: float, valve: float, h: float, friction: float
) -> None:
    model = PumpHil(params(friction_coefficient=friction), valve)
    x, y = model.step(0.0, h, model.initial_state(), _u(w, duty, steer))
    assert all(math.isfinite(v) for v in y.values()), y
    assert y["pump_torque_nm"] >= 0.0
    assert y["pump_pressure_bar"] >= 0.0
    assert y["pump_flow_l_min"] >= 0.0
    assert 0.0 <= x <= 1.0


@pytest.mark.parametrize("w", [0.0, -5.0, float("nan"), float("inf")])
def test_standing_pump_takes_no_torque(w: float) -> None:
    # zero speed, or no valid speed (the belt never reverses the pump)
    model = PumpHil(DEFAULT, 1.0)
    _, y = model.step(0.0, 0.0016, 1.0, _u(w, 1.0, 6.0))
    assert y["pump_torque_nm"] == 0.0
    assert y["pump_flow_l_min"] == 0.0


@pytest.mark.parametrize("w", [100.0, 400.0, 800.0])
@pytest.mark.parametrize("steer", [0.0, 3.0, 5.0])
def test_torque_is_hydraulic_power_over_efficiency_plus_friction(w: float, steer: float) -> None:
    # (4.38): eta T w = V_p w (p_r - p_l); plus the cycle-mean vane friction
    model = PumpHil(DEFAULT, 1.0)
    _, y = model.step(0.0, 0.0016, 1.0, _u(w, 1.0, steer))
    dp = (y["pump_pressure_bar"] - DEFAULT.intake_pressure_bar) * 1e5
    hydraulic_power = displacement_m3_rad(DEFAULT) * w * dp
    np.testing.assert_allclose(DEFAULT.efficiency * y["pump_static_torque_nm"] * w, hydraulic_power, rtol=1e-12)
    np.testing.assert_allclose(
        y["pump_torque_nm"], y["pump_static_torque_nm"] + y["pump_friction_torque_nm"], rtol=1e-12
    )


def test_friction_grows_with_speed_squared() -> None:
    model = PumpHil(DEFAULT, 1.0)
    f = [model.step(0.0, 0.0016, 1.0, _u(w))[1]["pump_friction_torque_nm"] for w in (150.0, 300.0, 600.0)]
    np.testing.assert_allclose([f[1] / f[0], f[2] / f[1]], [4.0, 4.0], rtol=1e-12)
    assert PumpHil(params(friction_coefficient=0.0), 1.0).friction_k == 0.0


def test_closing_the_valve_follows_the_solenoid_lag_in_the_plant() -> None:
    config = load_config(overrides={"pump.relief_pressure_bar": 200.0})
    plant = build_plant(config, "hil")
    h = plant.h
    tau = config.section("pump", type(DEFAULT)).valve_time_constant_s
    steps = round(tau / h)
    out = {}
    for _ in range(steps):
        out = plant.step({"engine_speed_rpm": 1500.0, "pump_valve_duty": 1.0, "steering_torque_nm": 3.0})
    np.testing.assert_allclose(out["pump_valve_closed"], 1 - math.exp(-steps * h / tau), rtol=1e-9)
    for _ in range(40 * steps):
        out = plant.step({"engine_speed_rpm": 1500.0, "pump_valve_duty": 1.0, "steering_torque_nm": 3.0})
    # valve closed, 1800 rpm pump: regulated flow through the gear alone -> standby + boost(3 Nm)
    np.testing.assert_allclose(out["pump_pressure_bar"], 4.0 + 20.0, rtol=1e-6)
    np.testing.assert_allclose(out["pump_flow_l_min"], 8.0, rtol=1e-6)


def test_a_long_lived_pump_steps_exactly_like_a_fresh_one() -> None:
    """The valve-lag gain and the gear conductance it keeps between steps never go stale."""
    pump = PumpHil(DEFAULT, 0.5)
    x = 0.5
    for k in range(60):
        h = (0.0016, 0.0005, 0.01)[(k // 20) % 3]
        u = _u(300.0 + 5.0 * k, duty=(0.0, 1.0, 0.3)[k % 3], steer=(0.0, 2.0, 2.0, -5.0, math.nan)[k % 5])
        mine = pump.step(k * h, h, x, u)
        fresh = PumpHil(DEFAULT, 0.5).step(k * h, h, x, u)
        assert repr(mine) == repr(fresh), k  # repr: NaN-safe and exact
        x = mine[0]
