"""The hydraulic circuit around the pump (thesis 2.3.1, 2.3.2), scalar and cheap.

Flow path, all pressures gauge (over the vented reservoir)::

    pump (V_p w) -> flow-control valve (spills the excess above the limit
    back to the inlet) -> node at the discharge pressure p_r
        -> steering gear's open-centre rotary valve (area set by the
           driver's torque: the boost curve) -> reservoir
        -> ECU bypass valve (solenoid, PWM duty 0 = open, 1 = closed) -> reservoir
        -> relief valve (opens at relief_pressure_bar) -> reservoir

Both valves are sharp-edged orifices, ``Q = G sqrt(p)``, in parallel from
the same node to the same reservoir, so the regulated flow ``Q_reg`` splits in
proportion to their conductances and sets the pressure::

    p_r = (Q_reg / (G_gear + G_bypass))^2,  capped at the relief pressure.

``G_gear`` comes from the boost curve: with the regulated flow through the
gear alone (bypass closed) the pressure is exactly the standby pressure plus
the boost-curve assist pressure, ``G_gear = Q_limit / sqrt(p_standby +
p_assist(|T_steer|))``.  The bypass conductance is ``(1 - x) C_d A_bypass
sqrt(2 / rho)`` where ``x`` in [0, 1] is how closed the valve is: the
solenoid's first-order lag of the PWM duty (the duty-averaged magnetisation
of thesis 2.3.2).  An open bypass takes flow away from the gear and so lowers
the discharge pressure and the pump torque; the pump itself always delivers
its whole displacement at ``p_r`` (flow-control and bypass spill downstream
of the rotor), so the torque depends on ``p_r`` alone, as (4.39) says.
"""

from __future__ import annotations

import logging
import math
from bisect import bisect_right
from typing import Final, NamedTuple

from mypy_extensions import mypyc_attr

from auxhil.devices.pump.geometry import displacement_m3_rad
from auxhil.devices.pump.params import PumpParams
from auxhil.signals import M3_S_TO_L_MIN, PA_PER_BAR

LOG = logging.getLogger(__name__)

#: ``tuple.__new__``: builds a NamedTuple without its Python-level ``__new__`` frame
_new_tuple: Final = tuple.__new__


class CircuitState(NamedTuple):
    #: discharge pressure p_r, Pa gauge
    pressure_pa: float
    #: flow through the steering gear, m^3/s
    gear_flow_m3_s: float
    #: flow through the ECU bypass valve, m^3/s
    bypass_flow_m3_s: float


@mypyc_attr(allow_interpreted_subclasses=True)
class Circuit:
    """Discharge pressure and flows from shaft speed, steering torque and valve position."""

    def __init__(self, p: PumpParams) -> None:
        self.params = p
        #: geometric displacement V_p, m^3/rad
        self.displacement_m3_rad = displacement_m3_rad(p)
        self.flow_limit_m3_s = p.flow_limit_l_min / M3_S_TO_L_MIN
        self.relief_pa = p.relief_pressure_bar * PA_PER_BAR
        self.standby_pa = p.standby_pressure_bar * PA_PER_BAR
        self.boost_t = tuple(float(v) for v in p.boost_torque_nm)
        self.boost_p = tuple(float(v) * PA_PER_BAR for v in p.boost_pressure_bar)
        #: fully open bypass conductance C_d A sqrt(2 / rho), m^3/s/sqrt(Pa)
        self.bypass_g_max = p.discharge_coefficient * p.bypass_area_m2 * math.sqrt(2.0 / p.oil_density_kg_m3)
        #: memo (steering torque, G_gear) of the last torque; one tuple, so it is replaced atomically
        self._gear: tuple[float, float] = (math.nan, math.nan)

    def assist_pa(self, steering_torque_nm: float) -> float:
        """Boost-curve assist pressure for a steering torque (either sign), Pa; held at the ends."""
        t = abs(steering_torque_nm)
        xs = self.boost_t
        ys = self.boost_p
        if not t > xs[0]:  # also NaN
            return ys[0]
        if t >= xs[-1]:
            return ys[-1]
        i = bisect_right(xs, t)
        x0 = xs[i - 1]
        y0 = ys[i - 1]
        return y0 + (ys[i] - y0) * (t - x0) / (xs[i] - x0)

    def solve(self, shaft_speed_rad_s: float, steering_torque_nm: float, valve_closed: float) -> CircuitState:
        """The circuit's operating point; finite and non-negative for any input."""
        w = shaft_speed_rad_s if shaft_speed_rad_s > 0.0 else 0.0
        q_pump = self.displacement_m3_rad * w
        limit = self.flow_limit_m3_s
        q_reg = q_pump if q_pump < limit else limit
        # G_gear depends on the steering torque alone: memoised (a NaN torque never matches)
        gear = self._gear
        if gear[0] != steering_torque_nm:
            gear = (steering_torque_nm, limit / math.sqrt(self.standby_pa + self.assist_pa(steering_torque_nm)))
            self._gear = gear
        g_gear = gear[1]
        x = 0.0 if not valve_closed > 0.0 else (1.0 if valve_closed > 1.0 else valve_closed)
        g_bypass = (1.0 - x) * self.bypass_g_max
        q_over_g = q_reg / (g_gear + g_bypass)
        pressure = q_over_g * q_over_g
        relief = self.relief_pa
        pressure = relief if relief < pressure else pressure  # min(pressure, relief)
        root = math.sqrt(pressure)
        # CircuitState(pressure, gear flow, bypass flow), built positionally (hot path)
        return _new_tuple(CircuitState, (pressure, g_gear * root, g_bypass * root))


def valve_lag(valve_closed: float, duty: float, h: float, time_constant_s: float) -> float:
    """The solenoid valve position after ``h``: exact step of ``tau dx/dt = duty - x``."""
    d = 0.0 if not duty > 0.0 else (1.0 if duty > 1.0 else duty)
    return valve_closed + (1.0 - math.exp(-h / time_constant_s)) * (d - valve_closed)
