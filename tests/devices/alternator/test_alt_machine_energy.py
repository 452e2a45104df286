"""Energy balance of the in-cycle (mil) machine and of the hil map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.alternator import max_rotor_speed_rad_s
from auxhil.devices.alternator.hilmap import bridge_map, hil_steady_cycle
from auxhil.devices.alternator.machine import mil_steady_cycle
from auxhil.signals import RPM_TO_RAD_S

from .alt_helpers import default_params

MACHINE = default_params().machine


POINTS = [(1800.0, 7.0), (3000.0, 4.0), (6000.0, 6.0), (9000.0, 2.5)]


@pytest.mark.parametrize(
    ("rotor_rpm", "i_f", "h"),
    # the fine mil step, and the real-time substep (0.9 electrical rad per step at 9000 rotor rpm)
    [(*p, 2e-5) for p in POINTS] + [(*p, 1.6e-4) for p in POINTS],
)
def test_mil_mean_torque_times_speed_is_dc_power_plus_losses(rotor_rpm: float, i_f: float, h: float) -> None:
    """mean(T) w_m = V_dc I_dc + R sum i^2 + 2 V_d I_dc + P_fe + P_st + T_f w_m, cycle-averaged, within 1%."""
    w = rotor_rpm * RPM_TO_RAD_S
    r = mil_steady_cycle(MACHINE, w, i_f, 14.0, h)
    assert r.i_dc_a > 5.0  # a loaded operating point
    assert r.iron_loss_w > 0.0 and r.stray_loss_w > 0.0  # every loss is there and counted
    mechanical = r.torque_nm * w
    electrical = (r.dc_power_w + r.copper_loss_w + r.diode_loss_w + r.iron_loss_w + r.stray_loss_w
                  + r.torque_friction_nm * w)
    np.testing.assert_allclose(mechanical, electrical, rtol=0.01)
    # the losses are the ones named: the copper loss is R times the mean square phase current,
    # positive, and the electromagnetic power exceeds the DC power by exactly the losses
    assert r.copper_loss_w > 0.0
    np.testing.assert_allclose(r.torque_em_nm * w - r.dc_power_w, r.copper_loss_w + r.diode_loss_w, rtol=0.02)


@pytest.mark.parametrize(("rotor_rpm", "i_f", "v_dc"), [(2000.0, 7.0, 13.0), (4500.0, 5.0, 14.5), (12000.0, 3.0, 14.0)])
def test_hil_energy_balance_holds_by_construction(rotor_rpm: float, i_f: float, v_dc: float) -> None:
    bmap = bridge_map(MACHINE, max_rotor_speed_rad_s(3.0))
    w = rotor_rpm * RPM_TO_RAD_S
    r = hil_steady_cycle(bmap, MACHINE, w, i_f, v_dc)
    assert r.i_dc_a > 5.0
    assert r.iron_loss_w > 0.0 and r.stray_loss_w > 0.0
    np.testing.assert_allclose(
        r.torque_nm * w,
        r.dc_power_w + r.copper_loss_w + r.diode_loss_w + r.iron_loss_w + r.stray_loss_w + r.torque_friction_nm * w,
        rtol=1e-12,
    )


def test_friction_and_windage_are_the_documented_laws() -> None:
    """T_f = T_f0 tanh(w / w_s) + k_w w^2: ~0 at standstill, T_f0 + k_w w^2 when turning."""
    assert MACHINE.friction_torque(0.0) == 0.0
    w = 6000.0 * RPM_TO_RAD_S
    expected = MACHINE.friction_torque_nm + MACHINE.windage_coefficient_nm_s2 * w * w
    np.testing.assert_allclose(MACHINE.friction_torque(w), expected, rtol=1e-9)
    # the shipped values: ~60 W of friction and ~150 W of windage at 6000 rotor rpm
    np.testing.assert_allclose(MACHINE.friction_torque_nm * w, 63.0, rtol=0.05)
    np.testing.assert_allclose(MACHINE.windage_coefficient_nm_s2 * w**3, 150.0, rtol=0.05)


def test_equivalent_phase_inductance_is_design_note_6() -> None:
    """lambda_a = (L_ls + 3/2 L_ms) i_a + L_ar i_r when i_a + i_b + i_c = 0 (not 1/2 L_ms - L_ls)."""
    l_ls = MACHINE.stator_leakage_inductance_h
    l_ms = MACHINE.stator_magnetizing_inductance_h
    # (4.31) with L_s = L_ls + L_ms and L_ss = -L_ms / 2 for a balanced current set
    i = np.array([1.0, -0.3, -0.7])
    matrix = np.full((3, 3), -0.5 * l_ms) + np.eye(3) * (l_ls + 1.5 * l_ms)
    lam = matrix @ i
    np.testing.assert_allclose(lam, MACHINE.phase_inductance_h * i, rtol=1e-12)
    assert not math.isclose(MACHINE.phase_inductance_h, 0.5 * l_ms - l_ls)
