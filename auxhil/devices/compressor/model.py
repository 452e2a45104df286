"""The compressor device model: clutch, shaft, stroke control and the steady relations around the kernel."""

from __future__ import annotations

import bisect
import copy
import dataclasses
import math
import sys
from collections.abc import Mapping
from typing import Any, ClassVar, Final, Literal, NamedTuple

from mypy_extensions import mypyc_attr

from auxhil import diskcache
from auxhil.devices.compressor import fast, kernel, leakage
from auxhil.devices.compressor.capacity import enthalpy_rise_j_kg
from auxhil.devices.compressor.fast import FastMeanKernel, sweep_instant
from auxhil.devices.compressor.kernel import MAX_SWEEP_RAD, PI, TWO_PI, Cylinders, Sweep, gauss_legendre, sweep
from auxhil.devices.compressor.leakage import MAX_SUCTION_DROP, build_losses, leak, leak_exact, valve_pressures
from auxhil.devices.compressor.params import CompressorParams
from auxhil.lazynumpy import np
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED, DeviceModel, Fidelity, Inputs, Outputs
from auxhil.signals import RAD_S_TO_RPM, RPM_TO_RAD_S

#: ``tuple.__new__``: builds a NamedTuple state without its generated ``__new__`` (a Python call)
_new_tuple: Final = tuple.__new__


class CompressorState(NamedTuple):
    """State of the compressor (immutable; the model returns a new one)."""

    #: shaft angle theta in [0, 2 pi), rad
    theta_rad: float
    #: trapped refrigerant mass per cylinder, kg
    mass_kg: tuple[float, ...]
    #: swash plate angle alpha, rad
    alpha_rad: float
    #: speed of the shaft behind the clutch, rad/s
    shaft_speed_rad_s: float
    #: clutch torque capacity as a share of the full capacity, 0..1
    clutch: float
    #: the clutch is locked (shaft turns with the pulley)
    locked: bool
    #: integral part of the internal controller, stroke 0..1
    integrator: float


#: the torque limit's stored tables' kind in :mod:`auxhil.diskcache`
TABLE_STORE_KIND = "compressor-torque-table"

#: the compressor's top shaft speed, rpm (thesis 5.2.1): ``mil_max_step_s`` is the step at it, so
#: ``mil_max_step_s`` times this speed is the largest angle per mil step
MIL_TOP_SPEED_RPM = 5250.0
#: longest mil step, s: a shaft at rest or turning slowly still sees a new clutch or stroke command within
#: 0.1 ms, 0.2 % of the 50 ms clutch engagement (the clutch and swash are exact for any step, the blow-by's
#: explicit step errs by ~K p h / V ~ 1e-5 of its leak at 0.1 ms)
MIL_MAX_HOLD_S = 1e-4


@mypyc_attr(allow_interpreted_subclasses=True)
class Compressor(DeviceModel):
    """Variable-angle swash-plate compressor with clutch and stroke control."""

    name = "compressor"
    belt_key = "compressor"
    inputs = ("ac_clutch", "ac_duty", "ac_cooling_demand", "ac_torque_limit_nm")
    outputs: ClassVar[Mapping[str, str]] = {
        "ac_torque_nm": "Nm",
        "ac_swash_angle_deg": "deg",
        "ac_mass_flow_kg_s": "kg/s",
        "ac_indicated_power_w": "W",
        "ac_cooling_capacity_w": "W",
        "ac_shaft_speed_rpm": "rpm",
        "ac_stroke": "0..1",
        "ac_stroke_command": "0..1",
        "ac_discharge_flow_kg_s": "kg/s",
    }
    torque_output = "ac_torque_nm"

    def __init__(self, params: CompressorParams, fidelity: Fidelity) -> None:
        super().__init__(fidelity)
        p = params
        self.params = p
        if fidelity == "mil":
            # at its own step (the plant's MultiRate.divider_at): mil_max_step_s is a shaft angle, the one it
            # takes at the top speed (0.63 deg at 5250 rpm); the mil kernel's torque is the instantaneous one at
            # the step's start and its masses follow the polytropes and valves exactly over any sweep, so a
            # slower shaft takes as many 20 us ticks as that angle allows, up to MIL_MAX_HOLD_S
            self.max_step_angle_rad = p.mil_max_step_s * MIL_TOP_SPEED_RPM * RPM_TO_RAD_S
            self.max_step_s = max(MIL_MAX_HOLD_S, p.mil_max_step_s)
        else:
            self.max_step_s = math.inf
        self.inertia_kg_m2 = p.pulley_inertia_kg_m2
        ref = p.refrigerants[p.refrigerant]
        self.gamma = ref.gamma
        self.C = ref.C
        self.n = p.cylinders
        self.area_m2 = 0.25 * math.pi * p.bore_m**2
        self.r = p.pitch_radius_m
        self.tan_max = math.tan(math.radians(p.max_swash_angle_deg))
        self.alpha_max = math.radians(p.max_swash_angle_deg)
        self.phases = tuple(TWO_PI * i / self.n for i in range(self.n))
        self.p_l = p.suction_pressure_pa
        self.p_r = p.discharge_pressure_pa
        self.p_cc = p.crankcase_pressure_pa
        #: specific volume of the vapour at suction / discharge pressure, m^3/kg
        self.v_l = (self.C / self.p_l) ** (1.0 / self.gamma)
        self.v_r = (self.C / self.p_r) ** (1.0 / self.gamma)
        #: technical work per kg along the polytrope from p_l to p_r, J/kg (int v dp)
        self.w_t = _technical_work(self.C, self.gamma, self.p_l, self.p_r)
        xg, wg = gauss_legendre(p.hil_friction_points)
        #: the cylinder bank the kernels step
        self.cylinders = Cylinders(
            n=self.n, phases=self.phases, area_m2=self.area_m2, r=self.r, tan_max=self.tan_max,
            vc=p.clearance_volume_m3, fixed_tdc=p.pivot == "fixed_tdc", gamma=self.gamma, C=self.C,
            p_l=self.p_l, p_r=self.p_r, p_cc=self.p_cc, piston_mass_kg=p.piston_mass_kg,
            friction_coefficient=p.friction_coefficient,
            quad=tuple((0.5 * (x + 1.0), 0.5 * w) for x, w in zip(xg, wg)),
        )
        self._fast = FastMeanKernel(self.cylinders)
        self._hil = fidelity == "hil"
        #: valve losses and blow-by (:mod:`.leakage`)
        self.losses = build_losses(
            zeta=p.valve_loss_coefficient, suction_port_m2=p.suction_port_area_m2,
            discharge_port_m2=p.discharge_port_area_m2, area_m2=self.area_m2, r=self.r, bore_m=p.bore_m,
            clearance_m=p.piston_clearance_m, seal_length_m=p.piston_seal_length_m,
            viscosity_pa_s=p.vapour_viscosity_pa_s, gamma=self.gamma, C=self.C,
            p_l=self.p_l, p_r=self.p_r, p_cc=self.p_cc, phases=self.phases,
        )
        #: the valve pressures the kernels run at now, the readable kernel's bank at them (built
        #: when first needed) and the specific volumes there: (p_l', p_r', bank, v_l', v_r')
        self._valves: tuple[float, float, Cylinders | None, float, float] = (
            self.p_l, self.p_r, self.cylinders, self.v_l, self.v_r
        )
        self._suction_k = self.losses.suction_k
        self._discharge_k = self.losses.discharge_k
        # what is switched off is resolved here, once: without valve losses the valve pressures
        # stay the line pressures, without blow-by no mass leaks (``step`` skips both, exactly)
        self._valve_losses = self._suction_k != 0.0 or self._discharge_k != 0.0
        self._blowby = self.losses.conductance > 0.0
        self._drop_cap = MAX_SUCTION_DROP * self.p_l
        self._ar = self.area_m2 * self.r
        self._vc = p.clearance_volume_m3
        self._fixed_tdc = p.pivot == "fixed_tdc"
        self._v_off_centre = self._vc + self._ar * self.tan_max
        #: the evaporator's enthalpy rise, J/kg (:mod:`.capacity`)
        self.enthalpy_rise_j_kg = enthalpy_rise_j_kg(p.refrigerant, self.p_l, self.p_r)
        self._duty: list[float] = [float(d) for d in p.duty_points]
        self._stroke: list[float] = [float(v) for v in p.stroke_points]
        #: (h, share of the way the swash angle goes to its command in h)
        self._decay_cache: tuple[float, float] = (math.nan, math.nan)
        #: (ac_duty, stroke_of_duty(ac_duty)): the duty changes only with a new command frame
        self._duty_cache: tuple[float, float] = (math.nan, math.nan)
        #: the internal controller's 100 %: mass flow at full stroke and the reference speed, kg/s
        self.max_mass_flow_kg_s = self.mass_flow_kg_s(
            self.alpha_of_stroke(1.0), p.control_reference_speed_rpm * RPM_TO_RAD_S
        )
        #: the cooling capacity of that flow, W
        self.max_cooling_capacity_w = self.max_mass_flow_kg_s * self.enthalpy_rise_j_kg
        self._build_torque_table()

    # -- geometry and steady-state relations -------------------------------

    def alpha_of_stroke(self, stroke: float) -> float:
        """Swash angle of a stroke share ``tan(alpha) / tan(alpha_max)``, rad."""
        return math.atan(stroke * self.tan_max)

    def volumes_m3(self, theta: float, alpha: float) -> np.ndarray:
        """Cylinder volumes at shaft angle ``theta`` and swash angle ``alpha``, m^3 ((4.7) + V_c)."""
        v_off, k = self.cylinders.stroke_volume(math.tan(alpha))
        return v_off + k * np.cos(theta - np.asarray(self.phases))

    def volume_range_m3(self, alpha: float) -> tuple[float, float]:
        """Smallest and largest cylinder volume at swash angle ``alpha``, m^3."""
        v_off, k = self.cylinders.stroke_volume(math.tan(alpha))
        return v_off - k, v_off + k

    def pressures_pa(self, x: CompressorState) -> np.ndarray:
        """Cylinder pressures of state ``x``, Pa (specific volume V/m on (4.14), valves (4.15))."""
        vol = self.volumes_m3(x.theta_rad, x.alpha_rad)
        m = np.clip(np.asarray(x.mass_kg), vol / self.v_l, vol / self.v_r)
        return np.clip(self.C * (vol / m) ** (-self.gamma), self.p_l, self.p_r)

    def valve_volumes(self, alpha: float, shaft_speed: float) -> tuple[float, float, float, float]:
        """Valve pressures at a swash angle and shaft speed (:func:`.leakage.valve_pressures`) and the
        specific volumes there: ``(p_l', p_r', v_l', v_r')``, Pa and m^3/kg."""
        p_l, p_r = valve_pressures(self.losses, math.tan(alpha), shaft_speed)
        return p_l, p_r, (self.C / p_l) ** (1.0 / self.gamma), (self.C / p_r) ** (1.0 / self.gamma)

    def delivered_mass_kg(self, alpha: float, shaft_speed: float = 0.0) -> float:
        """Mass one cylinder delivers per revolution at a constant swash angle, kg (corrected (4.20)).

        With the valve losses at ``shaft_speed``; without blow-by (the model's flow subtracts it per step).
        """
        v_min, v_max = self.volume_range_m3(alpha)
        _, _, v_l, v_r = self.valve_volumes(alpha, shaft_speed)
        return max(0.0, v_max / v_l - v_min / v_r)

    def mass_flow_kg_s(self, alpha: float, shaft_speed: float) -> float:
        """Mean delivered mass flow without blow-by, kg/s (corrected (4.21): N m_d w / 2 pi)."""
        return self.n * self.delivered_mass_kg(alpha, shaft_speed) * shaft_speed / TWO_PI

    def volumetric_efficiency(self, alpha: float, shaft_speed: float) -> float:
        """Delivered mass over the swept volume filled at suction state, without blow-by, -."""
        v_min, v_max = self.volume_range_m3(alpha)
        swept = v_max - v_min
        return self.delivered_mass_kg(alpha, shaft_speed) * self.v_l / swept if swept > 0.0 else 0.0

    def mean_gas_torque_nm(self, alpha: float, shaft_speed: float = 0.0) -> float:
        """Mean gas torque over a revolution at constant angle and speed, without blow-by, Nm.

        The ideal-valve cycle between the valve pressures at that speed: ``N m_d int v dp / 2 pi``.
        """
        p_l, p_r, _, _ = self.valve_volumes(alpha, shaft_speed)
        w_t = _technical_work(self.C, self.gamma, p_l, p_r)
        return self.n * self.delivered_mass_kg(alpha, shaft_speed) * w_t / TWO_PI

    def _bank(self) -> Cylinders:
        """The readable kernel's bank at the present valve pressures (a copy of the ideal one)."""
        p_l, p_r, bank, v_l, v_r = self._valves
        if bank is None:
            bank = self.cylinders.at_valves(p_l, p_r)
            self._valves = (p_l, p_r, bank, v_l, v_r)
        return bank

    def _steady_profile(self, alpha: np.ndarray, psi: np.ndarray, p_l: np.ndarray, p_r: np.ndarray) -> np.ndarray:
        """Steady periodic pressure of one cylinder over its phase ``psi``; rows = angles ``alpha`` at
        valve pressures ``p_l``, ``p_r`` (one per row)."""
        tan_a = np.tan(alpha)[:, None]
        k = self.area_m2 * self.r * tan_a
        if self.params.pivot == "fixed_tdc":
            v_off = self.params.clearance_volume_m3 + k
        else:
            v_off = self.params.clearance_volume_m3 + self.area_m2 * self.r * self.tan_max + 0.0 * k
        vol = v_off + k * np.cos(psi)[None, :]
        v_min, v_max = v_off - k, v_off + k
        lo = p_l[:, None]
        hi = p_r[:, None]
        m_bdc = v_max / (self.C / lo) ** (1.0 / self.gamma)
        m_tdc = np.minimum(m_bdc, v_min / (self.C / hi) ** (1.0 / self.gamma))
        comp = (psi % TWO_PI < PI)[None, :]
        m = np.where(comp, m_bdc, m_tdc)
        return np.clip(self.C * (vol / m) ** (-self.gamma), lo, hi)

    def _build_torque_table(self) -> None:
        """The torque limit's table (:meth:`_torque_table`), stored between processes (:mod:`auxhil.diskcache`).

        Computing it takes numpy (and 21 ms in a profile on a slow host); its key is the parameters and the
        sources of the code that computes it, so a change of either computes it anew.
        """
        key = f"{diskcache.source_hash(sys.modules[__name__], kernel, fast, leakage)}|{self.params!r}"
        strokes, speeds, rows = diskcache.stored(TABLE_STORE_KIND, key, self._torque_table)
        self._stroke_grid: list[float] = strokes
        self._table_speeds: list[float] = speeds
        self._table_rows: list[list[float]] = rows
        #: the largest mean torque of the table, Nm: a limit at or above it never bounds the stroke
        #: (the rows are non-decreasing in stroke, the fast path per frame)
        self._table_max_nm = max(max(row) for row in rows)

    def _torque_table(self) -> list[Any]:
        """Mean torque (gas + friction) over a revolution on a stroke x speed grid, for the torque limit:
        ``[strokes, speeds (rad/s), rows of torque per stroke (Nm), one per speed]``."""
        p = self.params
        strokes = np.linspace(0.0, 1.0, p.torque_table_points)
        speeds = np.linspace(0.0, p.torque_table_max_speed_rpm * RPM_TO_RAD_S, 9)
        alpha = np.arctan(strokes * self.tan_max)
        psi = np.linspace(0.0, TWO_PI, 720, endpoint=False)
        rt = self.r * np.tan(alpha)
        table = np.empty((len(speeds), len(strokes)))
        for j, w in enumerate(speeds):
            valves = np.array([valve_pressures(self.losses, math.tan(a), w) for a in alpha])
            pres = self._steady_profile(alpha, psi, valves[:, 0], valves[:, 1])  # (S, P)
            gas = np.array([self.mean_gas_torque_nm(a, w) for a in alpha])
            q = self.area_m2 * (pres - self.p_cc) + (p.piston_mass_kg * rt * w * w)[:, None] * np.cos(psi)[None, :]
            # Coulomb friction: the w = 0 row is the limit w -> 0+ (a turning shaft always has it)
            fric = p.friction_coefficient * self.r / np.cos(alpha) * self.n * np.mean(np.abs(q), axis=1)
            table[j] = np.maximum.accumulate(gas + fric)
        return [strokes.tolist(), speeds.tolist(), table.tolist()]

    def _table_row(self, shaft_speed: float) -> list[float]:
        """Mean torque over the stroke grid at a shaft speed (linear in speed between table rows)."""
        rows = self._table_rows
        top = self._table_speeds[-1]
        f = min(max(shaft_speed, 0.0), top) / top * (len(rows) - 1)
        j = min(int(f), len(rows) - 2)
        frac = f - j
        a, b = rows[j], rows[j + 1]
        return [ta + frac * (tb - ta) for ta, tb in zip(a, b)]

    def stroke_limit(self, torque_limit_nm: float, shaft_speed: float) -> float:
        """Largest stroke share whose steady mean torque stays at or under the limit, 0..1."""
        if not torque_limit_nm < self._table_max_nm:
            return 1.0
        row = self._table_row(shaft_speed)
        if torque_limit_nm >= row[-1]:
            return 1.0
        if torque_limit_nm <= row[0]:
            return 0.0
        # the row is non-decreasing: the first stroke whose torque exceeds the limit bounds it
        i = bisect.bisect_right(row, torque_limit_nm)
        t0, t1 = row[i - 1], row[i]
        s0, s1 = self._stroke_grid[i - 1], self._stroke_grid[i]
        return s0 + (s1 - s0) * (torque_limit_nm - t0) / (t1 - t0) if t1 > t0 else s0

    # -- states ------------------------------------------------------------

    def initial_state(self) -> CompressorState:
        """Clutch open, shaft at rest at theta = 0, zero stroke, cylinders at suction pressure."""
        return self.running_state(0.0, 0.0, engaged=False)

    def running_state(self, stroke: float, shaft_speed: float, engaged: bool = True) -> CompressorState:
        """A state at a stroke share and shaft speed, clutch locked (or open), cylinders at suction pressure."""
        alpha = self.alpha_of_stroke(stroke)
        v_off, k = self.cylinders.stroke_volume(math.tan(alpha))
        mass = tuple((v_off + k * math.cos(-phi)) / self.v_l for phi in self.phases)  # volumes_m3(0, alpha) / v_l
        return CompressorState(0.0, mass, alpha, float(shaft_speed), 1.0 if engaged else 0.0, engaged, 0.0)

    # -- the in-cycle kernel -----------------------------------------------

    def sweep(
        self, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float, average: bool
    ) -> Sweep:
        """The cylinders over ``dtheta`` (:func:`.kernel.sweep`): masses after, torque, mass discharged."""
        return sweep(self.cylinders, theta, dtheta, mass, alpha, w, wdot, average)

    def _other_sweep(
        self, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float
    ) -> Sweep:
        """The sweep of a step that is not a hil frame's single pass: the instantaneous torque of
        the mil step and of a hil shaft at rest (:func:`.fast.sweep_instant`, the readable
        kernel's written-out copy), else the readable :func:`.kernel.sweep` (a hil sweep longer
        than one pass)."""
        if self._hil and dtheta > 1e-12:
            return sweep(self._bank(), theta, dtheta, mass, alpha, w, wdot, True)
        return sweep_instant(self._bank(), theta, dtheta, mass, alpha, w, wdot)

    # -- control -----------------------------------------------------------

    def with_control(self, control: Literal["external", "internal"]) -> Compressor:
        """This compressor under another stroke control: a copy sharing the tables (only the step reads the
        control), made at a frame boundary without the torque table's build; its kernel is its own copy
        (the kernel keeps the valve pressures it was last given)."""
        model = copy.copy(self)
        model.params = dataclasses.replace(self.params, control=control)
        model._fast = copy.copy(self._fast)
        return model

    def _decay(self, h: float) -> float:
        """Share of the way to its command the swash angle goes in ``h`` (exact first order)."""
        return -math.expm1(-h / self.params.swash_time_constant_s)

    def stroke_of_duty(self, duty: float) -> float:
        """Stroke share the control valve's PWM duty asks for (the characteristic, held at its ends), 0..1."""
        xs = self._duty
        ys = self._stroke
        if duty <= xs[0]:
            return ys[0]
        if duty >= xs[-1]:
            return ys[-1]
        i = bisect.bisect_right(xs, duty)
        x0, x1 = xs[i - 1], xs[i]
        return ys[i - 1] + (ys[i] - ys[i - 1]) * (duty - x0) / (x1 - x0)

    def shaft_speed_rad_s(self, x: CompressorState, pulley_rad_s: float) -> float:
        """The pulley's speed with the clutch locked, else the shaft's own (at rest with the clutch open), rad/s.

        An engaging clutch speeds a slipping shaft by at most ``T_cap / J_s`` (its capacity over the shaft's
        inertia) in a step: with ``MIL_MAX_HOLD_S`` a few rad/s, a small share of the angle bound's speed.
        """
        return pulley_rad_s if x[5] else x[3]

    # -- step --------------------------------------------------------------

    def step(self, t: float, h: float, x: CompressorState, u: Inputs) -> tuple[CompressorState, Outputs]:
        p = self.params
        w_p = u[SHAFT_SPEED]
        a_p = u[SHAFT_ACCEL]
        theta, mass, alpha, w_shaft, clutch, was_locked, integ = x
        engage = u["ac_clutch"] >= 0.5
        clutch = clutch + h / p.clutch_engage_s if engage else clutch - h / p.clutch_engage_s
        clutch = 1.0 if clutch > 1.0 else (0.0 if clutch < 0.0 else clutch)
        t_cap = clutch * p.clutch_torque_capacity_nm
        locked = was_locked
        w_s = w_p if locked else w_shaft
        wdot = a_p if locked else 0.0
        dtheta = w_s * h
        hil = self._hil
        tan_a = math.tan(alpha)
        valves = self._valves
        if self._valve_losses:  # valve_pressures written out (a call less per frame)
            q = tan_a * w_s
            q *= q
            drop = self._suction_k * q
            p_le = self.p_l - (drop if drop < self._drop_cap else self._drop_cap)
            p_re = self.p_r + self._discharge_k * q
            if p_le != valves[0] or p_re != valves[1]:  # both kernels at the new valve pressures (nearly every frame)
                fast = self._fast
                fast.set_valve_pressures(p_le, p_re)
                valves = self._valves = (p_le, p_re, None, fast.v_l, fast.v_r)
        if hil and 1e-12 < dtheta <= MAX_SWEEP_RAD:  # the real-time frame: one pass of the written-out kernel
            mass, t_load, discharged, indicated = self._fast(theta, dtheta, mass, alpha, w_s, wdot)
        else:
            mass, t_load, discharged, indicated = self._other_sweep(theta, dtheta, mass, alpha, w_s, wdot)
        k = self._ar * tan_a
        v_off = self._vc + k if self._fixed_tdc else self._v_off_centre  # stroke_volume(tan_a)
        theta_next = (theta + dtheta) % TWO_PI
        lost = 0.0
        if self._blowby:  # running: the explicit update at the end volume; at rest: the exact logistic
            mass, lost = (
                leak(self.losses, mass, theta_next, v_off, k, h, valves[3], valves[4]) if dtheta > 0.0
                else (leak_exact(self.losses, mass, theta_next, v_off, k, h), 0.0)
            )
        # clutch: locked while the capacity carries the load, else slipping
        j_s = p.shaft_inertia_kg_m2
        t_pulley = 0.0
        if locked:
            t_req = t_load + j_s * a_p
            if clutch > 0.0 and abs(t_req) <= t_cap:
                t_pulley = t_req
                w_next = w_p
            else:
                locked = False
        if not locked:
            slip = w_p - w_s
            # the clutch carries its capacity against the slip; without slip the load, up to the capacity
            t_cl = t_cap if slip > 0.0 else (-t_cap if slip < 0.0 else max(-t_cap, min(t_cap, t_load)))
            w_next = w_s + h * (t_cl - t_load) / j_s
            if w_next <= 0.0 or (w_s == 0.0 and clutch == 0.0):
                w_next = 0.0
            crossed = (slip >= 0.0) != (w_p - w_next > 0.0) or slip == 0.0
            if clutch > 0.0 and crossed and abs(t_load) <= t_cap and w_p > 0.0:
                locked = True
                w_next = w_p
            t_pulley = t_cl
        # delivery at the present angle (mass_flow_kg_s written out) less the blow-by of this step
        m_d = (v_off + k) / valves[3] - (v_off - k) / valves[4]  # delivered_mass_kg
        mdot = self.n * (m_d if m_d > 0.0 else 0.0) * w_s / TWO_PI - lost / h
        mdot = mdot if mdot > 0.0 else 0.0
        # stroke command
        limit = self.stroke_limit(u["ac_torque_limit_nm"], w_s)
        if p.control == "external":
            duty = u["ac_duty"]
            cached = self._duty_cache
            if cached[0] != duty:
                cached = (duty, self.stroke_of_duty(duty))
                self._duty_cache = cached
            cmd = cached[1]
        else:
            err = u["ac_cooling_demand"] - mdot / self.max_mass_flow_kg_s
            if was_locked:
                integ += p.controller_ki_per_s * err * h
                integ = max(0.0, min(limit, integ))
            cmd = max(0.0, p.controller_kp * err + integ)
        cmd = limit if cmd > limit else cmd  # min(cmd, limit, 1.0) without the builtin's call
        cmd = 1.0 if cmd > 1.0 else cmd
        alpha_cmd = math.atan(cmd * self.tan_max)
        decay = self._decay_cache
        if decay[0] != h:
            decay = (h, self._decay(h))
            self._decay_cache = decay
        alpha_next = alpha + decay[1] * (alpha_cmd - alpha)
        # tuple.__new__: CompressorState(...) without the keyword handling of its generated __new__
        x_next = _new_tuple(CompressorState, (theta_next, mass, alpha_next, w_next, clutch, locked, integ))
        y = {
            "ac_torque_nm": t_pulley,
            "ac_swash_angle_deg": math.degrees(alpha),
            "ac_mass_flow_kg_s": mdot,
            "ac_indicated_power_w": indicated / h,
            "ac_cooling_capacity_w": mdot * self.enthalpy_rise_j_kg,
            "ac_shaft_speed_rpm": w_s * RAD_S_TO_RPM,
            "ac_stroke": tan_a / self.tan_max,
            "ac_stroke_command": cmd,
            "ac_discharge_flow_kg_s": discharged / h,
        }
        return x_next, y



def _technical_work(C: float, gamma: float, p_l: float, p_r: float) -> float:
    """int_{p_l}^{p_r} v dp along p v^gamma = C, J/kg."""
    e = 1.0 - 1.0 / gamma
    c = C ** (1.0 / gamma)
    if abs(e) < 1e-12:
        return c * math.log(p_r / p_l)
    return c * (p_r**e - p_l**e) / e
