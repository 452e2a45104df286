"""Vane-pump geometry shared by both fidelities (thesis 4.3.2, 4.3.3).

The chamber wall is the curve ``r = L_cw(theta)`` of (4.41) in polar
coordinates about the rotor centre, ``theta`` measured from the minor axis
(where the rotor of radius ``L_1`` touches the wall) in the direction of
rotation.  A seal is the space between two neighbouring (thin) vanes; it is
named by the angle ``theta_i`` of its trailing vane and spans
``[theta_i, theta_i + Delta_N]``.

The geometric displacement follows from (4.50): each seal swells from
``V_min`` to ``V_max`` and back twice per revolution (two chambers), so the
volume pumped per revolution is ``2 N (V_max - V_min) = N b (L_2^2 - L_1^2)
sin(Delta_N)`` and, per radian, :func:`displacement_m3_rad`.  This is the
``V_p`` of (4.36)-(4.39) for this geometry.
"""

from __future__ import annotations

import logging
import math
import sys

from auxhil import diskcache
from auxhil.devices.pump.params import PumpParams
from auxhil.lazynumpy import np

LOG = logging.getLogger(__name__)

#: the stored friction coefficients' kind in :mod:`auxhil.diskcache`
FRICTION_STORE_KIND = "pump-friction-coefficient"


def displacement_m3_rad(p: PumpParams) -> float:
    """Geometric displacement ``V_p`` per radian of the shaft, m^3/rad."""
    d2 = p.chamber_major_radius_m**2 - p.rotor_radius_m**2
    return p.vanes * p.chamber_depth_m * d2 * math.sin(p.pitch_rad) / (2.0 * math.pi)


def wall_radius_m(p: PumpParams, theta: np.ndarray) -> np.ndarray:
    """``L_cw(theta)`` of (4.41), m."""
    l1 = p.rotor_radius_m
    l2 = p.chamber_major_radius_m
    s = np.sin(theta)
    return np.sqrt(l1 * l1 - (l1 * l1 - l2 * l2) * s * s)


def seal_volume_m3(p: PumpParams, theta: np.ndarray) -> np.ndarray:
    """Volume of the seal whose trailing vane is at ``theta``, (4.50), m^3."""
    k = 0.25 * p.chamber_depth_m * (p.chamber_major_radius_m**2 - p.rotor_radius_m**2)
    dn = p.pitch_rad
    return k * (dn - math.sin(dn) * np.cos(2.0 * theta + dn))


def vane_area_moment_m3(p: PumpParams, theta: np.ndarray) -> np.ndarray:
    """Pressure-to-torque factor of a vane at ``theta``, m^3.

    (4.61)-(4.63): active area ``b (L_cw - L_1)`` times moment arm
    ``(L_1 + L_cw) / 2`` = ``b (L_cw^2 - L_1^2) / 2``; a pressure difference
    across the vane (front minus back) times this is the vane's torque.
    """
    s = np.sin(theta)
    return 0.5 * p.chamber_depth_m * (p.chamber_major_radius_m**2 - p.rotor_radius_m**2) * s * s


def vane_normal_accel_per_w2(p: PumpParams, theta: np.ndarray) -> np.ndarray:
    """Inward wall force per vane mass and per speed squared, ``-a_v / w^2`` of (4.45), m/rad^2.

    ``a_v = R'' - R w^2`` with ``R = L_cw - L_v / 2`` (4.42) and ``R''`` from
    (4.44) at constant speed.  The wall pushes the vane inwards with
    ``m_v (R w^2 - R'')``; where that would be negative the vane lifts off the
    wall (no contact, no friction), so it is clipped at zero.
    """
    l1 = p.rotor_radius_m
    l2 = p.chamber_major_radius_m
    d = l1 * l1 - l2 * l2
    s = np.sin(theta)
    c = np.cos(theta)
    lcw = np.sqrt(l1 * l1 - d * s * s)
    r = lcw - 0.5 * p.vane_length_m
    r_dd = -(d * (c * c - s * s) / lcw + d * d * c * c * s * s / lcw**3)
    return np.maximum(r - r_dd, 0.0)


def friction_torque_per_w2(p: PumpParams, theta: np.ndarray) -> np.ndarray:
    """Friction torque of one vane at ``theta`` per speed squared, (4.47), N m s^2/rad^2.

    Friction force ``mu_f`` times the wall's normal force, acting at the vane
    tip radius ``L_cw``.
    """
    return p.friction_coefficient * p.vane_mass_kg * wall_radius_m(p, theta) * vane_normal_accel_per_w2(p, theta)


def mean_friction_coefficient(p: PumpParams, samples: int = 4096) -> float:
    """Cycle-mean friction torque of all vanes over ``w^2``, N m s^2/rad^2.

    ``T_f,mean = K_f w^2``: the mean of (4.47) over one revolution (midpoint rule), stored between
    processes (:mod:`auxhil.diskcache`, keyed by the parameters and this module's source): building a
    pump then needs no numpy.
    """
    key = f"{diskcache.source_hash(sys.modules[__name__])}|{samples}|{p!r}"
    return diskcache.stored(FRICTION_STORE_KIND, key, lambda: _mean_friction_coefficient(p, samples))


def _mean_friction_coefficient(p: PumpParams, samples: int) -> float:
    theta = (np.arange(samples) + 0.5) * (2.0 * math.pi / samples)
    return float(p.vanes * np.mean(friction_torque_per_w2(p, theta)))
