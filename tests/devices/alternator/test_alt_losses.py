"""Iron and stray load losses, saturation, and the efficiency and output-current curves they give."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.alternator import max_rotor_speed_rad_s
from auxhil.devices.alternator.hilmap import bridge_map
from auxhil.devices.alternator.losses import IronLoss
from auxhil.devices.alternator.rating import full_excitation_point
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import BASE_INPUTS, default_params, model

PARAMS = default_params()
MACHINE = PARAMS.machine
BMAP = bridge_map(MACHINE, max_rotor_speed_rad_s(3.0))


def test_saturated_flux_linkage_is_the_documented_knee() -> None:
    """psi = L_sr i_f / (1 + (i_f / i_sat)^n)^(1/n): by hand with L_sr = sqrt(0.2 H x 40 uH), 4.5 A, n = 4."""
    l_sr = math.sqrt(0.2 * 4.0e-5)  # 2.828 mH, coupling 1
    # 7 A: (7/4.5)^4 = 5.8552, (6.8552)^(1/4) = 1.61810 -> 12.236 mWb (the unsaturated 19.8 mWb bent over)
    np.testing.assert_allclose(MACHINE.flux_linkage_wb(7.0), l_sr * 7.0 / 1.61810, rtol=1e-5)
    np.testing.assert_allclose(MACHINE.flux_linkage_wb(7.0), 12.236e-3, rtol=1e-4)
    # well below the knee it is linear, and it never falls with the current
    np.testing.assert_allclose(MACHINE.flux_linkage_wb(0.5), l_sr * 0.5, rtol=1e-4)
    currents = np.linspace(0.0, 20.0, 201)
    assert np.all(np.diff([MACHINE.flux_linkage_wb(i) for i in currents]) > 0.0)


def test_iron_loss_is_the_steinmetz_formula_worked_by_hand() -> None:
    """6000 rotor rpm, full field (7 A): f = 6 x 100 Hz = 600 Hz, B = psi / (N A) = 12.236 mWb / (20 x 3.8 cm^2).

    B = 1.6100 T; hysteresis 1.0 kg x 0.05 x 600 x 1.61^2 = 77.76 W; eddy 1.0 kg x 2.2e-4 x 600^2 x 1.61^2
    = 205.3 W; together 283.1 W, drawn from the shaft as 283.1 W / 628.3 rad/s = 0.4505 Nm.
    """
    w = 6000.0 * RPM_TO_RAD_S
    psi = MACHINE.flux_linkage_wb(7.0)
    b = psi / (20.0 * 3.8e-4)
    np.testing.assert_allclose(b, 1.6100, rtol=1e-4)
    hand = 1.0 * (0.05 * 600.0 * b**2.0 + 2.2e-4 * 600.0**2 * b**2)
    np.testing.assert_allclose(hand, 283.1, rtol=1e-3)
    np.testing.assert_allclose(MACHINE.iron_loss_w(w, psi), hand, rtol=1e-9)
    torques = IronLoss(MACHINE.losses, MACHINE.pole_pairs, MACHINE.friction_smoothing_rad_s).torques(w, psi, 0.0)
    np.testing.assert_allclose(torques.iron_nm * w, hand, rtol=1e-9)
    assert torques.stray_nm == 0.0  # no current, no stray load loss
    # the law's shape: hysteresis ~ f, eddy ~ f^2 (at a fixed flux, doubling the speed)
    p1, p2 = MACHINE.iron_loss_w(w, psi), MACHINE.iron_loss_w(2.0 * w, psi)
    np.testing.assert_allclose(p2, 2.0 * 77.76 + 4.0 * 205.3, rtol=2e-3)
    assert p1 < p2


def test_stray_load_loss_is_an_equivalent_resistance_growing_with_frequency() -> None:
    """P_st = k_st omega_e <sum i^2>: at 6000 rpm and 150 A (<sum i^2> ~ 3 (0.816 x 150)^2) ~2.3 % of the input."""
    w = 6000.0 * RPM_TO_RAD_S
    sum_sq = 3.0 * (0.816 * 150.0) ** 2
    expected = 5.7e-7 * 6.0 * w * sum_sq  # 5.7e-7 x 3769.9 rad/s x 44945 A^2 = 96.6 W
    np.testing.assert_allclose(MACHINE.stray_loss_w(w, sum_sq), expected, rtol=1e-12)
    np.testing.assert_allclose(expected, 96.6, rtol=1e-3)
    torques = IronLoss(MACHINE.losses, MACHINE.pole_pairs, MACHINE.friction_smoothing_rad_s).torques(w, 0.0, sum_sq)
    np.testing.assert_allclose(torques.stray_nm * w, expected, rtol=1e-12)
    assert torques.iron_nm == 0.0  # no flux, no iron loss


def test_a_hil_step_brakes_the_shaft_by_every_loss_it_reports() -> None:
    """T w_m = (V_dc + 2 V_d) I_dc + P_cu + P_fe + P_st + P_mech exactly, and the reported powers add up to it."""
    m = model("hil")
    x = m.initial_state()._replace(i_f=6.0, v_dc=14.0)
    w = 5000.0 * RPM_TO_RAD_S
    u = dict(BASE_INPUTS, electrical_load_w=1500.0)
    u[SHAFT_SPEED] = w
    u[SHAFT_ACCEL] = 0.0
    _, y = m.step(3 * 1.6e-3, 1.6e-3, x, u)
    losses = ("alt_stator_copper_loss_w", "alt_rectifier_loss_w", "alt_iron_loss_w", "alt_stray_loss_w",
              "alt_mechanical_loss_w")
    assert all(y[k] > 0.0 for k in losses)
    i_dc = y["alt_rectifier_loss_w"] / (2.0 * MACHINE.diode_forward_drop_v)
    np.testing.assert_allclose(
        y["alt_torque_nm"] * w, 14.0 * i_dc + sum(y[k] for k in losses), rtol=1e-12
    )
    np.testing.assert_allclose(y["alt_iron_loss_w"], MACHINE.iron_loss_w(w, MACHINE.flux_linkage_wb(6.0)), rtol=1e-12)


SPEEDS = (1300.0, 1500.0, 1800.0, 2200.0, 2500.0, 3000.0, 4000.0, 5000.0, 6000.0, 9000.0, 12000.0, 18000.0)


@pytest.fixture(scope="module")
def hot_curve() -> dict[float, float]:
    return {s: full_excitation_point(MACHINE, BMAP, s, hot=True).efficiency for s in SPEEDS}


def test_efficiency_starts_near_zero_at_cut_in(hot_curve: dict[float, float]) -> None:
    """Just above cut-in the output is small beside the field and friction losses."""
    cut_in = full_excitation_point(MACHINE, BMAP, 1300.0, hot=True)
    assert cut_in.current_a < 10.0  # 1300 rpm is at the hot machine's cut-in
    assert hot_curve[1300.0] < 0.1
    assert hot_curve[1500.0] > hot_curve[1300.0] + 0.3  # then it climbs steeply


def test_efficiency_peaks_at_60_to_70_percent_at_a_few_thousand_rpm(hot_curve: dict[float, float]) -> None:
    best = max(hot_curve, key=lambda s: hot_curve[s])
    assert 1500.0 <= best <= 4000.0
    assert 0.60 <= hot_curve[best] <= 0.70


def test_efficiency_falls_at_high_speed_with_iron_windage_and_stray_losses(hot_curve: dict[float, float]) -> None:
    peak = max(hot_curve.values())
    assert hot_curve[6000.0] < peak - 0.1
    assert hot_curve[12000.0] < hot_curve[9000.0] < hot_curve[6000.0]
    assert hot_curve[18000.0] < 0.3
    # and the speed-dependent losses are what does it: at 12000 rpm iron + stray + mechanical exceed copper
    p = full_excitation_point(MACHINE, BMAP, 12000.0, hot=True)
    speed_losses = p.cycle.iron_loss_w + p.cycle.stray_loss_w + p.cycle.torque_friction_nm * p.cycle.omega_m
    assert speed_losses > p.cycle.copper_loss_w


def test_iso_8854_hot_output_is_below_cold_by_a_data_sheet_margin() -> None:
    """At 6000 rpm the hot output is 5-15 % below the cold one (data sheets' cold / hot ratings); near cut-in
    (1800 rpm) the margin is larger, because the hot machine also cuts in later."""
    drops = {}
    for rpm in (1800.0, 6000.0):
        cold = full_excitation_point(MACHINE, BMAP, rpm, hot=False)
        hot = full_excitation_point(MACHINE, BMAP, rpm, hot=True)
        assert hot.temperatures.stator_c > cold.temperatures.stator_c + 40.0  # a stabilised, loaded machine
        drops[rpm] = 1.0 - hot.current_a / cold.current_a
    assert 0.05 <= drops[6000.0] <= 0.15
    assert drops[6000.0] < drops[1800.0] < 0.30


def test_the_model_stays_at_the_hot_point_it_is_started_at() -> None:
    """The rating tool and the time-stepped model agree: started at the hot 6000 rpm point (full excitation,
    13.5 V battery), the hil model holds its temperatures and delivers the hot point's current."""
    point = full_excitation_point(MACHINE, BMAP, 6000.0, hot=True)
    params = default_params(battery={"ocv_v": [13.5] * 5, "series_resistance_ohm": 1e-4,
                                     "polarization_charge_ohm": 0.0})
    m = model("hil", params)
    ts, tr, td = point.temperatures
    x = m.initial_state()._replace(i_f=point.field_current_a, t_stator=ts, t_rotor=tr, t_diode=td)
    u = dict(BASE_INPUTS, electrical_load_w=0.0, alternator_setpoint_v=16.0, alternator_exc_limit_a=20.0)
    u[SHAFT_SPEED] = 6000.0 * RPM_TO_RAD_S
    u[SHAFT_ACCEL] = 0.0
    h = 1.6e-3
    for k in range(round(2.0 / h)):
        x, y = m.step(k * h, h, x, u)
    np.testing.assert_allclose(y["alt_current_a"], point.current_a, rtol=0.01)
    np.testing.assert_allclose([x.t_stator, x.t_rotor, x.t_diode], [ts, tr, td], atol=0.05)


def test_a_machine_without_a_losses_section_has_no_iron_or_stray_torque() -> None:
    """``alternator.losses: null`` is a valid machine whose iron and stray torques are 0 at any operating point."""
    none = IronLoss(None, MACHINE.pole_pairs, MACHINE.friction_smoothing_rad_s)
    for omega_m, psi, i_sq in ((628.3, 12.2e-3, 3.0e4), (50.0, 1e-3, 10.0)):
        assert none.torques(omega_m, psi, i_sq) == (0.0, 0.0)
