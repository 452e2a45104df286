"""The electrical system with a fault: the same states, a changed circuit.

:func:`faulted_variant` turns a healthy :class:`.model.AlternatorModel` into
a :class:`FaultedAlternatorModel` that shares its frozen parameters, its hil
bridge map and its regulator, so the plant can swap it in at a frame boundary
and keep the state (and swap the healthy model back when the fault clears).
The step is the readable kernel of :mod:`.model` with the fault's changes:

* **battery disconnected** (load dump): the battery branch ``(V - E)/R0`` is
  removed from the B+ node; the bridge feeds the DC-link capacitor and the
  loads only.  With ``alternator.zener_clamp_v`` > 0 the bridge's Zener
  diodes conduct above that voltage (a source ``V_z`` behind
  ``ZENER_RESISTANCE_OHM``), which clamps the peak.
* **open diodes or phase, a shorted diode** (:mod:`.faultbridge`): the
  in-cycle bridge with those branches removed or tied, at either fidelity (in hil the plant substeps the
  model at ``alternator.mil_max_step_s``; the map assumes a healthy bridge).
* **field open**: the field switch never conducts, the field current
  freewheels down with ``L_f / R_f``.
* **full field** (switch stuck on): duty 1 whatever the regulator asks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from auxhil.devices.alternator.battery import BatteryState as _BatteryState
from auxhil.devices.alternator.battery import slow_step, source_voltage
from auxhil.devices.alternator.faultbridge import OpenDiodes, ShortedDiode
from auxhil.devices.alternator.hilmap import CycleAverager
from auxhil.devices.alternator.loads import load_current
from auxhil.devices.alternator.machine import field_step
from auxhil.devices.alternator.model import AlternatorModel, AlternatorState
from auxhil.devices.alternator.regulator import RegulatorInputs
from auxhil.devices.alternator.stator import TWO_PI, stator_step
from auxhil.plant.base import SHAFT_SPEED, Inputs, Outputs

#: dynamic resistance of a conducting Zener rectifier diode set, ohm (data sheets: tens of milliohm)
ZENER_RESISTANCE_OHM = 0.02
#: most Newton iterations of the B+ node per step (Newton converges in a few; bisection is the fallback)
NEWTON_ITERATIONS = 40


@dataclass(frozen=True)
class AlternatorFault:
    """What is broken in the electrical system."""

    #: the battery is on B+
    battery_connected: bool = True
    #: open bridge diodes, 0..2 upper of phases a..c, 3..5 lower
    open_diodes: frozenset[int] = frozenset()
    #: a shorted bridge diode (0..5), None for none (a short takes precedence over open diodes)
    shorted_diode: int | None = None
    #: the field supply is open
    field_open: bool = False
    #: the field switch is stuck on
    full_field: bool = False

    @property
    def bridge_faulted(self) -> bool:
        return bool(self.open_diodes) or self.shorted_diode is not None

    @property
    def healthy(self) -> bool:
        return self == AlternatorFault()


class FaultedAlternatorModel(AlternatorModel):
    """:class:`AlternatorModel` with an :class:`AlternatorFault`; build it with :func:`faulted_variant`."""

    fault: AlternatorFault
    _bridge_topology: OpenDiodes | ShortedDiode | None

    def step(self, t: float, h: float, x: AlternatorState, u: Inputs) -> tuple[AlternatorState, Outputs]:
        p = self.params
        mp = p.machine
        f = self.fault
        w = u[SHAFT_SPEED]
        w = w if w > 0.0 else 0.0
        e_batt = source_voltage(p.battery, x.battery)
        r_s = mp.stator_resistance_at(x.t_stator)
        r_f = mp.rotor_resistance_at(x.t_rotor)
        reg_u = RegulatorInputs(
            x.v_dc, x.i_f, w, u["alternator_setpoint_v"], u["alternator_lrc_s"], u["alternator_exc_limit_a"],
            u["alternator_lin_age_s"], u["alternator_lrc_cutoff_rpm"], r_f,
        )
        reg, reg_y = self._regulator.step(x.regulator, h, reg_u)
        duty = 1.0 if f.full_field else reg_y.duty
        duty = 0.0 if f.field_open else duty
        psi = mp.flux_linkage_wb(x.i_f)
        in_cycle = self.fidelity == "mil" or f.bridge_faulted
        if self.fidelity == "mil":
            on, pwm_period, pwm_duty = self._pwm_on_fraction(t, h, x, duty)
        else:
            on, pwm_period, pwm_duty = duty, x.pwm_period, duty
        i_f_next = field_step(x.i_f, h, on, x.v_dc, mp, r_f)
        i_supply = on * 0.5 * (x.i_f + i_f_next)
        if in_cycle:
            omega_e = mp.pole_pairs * w
            r = stator_step(
                x.i_a, x.i_b, x.i_c, x.theta, omega_e, psi, x.v_dc, h,
                r_s, mp.phase_inductance_h, mp.diode_forward_drop_v, self._bridge_topology,
            )
            i_a, i_b, i_c = r.i_a, r.i_b, r.i_c
            theta = (x.theta + omega_e * h) % TWO_PI
            i_bridge = r.i_dc
            torque_em = mp.pole_pairs * psi * r.sin_current
            current_sq = r.current_sq
            v_next, i_load_next, i_batt = self._node(h, x.v_dc, lambda _v: (i_bridge, 0.0), i_supply,
                                                     u["electrical_load_w"], e_batt)
        else:
            averager = self._averager
            assert averager is not None
            v_next, i_load_next, i_batt = self._node(h, x.v_dc, lambda v: _bridge_at(averager, w, psi, v, r_s),
                                                     i_supply, u["electrical_load_w"], e_batt)
            i_bridge, p_cu, _ = averager.average(w, psi, v_next, r_s)  # the bridge at the solved voltage
            current_sq = p_cu / r_s
            torque_em = ((v_next + self._vd2) * i_bridge + p_cu) / w if w > 0.0 else 0.0
            i_a = i_b = i_c = theta = 0.0
        bat = x.battery
        bat = _BatteryState(bat.soc, bat.v_rc, bat.charge_c + i_batt * h, bat.elapsed_s + h)
        if round(t / h) % self.battery_schedule(h).divider == 0:
            bat = slow_step(p.battery, bat)
        friction_nm = mp.friction_torque(w)
        t_fe, t_st = self._iron.torques(w, psi, current_sq)
        torque = torque_em + friction_nm + t_fe + t_st
        p_cu = r_s * current_sq
        p_fcu = r_f * x.i_f * x.i_f
        p_diode = self._vd2 * i_bridge
        t_s, t_r, t_d = x.t_stator, x.t_rotor, x.t_diode
        if self._network is not None:
            t_s, t_r, t_d, _ = self._network.step(
                t_s, t_r, t_d, h, w, u["underhood_temp_c"], p_cu + (t_fe + t_st) * w, p_fcu, p_diode
            )
        state = AlternatorState(i_f_next, i_a, i_b, i_c, theta, v_next, pwm_period, pwm_duty, reg, bat, t_s, t_r, t_d)
        y = {
            "alt_torque_nm": torque,
            "alt_current_a": i_bridge - i_supply,
            "alt_exc_current_a": i_f_next,
            "alt_duty": duty,
            "alt_voltage_v": v_next,
            "battery_voltage_v": v_next if f.battery_connected else source_voltage(p.battery, bat),
            "battery_current_a": i_batt,
            "battery_soc": bat.soc,
            "alt_stator_temp_c": t_s,
            "alt_rotor_temp_c": t_r,
            "alt_diode_temp_c": t_d,
            "alt_flag_electrical": reg_y.flag_electrical,
            "alt_flag_mechanical": reg_y.flag_mechanical,
            "alt_flag_lin_timeout": reg_y.flag_lin_timeout,
            "alt_flag_exc_limit": reg_y.exc_limited,
            "alt_setpoint_clamps": float(reg.clamps),
            "alt_setpoint_active_v": reg_y.setpoint_v,
            "alt_load_current_a": i_load_next,
            "alt_stator_copper_loss_w": p_cu,
            "alt_field_copper_loss_w": p_fcu,
            "alt_iron_loss_w": t_fe * w,
            "alt_stray_loss_w": t_st * w,
            "alt_rectifier_loss_w": p_diode,
            "alt_mechanical_loss_w": friction_nm * w,
        }
        return state, y

    def _node(
        self, h: float, v: float, bridge: Callable[[float], tuple[float, float]], i_supply: float, power_w: float,
        e_batt: float,
    ) -> tuple[float, float, float]:
        """B+ by backward Euler, solved by Newton: ``(v_next, load current, battery current)``.

        ``bridge(V)`` is the bridge current and its slope at ``V``.  The node
        is ``C (V - v)/h = I_bridge(V) - I_supply - I_load(V) - (V - E)/R0 [battery on]
        - (V - V_z)/R_z [Zener, V > V_z]``: without the battery nothing stiff
        holds B+, so the bridge's and the loads' curves are followed exactly
        rather than linearised (a linearised bridge overshoots its open-circuit
        voltage in one frame).
        """
        c_h = self._c_link / h
        g_b = self._g0 if self.fault.battery_connected else 0.0
        vz = self.params.machine.zener_clamp_v
        loads = self.params.loads

        def residual(x: float) -> tuple[float, float]:
            i_br, g_br = bridge(x)
            i_load, g_load = load_current(loads, power_w, x)
            f = c_h * (x - v) - i_br + i_supply + i_load + g_b * (x - e_batt)
            df = c_h - g_br + g_b + g_load
            if vz > 0.0 and x > vz:
                f += (x - vz) / ZENER_RESISTANCE_OHM
                df += 1.0 / ZENER_RESISTANCE_OHM
            return f, df

        x = _bracketed_newton(residual, v, c_h)
        i_load, _ = load_current(loads, power_w, x)
        return x, i_load, (x - e_batt) * g_b


def _bracketed_newton(residual: Callable[[float], tuple[float, float]], v: float, c_h: float) -> float:
    """The root of ``residual`` (value, slope) in ``[0, hi]``: Newton's step where it stays inside the bracket,
    bisection where it leaves it.  ``residual`` rises with ``c_h`` V per volt, so a bracket is found by doubling."""
    lo, hi = 0.0, max(v, 1.0)
    f_lo, _ = residual(lo)
    if f_lo >= 0.0:
        return 0.0
    for _ in range(40):
        f_hi, _ = residual(hi)
        if f_hi > 0.0:
            break
        lo, hi = hi, 2.0 * hi
    x = min(max(v, lo), hi)
    for _ in range(NEWTON_ITERATIONS):
        f, df = residual(x)
        if f > 0.0:
            hi = x
        else:
            lo = x
        x_new = x - f / df if df > 0.0 else 0.5 * (lo + hi)
        if not lo < x_new < hi:
            x_new = 0.5 * (lo + hi)
        if abs(x_new - x) < 1e-9 * (1.0 + x):
            return x_new
        x = x_new
    return x


def _bridge_at(averager: CycleAverager, w: float, psi: float, v: float, r_s: float) -> tuple[float, float]:
    i_br, _, g_br = averager.average(w, psi, v, r_s)
    return i_br, g_br


def faulted_variant(base: AlternatorModel, fault: AlternatorFault) -> AlternatorModel:
    """``base`` itself when ``fault`` is healthy, else a faulted model sharing its parameters and map.

    Built off the frame (it copies references only, nothing is generated);
    takes the same state as ``base``.
    """
    if fault.healthy:
        return base
    model = FaultedAlternatorModel.__new__(FaultedAlternatorModel)
    # base's attributes as copy.copy takes them: a __dict__, or the fields of the compiled build's class
    state: Any = base.__reduce_ex__(4)[2]
    if hasattr(model, "__setstate__"):
        model.__setstate__(state)
    else:
        model.__dict__.update(state)
    model.fault = fault
    model._bridge_topology = OpenDiodes(fault.open_diodes) if fault.open_diodes else None
    if fault.shorted_diode is not None:
        model._bridge_topology = ShortedDiode(fault.shorted_diode)
    if fault.bridge_faulted:
        model.max_step_s = base.params.machine.mil_max_step_s
    return model


__all__ = ["ZENER_RESISTANCE_OHM", "AlternatorFault", "FaultedAlternatorModel", "faulted_variant"]
