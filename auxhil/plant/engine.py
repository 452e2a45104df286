"""A minimal engine for the belt's torque mode: friction rising with speed and a rev limiter.

In torque mode ``engine_torque_nm`` is the engine's *indicated* torque (what the
combustion gives the crank); the crank sees

    T_crank = f T_ind - T_f(w),    f = 0 while the rev limiter cuts fuel, else 1

with the friction torque of a four-stroke engine from its friction mean
effective pressure,

    T_f = fmep V_d / (4 pi),   fmep = c0 + c1 (n / 1000) + c2 (n / 1000)^2,  n in rpm,

the motored-friction correlation for spark-ignition engines of 0.845-2 L
(Heywood, *Internal Combustion Engine Fundamentals*, 1988, eq. 13.15:
``c0 = 0.97``, ``c1 = 0.15``, ``c2 = 0.05`` bar).  The limiter cuts fuel when the
crank passes ``rev_limit_rpm`` and restores it below ``rev_limit_rpm -
rev_limit_hysteresis_rpm``: with any input torque the crank stays within one
frame's overshoot of the limit, inside ``engine_speed_rpm``'s range.  The
friction acts only while the crank turns (the belt holds a stopped crank at 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auxhil.params import Checks
from auxhil.signals import RAD_S_TO_RPM

#: J per (bar m^3): 1 bar x 1 m^3
_PA_PER_BAR = 1.0e5


@dataclass(frozen=True)
class EngineParams:
    """The ``belt.engine`` section: friction and rev limiter of the torque mode."""

    #: swept volume of the engine, m^3 (four-stroke); range [1e-4, 0.02]
    displacement_m3: float
    #: friction mean effective pressure at zero speed, bar; range [0, 5]
    fmep_constant_bar: float
    #: its rise per 1000 rpm, bar; range [0, 2]
    fmep_linear_bar: float
    #: its rise per (1000 rpm)^2, bar; range [0, 1]
    fmep_quadratic_bar: float
    #: crank speed above which the rev limiter cuts fuel, rpm; range [500, 8000]
    rev_limit_rpm: float
    #: fuel returns below rev_limit_rpm minus this, rpm; range [0, 2000]
    rev_limit_hysteresis_rpm: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("displacement_m3", 1.0e-4, 0.02)
        c.in_range("fmep_constant_bar", 0.0, 5.0)
        c.in_range("fmep_linear_bar", 0.0, 2.0)
        c.in_range("fmep_quadratic_bar", 0.0, 1.0)
        c.in_range("rev_limit_rpm", 500.0, 8000.0)
        c.in_range("rev_limit_hysteresis_rpm", 0.0, 2000.0)
        c.done()


def friction_torque_nm(p: EngineParams, w: float) -> float:
    """Friction torque of the engine at crank speed ``w`` (rad/s), Nm (0 at rest)."""
    if w <= 0.0:
        return 0.0
    n = w * RAD_S_TO_RPM / 1000.0
    fmep = p.fmep_constant_bar + n * (p.fmep_linear_bar + n * p.fmep_quadratic_bar)
    return fmep * _PA_PER_BAR * p.displacement_m3 / (4.0 * math.pi)


def fuel_cut(p: EngineParams, w: float, was_cut: bool) -> bool:
    """Whether the rev limiter cuts fuel at crank speed ``w`` (rad/s), given its state before."""
    rpm = w * RAD_S_TO_RPM
    if was_cut:
        return rpm > p.rev_limit_rpm - p.rev_limit_hysteresis_rpm
    return rpm > p.rev_limit_rpm


def crank_torque_nm(p: EngineParams, w: float, indicated_nm: float, cut: bool) -> float:
    """Torque the engine puts on the belt at ``w``: the indicated torque unless cut, less friction, Nm."""
    return (0.0 if cut else indicated_nm) - friction_torque_nm(p, w)
