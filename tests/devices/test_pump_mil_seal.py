"""One seal of the ODE model (4.52)-(4.57) against hand-worked limits.

* Trapped (no port area): mass is conserved and the bulk modulus (4.54)
  integrates to ``p = p0 + beta ln(V0 / V)``; a shrinking seal gains pressure
  (the thesis's (4.57) has the sign of its ``dV/dtheta`` term reversed).
* Fully over a port at constant speed: the orifice (4.56) must pass the
  swept flow ``Q = w dV/dtheta``, so the seal sits ``rho/2 (Q / C_d A)^2``
  below the intake pressure (inlet) or above the discharge pressure (outlet).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxhil.devices.pump import PumpMil, PumpMilState, PumpParams
from auxhil.plant.base import SHAFT_SPEED

from .pump_helpers import fixed_pressure


def _u(w: float) -> dict[str, float]:
    return {SHAFT_SPEED: w, "pump_valve_duty": 1.0, "steering_torque_nm": 0.0}


def _volume(p: PumpParams, theta: float) -> float:
    """(4.48) by quadrature: b * int (L_cw^2 - L_1^2) / 2 over the seal's arc."""
    th = np.linspace(theta, theta + p.pitch_rad, 20001)
    lcw2 = p.rotor_radius_m**2 * np.cos(th) ** 2 + p.chamber_major_radius_m**2 * np.sin(th) ** 2
    return float(p.chamber_depth_m * np.trapezoid(0.5 * (lcw2 - p.rotor_radius_m**2), th))


def test_trapped_seal_follows_the_bulk_modulus() -> None:
    p = fixed_pressure(10.0, port_area_m2=1e-15)
    model = PumpMil(p, 1.0)
    start = math.pi / 2 - p.pitch_rad / 2  # seal 0 at its largest volume, about to shrink
    p0 = 10e5
    x = PumpMilState(start, np.full(p.vanes, p0), 1.0)
    w, steps = 100.0, 60
    h = math.radians(3.0) / steps / w
    for k in range(steps):
        x, _ = model.step(k * h, h, x, _u(w))
    end = x.angle_rad  # where the seals were last updated (the pump at its own step: within 0.5 deg of 3 deg)
    assert start + math.radians(2.5) <= end <= start + math.radians(3.0) + 1e-12
    expected = p0 + p.oil_bulk_modulus_pa * math.log(_volume(p, start) / _volume(p, end))
    assert expected > p0 + 25e5  # 2.5-3 deg past the maximum: 33-39 bar of compression
    np.testing.assert_allclose(x.seal_pressure_pa[0], expected, rtol=1e-6)


@pytest.mark.parametrize("w", [300.0, 600.0])
@pytest.mark.parametrize(("port", "centre_deg"), [("inlet", 45.0), ("outlet", 135.0)])
def test_seal_over_a_port_passes_its_swept_flow_through_the_orifice(w: float, port: str, centre_deg: float) -> None:
    p = fixed_pressure(50.0)
    model = PumpMil(p, 1.0)
    dn = p.pitch_rad
    # seal 0 centred on the port: fully open, and its volume changes fastest (sin(2 theta + Delta) = +-1)
    target = math.radians(centre_deg) - dn / 2
    step = math.radians(0.5)  # half the largest angle: the seals are updated every step (the pump's own step)
    n_target = round(target / step)
    h = step / w
    x = model.initial_state()
    per_rev = round(2 * math.pi / step)
    for k in range(per_rev + n_target):
        x, _ = model.step(k * h, h, x, _u(w))
    theta = x.angle_rad
    np.testing.assert_allclose(theta, target, atol=1e-9)
    d = 1e-6
    q = w * abs(_volume(p, theta + d) - _volume(p, theta - d)) / (2 * d)
    drop = 0.5 * p.oil_density_kg_m3 * (q / (p.discharge_coefficient * p.port_area_m2)) ** 2
    boundary = p.intake_pressure_bar * 1e5 if port == "inlet" else 50e5
    expected = boundary - drop if port == "inlet" else boundary + drop
    np.testing.assert_allclose(x.seal_pressure_pa[0], expected, atol=0.002 * drop)


@pytest.mark.parametrize(
    ("trailing_deg", "share"),
    [
        (30.0, 0.0),  # over the inlet: p_l
        (60.0, 0.0),  # trailing vane at phi_2: the ramp starts
        (67.0, 0.5),  # half-way between phi_2 = 60 and phi_3 - Delta = 74
        (100.0, 1.0),  # over the outlet: p_r
        (162.0, 0.5),  # half-way down between phi_4 = 160 and phi_1 + 180 - Delta = 164
        (200.0, 0.0),  # the second chamber's inlet
        (247.0, 0.5),  # the second chamber's ramp
    ],
)
def test_profile_is_the_thesis_ramp_across_the_land(trailing_deg: float, share: float) -> None:
    # (4.58) with lands wider than a pitch: inlet 20-60 deg, outlet 110-160 deg, 36 deg pitch
    p = fixed_pressure(
        80.0, pressure_model="profile", inlet_open_deg=20.0, inlet_close_deg=60.0,
        outlet_open_deg=110.0, outlet_close_deg=160.0,
    )
    model = PumpMil(p, 1.0)
    pressure = model.profile_pressure(np.radians([trailing_deg]), 80e5)[0]
    np.testing.assert_allclose(pressure, share * 80e5, atol=1.0)
