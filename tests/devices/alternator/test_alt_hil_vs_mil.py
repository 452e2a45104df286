"""The hil map against the mil machine: mean DC current and mean torque within 5%."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from auxhil.devices.alternator import max_rotor_speed_rad_s
from auxhil.devices.alternator.hilmap import bridge_map, hil_steady_cycle
from auxhil.devices.alternator.machine import mil_steady_cycle
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import default_params, model, run

PARAMS = default_params(battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})
MACHINE = PARAMS.machine
SPEEDS_RPM = (2000.0, 3000.0, 6000.0, 12000.0)
FIELD_A = (3.5, 5.0, 7.0)
BATTERY_V = (12.5, 14.5)


@pytest.mark.parametrize(("rotor_rpm", "i_f", "v_dc"), list(itertools.product(SPEEDS_RPM, FIELD_A, BATTERY_V)))
def test_hil_cycle_means_match_mil(rotor_rpm: float, i_f: float, v_dc: float) -> None:
    w = rotor_rpm * RPM_TO_RAD_S
    mil = mil_steady_cycle(MACHINE, w, i_f, v_dc, 2e-5)
    hil = hil_steady_cycle(bridge_map(MACHINE, max_rotor_speed_rad_s(3.0)), MACHINE, w, i_f, v_dc)
    np.testing.assert_allclose(hil.i_dc_a, mil.i_dc_a, rtol=0.05, atol=0.5)
    np.testing.assert_allclose(hil.torque_nm, mil.torque_nm, rtol=0.05, atol=0.02)


def test_grid_covers_loaded_points() -> None:
    """The grid above is a real test: most of its points deliver tens of amperes."""
    bmap = bridge_map(MACHINE, max_rotor_speed_rad_s(3.0))
    currents = [
        hil_steady_cycle(bmap, MACHINE, s * RPM_TO_RAD_S, i, v).i_dc_a
        for s, i, v in itertools.product(SPEEDS_RPM, FIELD_A, BATTERY_V)
    ]
    assert sum(c > 20.0 for c in currents) >= 20


def test_closed_loop_hil_and_mil_agree() -> None:
    """The whole chain (regulator, PWM field, bridge, DC link, battery) at 4500 rotor rpm, 1200 W."""
    means = {}
    for fidelity, h in (("hil", 1.6e-3), ("mil", 4e-5)):
        r = run(model(fidelity, PARAMS), 1.2, h, 4500.0, {"electrical_load_w": 1200.0})
        late = r["t"] >= 0.8
        means[fidelity] = {k: float(r[k][late].mean()) for k in ("alt_current_a", "alt_torque_nm", "battery_voltage_v")}
    for key in ("alt_current_a", "alt_torque_nm"):
        np.testing.assert_allclose(means["hil"][key], means["mil"][key], rtol=0.05)
    np.testing.assert_allclose(means["hil"]["battery_voltage_v"], means["mil"]["battery_voltage_v"], atol=0.05)
