"""The thermal network, the copper resistances at temperature, and the energy and heat balances of the model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from auxhil.devices.alternator import max_rotor_speed_rad_s
from auxhil.devices.alternator.hilmap import bridge_map, hil_steady_cycle
from auxhil.devices.alternator.machine import mil_steady_cycle
from auxhil.devices.alternator.thermal import ThermalNetwork, steady_temperatures
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import BASE_INPUTS, default_params, model, replace

PARAMS = default_params()
MACHINE = PARAMS.machine
THERMAL = MACHINE.thermal
assert THERMAL is not None


def test_copper_resistance_at_100_c_is_r20_times_1_plus_alpha_80() -> None:
    np.testing.assert_allclose(MACHINE.stator_resistance_at(100.0), 0.02 * (1.0 + 0.00393 * 80.0), rtol=1e-12)
    np.testing.assert_allclose(MACHINE.rotor_resistance_at(100.0), 2.0 * (1.0 + 0.00393 * 80.0), rtol=1e-12)
    assert MACHINE.stator_resistance_at(20.0) == 0.02
    # without a thermal section the resistances are what the file says, at any temperature
    assert replace(MACHINE, thermal=None).stator_resistance_at(150.0) == 0.02


def test_fan_conductance_rises_with_speed_as_forced_convection() -> None:
    """G(w) = G_0 + G_fan (w / w_ref)^0.8: at standstill the still value, at 6000 rpm G_0 + G_fan."""
    g0 = THERMAL.conductances(0.0)
    assert g0 == (1.0, 0.3, 0.5)
    np.testing.assert_allclose(THERMAL.conductances(6000.0 * RPM_TO_RAD_S), (12.0, 1.2, 2.5), rtol=1e-12)
    half = 0.5**0.8  # 0.5743
    np.testing.assert_allclose(THERMAL.conductances(3000.0 * RPM_TO_RAD_S),
                               (1.0 + 11.0 * half, 0.3 + 0.9 * half, 0.5 + 2.0 * half), rtol=1e-12)


def test_thermal_steady_state_worked_by_hand() -> None:
    """6000 rpm, 25 C air, 1000 W into the stator, 70 W into the rotor, 230 W into the rectifier.

    Rectifier: 25 + 230 / 2.5 = 117.0 C.  Stator and rotor, coupled by G_sr = 1 W/K:
    [13 -1; -1 2.2] [dTs dTr] = [1000 70], det = 27.6: dTs = (2.2 x 1000 + 70) / 27.6 = 82.25 K,
    dTr = (1000 + 13 x 70) / 27.6 = 69.20 K.
    """
    w = 6000.0 * RPM_TO_RAD_S
    hand = (25.0 + 2270.0 / 27.6, 25.0 + 1910.0 / 27.6, 117.0)
    np.testing.assert_allclose(steady_temperatures(THERMAL, w, 25.0, 1000.0, 70.0, 230.0), hand, rtol=1e-12)
    # the time-stepped network settles there (rotor time constant ~800 J/K / 2.2 W/K = 6 min)
    net = ThermalNetwork(THERMAL)
    ts = tr = td = 25.0
    for _ in range(20000):
        ts, tr, td, _out = net.step(ts, tr, td, 0.5, w, 25.0, 1000.0, 70.0, 230.0)
    np.testing.assert_allclose((ts, tr, td), hand, rtol=1e-6)


def _step_inputs(rpm: float, **inputs: float) -> dict[str, float]:
    u = dict(BASE_INPUTS, **inputs)
    u[SHAFT_SPEED] = rpm * RPM_TO_RAD_S
    u[SHAFT_ACCEL] = 0.0
    return u


def test_heat_balance_of_the_model_losses_in_equal_heat_out_plus_stored() -> None:
    """hil at 6000 rpm and 1800 W, 40 C air, 20 s from a cold start: the losses fed into the nodes equal the heat
    to ambient plus what the nodes store, sum C dT, to rounding."""
    m = model("hil")
    x = m.initial_state()
    u = _step_inputs(6000.0, electrical_load_w=1800.0, underhood_temp_c=40.0)
    w = u[SHAFT_SPEED]
    gs, gr, gd = THERMAL.conductances(w)
    h = 1.6e-3
    heat_in = heat_out = 0.0
    x0 = x
    for k in range(round(20.0 / h)):
        heat_out += h * (gs * (x.t_stator - 40.0) + gr * (x.t_rotor - 40.0) + gd * (x.t_diode - 40.0))
        x, y = m.step(k * h, h, x, u)
        heat_in += h * (y["alt_stator_copper_loss_w"] + y["alt_iron_loss_w"] + y["alt_stray_loss_w"]
                        + y["alt_field_copper_loss_w"] + y["alt_rectifier_loss_w"])
    stored = (THERMAL.stator_heat_capacity_j_k * (x.t_stator - x0.t_stator)
              + THERMAL.rotor_heat_capacity_j_k * (x.t_rotor - x0.t_rotor)
              + THERMAL.diode_heat_capacity_j_k * (x.t_diode - x0.t_diode))
    assert heat_in > 20e3 and stored > 0.5 * heat_in  # a warming machine, most of the heat still stored
    np.testing.assert_allclose(heat_in, heat_out + stored, rtol=1e-9)
    assert x.t_stator > x.t_diode > x.t_rotor > 25.0  # the stator takes the most heat


@pytest.mark.parametrize(("fidelity", "h"), [("hil", 1.6e-3), ("mil", 4e-5)])
def test_energy_balance_closes_with_every_loss_counted(fidelity: str, h: float) -> None:
    """int T w dt = int V I_out dt + every loss + the field's stored energy, over 0.4 s at 4500 rpm, 1200 W.

    Every loss: stator copper, rectifier, iron, stray load, friction and windage, field copper and the field's
    freewheeling diode.

    The field is supplied from B+: V i_supply = R_f i_f^2 + V_fw i_fw + d/dt(L_f i_f^2 / 2), so its copper loss
    and its freewheeling diode's loss are counted with the machine's.
    """
    p = default_params(battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})
    m = model(fidelity, p)
    x = m.initial_state()._replace(i_f=4.0)
    u = _step_inputs(4500.0, electrical_load_w=1200.0)
    w = u[SHAFT_SPEED]
    # settle the regulator, then count over whole PWM periods
    for k in range(round(0.6 / h)):
        x, _ = m.step(k * h, h, x, u)
    start = x
    k0 = round(0.6 / h)
    mech = out = losses = freewheel = 0.0
    names = ("alt_stator_copper_loss_w", "alt_rectifier_loss_w", "alt_iron_loss_w", "alt_stray_loss_w",
             "alt_mechanical_loss_w", "alt_field_copper_loss_w")
    for k in range(k0, k0 + round(0.4 / h)):
        before = x
        x, y = m.step(k * h, h, x, u)
        mech += h * y["alt_torque_nm"] * w
        out += h * 0.5 * (before.v_dc + x.v_dc) * y["alt_current_a"]
        losses += h * sum(y[n] for n in names)
        # the switch's on share of the step: the duty (hil) or the resolved PWM (mil)
        on = y["alt_duty"] if fidelity == "hil" else m._pwm_on_fraction(k * h, h, before, y["alt_duty"])[0]
        freewheel += h * (1.0 - on) * MACHINE.freewheel_diode_drop_v * before.i_f
    stored = 0.5 * MACHINE.rotor_inductance_h * (x.i_f**2 - start.i_f**2)
    assert out > 0.5 * mech and losses > 0.3 * mech and freewheel > 0.0
    # measured: 3e-6 (hil, torque from power) and 8e-5 (mil, the in-cycle bridge at 40 us)
    np.testing.assert_allclose(mech, out + losses + freewheel + stored, rtol=5e-4)


@pytest.mark.parametrize(("rotor_rpm", "i_f", "v_dc"), list(itertools.product((2000.0, 6000.0, 12000.0),
                                                                              (3.5, 7.0), (12.5, 14.5))))
def test_hil_matches_mil_with_a_hot_stator(rotor_rpm: float, i_f: float, v_dc: float) -> None:
    """At 160 C the phase resistance is 1.55 x R_20: the map's b axis carries it (no regeneration, no correction)."""
    w = rotor_rpm * RPM_TO_RAD_S
    bmap = bridge_map(MACHINE, max_rotor_speed_rad_s(3.0))
    mil = mil_steady_cycle(MACHINE, w, i_f, v_dc, 2e-5, stator_temp_c=160.0)
    hil = hil_steady_cycle(bmap, MACHINE, w, i_f, v_dc, stator_temp_c=160.0)
    cold = hil_steady_cycle(bmap, MACHINE, w, i_f, v_dc, stator_temp_c=25.0)
    np.testing.assert_allclose(hil.i_dc_a, mil.i_dc_a, rtol=0.05, atol=0.5)
    np.testing.assert_allclose(hil.torque_nm, mil.torque_nm, rtol=0.05, atol=0.02)
    np.testing.assert_allclose(hil.copper_loss_w, mil.copper_loss_w, rtol=0.05, atol=1.0)
    if cold.i_dc_a > 20.0:
        assert hil.i_dc_a < cold.i_dc_a  # the hot winding delivers less


def test_closed_loop_hil_and_mil_agree_hot() -> None:
    """The whole chain at 4500 rpm, 1200 W with the windings at 150 C (stator) and 130 C (rotor)."""
    p = default_params(battery={"initial_soc": 0.95, "initial_polarization_v": 1.6})
    means = {}
    for fidelity, h in (("hil", 1.6e-3), ("mil", 4e-5)):
        m = model(fidelity, p)
        x = m.initial_state()._replace(t_stator=150.0, t_rotor=130.0, t_diode=120.0)
        u = _step_inputs(4500.0, electrical_load_w=1200.0, underhood_temp_c=90.0)
        rows = []
        for k in range(round(1.2 / h)):
            x, y = m.step(k * h, h, x, u)
            if k * h >= 0.8:
                rows.append((y["alt_current_a"], y["alt_torque_nm"], y["battery_voltage_v"], y["alt_exc_current_a"]))
        means[fidelity] = np.mean(rows, axis=0)
    np.testing.assert_allclose(means["hil"][:2], means["mil"][:2], rtol=0.05)
    np.testing.assert_allclose(means["hil"][2], means["mil"][2], atol=0.05)
    np.testing.assert_allclose(means["hil"][3], means["mil"][3], rtol=0.05)
