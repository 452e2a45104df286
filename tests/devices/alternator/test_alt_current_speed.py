"""Output current versus speed, and torque versus speed and load (thesis 6.1.2, 6.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.alternator import max_rotor_speed_rad_s
from auxhil.devices.alternator.hilmap import bridge_map, hil_steady_cycle
from auxhil.devices.alternator.machine import mil_steady_cycle
from auxhil.signals import RAD_S_TO_RPM, RPM_TO_RAD_S

from .alt_helpers import default_params, model, run

PARAMS = default_params(battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})
MACHINE = PARAMS.machine
V_DC = 14.0
FULL_FIELD_A = V_DC / MACHINE.rotor_resistance_ohm


def cut_in_rpm(i_f: float, v_dc: float) -> float:
    """Hand-worked cut-in: the line EMF peak sqrt(3) (P/2) w psi reaches V_dc + 2 V_d."""
    psi = MACHINE.flux_linkage_wb(i_f)
    v = v_dc + 2.0 * MACHINE.diode_forward_drop_v
    return v / (math.sqrt(3.0) * MACHINE.pole_pairs * psi) * RAD_S_TO_RPM


def test_cut_in_is_where_the_line_emf_reaches_the_dc_voltage() -> None:
    n_c = cut_in_rpm(FULL_FIELD_A, V_DC)
    assert 1000.0 < n_c < 1500.0  # a real claw-pole machine's cut-in
    below = mil_steady_cycle(MACHINE, 0.97 * n_c * RPM_TO_RAD_S, FULL_FIELD_A, V_DC, 2e-5)
    above = mil_steady_cycle(MACHINE, 1.10 * n_c * RPM_TO_RAD_S, FULL_FIELD_A, V_DC, 2e-5)
    assert below.i_dc_a == 0.0
    assert above.i_dc_a > 1.0


def test_full_field_current_rises_steeply_then_saturates_near_150_a() -> None:
    speeds = np.array([900.0, 1100.0, 1500.0, 1800.0, 2500.0, 3500.0, 4500.0, 6000.0, 9000.0, 12000.0])
    bmap = bridge_map(MACHINE, max_rotor_speed_rad_s(3.0))
    current = np.array([hil_steady_cycle(bmap, MACHINE, s * RPM_TO_RAD_S, FULL_FIELD_A, V_DC).i_dc_a for s in speeds])
    assert np.all(current[speeds < 1100.0 + 1.0] == 0.0)
    assert np.all(np.diff(current[speeds >= 1100.0]) > 0.0)  # monotonic
    i6000 = current[speeds == 6000.0][0]
    assert 140.0 <= i6000 <= 160.0
    # saturating: doubling the speed from 6000 rpm adds less than 6 %, while 1500 -> 3000 more than doubles it
    assert current[speeds == 12000.0][0] < 1.06 * i6000
    assert current[speeds == 2500.0][0] > 2.0 * current[speeds == 1500.0][0]
    # and the first rise is steep: half of the 6000 rpm current by 1.5 x cut-in
    n15 = 1.5 * cut_in_rpm(FULL_FIELD_A, V_DC)
    i15 = hil_steady_cycle(bmap, MACHINE, n15 * RPM_TO_RAD_S, FULL_FIELD_A, V_DC).i_dc_a
    assert i15 > 0.4 * i6000


def test_closed_loop_current_vs_speed_at_full_excitation() -> None:
    """A slow speed ramp with a load no alternator delivers: the regulator saturates throughout."""
    m = model("hil", PARAMS)
    r = run(m, 12.0, 1.6e-3, lambda t: 600.0 + 1000.0 * t, {"electrical_load_w": 4000.0}, every=10)
    rpm = 600.0 + 1000.0 * r["t"]
    assert np.all(r["alt_duty"][r["t"] > 0.5] == 1.0)
    current = r["alt_current_a"]
    assert np.all(current[rpm < 1000.0] <= 0.0)  # only the field supply below cut-in
    rising = current[rpm > 1600.0]
    assert np.all(np.diff(rising) > -0.2)  # monotonic (to within the battery's slow drift)
    # at 6000 rpm: the static full-field characteristic at the sagging B+ voltage and field current
    k = int(np.argmin(abs(rpm - 6000.0)))
    static = hil_steady_cycle(
        bridge_map(MACHINE, max_rotor_speed_rad_s(3.0)),
        MACHINE,
        6000.0 * RPM_TO_RAD_S,
        r["alt_exc_current_a"][k],
        r["battery_voltage_v"][k],
    ).i_dc_a
    np.testing.assert_allclose(current[k], static - r["alt_exc_current_a"][k], rtol=0.02)
    assert 110.0 < current[k] < 160.0
    assert np.all(r["battery_current_a"] < 0.0)  # the battery makes up the rest


@pytest.mark.parametrize("load_w", [500.0, 1000.0])
def test_torque_falls_as_speed_rises_at_fixed_load(load_w: float) -> None:
    torques = []
    for rotor_rpm in (2500.0, 3500.0, 4500.0, 6000.0):
        r = run(model("hil", PARAMS), 3.0, 1.6e-3, rotor_rpm, {"electrical_load_w": load_w})
        torques.append(r["alt_torque_nm"][-200:].mean())
    assert np.all(np.diff(torques) < 0.0), torques


def test_torque_rises_with_load() -> None:
    torques = []
    for load_w in (300.0, 700.0, 1100.0, 1500.0):
        r = run(model("hil", PARAMS), 3.0, 1.6e-3, 4500.0, {"electrical_load_w": load_w})
        torques.append(r["alt_torque_nm"][-200:].mean())
    assert np.all(np.diff(torques) > 0.0), torques
