"""Valve pressure losses and piston blow-by: what makes the compressor's delivery depend on speed.

**Valve losses.**  Gas enters and leaves the cylinders through reed valves
whose pressure drop grows with the square of the flow through them, ``dp =
zeta rho u^2 / 2`` with the port velocity ``u = A_p s' / A_v`` and the piston
speed ``s' = r tan(alpha) w sin(psi)``.  Over the stroke the mean of ``sin^2``
is 1/2, so the stroke-mean drop is

    dp = zeta rho (A_p r tan(alpha) w / A_v)^2 / 4,

``rho`` the vapour density at the line pressure.  The kernels keep their
closed-form valves: the suction valve now holds the cylinder at ``p_l - dp_s``
and the discharge valve at ``p_r + dp_d`` (:func:`valve_pressures`), so less
mass is trapped at the bottom dead centre and more re-expands from the top:
the volumetric efficiency falls with speed, and the indicated work per mass
rises.  The drop is capped at half the suction pressure (a choked port; far
beyond the data-sheet speeds).

**Blow-by.**  The gap of width ``delta`` between piston and bore (length ``L``
of the seal) lets gas pass to the crankcase as a laminar (Poiseuille) flow,

    mdot = rho K (p - p_cc),   K = pi B delta^3 / (12 mu L),

``rho = m / V`` the cylinder gas density.  With the volume held over a step
and ``p = C (V / m)^-gamma`` this is ``dp/dt = -a p (p - p_cc)`` with
``a = gamma K / V``, solved exactly:

    p(t) = p_cc / (1 - (1 - p_cc / p0) exp(-a p_cc t)),

a logistic whose late time constant is ``tau = V / (gamma K p_cc)``: at
standstill with the clutch engaged the cylinder pressures relax to the
crankcase pressure and the torque they hold on the plate decays.  Running, the
update is applied after each kernel sweep at the end volume (operator
splitting; ``h / tau`` is ~1e-4 in the hil frame).  Gas lost while a cylinder
compresses is gas the discharge valve does not deliver; gas lost during
re-expansion goes to the crankcase, which is bled back to suction, and changes
no delivery.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import exp
from typing import Final

from mypy_extensions import mypyc_attr

#: a cylinder within this relative volume of its suction limit has the valve open
_OPEN: Final = 1.0 + 1e-12
#: the suction valve's drop is capped at this share of the suction pressure (choked port)
MAX_SUCTION_DROP: Final = 0.5


@mypyc_attr(native_class=False)
@dataclass(frozen=True)
class Losses:
    """The derived constants of the valve losses and the blow-by of one cylinder bank."""

    #: dp_s = suction_k (tan(alpha) w)^2, Pa s^2
    suction_k: float
    #: dp_d = discharge_k (tan(alpha) w)^2, Pa s^2
    discharge_k: float
    #: laminar gap conductance K = pi B delta^3 / (12 mu L), m^3 / (s Pa); 0 = no blow-by
    conductance: float
    #: exponent and constant of p v^gamma = C
    gamma: float
    C: float
    #: line pressures p_l, p_r and crankcase pressure p_cc, Pa
    p_l: float
    p_r: float
    p_cc: float
    #: cos and sin of the pistons' phases
    cos_phi: tuple[float, ...]
    sin_phi: tuple[float, ...]


def build_losses(
    *, zeta: float, suction_port_m2: float, discharge_port_m2: float, area_m2: float, r: float,
    bore_m: float, clearance_m: float, seal_length_m: float, viscosity_pa_s: float,
    gamma: float, C: float, p_l: float, p_r: float, p_cc: float, phases: tuple[float, ...],
) -> Losses:
    """The loss constants from the geometry and the gas (the parameter docs give the sources)."""
    rho_l = (p_l / C) ** (1.0 / gamma)
    rho_r = (p_r / C) ** (1.0 / gamma)
    return Losses(
        suction_k=0.25 * zeta * rho_l * (area_m2 * r / suction_port_m2) ** 2,
        discharge_k=0.25 * zeta * rho_r * (area_m2 * r / discharge_port_m2) ** 2,
        conductance=math.pi * bore_m * clearance_m**3 / (12.0 * viscosity_pa_s * seal_length_m),
        gamma=gamma, C=C, p_l=p_l, p_r=p_r, p_cc=p_cc,
        cos_phi=tuple(math.cos(f) for f in phases), sin_phi=tuple(math.sin(f) for f in phases),
    )


def valve_pressures(lk: Losses, tan_a: float, w: float) -> tuple[float, float]:
    """Pressures the suction and discharge valves hold the cylinders to at a stroke and speed, Pa."""
    q = tan_a * w
    q *= q
    drop = lk.suction_k * q
    cap = MAX_SUCTION_DROP * lk.p_l
    return lk.p_l - (drop if drop < cap else cap), lk.p_r + lk.discharge_k * q


def relax_pressure(p0: float, p_cc: float, rate: float, t: float) -> float:
    """``p(t)`` of ``dp/dt = -(rate / p_cc) p (p - p_cc)`` from ``p0``: the exact logistic, Pa.

    ``rate = a p_cc = 1 / tau``; for ``p_cc = 0`` pass ``rate = a`` (then ``p0 / (1 + a p0 t)``).
    """
    if p_cc <= 0.0:
        return p0 / (1.0 + rate * p0 * t)
    return p_cc / (1.0 - (1.0 - p_cc / p0) * exp(-rate * t))


def time_constant_s(lk: Losses, volume_m3: float) -> float:
    """Late time constant ``V / (gamma K p_cc)`` of a shut cylinder's pressure relaxing to the crankcase, s."""
    return volume_m3 / (lk.gamma * lk.conductance * lk.p_cc)


def leak(
    lk: Losses, mass: tuple[float, ...], theta: float, v_off: float, k: float, h: float, v_l: float, v_r: float,
) -> tuple[tuple[float, ...], float]:
    """The trapped masses after ``h`` of blow-by at shaft angle ``theta``, and the mass lost by compressing cylinders.

    ``v_off``, ``k``: the bank's volumes ``V_i = v_off + k cos(theta - phi_i)``; ``v_l``, ``v_r``:
    the specific volumes at the valve pressures.  A cylinder with its suction valve open
    changes nothing (what leaks in from the crankcase the valve does not draw); one with its
    discharge valve open is at the discharge valve's pressure; a shut one at ``C (V/m)^-gamma``.
    The update ``dm = -(m / V) K (p - p_cc) h`` is explicit: in the frame ``K p h / V`` is ~1e-3,
    its error ~1e-6 of the step's leak.  At standstill :func:`leak_exact` applies.
    """
    K = lk.conductance
    if K <= 0.0 or h <= 0.0:
        return mass, 0.0
    p_cc = lk.p_cc
    C = lk.C
    ng = -lk.gamma
    p_r = C * math.pow(v_r, ng)
    kh = K * h
    ct = math.cos(theta)
    st = math.sin(theta)
    out = []
    lost = 0.0
    for m, cp, sp in zip(mass, lk.cos_phi, lk.sin_phi):
        v = v_off + k * (ct * cp + st * sp)  # cos(theta - phi)
        if m * v_l <= v * _OPEN:  # suction valve open: m on its limit V / v_l (to rounding)
            out.append(m)
            continue
        p = p_r if m * v_r >= v else C * math.pow(v / m, ng)  # discharge valve open: V / m <= v_r
        dm = m * kh * (p - p_cc) / v
        out.append(m - dm)
        if dm > 0.0 and st * cp - ct * sp >= 0.0:  # sin(theta - phi) >= 0: compressing
            lost += dm
    return tuple(out), lost


def leak_exact(
    lk: Losses, mass: tuple[float, ...], theta: float, v_off: float, k: float, h: float
) -> tuple[float, ...]:
    """The trapped masses after ``h`` of blow-by with the shaft at rest: each the exact logistic, kg.

    The valves are where the kernel left them (the model clips the masses to their limits at rest).
    """
    K = lk.conductance
    if K <= 0.0 or h <= 0.0:
        return mass
    g = lk.gamma
    ct = math.cos(theta)
    st = math.sin(theta)
    out = []
    for m, cp, sp in zip(mass, lk.cos_phi, lk.sin_phi):
        v = v_off + k * (ct * cp + st * sp)  # cos(theta - phi)
        p = lk.C * math.pow(v / m, -g)
        if p == lk.p_cc:
            out.append(m)
            continue
        a = g * K / v
        rate = a * lk.p_cc if lk.p_cc > 0.0 else a
        out.append(m * math.pow(relax_pressure(p, lk.p_cc, rate, h) / p, 1.0 / g))
    return tuple(out)
