"""Real-time pump model: the simple model (4.36)-(4.39) plus the circuit.

``T = V_p (p_r - p_l) / eta + K_f w^2``: the static torque of (4.39) with the
geometric displacement of the configured vanes, and the cycle-mean of the
centrifugal vane friction (4.47), which is exactly proportional to ``w^2``
at steady speed.  Scalar ``math`` only; the state is the bypass valve
position (a float, 0 = open, 1 = closed).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

from mypy_extensions import mypyc_attr

from auxhil.devices.pump.circuit import Circuit
from auxhil.devices.pump.geometry import mean_friction_coefficient
from auxhil.devices.pump.params import PumpParams
from auxhil.plant.base import SHAFT_SPEED, DeviceModel, Fidelity, Inputs, Outputs
from auxhil.signals import M3_S_TO_L_MIN, PA_PER_BAR

#: a float, or a numpy array of one quantity of many pumps
T = TypeVar("T", float, Any)

LOG = logging.getLogger(__name__)

#: every pump output and its unit (both fidelities publish the same set)
PUMP_OUTPUTS: Mapping[str, str] = {
    "pump_torque_nm": "Nm",
    "pump_pressure_bar": "bar",
    "pump_flow_l_min": "L/min",
    "pump_static_torque_nm": "Nm",
    "pump_friction_torque_nm": "Nm",
    "pump_bypass_flow_l_min": "L/min",
    "pump_valve_closed": "0..1",
}


def pump_outputs(static: T, friction: T, pressure: T, gear_flow: T, bypass_flow: T, valve_closed: T) -> dict[str, T]:
    """The pump's outputs in their units from the step's SI quantities (floats, or arrays of many pumps)."""
    return {
        "pump_torque_nm": static + friction,
        "pump_pressure_bar": pressure / PA_PER_BAR,
        "pump_flow_l_min": gear_flow * M3_S_TO_L_MIN,
        "pump_static_torque_nm": static,
        "pump_friction_torque_nm": friction,
        "pump_bypass_flow_l_min": bypass_flow * M3_S_TO_L_MIN,
        "pump_valve_closed": valve_closed,
    }


@mypyc_attr(allow_interpreted_subclasses=True)
class PumpBase(DeviceModel):
    """What both pump fidelities share: interface, circuit, valve lag."""

    name: ClassVar[str] = "pump"
    belt_key: ClassVar[str] = "pump"
    inputs: ClassVar[tuple[str, ...]] = ("pump_valve_duty", "steering_torque_nm")
    outputs: ClassVar[Mapping[str, str]] = PUMP_OUTPUTS
    torque_output: ClassVar[str] = "pump_torque_nm"

    def __init__(self, params: PumpParams, fidelity: Fidelity, initial_valve_duty: float) -> None:
        super().__init__(fidelity)
        self.params = params
        self.circuit = Circuit(params)
        #: geometric displacement V_p, m^3/rad
        self.displacement_m3_rad = self.circuit.displacement_m3_rad
        #: cycle-mean friction torque / w^2, N m s^2
        self.friction_k = mean_friction_coefficient(params)
        self.inertia_kg_m2 = params.inertia_kg_m2
        self.initial_valve_closed = min(max(float(initial_valve_duty), 0.0), 1.0)
        self._intake_pa = params.intake_pressure_bar * PA_PER_BAR
        self._static_factor = self.displacement_m3_rad / params.efficiency

    def static_torque_nm(self, discharge_pa: float) -> float:
        """(4.39): ``V_p (p_r - p_l) / eta``, Nm (p_l <= 0 <= p_r, so never negative)."""
        return self._static_factor * (discharge_pa - self._intake_pa)


@mypyc_attr(allow_interpreted_subclasses=True)
class PumpHil(PumpBase):
    """The simple model at the real-time frame; state: bypass valve position."""

    def __init__(self, params: PumpParams, initial_valve_duty: float) -> None:
        super().__init__(params, "hil", initial_valve_duty)
        self._valve_tau = params.valve_time_constant_s
        #: memo (h, 1 - exp(-h / tau)) of the valve lag's gain; one tuple, replaced atomically
        self._valve_gain: tuple[float, float] = (math.nan, math.nan)

    def initial_state(self) -> float:
        return self.initial_valve_closed

    def step(self, t: float, h: float, x: float, u: Inputs) -> tuple[float, Outputs]:
        w = u[SHAFT_SPEED]
        if not 0.0 < w < math.inf:  # standing, or no valid speed: no flow, no friction
            w = 0.0
        # x_next = valve_lag(x, duty, h, tau), its gain memoised per step length
        gain = self._valve_gain
        if gain[0] != h:
            gain = (h, 1.0 - math.exp(-h / self._valve_tau))
            self._valve_gain = gain
        duty = u["pump_valve_duty"]
        d = 0.0 if not duty > 0.0 else (1.0 if duty > 1.0 else duty)
        x_next = x + gain[1] * (d - x)
        pressure, gear_flow, bypass_flow = self.circuit.solve(w, u["steering_torque_nm"], x_next)
        static = self._static_factor * (pressure - self._intake_pa)  # static_torque_nm(pressure)
        friction = self.friction_k * w * w
        return x_next, pump_outputs(static, friction, pressure, gear_flow, bypass_flow, x_next)
