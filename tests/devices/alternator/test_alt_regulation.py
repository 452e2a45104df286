"""Voltage regulation: the set point when the machine can deliver, flags when it cannot."""

from __future__ import annotations

import numpy as np
import pytest

from .alt_helpers import default_params, model, run

#: a battery near charge equilibrium at 14.3 V (about 10 A of charge acceptance)
SETTLED = default_params(battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})


@pytest.mark.parametrize(
    ("setpoint_v", "rotor_rpm", "load_w"),
    [(14.3, 4500.0, 900.0), (13.5, 3000.0, 600.0), (15.0, 6000.0, 1500.0), (14.0, 2400.0, 300.0)],
)
def test_steady_state_voltage_is_within_0_1_v_of_the_set_point(
    setpoint_v: float, rotor_rpm: float, load_w: float
) -> None:
    r = run(model("hil", SETTLED), 8.0, 1.6e-3, rotor_rpm,
            {"electrical_load_w": load_w, "alternator_setpoint_v": setpoint_v})
    late = r["t"] > 7.0
    assert r["alt_duty"][late].max() < 1.0  # the machine can deliver: not saturated
    np.testing.assert_allclose(r["battery_voltage_v"][late], setpoint_v, atol=0.1)
    assert r["alt_flag_electrical"][late].max() == 0.0


def test_mil_regulates_to_the_set_point_too() -> None:
    r = run(model("mil", SETTLED), 1.5, 1.6e-4, 4500.0, {"electrical_load_w": 900.0})
    late = r["t"] > 1.0
    np.testing.assert_allclose(r["battery_voltage_v"][late].mean(), 14.3, atol=0.1)
    assert r["alt_duty"][late].max() < 1.0


def test_when_the_machine_cannot_deliver_duty_saturates_battery_discharges_flag_rises() -> None:
    """1300 rotor rpm (just above cut-in) and 2000 W: far beyond what the machine gives there."""
    r = run(model("hil", SETTLED), 4.0, 1.6e-3, 1300.0, {"electrical_load_w": 2000.0})
    late = r["t"] > 2.0
    assert np.all(r["alt_duty"][late] == 1.0)
    assert np.all(r["battery_current_a"][late] < -50.0)
    assert r["battery_soc"][-1] < r["battery_soc"][0]
    assert np.all(r["battery_voltage_v"][late] < 14.3 - 0.3)
    assert np.all(r["alt_flag_electrical"][late] == 1.0)
    assert r["alt_flag_mechanical"].max() == 0.0


def test_electrical_flag_waits_for_its_delay() -> None:
    p = SETTLED.regulator
    r = run(model("hil", SETTLED), 1.5, 1.6e-3, 1300.0, {"electrical_load_w": 2000.0})
    condition = (r["alt_duty"] >= 1.0) & (r["battery_voltage_v"] < 14.3 - p.electrical_flag_margin_v)
    onset = r["t"][np.argmax(condition)]
    assert condition[r["t"] >= onset].all()  # and it holds from then on
    first = r["t"][np.argmax(r["alt_flag_electrical"] > 0.0)]
    np.testing.assert_allclose(first - onset, p.electrical_flag_delay_s, atol=0.01)


def test_lin_setpoint_step_is_followed() -> None:
    def inputs(t: float) -> dict[str, float]:
        return {"electrical_load_w": 900.0, "alternator_setpoint_v": 13.8 if t < 3.0 else 14.6}

    r = run(model("hil", SETTLED), 7.0, 1.6e-3, 4500.0, inputs)
    before = (r["t"] > 2.5) & (r["t"] < 3.0)
    after = r["t"] > 6.0
    np.testing.assert_allclose(r["battery_voltage_v"][before], 13.8, atol=0.1)
    np.testing.assert_allclose(r["battery_voltage_v"][after], 14.6, atol=0.1)
    assert r["alt_torque_nm"][after].mean() > r["alt_torque_nm"][before].mean()  # more charge, more torque
    np.testing.assert_allclose(r["alt_setpoint_active_v"][after], 14.6, atol=1e-9)


def test_mechanical_flag_and_preexcitation_at_standstill() -> None:
    p = SETTLED.regulator
    r = run(model("hil", SETTLED), 1.0, 1.6e-3, 0.0, {"electrical_load_w": 300.0})
    assert np.all(r["alt_flag_mechanical"] == 1.0)
    assert r["alt_duty"].max() <= p.preexcitation_duty + 1e-12
    assert np.all(r["alt_current_a"] <= 0.0)
    assert r["alt_flag_electrical"].max() == 0.0  # standstill is the mechanical flag's business
    np.testing.assert_allclose(r["alt_torque_nm"], 0.0, atol=1e-12)
