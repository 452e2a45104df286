"""The claw-pole machine: field circuit, EMF, three Y-connected phases, diode bridge.

Thesis 4.2 with two corrections (docs/alternator.md):

* field circuit (4.22): ``L_r di_f/dt + R_r i_f = u_f`` with
  ``L_r = L_lr + L_mr``; ``u_f`` is the B+ voltage while the regulator's
  switch is on and ``-V_fw`` (freewheeling diode) while it is off and current
  flows (thesis 2.2.4, Figure 2.11);
* electrical angle and speed ``theta = P/2 theta_m``, ``omega = P/2 omega_m``
  (4.23);
* rotor flux linkage of phase k ``psi cos(theta - phi_k)`` with
  ``psi = L_sr i_f``, ``L_sr = k sqrt(L_mr L_ms)`` (4.27), (4.33), so the
  speed voltage is ``e_k = omega psi sin(theta - phi_k)`` (4.29);
* each phase ``L di_k/dt = e_k - R_s i_k - (v_k - v_n)`` (4.34) with the
  equivalent inductance ``L = L_ls + 3/2 L_ms`` (the
  thesis's ``1/2 L_ms - L_ls`` in (4.33) is a slip);
* a three-phase diode bridge (thesis 2.2.3) with a forward drop ``V_d`` per
  diode: a phase whose current is positive sits at ``V_dc + V_d``, a negative
  one at ``-V_d``, a phase without current floats until its potential forward
  biases a diode;
* torque from power: ``T_em = sum e_k i_k / omega_m``, written
  as ``P/2 psi sum sin(theta - phi_k) i_k`` so that nothing divides by the
  speed; ``T_em omega_m = P_dc + copper + diode losses`` by construction;
* friction (bearings, brushes) ``T_f0 tanh(omega_m / omega_s)`` and fan
  windage ``k_w omega_m^2``;
* magnetic saturation of the claw poles (optional,
  ``field_saturation_current_a``): ``psi = L_sr i_f / (1 + (i_f / i_sat)^n)^(1/n)``,
  linear (slope ``L_sr``) at small field currents and bending towards
  ``L_sr i_sat`` above ``i_sat``;
* iron and stray load losses (:mod:`.losses`, section ``alternator.losses``) and
  the winding temperatures (:mod:`.thermal`, section ``alternator.thermal``).

The transformer voltage of (4.28) (a changing field current) is left out, as
the thesis does for steady operation: the field circuit and the stator
exchange no energy, the field winding is a resistive-inductive load on B+.

The phases and the bridge step in :mod:`.stator`; this module holds the
parameters, the field circuit and the steady-cycle tool built on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auxhil.devices.alternator.losses import LossParams, iron_loss_w
from auxhil.devices.alternator.stator import TWO_PI, StatorStep, stator_step
from auxhil.devices.alternator.thermal import ThermalParams
from auxhil.lazynumpy import np
from auxhil.params import MAX_ROTOR_INERTIA_KG_M2, Checks

#: physical ranges of the machine's parameters (checked in ``__post_init__``; documented in default.yaml)
RANGES: dict[str, tuple[float, float]] = {
    "stator_resistance_ohm": (1e-4, 1.0),
    "stator_leakage_inductance_h": (0.0, 1e-2),
    "stator_magnetizing_inductance_h": (1e-7, 1e-2),
    "rotor_resistance_ohm": (0.1, 50.0),
    "rotor_leakage_inductance_h": (0.0, 10.0),
    "rotor_magnetizing_inductance_h": (1e-3, 10.0),
    "diode_forward_drop_v": (0.0, 3.0),
    "freewheel_diode_drop_v": (0.0, 3.0),
    "dc_link_capacitance_f": (1e-7, 10.0),
    "friction_torque_nm": (0.0, 5.0),
    "friction_smoothing_rad_s": (1e-3, 100.0),
    "windage_coefficient_nm_s2": (0.0, 1e-4),
    "hil_map_min_dc_voltage_v": (1.0, 30.0),
    "field_saturation_exponent": (1.0, 20.0),
}

__all__ = ["TWO_PI", "MachineParams", "StatorStep", "SteadyCycle", "field_step", "mil_steady_cycle", "stator_step"]


@dataclass(frozen=True)
class MachineParams:
    """Section ``alternator``: the machine, its bridge and the DC-link capacitor."""

    #: number of rotor poles P, - (thesis 5.2.2: 12); range even, [2, 48]
    poles: int
    #: stator phase resistance R_s, ohm; range [1e-4, 1] at 20 C
    stator_resistance_ohm: float
    #: stator leakage inductance L_ls, H; range [0, 0.01]
    stator_leakage_inductance_h: float
    #: stator magnetizing inductance L_ms, H; range [1e-7, 0.01]
    stator_magnetizing_inductance_h: float
    #: field (rotor) winding resistance R_r, ohm; range [0.1, 50] at 20 C
    rotor_resistance_ohm: float
    #: rotor leakage inductance L_lr, H; range [0, 10]
    rotor_leakage_inductance_h: float
    #: rotor magnetizing inductance L_mr, H; range [1e-3, 10]
    rotor_magnetizing_inductance_h: float
    #: stator-rotor magnetic coupling coefficient k of L_sr = k sqrt(L_mr L_ms), -; range (0, 1]
    coupling_coefficient: float
    #: forward drop of one bridge diode V_d, V; range [0, 3]
    diode_forward_drop_v: float
    #: forward drop of the field's freewheeling diode V_fw, V; range [0, 3]
    freewheel_diode_drop_v: float
    #: capacitance of the DC link between bridge and battery, F; range [1e-7, 10]
    dc_link_capacitance_f: float
    #: bearing and brush friction torque T_f0, Nm; range [0, 5]
    friction_torque_nm: float
    #: speed over which the friction torque builds up (tanh), rad/s; range [1e-3, 100]
    friction_smoothing_rad_s: float
    #: fan windage coefficient k_w of T = k_w omega^2, Nm s^2/rad^2; range [0, 1e-4]
    windage_coefficient_nm_s2: float
    #: rotor, fan and pulley moment of inertia, kg m^2; range [0, 0.1]
    inertia_kg_m2: float
    #: largest step of the in-cycle (mil) model, s (thesis 5.2.2: 0.15 ms for 1 rad); range [1e-7, 1e-3]
    mil_max_step_s: float
    #: hil bridge map: points along the EMF / DC-voltage axis, -; range [8, 200]
    hil_map_points_a: int
    #: hil bridge map: points along the resistance / reactance axis, -; range [2, 50]
    hil_map_points_b: int
    #: hil bridge map: integration steps per electrical period when the map is generated, -; range [36, 2000]
    hil_map_steps_per_period: int
    #: hil bridge map: lowest DC voltage (plus two diode drops) the map covers, V; range [1, 30]
    hil_map_min_dc_voltage_v: float
    #: Zener breakdown voltage of a Zener-diode bridge (load-dump protection, ISO 16750-2 Test B), V; 0 = plain
    #: diodes.  Range 0 or [16, 60]; source: Zener rectifier data sheets (12 V systems: 24-32 V)
    zener_clamp_v: float = 0.0
    #: field current i_sat above which the claw poles saturate, A; None = linear magnetics. Range [0.1, 50];
    #: estimate: the knee of a 14 V claw-pole's no-load curve lies at 60-70 % of the full field current
    field_saturation_current_a: float | None = None
    #: sharpness n of the saturation knee, -; range [1, 20]; estimate: 4 gives the no-load curve's bend
    field_saturation_exponent: float = 4.0
    #: iron and stray load losses (section ``alternator.losses``); None = none
    losses: LossParams | None = None
    #: thermal network and copper temperature coefficient (section ``alternator.thermal``); None = every
    #: winding held at its given resistance and the temperatures at 20 C
    thermal: ThermalParams | None = None

    def __post_init__(self) -> None:
        c = Checks(self)
        c.check("poles", isinstance(self.poles, int) and 2 <= self.poles <= 48 and self.poles % 2 == 0,
                "an even integer in [2, 48]")
        for name, (low, high) in RANGES.items():
            c.in_range(name, low, high)
        c.in_range("inertia_kg_m2", 0.0, MAX_ROTOR_INERTIA_KG_M2)
        c.check("field_saturation_current_a",
                self.field_saturation_current_a is None
                or (isinstance(self.field_saturation_current_a, (int, float))
                    and 0.1 <= self.field_saturation_current_a <= 50.0),
                "null (linear) or a number in [0.1, 50]")
        c.in_range("coupling_coefficient", 0.0, 1.0, low_open=True)
        c.in_range("mil_max_step_s", 1e-7, 1e-3)
        c.check("zener_clamp_v", self.zener_clamp_v == 0.0 or 16.0 <= self.zener_clamp_v <= 60.0,
                "0 (no Zener bridge) or a voltage in [16, 60] V")
        c.check("hil_map_points_a", isinstance(self.hil_map_points_a, int) and 8 <= self.hil_map_points_a <= 200,
                "an integer in [8, 200]")
        c.check("hil_map_points_b", isinstance(self.hil_map_points_b, int) and 2 <= self.hil_map_points_b <= 50,
                "an integer in [2, 50]")
        c.check("hil_map_steps_per_period",
                isinstance(self.hil_map_steps_per_period, int) and 36 <= self.hil_map_steps_per_period <= 2000,
                "an integer in [36, 2000]")
        c.done()

    @property
    def pole_pairs(self) -> float:
        """P/2, -."""
        return self.poles / 2.0

    @property
    def phase_inductance_h(self) -> float:
        """Equivalent phase inductance ``L_ls + 3/2 L_ms``, H."""
        return self.stator_leakage_inductance_h + 1.5 * self.stator_magnetizing_inductance_h

    @property
    def rotor_inductance_h(self) -> float:
        """Field winding inductance ``L_r = L_lr + L_mr`` (thesis 4.2.1), H."""
        return self.rotor_leakage_inductance_h + self.rotor_magnetizing_inductance_h

    @property
    def mutual_inductance_h(self) -> float:
        """Peak stator-rotor mutual inductance ``L_sr = k sqrt(L_mr L_ms)`` (thesis 4.2.3), H."""
        return self.coupling_coefficient * math.sqrt(
            self.rotor_magnetizing_inductance_h * self.stator_magnetizing_inductance_h
        )

    def flux_linkage_wb(self, i_f: float) -> float:
        """Peak rotor flux linkage of a phase ``psi = L_sr i_f / (1 + (i_f / i_sat)^n)^(1/n)``, Wb
        (``L_sr i_f`` without saturation)."""
        linear = self.mutual_inductance_h * i_f
        i_sat = self.field_saturation_current_a
        if i_sat is None or not i_f > 0.0:
            return linear
        n = self.field_saturation_exponent
        return linear / (1.0 + (i_f / i_sat) ** n) ** (1.0 / n)

    def stator_resistance_at(self, temp_c: float) -> float:
        """Phase resistance at a winding temperature, ohm (the given value without a thermal section)."""
        t = self.thermal
        return self.stator_resistance_ohm if t is None else t.resistance(self.stator_resistance_ohm, temp_c)

    def rotor_resistance_at(self, temp_c: float) -> float:
        """Field winding resistance at a winding temperature, ohm (the given value without a thermal section)."""
        t = self.thermal
        return self.rotor_resistance_ohm if t is None else t.resistance(self.rotor_resistance_ohm, temp_c)

    @property
    def initial_temp_c(self) -> float:
        """Temperature of the nodes at t = 0, C (the resistances' reference without a thermal section)."""
        return 20.0 if self.thermal is None else self.thermal.initial_temp_c

    def iron_loss_w(self, omega_m: float, psi: float) -> float:
        """Iron loss at rotor speed and flux linkage, W (0 without a losses section)."""
        if self.losses is None:
            return 0.0
        return iron_loss_w(self.losses, self.pole_pairs, self.friction_smoothing_rad_s, omega_m, psi)

    def stray_loss_w(self, omega_m: float, current_sq: float) -> float:
        """Stray load loss ``k_st omega_e <sum i^2>``, W (0 without a losses section)."""
        if self.losses is None:
            return 0.0
        return self.losses.stray_loss_coefficient_ohm_s * self.pole_pairs * omega_m * current_sq

    def friction_torque(self, omega_m: float) -> float:
        """Friction and windage torque at rotor speed ``omega_m`` (rad/s), Nm."""
        return (
            self.friction_torque_nm * math.tanh(omega_m / self.friction_smoothing_rad_s)
            + self.windage_coefficient_nm_s2 * omega_m * abs(omega_m)
        )


def field_step(
    i_f: float, h: float, on_fraction: float, v_supply: float, p: MachineParams, r_field: float | None = None
) -> float:
    """Field current after ``h`` with the switch on for ``on_fraction`` of the step.

    While off, a positive current freewheels through the diode (``-V_fw``); the
    current never goes negative (the diode blocks).  Explicit Euler (thesis 3.2).
    ``r_field``: the winding's resistance at its temperature (default: as given).
    """
    r = p.rotor_resistance_ohm if r_field is None else r_field
    u = on_fraction * v_supply
    if i_f > 0.0:
        u -= (1.0 - on_fraction) * p.freewheel_diode_drop_v
    i_next = i_f + h * (u - r * i_f) / p.rotor_inductance_h
    return i_next if i_next > 0.0 else 0.0


@dataclass(frozen=True)
class SteadyCycle:
    """Cycle averages of an in-cycle run at fixed speed, field and DC voltage."""

    #: mean electromagnetic torque, Nm
    torque_em_nm: float
    #: mean friction and windage torque, Nm
    torque_friction_nm: float
    #: mean DC current out of the bridge, A
    i_dc_a: float
    #: mean copper loss, W
    copper_loss_w: float
    #: mean diode loss (two conducting diodes), W
    diode_loss_w: float
    #: mean DC output power V_dc i_dc, W
    dc_power_w: float
    #: rotor speed, rad/s
    omega_m: float
    #: electromagnetic torque at each recorded step, Nm
    torque_trace: np.ndarray
    #: step of the trace, s
    trace_step_s: float
    #: mean iron loss, W (drawn from the shaft)
    iron_loss_w: float = 0.0
    #: mean stray load loss, W (drawn from the shaft)
    stray_loss_w: float = 0.0

    @property
    def torque_nm(self) -> float:
        """Mean shaft torque (electromagnetic, friction, iron and stray losses), Nm."""
        loss = (self.iron_loss_w + self.stray_loss_w) / self.omega_m if self.omega_m > 0.0 else 0.0
        return self.torque_em_nm + self.torque_friction_nm + loss


def mil_steady_cycle(
    p: MachineParams,
    omega_m: float,
    i_f: float,
    v_dc: float,
    h: float,
    settle_s: float | None = None,
    periods: int = 2,
    stator_temp_c: float | None = None,
) -> SteadyCycle:
    """Run the in-cycle stator at fixed speed, field current and DC voltage, then average.

    Settles for ``settle_s`` (default: six stator time constants) and averages
    over ``periods`` whole electrical periods.  ``stator_temp_c``: the
    winding's temperature (default: the initial one).  A tool for tests, maps
    and benchmarks; the device model itself steps :func:`stator_step`.
    """
    omega_e = p.pole_pairs * omega_m
    psi = p.flux_linkage_wb(i_f)
    R = p.stator_resistance_at(p.initial_temp_c if stator_temp_c is None else stator_temp_c)
    tau = p.phase_inductance_h / R
    settle = 6.0 * tau if settle_s is None else settle_s
    period = TWO_PI / omega_e
    n_settle = math.ceil(settle / h)
    n_avg = max(1, round(periods * period / h))
    h_avg = periods * period / n_avg  # whole periods exactly
    L = p.phase_inductance_h
    vd = p.diode_forward_drop_v
    ia = ib = ic = 0.0
    for n in range(n_settle):
        theta = (omega_e * h * n) % TWO_PI
        r = stator_step(ia, ib, ic, theta, omega_e, psi, v_dc, h, R, L, vd)
        ia, ib, ic = r.i_a, r.i_b, r.i_c
    theta0 = omega_e * h * n_settle
    trace = np.empty(n_avg)
    sum_idc = sum_sq = 0.0
    for n in range(n_avg):
        theta = (theta0 + omega_e * h_avg * n) % TWO_PI
        r = stator_step(ia, ib, ic, theta, omega_e, psi, v_dc, h_avg, R, L, vd)
        ia, ib, ic = r.i_a, r.i_b, r.i_c
        trace[n] = p.pole_pairs * psi * r.sin_current
        sum_idc += r.i_dc
        sum_sq += r.current_sq
    i_dc = sum_idc / n_avg
    return SteadyCycle(
        torque_em_nm=float(trace.mean()),
        torque_friction_nm=p.friction_torque(omega_m),
        i_dc_a=i_dc,
        copper_loss_w=R * sum_sq / n_avg,
        diode_loss_w=2.0 * p.diode_forward_drop_v * i_dc,
        dc_power_w=v_dc * i_dc,
        omega_m=omega_m,
        torque_trace=trace,
        trace_step_s=h_avg,
        iron_loss_w=p.iron_loss_w(omega_m, psi),
        stray_loss_w=p.stray_loss_w(omega_m, sum_sq / n_avg),
    )
