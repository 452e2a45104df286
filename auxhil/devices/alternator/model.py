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
  bridge is resolved in-cycle (:func:`.stator.stator_step`).  Stepped at up
  to ``alternator.mil_max_step_s`` (0.16 ms: 10 substeps per 1.6 ms frame).
* ``hil``: the duty-averaged field voltage, and the bridge's cycle-averaged
  DC current and copper loss from a map generated from the mil stator at
  construction (:mod:`.hilmap`); torque from power.

Both step the battery's slow states every ``battery.step_s`` (a
:class:`~auxhil.plant.base.MultiRate` divider of the base step) with the
charge counted at every step, and both take the iron and stray load losses
(:mod:`.losses`) as braking torques and step the stator, rotor and rectifier
temperatures (:mod:`.thermal`) at every step, from which the stator and field
resistances follow.  In hil the phase resistance moves the map's ``b``
coordinate (:mod:`.hilmap`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, Final, NamedTuple

from mypy_extensions import mypyc_attr

from auxhil.devices.alternator.battery import (
    BatteryParams,
    BatteryState,
    initial_battery,
    slow_step,
    source_voltage,
)
from auxhil.devices.alternator.hilmap import BridgeMap, CycleAverager
from auxhil.devices.alternator.loads import LoadParams
from auxhil.devices.alternator.losses import IronLoss
from auxhil.devices.alternator.machine import MachineParams, field_step
from auxhil.devices.alternator.mapstore import bridge_map
from auxhil.devices.alternator.regulator import (
    Regulator,
    RegulatorInputs,
    RegulatorParams,
    RegulatorState,
    initial_regulator,
)
from auxhil.devices.alternator.stator import TWO_PI, stator_step
from auxhil.devices.alternator.thermal import FAN_EXPONENT, ThermalNetwork
from auxhil.plant.base import SHAFT_SPEED, DeviceModel, Fidelity, Inputs, MultiRate, Outputs
from auxhil.signals import RPM_TO_RAD_S

#: ``tuple.__new__``: builds a NamedTuple state without its Python-level ``__new__`` frame (hot path)
_new_tuple: Final = tuple.__new__

#: the regulator's LIN status outputs (frame 0x11) and the other extras, with units
EXTRA_OUTPUTS: dict[str, str] = {
    "alt_flag_electrical": "0/1",
    "alt_flag_mechanical": "0/1",
    "alt_flag_lin_timeout": "0/1",
    "alt_flag_exc_limit": "0/1",
    "alt_setpoint_clamps": "count",
    "alt_setpoint_active_v": "V",
    "alt_load_current_a": "A",
    "alt_stator_copper_loss_w": "W",
    "alt_field_copper_loss_w": "W",
    "alt_iron_loss_w": "W",
    "alt_stray_loss_w": "W",
    "alt_rectifier_loss_w": "W",
    "alt_mechanical_loss_w": "W",
}

#: the temperature outputs (canonical: ``signals.OUTPUTS``)
TEMPERATURE_OUTPUTS: dict[str, str] = {
    "alt_stator_temp_c": "C",
    "alt_rotor_temp_c": "C",
    "alt_diode_temp_c": "C",
}


@mypyc_attr(native_class=False)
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
    #: stator (winding and core) temperature, C
    t_stator: float
    #: rotor (field winding) temperature, C
    t_rotor: float
    #: rectifier (diodes and heat sink) temperature, C
    t_diode: float


@mypyc_attr(allow_interpreted_subclasses=True)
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
        "underhood_temp_c",
    )
    outputs: ClassVar[Mapping[str, str]] = {
        "alt_torque_nm": "Nm",
        "alt_current_a": "A",
        "alt_exc_current_a": "A",
        "alt_duty": "0..1",
        "alt_voltage_v": "V",
        "battery_voltage_v": "V",
        "battery_current_a": "A",
        "battery_soc": "0..1",
        **TEMPERATURE_OUTPUTS,
        **EXTRA_OUTPUTS,
    }
    torque_output: ClassVar[str] = "alt_torque_nm"

    def __init__(self, params: ElectricalParams, fidelity: Fidelity, omega_m_max: float) -> None:
        super().__init__(fidelity)
        self.params = params
        mp = params.machine
        bp = params.battery
        self.inertia_kg_m2 = mp.inertia_kg_m2
        self.max_step_s = mp.mil_max_step_s if fidelity == "mil" else math.inf
        #: the hil bridge map (generated or taken from the cache at construction)
        self.bridge: BridgeMap | None = bridge_map(mp, omega_m_max) if fidelity == "hil" else None
        self._schedules: dict[float, MultiRate] = {}
        # -- the per-step path: the parameters' derived values read once (they are frozen)
        self._regulator = Regulator(params.regulator, mp.rotor_resistance_ohm, mp.freewheel_diode_drop_v)
        self._averager = CycleAverager(self.bridge, mp) if self.bridge is not None else None
        self._mutual_h = mp.mutual_inductance_h
        self._rotor_r = mp.rotor_resistance_ohm
        self._rotor_l = mp.rotor_inductance_h
        self._fw_drop = mp.freewheel_diode_drop_v
        self._vd2 = 2.0 * mp.diode_forward_drop_v
        self._c_link = mp.dc_link_capacitance_f
        self._stator_r = mp.stator_resistance_ohm
        self._phase_l = mp.phase_inductance_h
        self._vd = mp.diode_forward_drop_v
        self._pole_pairs = mp.pole_pairs
        # What is switched off (no thermal section, no losses) is resolved here, once: ``step`` then
        # skips its arithmetic, whose result would be the same to the last bit (the windings at their
        # reference resistances, the temperatures held, zero loss torques).
        #: the thermal network is on: the windings' resistances follow their temperatures
        self._thermal = mp.thermal is not None
        #: the iron and stray load losses are on
        self._lossy = mp.losses is not None
        # copper resistance R_ref (1 + alpha (T - T_ref)); without a thermal section alpha = 0
        self._alpha_cu = mp.thermal.copper_temp_coefficient_per_k if mp.thermal is not None else 0.0
        self._t_ref = mp.thermal.reference_temp_c if mp.thermal is not None else 20.0
        th = mp.thermal
        #: the thermal network (thermal.ThermalNetwork), written out in ``step``: 1/C per node (0 without a
        #: thermal section: the temperatures then hold) and the stator-rotor conductance
        self._network = ThermalNetwork(th) if th is not None else None
        self._inv_c = ((1.0 / th.stator_heat_capacity_j_k, 1.0 / th.rotor_heat_capacity_j_k,
                        1.0 / th.diode_heat_capacity_j_k) if th is not None else (0.0, 0.0, 0.0))
        self._g_sr = th.stator_rotor_conductance_w_k if th is not None else 0.0
        #: the conductances to ambient G = G_still + G_fan (w / w_ref)^FAN_EXPONENT of the stator, rotor and
        #: rectifier (thermal.ThermalParams.conductances), written out in ``_speed_terms``: the still and fan
        #: parts, and w_ref in rad/s
        self._g_still = ((th.stator_still_conductance_w_k, th.rotor_still_conductance_w_k,
                          th.diode_still_conductance_w_k) if th is not None else (0.0, 0.0, 0.0))
        self._g_fan = ((th.stator_fan_conductance_w_k, th.rotor_fan_conductance_w_k,
                        th.diode_fan_conductance_w_k) if th is not None else (0.0, 0.0, 0.0))
        self._fan_w = th.fan_reference_speed_rpm * RPM_TO_RAD_S if th is not None else 1.0
        #: the iron and stray load losses (losses.IronLoss), written out in ``step`` from its constants
        self._iron = IronLoss(mp.losses, mp.pole_pairs, mp.friction_smoothing_rad_s)
        self._iron_k = self._iron.constants
        # saturation psi = L_sr i_f / (1 + (i_f / i_sat)^n)^(1/n): 1/i_sat (0 = linear), n, 1/n
        i_sat = mp.field_saturation_current_a
        self._inv_isat = 0.0 if i_sat is None else 1.0 / i_sat
        self._sat_n = mp.field_saturation_exponent
        self._sat_inv_n = 1.0 / mp.field_saturation_exponent
        self._friction_nm = mp.friction_torque_nm
        self._friction_w = mp.friction_smoothing_rad_s
        self._windage = mp.windage_coefficient_nm_s2
        self._r0 = bp.series_resistance_ohm
        self._g0 = 1.0 / bp.series_resistance_ohm
        self._g0_half = 0.5 / bp.series_resistance_ohm
        self._load_floor = params.loads.voltage_floor_v
        self._load_floor_sq = params.loads.voltage_floor_v * params.loads.voltage_floor_v
        #: memo (soc, OCV(soc)): the state of charge only moves at the battery's slow steps
        self._ocv: tuple[float, float] = (math.nan, math.nan)
        #: memo of what depends on the rotor speed alone (often held from frame to frame): (speed, friction
        #: and windage torque, the hysteresis fade tanh(w / w_s), the stator, rotor, rectifier conductances)
        self._per_w: tuple[float, float, float, float, float, float] = (math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
        #: memo (h, C/h, C/h + 1/R0, C/h + 0.5/R0, battery divider) of the step length
        self._per_h: tuple[float, float, float, float, int] = (math.nan, math.nan, math.nan, math.nan, 1)

    # -- state ---------------------------------------------------------------

    def initial_state(self) -> AlternatorState:
        p = self.params
        bat = initial_battery(p.battery)
        v0 = source_voltage(p.battery, bat)
        t0 = p.machine.initial_temp_c
        return AlternatorState(
            0.0, 0.0, 0.0, 0.0, 0.0, v0, -1, 0.0, initial_regulator(p.regulator, v0), bat, t0, t0, t0
        )

    def battery_schedule(self, h: float) -> MultiRate:
        """The battery's divider of the base step ``h``."""
        sched = self._schedules.get(h)
        if sched is None:
            sched = MultiRate(divider=max(1, round(self.params.battery.step_s / h)))
            self._schedules[h] = sched
        return sched

    # -- step ----------------------------------------------------------------

    def step(self, t: float, h: float, x: AlternatorState, u: Inputs) -> tuple[AlternatorState, Outputs]:
        # The hot path of the real-time frame: the constants are hoisted into ``__init__``
        # and a few one-line helpers are written out where they are used (each says
        # which); the arithmetic is theirs, operation for operation.  With the losses and
        # the thermal network through their helpers the hil step took 1.5x the lossless
        # one, written out 1.27x (`auxhil bench` hil step, medians of 5 interleaved runs).
        w = u[SHAFT_SPEED]
        if not w > 0.0:
            w = 0.0
        i_f, _i_a, _i_b, _i_c, _theta, v_dc, pwm_period, _pwm_duty, reg_x, battery, t_s, t_r, t_d = x
        # the windings' resistances at their temperatures: R_ref (1 + alpha (T - T_ref)); without the
        # thermal network alpha = 0, i.e. R_ref
        thermal = self._thermal
        r_s = self._stator_r * (1.0 + self._alpha_cu * (t_s - self._t_ref)) if thermal else self._stator_r
        r_f = self._rotor_r * (1.0 + self._alpha_cu * (t_r - self._t_ref)) if thermal else self._rotor_r
        soc, v_rc, charge_c, elapsed_s = battery
        # e_batt = source_voltage(battery params, battery) with OCV(soc) memoised
        ocv = self._ocv
        if ocv[0] != soc:
            ocv = (soc, self.params.battery.ocv(soc))
            self._ocv = ocv
        e_batt = ocv[1] + v_rc
        # RegulatorInputs(...), built positionally
        reg_u = _new_tuple(RegulatorInputs, (
            v_dc,
            i_f,
            w,
            u["alternator_setpoint_v"],
            u["alternator_lrc_s"],
            u["alternator_exc_limit_a"],
            u["alternator_lin_age_s"],
            u["alternator_lrc_cutoff_rpm"],
            r_f,
        ))
        reg, reg_y = self._regulator.step(reg_x, h, reg_u)
        duty, setpoint_v, flag_el, flag_mech, flag_lin, flag_exc = reg_y
        # psi = machine.flux_linkage_wb(i_f), written out
        psi = self._mutual_h * i_f
        if self._inv_isat and i_f > 0.0:
            psi = psi / math.pow(1.0 + math.pow(i_f * self._inv_isat, self._sat_n), self._sat_inv_n)
        averager = self._averager
        if averager is not None:
            # hil: duty-averaged field voltage, cycle-averaged bridge
            # i_f_next = field_step(i_f, h, duty, v_dc, machine, r_f)
            u_f = duty * v_dc
            if i_f > 0.0:
                u_f -= (1.0 - duty) * self._fw_drop
            i_f_next = i_f + h * (u_f - r_f * i_f) / self._rotor_l
            if not i_f_next > 0.0:
                i_f_next = 0.0
            i_supply = duty * i_f
            i_bridge, p_cu, g_bridge = averager.average(w, psi, v_dc, r_s)
            current_sq = p_cu / r_s
            if w > 0.0:
                torque_em = ((v_dc + self._vd2) * i_bridge + p_cu) / w
            else:
                torque_em = 0.0
            i_a = i_b = i_c = theta = 0.0
            pwm_duty = duty
        else:
            mp = self.params.machine
            on, pwm_period, pwm_duty = self._pwm_on_fraction(t, h, x, duty)
            i_f_next = field_step(i_f, h, on, v_dc, mp, r_f)
            i_supply = on * 0.5 * (i_f + i_f_next)
            omega_e = self._pole_pairs * w
            r = stator_step(x.i_a, x.i_b, x.i_c, x.theta, omega_e, psi, v_dc, h, r_s, self._phase_l, self._vd)
            i_a, i_b, i_c = r.i_a, r.i_b, r.i_c
            theta = (x.theta + omega_e * h) % TWO_PI
            i_bridge = r.i_dc
            g_bridge = 0.0
            torque_em = self._pole_pairs * psi * r.sin_current
            current_sq = r.current_sq
            p_cu = r_s * current_sq
        # B+ node: backward Euler, linearised bridge and loads
        power = u["electrical_load_w"]
        # i_load, g_load = load_current(loads, power, v_dc)
        if power <= 0.0:
            i_load = g_load = 0.0
        elif v_dc >= self._load_floor:
            i_load = power / v_dc
            g_load = -i_load / v_dc
        else:
            g_load = power / self._load_floor_sq
            i_load = g_load * v_dc if v_dc > 0.0 else 0.0
        r0 = self._r0
        # per step length: C/h, C/h + 1/R0, C/h + 0.5/R0 and the battery's divider
        per_h = self._per_h
        if per_h[0] != h:
            c_h = self._c_link / h
            per_h = (h, c_h, c_h + self._g0, c_h + self._g0_half, self.battery_schedule(h).divider)
            self._per_h = per_h
        _, c_h, c_h_g0, c_h_g0_half, divider = per_h
        denom = c_h_g0 - g_bridge + g_load
        if denom < c_h_g0_half:  # a strongly negative load conductance: treat it explicitly
            g_load = 0.0
            denom = c_h_g0 - g_bridge
        v_next = (
            c_h * v_dc + i_bridge - g_bridge * v_dc - i_supply - i_load + g_load * v_dc + e_batt / r0
        ) / denom
        v_next = 0.0 if v_next < 0.0 else v_next  # max(v_next, 0.0)
        i_batt = (v_next - e_batt) / r0
        # bat = accumulate(battery, i_batt, h), built positionally
        bat = _new_tuple(BatteryState, (soc, v_rc, charge_c + i_batt * h, elapsed_s + h))
        if round(t / h) % divider == 0:
            bat = slow_step(self.params.battery, bat)
        # per speed: friction and windage machine.friction_torque(w) (abs(w) is w here, w >= 0), the
        # hysteresis fade and the conductances to ambient (thermal.ThermalParams.conductances)
        per_w = self._per_w
        if per_w[0] != w:
            per_w = self._speed_terms(w)
            self._per_w = per_w
        _, friction_nm, fade, g_s, g_r, g_d = per_w
        # iron and stray load losses as braking torques: losses.IronLoss.torques(w, psi, current_sq)
        # (without them both 0)
        lossy = self._lossy
        inv_na, alpha, k_hyst, k_eddy, k_stray = self._iron_k
        b = psi * inv_na
        t_fe = k_hyst * math.pow(b, alpha) * fade + k_eddy * b * b * w if lossy else 0.0
        t_st = k_stray * current_sq if lossy else 0.0
        p_fe = t_fe * w
        p_st = t_st * w
        torque = torque_em + friction_nm + t_fe + t_st
        p_fcu = r_f * i_f * i_f
        p_diode = self._vd2 * i_bridge
        if thermal:  # the three thermal nodes: thermal.ThermalNetwork.step, explicit Euler (else they hold)
            t_a = u["underhood_temp_c"]
            inv_cs, inv_cr, inv_cd = self._inv_c
            q_sr = self._g_sr * (t_s - t_r)
            t_s, t_r, t_d = (
                t_s + h * (p_cu + p_fe + p_st - g_s * (t_s - t_a) - q_sr) * inv_cs,
                t_r + h * (p_fcu - g_r * (t_r - t_a) + q_sr) * inv_cr,
                t_d + h * (p_diode - g_d * (t_d - t_a)) * inv_cd,
            )
        state = _new_tuple(
            AlternatorState, (i_f_next, i_a, i_b, i_c, theta, v_next, pwm_period, pwm_duty, reg, bat, t_s, t_r, t_d)
        )
        i_load_next = i_load + g_load * (v_next - v_dc)
        y = {
            "alt_torque_nm": torque,
            "alt_current_a": i_bridge + g_bridge * (v_next - v_dc) - i_supply,
            "alt_exc_current_a": i_f_next,
            "alt_duty": duty,
            "alt_voltage_v": v_next,
            "battery_voltage_v": v_next,
            "battery_current_a": i_batt,
            "battery_soc": bat.soc,
            "alt_stator_temp_c": t_s,
            "alt_rotor_temp_c": t_r,
            "alt_diode_temp_c": t_d,
            "alt_flag_electrical": flag_el,
            "alt_flag_mechanical": flag_mech,
            "alt_flag_lin_timeout": flag_lin,
            "alt_flag_exc_limit": flag_exc,
            "alt_setpoint_clamps": float(reg.clamps),
            "alt_setpoint_active_v": setpoint_v,
            "alt_load_current_a": i_load_next,
            "alt_stator_copper_loss_w": p_cu,
            "alt_field_copper_loss_w": p_fcu,
            "alt_iron_loss_w": p_fe,
            "alt_stray_loss_w": p_st,
            "alt_rectifier_loss_w": p_diode,
            "alt_mechanical_loss_w": friction_nm * w,
        }
        return state, y

    def _speed_terms(self, w: float) -> tuple[float, float, float, float, float, float]:
        """What depends on the rotor speed ``w`` (>= 0) alone: ``(w, T_friction, tanh(w / w_s), G_s, G_r, G_d)``."""
        fade = math.tanh(w / self._friction_w)
        g_s = g_r = g_d = 0.0
        if self._thermal:
            # net.params.conductances(w) written out: run at nearly every frame, its call on the uncompiled
            # parameters was 3.3 % of the compiled plant step (4 300 of 132 000 instructions, callgrind,
            # benchmarks/instructions.py)
            fan = math.pow(w / self._fan_w, FAN_EXPONENT)
            still_s, still_r, still_d = self._g_still
            fan_s, fan_r, fan_d = self._g_fan
            g_s = still_s + fan_s * fan
            g_r = still_r + fan_r * fan
            g_d = still_d + fan_d * fan
        return (w, self._friction_nm * fade + self._windage * w * w, fade, g_s, g_r, g_d)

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
