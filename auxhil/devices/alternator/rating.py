"""Data-sheet operating points: output current and efficiency at full excitation, cold and hot (ISO 8854 style).

An alternator's data sheet gives its output current at a test voltage (13.5 V
for a 14 V machine) and full excitation over the rotor speed, once with the
machine cold (at the ambient temperature) and once hot (its temperatures
stabilised at each speed).  :func:`full_excitation_point` computes such a
point from the hil model's own pieces: the bridge map's cycle averages
(:func:`.hilmap.hil_steady_cycle`), the field current ``V / R_f(T_r)`` of a
fully excited field (duty 1) and, for the hot curve, the fixed point of the
thermal network's steady state (:func:`.thermal.steady_temperatures`) with
the losses at those temperatures.

Efficiency is the net electrical output over the mechanical input,
``V (I_dc - i_f) / (T omega_m)``: the field is supplied from B+, so its
current is not output.  A tool for tests, figures and documentation; the
device model steps the same physics in time.
"""

from __future__ import annotations

from dataclasses import dataclass

from auxhil.devices.alternator.hilmap import BridgeMap, hil_steady_cycle
from auxhil.devices.alternator.machine import MachineParams, SteadyCycle
from auxhil.devices.alternator.thermal import Temperatures, steady_temperatures
from auxhil.errors import ModelError
from auxhil.signals import RPM_TO_RAD_S

#: ISO 8854 test voltage of a 14 V alternator, V
TEST_VOLTAGE_14V = 13.5


@dataclass(frozen=True)
class RatedPoint:
    """One full-excitation operating point."""

    #: rotor speed, rpm
    rotor_rpm: float
    #: net output current at B+ (bridge current less the field's), A
    current_a: float
    #: net electrical output over mechanical input, -
    efficiency: float
    #: field current, A
    field_current_a: float
    #: field winding copper loss, W
    field_loss_w: float
    #: node temperatures the point was computed at, C
    temperatures: Temperatures
    #: the bridge's and the shaft's cycle averages at that point
    cycle: SteadyCycle

    @property
    def mechanical_w(self) -> float:
        """Mechanical input ``T omega_m``, W."""
        return self.cycle.torque_nm * self.cycle.omega_m


def full_excitation_point(
    p: MachineParams, bmap: BridgeMap, rotor_rpm: float, voltage_v: float = TEST_VOLTAGE_14V,
    ambient_c: float = 25.0, hot: bool = True, iterations: int = 200,
) -> RatedPoint:
    """The output at full excitation and ``voltage_v``: cold (every node at ``ambient_c``) or hot (stabilised).

    The hot point iterates losses -> steady temperatures -> resistances to a fixed point (a contraction: the
    resistances change by a few per mille per kelvin); refused if it does not settle within ``iterations``.
    """
    if p.thermal is None and hot:
        raise ModelError("expected a machine with an alternator.thermal section for a hot point, but got none")
    w = rotor_rpm * RPM_TO_RAD_S
    temps = Temperatures(ambient_c, ambient_c, ambient_c)
    for _ in range(iterations if hot else 1):
        r_f = p.rotor_resistance_at(temps.rotor_c)
        i_f = voltage_v / r_f
        cycle = hil_steady_cycle(bmap, p, w, i_f, voltage_v, stator_temp_c=temps.stator_c)
        field_w = r_f * i_f * i_f
        if not hot or p.thermal is None:
            break
        nxt = steady_temperatures(
            p.thermal, w, ambient_c, cycle.copper_loss_w + cycle.iron_loss_w + cycle.stray_loss_w, field_w,
            cycle.diode_loss_w,
        )
        settled = max(abs(a - b) for a, b in zip(nxt, temps)) < 1e-6
        temps = nxt
        if settled:
            break
    else:
        raise ModelError(f"expected the hot point at {rotor_rpm} rpm to settle, but it did not in {iterations} steps")
    current = cycle.i_dc_a - i_f
    mech = cycle.torque_nm * w
    eff = voltage_v * current / mech if mech > 0.0 else 0.0
    return RatedPoint(rotor_rpm, current, eff, i_f, field_w, temps, cycle)


__all__ = ["TEST_VOLTAGE_14V", "RatedPoint", "full_excitation_point"]
