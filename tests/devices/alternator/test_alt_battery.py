"""Battery: charge counting, the equivalent circuit, the slow rate; loads: constant power."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.alternator.battery import AS_PER_AH, accumulate, initial_battery, slow_step, source_voltage
from auxhil.devices.alternator.loads import load_current

from .alt_helpers import default_params, model, run

PARAMS = default_params()


@pytest.mark.parametrize(
    ("rotor_rpm", "load_w", "charging"),
    [(4500.0, 300.0, True), (1300.0, 1500.0, False), (0.0, 600.0, False)],
)
def test_soc_follows_charge_counting(rotor_rpm: float, load_w: float, charging: bool) -> None:
    h = 1.6e-3
    p = default_params(battery={"initial_soc": 0.6})
    r = run(model("hil", p), 20.0, h, rotor_rpm, {"electrical_load_w": load_w})
    i_batt = r["battery_current_a"]
    surplus = r["alt_current_a"] - r["alt_load_current_a"]
    late = r["t"] > 1.0
    # charging exactly when the alternator gives more than the loads take (C dV/dt is negligible)
    assert np.all((surplus[late] > 0.0) == charging)
    np.testing.assert_allclose(i_batt[late], surplus[late], atol=0.5)
    # the state of charge is the counted charge (soc is updated on the battery's slow ticks)
    divider = round(p.battery.step_s / h)
    n = (len(i_batt) - 1) // divider * divider  # the last slow tick: it counts its own step too
    counted = p.battery.initial_soc + np.sum(i_batt[: n + 1]) * h / (p.battery.capacity_ah * AS_PER_AH)
    np.testing.assert_allclose(r["battery_soc"][n], counted, rtol=0, atol=1e-9)
    assert (r["battery_soc"][-1] > p.battery.initial_soc) == charging


def test_soc_is_stepped_at_the_slow_rate() -> None:
    h = 1.6e-3
    r = run(model("hil", PARAMS), 0.5, h, 0.0, {"electrical_load_w": 1000.0})
    changes = np.flatnonzero(np.diff(r["battery_soc"]) != 0.0) + 1
    divider = round(PARAMS.battery.step_s / h)
    assert divider == 10
    assert len(changes) > 0
    assert np.all(changes % divider == 0)


def test_equivalent_circuit_hand_worked() -> None:
    """OCV table, R0 and the RC pair's exact exponential with the direction's resistance."""
    b = PARAMS.battery
    np.testing.assert_allclose(b.ocv(0.0), 11.8)
    np.testing.assert_allclose(b.ocv(0.875), 0.5 * (12.45 + 12.7))
    np.testing.assert_allclose(b.ocv(1.5), 12.7)  # held outside the table
    x = initial_battery(b)
    for _ in range(100):
        x = accumulate(x, 20.0, 0.01)
    y = slow_step(b, x)
    np.testing.assert_allclose(y.soc, b.initial_soc + 20.0 * 1.0 / (b.capacity_ah * AS_PER_AH))
    tau = b.polarization_time_constant_s
    np.testing.assert_allclose(y.v_rc, b.polarization_charge_ohm * 20.0 * (1.0 - math.exp(-1.0 / tau)))
    np.testing.assert_allclose(source_voltage(b, y), b.ocv(y.soc) + y.v_rc)
    z = initial_battery(b)
    for _ in range(100):
        z = accumulate(z, -20.0, 0.01)
    z = slow_step(b, z)
    np.testing.assert_allclose(z.v_rc, -b.polarization_discharge_ohm * 20.0 * (1.0 - math.exp(-1.0 / tau)))


def test_terminal_voltage_is_emf_plus_r0_current() -> None:
    r = run(model("hil", PARAMS), 0.2, 1.6e-3, 0.0, {"electrical_load_w": 1200.0})
    b = PARAMS.battery
    expected = np.interp(r["battery_soc"], b.ocv_soc, b.ocv_v) + r["battery_current_a"] * b.series_resistance_ohm
    # the RC pair barely moves in 0.2 s of a 10 s time constant
    np.testing.assert_allclose(r["battery_voltage_v"][-1], expected[-1], atol=0.02)


@pytest.mark.parametrize("power_w", [0.0, 500.0, 2000.0])
def test_load_is_constant_power_above_the_floor_and_resistive_below(power_w: float) -> None:
    lp = PARAMS.loads
    floor = lp.voltage_floor_v
    for v in (floor, 12.0, 14.3):
        i, _ = load_current(lp, power_w, v)
        np.testing.assert_allclose(i * v, power_w, rtol=1e-12)
    r_equiv = floor * floor / power_w if power_w else math.inf
    for v in (0.0, 1.0, 0.5 * floor, floor * (1 - 1e-12)):
        i, g = load_current(lp, power_w, v)
        np.testing.assert_allclose(i, v / r_equiv, rtol=1e-9, atol=0.0)
        assert math.isfinite(i) and math.isfinite(g)
    # continuous at the floor
    above, _ = load_current(lp, power_w, floor)
    below, _ = load_current(lp, power_w, floor * (1 - 1e-9))
    np.testing.assert_allclose(above, below, rtol=1e-6, atol=1e-12)
