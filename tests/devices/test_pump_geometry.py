"""Vane-pump geometry (thesis 4.3.2-4.3.3, 4.3.5) against independent routes.

Closed forms of the model are checked against direct quadrature of their
definitions, finite differences and virtual work.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auxhil.devices.pump import PumpMil, PumpParams
from auxhil.devices.pump.geometry import (
    _mean_friction_coefficient,
    displacement_m3_rad,
    mean_friction_coefficient,
    seal_volume_m3,
    vane_normal_accel_per_w2,
    wall_radius_m,
)

from .pump_helpers import DEFAULT, params, zero_lap


def _quad_seal_volume(p: PumpParams, theta1: float) -> float:
    """(4.48) by the trapezoidal rule: b * int (L_cw^2 - L_1^2) / 2 dtheta over one pitch."""
    th = np.linspace(theta1, theta1 + p.pitch_rad, 4001)
    integrand = 0.5 * (wall_radius_m(p, th) ** 2 - p.rotor_radius_m**2)
    return float(p.chamber_depth_m * np.trapezoid(integrand, th))


def test_wall_radius_is_the_distance_to_the_ellipse_parametrisation() -> None:
    # (4.40): x = -L1 cos, y = L2 sin; (4.41) is its distance from the centre
    th = np.linspace(0.0, 2 * math.pi, 97)
    x = -DEFAULT.rotor_radius_m * np.cos(th)
    y = DEFAULT.chamber_major_radius_m * np.sin(th)
    np.testing.assert_allclose(wall_radius_m(DEFAULT, th), np.hypot(x, y), rtol=1e-12)


@pytest.mark.parametrize("vanes", [8, 10, 12])
@pytest.mark.parametrize("theta_deg", [0.0, 17.0, 72.0, 133.0, 250.0])
def test_seal_volume_matches_quadrature_of_its_definition(vanes: int, theta_deg: float) -> None:
    p = params(**zero_lap(vanes))
    theta = math.radians(theta_deg)
    np.testing.assert_allclose(seal_volume_m3(p, np.array([theta]))[0], _quad_seal_volume(p, theta), rtol=1e-6)


@pytest.mark.parametrize("vanes", [8, 10, 12])
def test_displacement_is_twice_n_seal_strokes_per_revolution(vanes: int) -> None:
    p = params(**zero_lap(vanes))
    volumes = [_quad_seal_volume(p, t) for t in np.linspace(0.0, math.pi, 721)]
    per_rev = 2 * vanes * (max(volumes) - min(volumes))  # two chambers, N seals
    np.testing.assert_allclose(displacement_m3_rad(p) * 2 * math.pi, per_rev, rtol=1e-5)


def test_default_displacement_is_a_typical_steering_pump() -> None:
    cm3_per_rev = displacement_m3_rad(DEFAULT) * 2 * math.pi * 1e6
    assert 8.0 <= cm3_per_rev <= 16.0  # HPAS pumps: 8-16 cm3/rev


def test_vane_acceleration_matches_finite_differences() -> None:
    # (4.44)/(4.45) at constant speed: -a_v / w^2 = R - d2R/dtheta2, R = L_cw - L_v/2
    th = np.linspace(0.05, 2 * math.pi, 211)
    d = 1e-4

    def r(t: np.ndarray) -> np.ndarray:
        return wall_radius_m(DEFAULT, t) - DEFAULT.vane_length_m / 2

    r_dd = (r(th + d) - 2 * r(th) + r(th - d)) / d**2
    np.testing.assert_allclose(vane_normal_accel_per_w2(DEFAULT, th), r(th) - r_dd, rtol=1e-5, atol=1e-9)


def test_friction_of_a_nearly_circular_chamber_is_the_centrifugal_force_times_radius() -> None:
    # L_2 -> L_1: R'' -> 0, every vane presses with m (L_1 - L_v/2) w^2 at radius L_1
    l1 = DEFAULT.rotor_radius_m
    p = params(chamber_major_radius_m=l1 * 1.0001, vane_length_m=0.5 * l1)
    expected = p.friction_coefficient * p.vane_mass_kg * p.vanes * l1 * (l1 - p.vane_length_m / 2)
    np.testing.assert_allclose(mean_friction_coefficient(p), expected, rtol=1e-3)


@pytest.mark.parametrize("theta", [0.0, 0.3, 1.1, 2.0])
def test_vane_torque_is_the_virtual_work_of_the_seal_pressures(theta: float) -> None:
    # (4.61)-(4.63): T = -sum_s p_s dV_s/dtheta for any seal pressures
    p = params()
    model = PumpMil(p, 1.0)
    rng = np.random.default_rng(7)
    pressures = rng.uniform(0.0, 1e7, p.vanes)
    trailing = theta + model.offsets
    d = 1e-6
    dv = (seal_volume_m3(p, trailing + d) - seal_volume_m3(p, trailing - d)) / (2 * d)
    np.testing.assert_allclose(model.pressure_torque_nm(trailing, pressures), -np.dot(pressures, dv), rtol=1e-6)


@pytest.mark.parametrize("vanes", [8, 10, 12])
def test_port_table_reproduces_the_arc_overlap(vanes: int) -> None:
    # the hot path's table against a direct sampling of the overlap of the seal arc with the ports
    p = params(**zero_lap(vanes))
    model = PumpMil(p, 1.0)
    theta = np.random.default_rng(3).uniform(0.0, 4 * math.pi, 400)
    g_in, g_out = model.port_conductances_fast(theta)
    phi = np.radians([p.inlet_open_deg, p.inlet_close_deg, p.outlet_open_deg, p.outlet_close_deg])
    s = np.linspace(0.0, p.pitch_rad, 20001)  # points along each seal's arc
    pos = np.mod(theta[:, None] + s[None, :], math.pi)
    in_inlet = (pos > phi[0]) & (pos < phi[1])
    in_outlet = (pos > phi[2]) & (pos < phi[3])
    full = model.port_g
    np.testing.assert_allclose(g_in, full * in_inlet.mean(axis=1), atol=1e-3 * full)
    np.testing.assert_allclose(g_out, full * in_outlet.mean(axis=1), atol=1e-3 * full)
    assert np.all((g_in == 0) | (g_out == 0))  # lands >= one pitch: never both ports at once


def test_the_friction_coefficient_stored_between_processes_is_the_computed_one(tmp_path: Path,
                                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    p = params()
    computed = _mean_friction_coefficient(p, 4096)
    assert mean_friction_coefficient(p) == computed  # computed and stored
    assert list((tmp_path / "cache").glob("pump-friction-coefficient-*.json"))
    assert mean_friction_coefficient(p) == computed  # read back, to the last bit
    assert mean_friction_coefficient(p, 64) == _mean_friction_coefficient(p, 64)  # another key
