"""The real-time path: its memos are transparent, its written-out map lookup keeps the map's scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.alternator import max_rotor_speed_rad_s
from auxhil.devices.alternator.battery import accumulate, source_voltage
from auxhil.devices.alternator.hilmap import A_CUT_IN, bridge_map, cycle_average
from auxhil.devices.alternator.loads import load_current
from auxhil.devices.alternator.losses import IronLoss
from auxhil.devices.alternator.machine import field_step
from auxhil.devices.alternator.thermal import ThermalNetwork
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import BASE_INPUTS, default_params, model

#: set-point requests in turn: repeated, clamped (twice), in range, not a number
REQUESTS = (14.3, 14.3, 17.0, 17.0, 13.5, float("nan"))


@pytest.mark.parametrize(("fidelity", "steps"), [("hil", (1.6e-3, 5e-4)), ("mil", (1.6e-4, 8e-5))])
def test_a_long_lived_model_steps_exactly_like_a_fresh_one(fidelity: str, steps: tuple[float, float]) -> None:
    """Nothing a model keeps between steps goes stale.

    Each step of one model equals the same step taken by a model built just
    for it, while the step length, the rotor speed, the set-point request,
    the LIN age and (through the battery's slow steps) the state of charge
    change.
    """
    params = default_params()
    long_lived = model(fidelity, params)
    x = long_lived.initial_state()
    soc0 = x.battery.soc
    for k in range(120):
        h = steps[(k // 30) % 2]
        u = dict(BASE_INPUTS)
        u["alternator_setpoint_v"] = REQUESTS[k % len(REQUESTS)]
        u["alternator_lin_age_s"] = 5.0 if k % 11 == 0 else 0.0
        u["electrical_load_w"] = 2500.0 if k % 40 < 20 else 300.0
        u[SHAFT_SPEED] = (4500.0, 4500.0, 7000.0)[k % 3] * RPM_TO_RAD_S  # held, then changed
        u[SHAFT_ACCEL] = 0.0
        t = k * h
        mine = long_lived.step(t, h, x, u)
        fresh = model(fidelity, params).step(t, h, x, u)
        assert repr(mine) == repr(fresh), k  # repr: NaN-safe and exact
        x = mine[0]
    assert x.battery.soc != soc0  # the slow battery steps did move the state of charge


@pytest.mark.parametrize("rotor_rpm", [1500.0, 3000.0, 6000.0, 18000.0])
@pytest.mark.parametrize("i_f", [0.5, 2.0, 5.0])
@pytest.mark.parametrize("v_dc", [11.0, 14.3])
def test_cycle_average_is_the_map_scaled_by_psi_over_l(rotor_rpm: float, i_f: float, v_dc: float) -> None:
    """The map's dimensional analysis (hilmap): ``I_dc = psi/L G(a, b)``, ``P_cu = R_s (psi/L)^2 H(a, b)``.

    With ``a = omega_e psi / (V_dc + 2 V_d)`` and ``b = R_s / (omega_e L)``;
    ``dI_dc/dV_dc = -psi/L dG/dln(a) / (V_dc + 2 V_d)``.
    """
    mp = default_params().machine
    bmap = bridge_map(mp, max_rotor_speed_rad_s(3.0))
    w = rotor_rpm * RPM_TO_RAD_S
    psi = mp.flux_linkage_wb(i_f)
    omega_e = mp.pole_pairs * w
    v_b = v_dc + 2.0 * mp.diode_forward_drop_v
    a = omega_e * psi / v_b
    g, h, slope = bmap.lookup(a, mp.stator_resistance_ohm / (omega_e * mp.phase_inductance_h))
    scale = psi / mp.phase_inductance_h
    i_dc, p_cu, di_dv = cycle_average(bmap, mp, w, psi, v_dc)
    if a <= A_CUT_IN:
        assert (i_dc, p_cu, di_dv) == (0.0, 0.0, 0.0)  # below cut-in the bridge does not conduct
        return
    np.testing.assert_allclose(
        [i_dc, p_cu, di_dv], [scale * g, mp.stator_resistance_ohm * scale**2 * h, -scale * slope / v_b], rtol=1e-12
    )
    assert math.isfinite(i_dc) and i_dc > 0.0


@pytest.mark.parametrize("power_w", [0.0, 900.0, 3000.0])
@pytest.mark.parametrize("v_dc", [6.0, 13.0, 14.6])
@pytest.mark.parametrize("i_f", [0.0, 1.5, 4.0])
def test_hil_step_obeys_the_field_load_battery_and_friction_laws(power_w: float, v_dc: float, i_f: float) -> None:
    """One hil step from a set state: each part of the step is its own law.

    The field follows (4.22) with the duty-averaged voltage (``field_step``) and the
    field resistance at the rotor's temperature,
    the load current is the load law linearised about the step's start
    (``load_current``), the battery current flows through R0 from the source
    voltage (``source_voltage``) and is counted (``accumulate``), and without
    excitation the shaft torque is friction and windage alone.
    """
    m = model("hil")
    p = m.params
    h = 1.6e-3
    x0 = m.initial_state()
    x = x0._replace(i_f=i_f, v_dc=v_dc)
    w = 5000.0 * RPM_TO_RAD_S
    u = dict(BASE_INPUTS, electrical_load_w=power_w)
    u[SHAFT_SPEED] = w
    u[SHAFT_ACCEL] = 0.0
    x1, y = m.step(3 * h, h, x, u)  # tick 3: not a slow battery step
    r_field = p.machine.rotor_resistance_at(x.t_rotor)
    assert y["alt_exc_current_a"] == x1.i_f == field_step(i_f, h, y["alt_duty"], v_dc, p.machine, r_field)
    i_load, g_load = load_current(p.loads, power_w, v_dc)
    v1 = y["battery_voltage_v"]
    np.testing.assert_allclose(y["alt_load_current_a"], i_load + g_load * (v1 - v_dc), rtol=1e-12, atol=1e-12)
    i_batt = (v1 - source_voltage(p.battery, x.battery)) / p.battery.series_resistance_ohm
    np.testing.assert_allclose(y["battery_current_a"], i_batt, rtol=1e-12, atol=1e-12)
    assert x1.battery == accumulate(x.battery, y["battery_current_a"], h)
    if i_f == 0.0:
        assert y["alt_current_a"] == 0.0  # no flux, no bridge current (and the field had no current to draw)
        np.testing.assert_allclose(y["alt_torque_nm"], p.machine.friction_torque(w), rtol=1e-12)


@pytest.mark.parametrize("fidelity", ["hil", "mil"])
@pytest.mark.parametrize("rotor_rpm", [0.0, 800.0, 6000.0])
def test_the_written_out_losses_and_thermal_nodes_are_their_kernels(fidelity: str, rotor_rpm: float) -> None:
    """The model's step writes out IronLoss.torques and ThermalNetwork.step: equal to them (rtol 1e-12).

    (Written out because the two calls cost about 1 us of a ~6 us hil step; measured with
    ``bench_hil_step_us`` against the calling version.)"""
    m = model(fidelity)
    mp = m.params.machine
    x = m.initial_state()._replace(i_f=5.0, v_dc=14.0, t_stator=120.0, t_rotor=100.0, t_diode=90.0)
    w = rotor_rpm * RPM_TO_RAD_S
    u = dict(BASE_INPUTS, electrical_load_w=1500.0, underhood_temp_c=60.0)
    u[SHAFT_SPEED] = w
    u[SHAFT_ACCEL] = 0.0
    h = 1.6e-3 if fidelity == "hil" else 1.6e-4
    x1, y = m.step(3 * h, h, x, u)
    psi = mp.flux_linkage_wb(5.0)
    r_s = mp.stator_resistance_at(120.0)
    torques = IronLoss(mp.losses, mp.pole_pairs, mp.friction_smoothing_rad_s).torques(
        w, psi, y["alt_stator_copper_loss_w"] / r_s
    )
    np.testing.assert_allclose([y["alt_iron_loss_w"], y["alt_stray_loss_w"]],
                               [torques.iron_nm * w, torques.stray_nm * w], rtol=1e-12, atol=1e-12)
    assert mp.thermal is not None
    temps = ThermalNetwork(mp.thermal).step(
        120.0, 100.0, 90.0, h, w, 60.0,
        y["alt_stator_copper_loss_w"] + y["alt_iron_loss_w"] + y["alt_stray_loss_w"],
        y["alt_field_copper_loss_w"], y["alt_rectifier_loss_w"],
    )
    np.testing.assert_allclose([x1.t_stator, x1.t_rotor, x1.t_diode], temps[:3], rtol=1e-12)
    assert (y["alt_stator_temp_c"], y["alt_rotor_temp_c"], y["alt_diode_temp_c"]) == (x1.t_stator, x1.t_rotor,
                                                                                      x1.t_diode)
