"""The canonical plant signals: names, units, physical ranges.

These names are the plant's whole interface.  Inputs come from a scenario, a
decoded frame or an operator; outputs go to the CSV, the bus and the tests.
The unit is in the name (``engine_speed_rpm``); inside the models everything
is SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final


@dataclass(frozen=True)
class Signal:
    #: canonical name, unit suffix included
    name: str
    #: unit as written in CSV headers and plots
    unit: str
    #: physical lower limit (inputs are clamped to it)
    minimum: float
    #: physical upper limit (inputs are clamped to it)
    maximum: float
    #: one line for humans
    description: str

    def clamp(self, value: float) -> float:
        """``value`` clamped to the physical range; NaN becomes the minimum."""
        if not value >= self.minimum:  # also catches NaN
            return self.minimum
        if value > self.maximum:
            return self.maximum
        return value


class InRangeInputs(dict[str, float]):
    """Plant inputs already checked where they were made: each a float within its range in :data:`INPUTS`.

    Not NaN, and infinite only where the range is unbounded (``ac_torque_limit_nm``: no limit).

    The bus decoder hands its inputs over as one, having scaled, clamped (to the intersection of the
    signal's range and the physical one) and counted every received value where the frame arrived;
    the plant then takes them without checking them again (3-4 % of a replay step's instructions).
    Whoever changes a value makes a plain ``dict`` of them first (the control plane's overrides do),
    and the plant checks that as any other mapping.
    """

    __slots__ = ()


_INF = math.inf

#: plant inputs, in their documented order
INPUTS: dict[str, Signal] = {
    s.name: s
    for s in (
        Signal("engine_speed_rpm", "rpm", 0.0, 8000.0, "crankshaft speed"),
        Signal("engine_torque_nm", "Nm", -500.0, 1500.0, "engine torque (belt torque mode only)"),
        Signal("electrical_load_w", "W", 0.0, 10000.0, "electrical consumers' demand"),
        Signal("alternator_setpoint_v", "V", 10.6, 16.0, "LIN target voltage"),
        Signal("alternator_lrc_s", "s", 0.0, 20.0, "LIN load-response-control ramp time, 0 = off"),
        Signal("alternator_exc_limit_a", "A", 0.0, 20.0, "LIN excitation current limit"),
        Signal(
            "alternator_lrc_cutoff_rpm", "rpm", 0.0, 20000.0,
            "LIN LRC cut-off: alternator rotor speed above which load-response control is off",
        ),
        Signal("ac_clutch", "0/1", 0.0, 1.0, "compressor clutch engaged"),
        Signal("ac_duty", "0..1", 0.0, 1.0, "compressor control-valve PWM duty"),
        Signal("ac_cooling_demand", "0..1", 0.0, 1.0, "cooling set point: share of the mass flow at full stroke"),
        Signal("pump_valve_duty", "0..1", 0.0, 1.0, "steering pump valve PWM duty, 1 = closed"),
        Signal("steering_torque_nm", "Nm", -20.0, 20.0, "driver's steering-wheel torque"),
        Signal("ac_torque_limit_nm", "Nm", 0.0, _INF, "engine ECU's limit on compressor mean torque"),
        Signal(
            "alternator_lin_age_s", "s", 0.0, _INF,
            "time since the last LIN master frame (0 offline); the regulator's LIN timeout reads it",
        ),
        Signal(
            "underhood_temp_c", "C", -40.0, 150.0,
            "air temperature around the alternator (its cooling air); ISO 16750-4 engine compartment -40 to 125 C",
        ),
    )
}

#: plant outputs in their documented order; devices may add their own after these
OUTPUTS: dict[str, Signal] = {
    s.name: s
    for s in (
        Signal("time_s", "s", 0.0, _INF, "simulated time"),
        Signal("engine_speed_rpm", "rpm", 0.0, 8000.0, "crankshaft speed"),
        Signal("ac_torque_nm", "Nm", -_INF, _INF, "compressor shaft torque"),
        Signal("alt_torque_nm", "Nm", -_INF, _INF, "alternator shaft torque"),
        Signal("pump_torque_nm", "Nm", -_INF, _INF, "steering pump shaft torque"),
        Signal("crank_load_torque_nm", "Nm", -_INF, _INF, "all devices reflected to the crank"),
        Signal("alt_current_a", "A", -_INF, _INF, "alternator DC output current"),
        Signal("alt_exc_current_a", "A", -_INF, _INF, "alternator excitation current"),
        Signal("alt_duty", "0..1", 0.0, 1.0, "excitation duty (LIN DFM)"),
        Signal("alt_voltage_v", "V", -_INF, _INF, "alternator B+ terminal voltage (the battery's while connected)"),
        Signal("battery_voltage_v", "V", -_INF, _INF, "battery terminal voltage"),
        Signal("battery_current_a", "A", -_INF, _INF, "battery current, + = charging"),
        Signal("battery_soc", "0..1", 0.0, 1.0, "battery state of charge"),
        Signal("ac_swash_angle_deg", "deg", -_INF, _INF, "swash plate angle"),
        Signal("ac_mass_flow_kg_s", "kg/s", -_INF, _INF, "refrigerant mass flow"),
        Signal("ac_indicated_power_w", "W", -_INF, _INF, "compressor indicated power: cylinder work per unit time"),
        Signal("ac_cooling_capacity_w", "W", -_INF, _INF, "cooling capacity: mass flow x evaporator enthalpy rise"),
        Signal("pump_pressure_bar", "bar", -_INF, _INF, "steering pump discharge pressure"),
        Signal("pump_flow_l_min", "L/min", -_INF, _INF, "steering pump delivered flow"),
        Signal("alt_stator_temp_c", "C", -_INF, _INF, "alternator stator (winding and core) temperature"),
        Signal("alt_rotor_temp_c", "C", -_INF, _INF, "alternator rotor (field winding) temperature"),
        Signal("alt_diode_temp_c", "C", -_INF, _INF, "alternator rectifier (diodes and heat sink) temperature"),
    )
}


#: ``2 pi / 60`` and ``60 / (2 pi)`` written as literals, which the compiled build inlines where they are imported
RPM_TO_RAD_S: Final = 0.10471975511965977
RAD_S_TO_RPM: Final = 9.549296585513721
PA_PER_BAR: Final = 1.0e5
M3_S_TO_L_MIN: Final = 60.0e3
