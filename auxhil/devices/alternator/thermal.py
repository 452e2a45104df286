"""Lumped thermal model of the alternator: stator, rotor and rectifier nodes, fan-cooled.

Three nodes with heat capacities ``C`` and conductances to the under-hood air
at ``T_a`` (input ``underhood_temp_c``)::

    C_s dT_s/dt = P_cu,s + P_fe + P_st - G_s(w) (T_s - T_a) - G_sr (T_s - T_r)
    C_r dT_r/dt = P_cu,f              - G_r(w) (T_r - T_a) + G_sr (T_s - T_r)
    C_d dT_d/dt = P_diode             - G_d(w) (T_d - T_a)

The stator takes its copper, iron and stray load losses, the rotor the field
winding's copper loss, the rectifier's heat sink the diodes' forward losses.
Stator and rotor exchange heat across the air gap (``G_sr``).  Friction and
windage heat the cooling air, which carries it out: they enter no node.

**Fan cooling.**  The alternator's own fan pushes air through it at a flow
proportional to the rotor speed, and a forced-convection film coefficient
grows like the air speed to the power 0.8 (turbulent flow, Nu ~ Re^0.8;
Incropera & DeWitt, *Fundamentals of Heat and Mass Transfer*, ch. 7), so each
conductance to ambient is ``G(w) = G_0 + G_fan (w / w_ref)^0.8``: ``G_0`` is
natural convection and conduction into the bracket at standstill.

**Copper resistance** follows the winding's node temperature,
``R(T) = R_20 (1 + alpha_20 (T - 20 C))`` with ``alpha_20 = 0.00393 / K``
(IEC 60028, annealed copper).

The nodes are stepped by explicit Euler at the model's step (thermal time
constants are minutes, the step milliseconds: ``h G / C`` is below 1e-4), so
the discrete heat balance (:class:`ThermalNetwork`) ``sum P h = sum heat out h + sum C dT`` is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, NamedTuple

from auxhil.params import Checks
from auxhil.signals import RPM_TO_RAD_S

#: exponent of the fan conductance's speed law (forced convection, turbulent: Nu ~ Re^0.8)
FAN_EXPONENT: Final = 0.8


@dataclass(frozen=True)
class ThermalParams:
    """Section ``alternator.thermal``: the three-node thermal network and the copper's temperature coefficient."""

    #: temperature at which the winding resistances are given, C; [-40, 200]; IEC 60028: 20 C
    reference_temp_c: float
    #: copper's temperature coefficient of resistance at the reference, 1/K; [0, 0.01]; IEC 60028: 0.00393
    copper_temp_coefficient_per_k: float
    #: temperature of every node at t = 0, C; [-40, 200]; estimate: a cold machine at the default ambient
    initial_temp_c: float
    #: stator (core, winding) heat capacity, J/K; [10, 1e5]; estimate: 1.0 kg steel x 460 + 0.5 kg copper x 385
    stator_heat_capacity_j_k: float
    #: rotor (claws, field winding) heat capacity, J/K; [10, 1e5]; estimate: 1.6 kg steel + 0.2 kg copper
    rotor_heat_capacity_j_k: float
    #: rectifier (diodes and heat sink) heat capacity, J/K; [1, 1e5]; estimate: 0.2 kg aluminium heat sink x 900
    diode_heat_capacity_j_k: float
    #: stator-to-ambient conductance at standstill G_s0, W/K; [0, 1000]; estimate: natural convection of the housing
    stator_still_conductance_w_k: float
    #: stator-to-ambient fan conductance G_s,fan at the reference speed, W/K; [0, 1000]; estimate: the stator
    #: winding settles ~110 K over ambient at full load and 6000 rpm (data sheets: insulation class H, 180 C)
    stator_fan_conductance_w_k: float
    #: rotor-to-ambient conductance at standstill, W/K; [0, 1000]; estimate
    rotor_still_conductance_w_k: float
    #: rotor-to-ambient fan conductance at the reference speed, W/K; [0, 1000]; estimate: the field winding
    #: settles ~90 K over ambient at full load and 6000 rpm
    rotor_fan_conductance_w_k: float
    #: rectifier-to-ambient conductance at standstill, W/K; [0, 1000]; estimate
    diode_still_conductance_w_k: float
    #: rectifier-to-ambient fan conductance at the reference speed, W/K; [0, 1000]; estimate: the diodes
    #: settle ~100 K over ambient at 150 A (press-fit diodes: junction limit 200 C)
    diode_fan_conductance_w_k: float
    #: stator-rotor conductance across the air gap G_sr, W/K; [0, 1000]; estimate
    stator_rotor_conductance_w_k: float
    #: rotor speed at which the fan conductances hold, rpm; [100, 30000]; estimate: 6000 rpm, the rated point
    fan_reference_speed_rpm: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("reference_temp_c", -40.0, 200.0)
        c.in_range("copper_temp_coefficient_per_k", 0.0, 0.01)
        c.in_range("initial_temp_c", -40.0, 200.0)
        c.in_range("stator_heat_capacity_j_k", 10.0, 1e5)
        c.in_range("rotor_heat_capacity_j_k", 10.0, 1e5)
        c.in_range("diode_heat_capacity_j_k", 1.0, 1e5)
        for name in ("stator_still_conductance_w_k", "stator_fan_conductance_w_k", "rotor_still_conductance_w_k",
                     "rotor_fan_conductance_w_k", "diode_still_conductance_w_k", "diode_fan_conductance_w_k",
                     "stator_rotor_conductance_w_k"):
            c.in_range(name, 0.0, 1000.0)
        for node in ("stator", "rotor", "diode"):
            name = f"{node}_still_conductance_w_k"
            total = getattr(self, name) + getattr(self, f"{node}_fan_conductance_w_k")
            c.check(name, not math.isfinite(total) or total > 0.0,
                    f"a path to ambient (a still or fan conductance of the {node} above 0)")
        c.in_range("fan_reference_speed_rpm", 100.0, 30000.0)
        c.done()

    def resistance(self, r_ref: float, temp_c: float) -> float:
        """A copper winding's resistance at ``temp_c``: ``R_ref (1 + alpha (T - T_ref))``, ohm."""
        return r_ref * (1.0 + self.copper_temp_coefficient_per_k * (temp_c - self.reference_temp_c))

    def conductances(self, omega_m: float) -> tuple[float, float, float]:
        """Stator, rotor and rectifier conductances to ambient at rotor speed ``omega_m``, W/K."""
        x = max(omega_m, 0.0) / (self.fan_reference_speed_rpm * RPM_TO_RAD_S)
        fan = x**FAN_EXPONENT
        return (
            self.stator_still_conductance_w_k + self.stator_fan_conductance_w_k * fan,
            self.rotor_still_conductance_w_k + self.rotor_fan_conductance_w_k * fan,
            self.diode_still_conductance_w_k + self.diode_fan_conductance_w_k * fan,
        )


class Temperatures(NamedTuple):
    """The three node temperatures, C."""

    stator_c: float
    rotor_c: float
    diode_c: float


def steady_temperatures(
    p: ThermalParams, omega_m: float, ambient_c: float, stator_w: float, rotor_w: float, diode_w: float
) -> Temperatures:
    """The nodes' steady state at fixed losses (the linear network solved), C."""
    gs, gr, gd = p.conductances(omega_m)
    g = p.stator_rotor_conductance_w_k
    # [gs + g, -g; -g, gr + g] [dTs, dTr] = [Ps, Pr]
    det = (gs + g) * (gr + g) - g * g
    dts = ((gr + g) * stator_w + g * rotor_w) / det
    dtr = (g * stator_w + (gs + g) * rotor_w) / det
    return Temperatures(ambient_c + dts, ambient_c + dtr, ambient_c + diode_w / gd)


class ThermalNetwork:
    """The three nodes of one machine, stepped by explicit Euler: constants read once, the conductances memoised
    on the speed (the model's hot path)."""

    def __init__(self, p: ThermalParams) -> None:
        self.params = p
        self._inv_cs = 1.0 / p.stator_heat_capacity_j_k
        self._inv_cr = 1.0 / p.rotor_heat_capacity_j_k
        self._inv_cd = 1.0 / p.diode_heat_capacity_j_k
        self._gsr = p.stator_rotor_conductance_w_k
        #: memo (omega_m, G_s, G_r, G_d): the speed is often held from frame to frame
        self._g: tuple[float, float, float, float] = (math.nan, 0.0, 0.0, 0.0)

    def step(
        self, ts: float, tr: float, td: float, h: float, omega_m: float, ambient_c: float,
        stator_w: float, rotor_w: float, diode_w: float,
    ) -> tuple[float, float, float, float]:
        """New stator, rotor and rectifier temperatures (C) and the heat to ambient over the step (W)."""
        g = self._g
        if g[0] != omega_m:
            g = (omega_m, *self.params.conductances(omega_m))
            self._g = g
        _, gs, gr, gd = g
        q_sr = self._gsr * (ts - tr)
        q_s = gs * (ts - ambient_c)
        q_r = gr * (tr - ambient_c)
        q_d = gd * (td - ambient_c)
        return (
            ts + h * (stator_w - q_s - q_sr) * self._inv_cs,
            tr + h * (rotor_w - q_r + q_sr) * self._inv_cr,
            td + h * (diode_w - q_d) * self._inv_cd,
            q_s + q_r + q_d,
        )


__all__ = [
    "FAN_EXPONENT",
    "Temperatures",
    "ThermalNetwork",
    "ThermalParams",
    "steady_temperatures",
]
