"""The circuit around the pump (thesis 2.3.1-2.3.2): hand-worked operating points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.pump.circuit import Circuit, valve_lag
from auxhil.devices.pump.geometry import displacement_m3_rad

from .pump_helpers import DEFAULT, params

BAR = 1e5
L_MIN = 1.0 / 60000.0
#: shaft speed at which the default pump delivers well above its 8 L/min flow limit
FAST = 300.0


@pytest.mark.parametrize(
    ("torque_nm", "assist_bar"),
    [(0.0, 0.0), (2.0, 8.0), (-2.0, 8.0), (2.5, 14.0), (4.5, 55.0), (9.0, 110.0)],
)
def test_closed_bypass_at_regulated_flow_gives_standby_plus_boost(torque_nm: float, assist_bar: float) -> None:
    # the default boost table: (2, 8), (3, 20), (4, 40), (5, 70), (6, 110); held beyond 6 Nm
    c = Circuit(DEFAULT)
    op = c.solve(FAST, torque_nm, 1.0)
    expected = min(DEFAULT.standby_pressure_bar + assist_bar, DEFAULT.relief_pressure_bar)
    np.testing.assert_allclose(op.pressure_pa / BAR, expected, rtol=1e-12)


def test_relief_valve_caps_the_pressure() -> None:
    c = Circuit(DEFAULT)
    op = c.solve(FAST, 6.0, 1.0)  # standby 4 + boost 110 > relief 100
    assert op.pressure_pa == pytest.approx(DEFAULT.relief_pressure_bar * BAR, rel=1e-12)
    # the relief spills the rest: gear flow below the regulated flow
    assert op.gear_flow_m3_s < DEFAULT.flow_limit_l_min * L_MIN


@pytest.mark.parametrize("w", [20.0, 50.0, 80.0, 300.0, 900.0])
@pytest.mark.parametrize("valve", [0.0, 0.4, 1.0])
def test_flow_balance_below_relief(w: float, valve: float) -> None:
    # gear + bypass = pump flow, limited by the flow-control valve (no relief flow at 2 Nm)
    c = Circuit(DEFAULT)
    op = c.solve(w, 2.0, valve)
    q_pump = displacement_m3_rad(DEFAULT) * w
    expected = min(q_pump, DEFAULT.flow_limit_l_min * L_MIN)
    np.testing.assert_allclose(op.gear_flow_m3_s + op.bypass_flow_m3_s, expected, rtol=1e-12)


def test_below_the_flow_limit_pressure_falls_with_flow_squared() -> None:
    # open-centre gear = orifice: p proportional to Q^2 when the pump cannot reach the limit
    c = Circuit(DEFAULT)
    w_limit = DEFAULT.flow_limit_l_min * L_MIN / displacement_m3_rad(DEFAULT)
    p_half = c.solve(0.5 * w_limit, 3.0, 1.0).pressure_pa
    p_full = c.solve(w_limit, 3.0, 1.0).pressure_pa
    np.testing.assert_allclose(p_half / p_full, 0.25, rtol=1e-9)


def test_open_bypass_shares_the_flow_by_orifice_areas() -> None:
    # two orifices from one node to the reservoir split the flow by conductance
    c = Circuit(DEFAULT)
    op = c.solve(FAST, 0.0, 0.0)
    g_bypass = DEFAULT.discharge_coefficient * DEFAULT.bypass_area_m2 * math.sqrt(2 / DEFAULT.oil_density_kg_m3)
    q = DEFAULT.flow_limit_l_min * L_MIN
    g_gear = q / math.sqrt(DEFAULT.standby_pressure_bar * BAR)
    np.testing.assert_allclose(op.bypass_flow_m3_s / op.gear_flow_m3_s, g_bypass / g_gear, rtol=1e-12)
    np.testing.assert_allclose(op.pressure_pa, (q / (g_gear + g_bypass)) ** 2, rtol=1e-12)
    assert op.pressure_pa < c.solve(FAST, 0.0, 1.0).pressure_pa  # duty low = open = less pressure


def test_no_bypass_area_makes_the_duty_irrelevant() -> None:
    c = Circuit(params(bypass_area_m2=0.0))
    assert c.solve(FAST, 3.0, 0.0) == c.solve(FAST, 3.0, 1.0)


@pytest.mark.parametrize("w", [0.0, -5.0, float("nan")])
def test_standing_pump_has_no_pressure_and_no_flow(w: float) -> None:
    op = Circuit(DEFAULT).solve(w, 5.0, 1.0)
    assert op == (0.0, 0.0, 0.0)


def test_solenoid_lag_is_first_order() -> None:
    tau = DEFAULT.valve_time_constant_s
    # one step of tau from 0 towards 1: 1 - 1/e; many small steps land at the same point
    np.testing.assert_allclose(valve_lag(0.0, 1.0, tau, tau), 1 - math.exp(-1), rtol=1e-12)
    x = 0.0
    n = 160
    for _ in range(n):
        x = valve_lag(x, 1.0, tau / n, tau)
    np.testing.assert_allclose(x, 1 - math.exp(-1), rtol=1e-12)
    assert valve_lag(0.3, 7.0, 1e9, tau) == pytest.approx(1.0)  # duty clamped to [0, 1]
