"""The vehicle electrical system as one device: alternator, regulator, DC link, battery, loads.

They are coupled through the B+ node (thesis Figure 2.4), so they are one
model: the regulator's duty drives the field, the field and the speed drive
the bridge current into the DC-link capacitor, which the battery and the
loads draw from; the capacitor voltage is what the regulator senses and what
supplies the field.

Node (B+, the DC-link capacitor ``C``)::

    C dV/dt = I_bridge - I_field_supply - I_loads(V) - (V - E_batt) / R0

with ``E_batt = OCV(soc) + v_rc``.  ``R0 C`` is microseconds, so the node is
stepped by backward Euler, with the constant-power load and (hil) the
bridge current linearised in ``V``: stable at any step.

Fidelities:

* ``mil``: the regulator's 400 Hz PWM switches the field voltage (the on
  fraction of every step is exact, the freewheeling diode conducts while
  off), the three phase currents and the electrical angle are states, the
  bridge is resolved in-cycle (:func:`.machine.stator_step`).  Stepped at up
  to ``alternator.mil_max_step_s`` (0.16 ms: 10 substeps per 1.6 ms frame).
* ``hil``: the duty-averaged field voltage, and the bridge's cycle-averaged
  DC current and copper loss from a map generated from the mil stator at
  construction (:mod:`.hilmap`); torque from power.

Both step the battery's slow states every ``battery.step_s`` (a
:class:`~auxhil.plant.base.MultiRate` divider of the base step) with the
charge counted at every step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from auxhil.devices.alternator.battery import (
    BatteryParams,
    BatteryState,
    accumulate,
    initial_battery,
    slow_step,
    source_voltage,
)
from auxhil.devices.alternator.hilmap import BridgeMap, bridge_map, cycle_average
from auxhil.devices.alternator.loads import LoadParams, load_current
from auxhil.devices.alternator.machine import TWO_PI, MachineParams, field_step, stator_step
from auxhil.devices.alternator.regulator import (
    RegulatorParams,
    RegulatorState,
    initial_regulator,
    regulate,
)
from auxhil.plant.base import SHAFT_SPEED, DeviceModel, Fidelity, Inputs, MultiRate, Outputs

#: the regulator's LIN status outputs (frame 0x11) and the other extras, with units
EXTRA_OUTPUTS: dict[str, str] = {
    "alt_flag_electrical": "0/1",
    "alt_flag_mechanical": "0/1",
    "alt_flag_lin_timeout": "0/1",
    "alt_flag_exc_limit": "0/1",
    "alt_setpoint_clamps": "count",
    "alt_setpoint_active_v": "V",
    "alt_load_current_a": "A",
}


@dataclass(frozen=True)
class ElectricalParams:
    """The four sections the electrical system owns."""

    #: section ``alternator``
    machine: MachineParams
    #: section ``regulator``
    regulator: RegulatorParams
    #: section ``battery``
    battery: BatteryParams
    #: section ``loads``
    loads: LoadParams


class AlternatorState(NamedTuple):
    #: field current, A
    i_f: float
    #: phase currents, A (mil; zero in hil)
    i_a: float
    i_b: float
    i_c: float
    #: electrical angle, rad in [0, 2 pi) (mil)
    theta: float
    #: DC-link (B+) voltage, V
    v_dc: float
    #: PWM period the latched duty belongs to (mil)
    pwm_period: int
    #: duty latched at that period's start (mil)
    pwm_duty: float
    #: regulator
    regulator: RegulatorState
    #: battery slow states and charge counter
    battery: BatteryState


class AlternatorModel(DeviceModel):
    """Claw-pole alternator with LIN regulator, DC link, battery and loads."""

    name: ClassVar[str] = "alternator"
    belt_key: ClassVar[str] = "alternator"
    inputs: ClassVar[tuple[str, ...]] = (
        "electrical_load_w",
        "alternator_setpoint_v",
        "alternator_lrc_s",
        "alternator_exc_limit_a",
        "alternator_lin_age_s",
        "alternator_lrc_cutoff_rpm",
    )
    outputs: ClassVar[Mapping[str, str]] = {
        "alt_torque_nm": "Nm",
        "alt_current_a": "A",
        "alt_exc_current_a": "A",
        "alt_duty": "0..1",
        "battery_voltage_v": "V",
        "battery_current_a": "A",
        "battery_soc": "0..1",
        **EXTRA_OUTPUTS,
    }
    torque_output: ClassVar[str] = "alt_torque_nm"

    def __init__(self, params: ElectricalParams, fidelity: Fidelity, omega_m_max: float) -> None:
        super().__init__(fidelity)
        self.params = params
        mp = params.machine
        self.inertia_kg_m2 = mp.inertia_kg_m2
        self.max_step_s = mp.mil_max_step_s if fidelity == "mil" else math.inf
        #: the hil bridge map (generated or taken from the cache at construction)
        self.bridge: BridgeMap | None = bridge_map(mp, omega_m_max) if fidelity == "hil" else None
        self._schedules: dict[float, MultiRate] = {}

    # -- state ---------------------------------------------------------------

    def initial_state(self) -> AlternatorState:
        p = self.params
        bat = initial_battery(p.battery)
        v0 = source_voltage(p.battery, bat)
        return AlternatorState(0.0, 0.0, 0.0, 0.0, 0.0, v0, -1, 0.0, initial_regulator(p.regulator, v0), bat)

    def battery_schedule(self, h: float) -> MultiRate:
        """The battery's divider of the base step ``h``."""
        sched = self._schedules.get(h)
        if sched is None:
            sched = MultiRate(divider=max(1, round(self.params.battery.step_s / h)))
            self._schedules[h] = sched
        return sched

    # -- step ----------------------------------------------------------------

    def step(self, t: float, h: float, x: AlternatorState, u: Inputs) -> tuple[AlternatorState, Outputs]:
        p = self.params
        mp = p.machine
        bp = p.battery
        w = u[SHAFT_SPEED]
        if not w > 0.0:
            w = 0.0
        v_dc = x.v_dc
        i_f = x.i_f
        e_batt = source_voltage(bp, x.battery)
        reg, ro = regulate(
            p.regulator,
            x.regulator,
            h,
            v_dc,
            i_f,
            w,
            u["alternator_setpoint_v"],
            u["alternator_lrc_s"],
            u["alternator_exc_limit_a"],
            u["alternator_lin_age_s"],
            u["alternator_lrc_cutoff_rpm"],
            mp.rotor_resistance_ohm,
            mp.freewheel_diode_drop_v,
        )
        psi = mp.mutual_inductance_h * i_f
        if self.bridge is not None:
            # hil: duty-averaged field voltage, cycle-averaged bridge
            on = ro.duty
            i_f_next = field_step(i_f, h, on, v_dc, mp)
            i_supply = on * i_f
            i_bridge, p_cu, g_bridge = cycle_average(self.bridge, mp, w, psi, v_dc)
            if w > 0.0:
                torque_em = ((v_dc + 2.0 * mp.diode_forward_drop_v) * i_bridge + p_cu) / w
            else:
                torque_em = 0.0
            i_a = i_b = i_c = theta = 0.0
            pwm_period, pwm_duty = x.pwm_period, ro.duty
        else:
            on, pwm_period, pwm_duty = self._pwm_on_fraction(t, h, x, ro.duty)
            i_f_next = field_step(i_f, h, on, v_dc, mp)
            i_supply = on * 0.5 * (i_f + i_f_next)
            omega_e = mp.pole_pairs * w
            r = stator_step(
                x.i_a, x.i_b, x.i_c, x.theta, omega_e, psi, v_dc, h,
                mp.stator_resistance_ohm, mp.phase_inductance_h, mp.diode_forward_drop_v,
            )
            i_a, i_b, i_c = r.i_a, r.i_b, r.i_c
            theta = (x.theta + omega_e * h) % TWO_PI
            i_bridge = r.i_dc
            g_bridge = 0.0
            torque_em = mp.pole_pairs * psi * r.sin_current
        # B+ node: backward Euler, linearised bridge and loads
        power = u["electrical_load_w"]
        i_load, g_load = load_current(p.loads, power, v_dc)
        r0 = bp.series_resistance_ohm
        c_h = mp.dc_link_capacitance_f / h
        denom = c_h + 1.0 / r0 - g_bridge + g_load
        if denom < c_h + 0.5 / r0:  # a strongly negative load conductance: treat it explicitly
            g_load = 0.0
            denom = c_h + 1.0 / r0 - g_bridge
        v_next = (
            c_h * v_dc + i_bridge - g_bridge * v_dc - i_supply - i_load + g_load * v_dc + e_batt / r0
        ) / denom
        v_next = max(v_next, 0.0)
        i_batt = (v_next - e_batt) / r0
        bat = accumulate(x.battery, i_batt, h)
        tick = round(t / h)
        if self.battery_schedule(h).due(tick):
            bat = slow_step(bp, bat)
        torque = torque_em + mp.friction_torque(w)
        state = AlternatorState(i_f_next, i_a, i_b, i_c, theta, v_next, pwm_period, pwm_duty, reg, bat)
        i_load_next = i_load + g_load * (v_next - v_dc)
        y = {
            "alt_torque_nm": torque,
            "alt_current_a": i_bridge + g_bridge * (v_next - v_dc) - i_supply,
            "alt_exc_current_a": i_f_next,
            "alt_duty": ro.duty,
            "battery_voltage_v": v_next,
            "battery_current_a": i_batt,
            "battery_soc": bat.soc,
            "alt_flag_electrical": ro.flag_electrical,
            "alt_flag_mechanical": ro.flag_mechanical,
            "alt_flag_lin_timeout": ro.flag_lin_timeout,
            "alt_flag_exc_limit": ro.exc_limited,
            "alt_setpoint_clamps": float(reg.clamps),
            "alt_setpoint_active_v": ro.setpoint_v,
            "alt_load_current_a": i_load_next,
        }
        return state, y

    def _pwm_on_fraction(self, t: float, h: float, x: AlternatorState, duty_now: float) -> tuple[float, int, float]:
        """Share of ``[t, t + h]`` the field switch is on, and the latched PWM period.

        The duty is latched at the start of every PWM period; the switch is on
        for the first ``duty`` of the period.  A step may straddle one period
        boundary (``h`` is below the PWM period).
        """
        period = 1.0 / self.params.regulator.pwm_frequency_hz
        k = math.floor(t / period + 1e-9)
        if k != x.pwm_period:
            latched = duty_now
        else:
            latched = x.pwm_duty
        start = k * period
        end_step = t + h
        on_end = start + latched * period
        on = max(0.0, min(end_step, on_end) - t)
        boundary = start + period
        if end_step > boundary + 1e-12:
            # the next period starts inside this step with the duty of now
            nxt = duty_now
            on += max(0.0, min(end_step, boundary + nxt * period) - boundary)
            return min(1.0, on / h), k + 1, nxt
        return min(1.0, on / h), k, latched
