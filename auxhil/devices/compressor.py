"""AC swash-plate compressor: kinematics, cylinder thermodynamics, torque, control.

Thesis 2.1, 4.1, 5.2.1, 6.1.1, with the corrections of DESIGN notes 2-5
(docs/compressor.md derives them):

* **Kinematics** (4.3)-(4.7) plus a clearance volume ``V_c`` per cylinder.  Piston
  ``i`` sits at phase ``phi_i = 2 pi i / N``; with ``psi_i = theta - phi_i`` and
  ``k = A_p r tan(alpha)`` its volume is ``V_i = V_off + k cos(psi_i)``, where
  ``V_off = V_c + k`` (``pivot: fixed_tdc``: the hinge keeps the top dead centre
  at the valve plate for every angle, as real variable compressors do) or
  ``V_off = V_c + A_p r tan(alpha_max)`` (``pivot: centre``: the thesis's (4.7)).
* **Cylinder gas**: the trapped mass ``m_i`` is the state; the pressure follows
  ``p = C (V/m)^-gamma`` on the specific volume (4.14) while both valves are
  shut, and the ideal valves keep ``p`` inside ``[p_l, p_r]`` (the corrected
  (4.15)): ``m_i`` can only be in ``[V_i / v_l, V_i / v_r]`` with
  ``v_l,r = (C / p_l,r)^(1/gamma)``, and on a stretch of monotonic volume the
  mass after the stretch is ``clip(m, V / v_l, V / v_r)`` *exactly*.  Each step
  is cut at the dead centres it passes, so the update is exact for any step.
* **Torque** by virtual work (DESIGN note 2): with the axial force the plate
  exerts, ``Q_i = A_p (p_i - p_cc) - m_p s''_i`` (``p_cc`` the crankcase
  pressure behind the pistons, ``s_i = r tan(alpha) cos(psi_i)`` + const the
  piston travel), ``T = sum Q_i r tan(alpha) sin(psi_i)`` and the slipper
  friction (note 3) ``T_f = mu_f r / cos(alpha) sum |Q_i|``.  Over a
  revolution at constant speed the gas part is ``-sum oint p dV / 2 pi`` and the
  piston inertia part averages to zero.
* **Mass flow and fluid power** (4.20), (4.21) corrected: the mass delivered per
  cylinder and revolution is ``max(0, V_max / v_l - V_min / v_r)`` (swept mass
  minus the re-expansion of the clearance gas), the flow that times
  ``N w / (2 pi)``; the fluid power is the thesis's ``(p_r - p_l) Q`` with
  ``Q = mdot v_l`` the delivered volume flow at suction state.
* **hil** averages the torque over the angle swept in the frame: the gas work
  is integrated in closed form per stretch, the inertia part analytically and
  the friction by Gauss-Legendre quadrature.  **mil** publishes the
  instantaneous torque at the start of each (fine) step.
* **Clutch**: the pulley always turns with the belt; the electromagnetic clutch
  transmits up to ``clutch fraction x clutch_torque_capacity_nm``, the fraction
  ramping over ``clutch_engage_s``; the shaft behind it (inertia
  ``shaft_inertia_kg_m2``) slips until it reaches pulley speed, then locks.
* **Control**: ``external``: ``ac_duty`` -> stroke via the characteristic;
  ``internal``: a PI controller sets the stroke so that the fluid power is
  ``ac_cooling_demand x`` the fluid power at full stroke and
  ``control_reference_speed_rpm``.  Either way the stroke command is capped so
  that the steady mean torque stays under ``ac_torque_limit_nm``, and the swash
  angle follows the command with a first-order lag.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Literal, NamedTuple

import numpy as np

from auxhil.devices import DeviceSpec
from auxhil.errors import ConfigError
from auxhil.params import Checks
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED, DeviceModel, Fidelity, Inputs, Outputs
from auxhil.signals import RAD_S_TO_RPM, RPM_TO_RAD_S

if TYPE_CHECKING:
    from auxhil.config import Config

TWO_PI = 2.0 * math.pi
PI = math.pi
#: longest angle one kernel pass sweeps, rad (< pi: at most one dead centre per pass)
_MAX_SWEEP_RAD = 3.0


@dataclass(frozen=True)
class RefrigerantConstants:
    """``p v^gamma = C`` of a refrigerant's vapour (thesis (4.9), v specific volume)."""

    #: exponent gamma, -
    gamma: float
    #: constant C, Pa (m^3/kg)^gamma
    C: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("gamma", 0.5, 2.0)
        c.positive("C")
        c.done()


@dataclass(frozen=True)
class CompressorParams:
    """The ``compressor`` section of the parameter file."""

    #: number of pistons N, -
    cylinders: int
    #: cylinder bore B, m
    bore_m: float
    #: piston pitch radius r (shaft axis to piston axis), m
    pitch_radius_m: float
    #: largest swash plate angle alpha_max, deg
    max_swash_angle_deg: float
    #: clearance volume per cylinder at top dead centre, m^3 (DESIGN note 4)
    clearance_volume_m3: float
    #: ``fixed_tdc``: the hinge keeps the top dead centre for every angle; ``centre``: thesis (4.7)
    pivot: Literal["fixed_tdc", "centre"]
    #: mass of one piston with its slippers, kg
    piston_mass_kg: float
    #: slipper-to-plate friction coefficient mu_f of (4.19), - (0 disables friction)
    friction_coefficient: float
    #: suction (evaporator-side) pressure p_l, Pa absolute
    suction_pressure_pa: float
    #: discharge (condenser-side) pressure p_r, Pa absolute
    discharge_pressure_pa: float
    #: crankcase pressure behind the pistons, Pa absolute
    crankcase_pressure_pa: float
    #: name of the refrigerant in ``refrigerants``
    refrigerant: str
    #: refrigerant name -> constants of p v^gamma = C
    refrigerants: Mapping[str, RefrigerantConstants]
    #: ``external``: ac_duty sets the stroke; ``internal``: fluid-power controller on ac_cooling_demand
    control: Literal["external", "internal"]
    #: control-valve duty points of the duty -> stroke characteristic, 0..1
    duty_points: tuple[float, ...]
    #: stroke (share of the largest displacement, tan(alpha) / tan(alpha_max)) at the duty points, 0..1
    stroke_points: tuple[float, ...]
    #: time constant of the swash angle following its command, s
    swash_time_constant_s: float
    #: internal control: proportional gain, stroke per unit of fluid-power error (share of maximum)
    controller_kp: float
    #: internal control: integral gain, stroke per second per unit of fluid-power error, 1/s
    controller_ki_per_s: float
    #: internal control: compressor shaft speed at which full stroke gives the maximum fluid power, rpm
    control_reference_speed_rpm: float
    #: time for the clutch's torque capacity to rise from 0 to full (and fall back), s
    clutch_engage_s: float
    #: torque the fully engaged clutch transmits before it slips, Nm
    clutch_torque_capacity_nm: float
    #: inertia of what the clutch drives (armature, shaft, swash plate), kg m^2
    shaft_inertia_kg_m2: float
    #: inertia of the pulley rotor that always turns with the belt, kg m^2
    pulley_inertia_kg_m2: float
    #: largest step of the mil (in-cycle) model, s
    mil_max_step_s: float
    #: Gauss-Legendre points per frame for the hil friction average, -
    hil_friction_points: int
    #: stroke points of the mean-torque table used by the torque limit, -
    torque_table_points: int
    #: highest compressor shaft speed of the mean-torque table, rpm
    torque_table_max_speed_rpm: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.check("cylinders", isinstance(self.cylinders, int) and 1 <= self.cylinders <= 12, "an integer in [1, 12]")
        c.in_range("bore_m", 0.005, 0.1)
        c.in_range("pitch_radius_m", 0.005, 0.2)
        c.in_range("max_swash_angle_deg", 0.0, 45.0, low_open=True)
        c.positive("clearance_volume_m3")
        c.non_negative("piston_mass_kg")
        c.in_range("friction_coefficient", 0.0, 1.0)
        c.positive("suction_pressure_pa")
        c.positive("discharge_pressure_pa")
        c.check(
            "discharge_pressure_pa",
            _num(self.discharge_pressure_pa) and _num(self.suction_pressure_pa)
            and self.discharge_pressure_pa > self.suction_pressure_pa,
            f"a pressure above suction_pressure_pa ({self.suction_pressure_pa!r} Pa)",
        )
        c.check(
            "crankcase_pressure_pa",
            _num(self.crankcase_pressure_pa) and 0.0 <= self.crankcase_pressure_pa <= self.discharge_pressure_pa,
            "a pressure in [0, discharge_pressure_pa]",
        )
        c.check(
            "refrigerant",
            self.refrigerant in self.refrigerants,
            "one of the names in compressor.refrigerants (" + ", ".join(sorted(self.refrigerants)) + ")",
        )
        c.check(
            "duty_points",
            len(self.duty_points) >= 2 and all(0.0 <= d <= 1.0 for d in self.duty_points),
            "at least 2 duties in [0, 1]",
        )
        if len(self.duty_points) >= 2:
            c.increasing("duty_points")
        c.check(
            "stroke_points",
            len(self.stroke_points) == len(self.duty_points) and all(0.0 <= s <= 1.0 for s in self.stroke_points),
            "one stroke in [0, 1] per duty point",
        )
        c.positive("swash_time_constant_s")
        c.non_negative("controller_kp")
        c.non_negative("controller_ki_per_s")
        c.in_range("control_reference_speed_rpm", 0.0, 20000.0, low_open=True)
        c.positive("clutch_engage_s")
        c.positive("clutch_torque_capacity_nm")
        c.positive("shaft_inertia_kg_m2")
        c.non_negative("pulley_inertia_kg_m2")
        c.in_range("mil_max_step_s", 1e-7, 1e-3)
        c.check("hil_friction_points", 1 <= self.hil_friction_points <= 8, "an integer in [1, 8]")
        c.check("torque_table_points", 3 <= self.torque_table_points <= 1000, "an integer in [3, 1000]")
        c.in_range("torque_table_max_speed_rpm", 0.0, 50000.0, low_open=True)
        if not c.problems:
            c.check("clearance_volume_m3", self._delivers_at_full_stroke(), self._delivery_expectation())
        c.done()

    def _full_stroke_volumes(self) -> tuple[float, float, float, float]:
        """Smallest and largest cylinder volume at full stroke and v_l, v_r (both pivots alike)."""
        ref = self.refrigerants[self.refrigerant]
        swept = 0.5 * math.pi * self.bore_m**2 * self.pitch_radius_m * math.tan(math.radians(self.max_swash_angle_deg))
        v_l = (ref.C / self.suction_pressure_pa) ** (1.0 / ref.gamma)
        v_r = (ref.C / self.discharge_pressure_pa) ** (1.0 / ref.gamma)
        return self.clearance_volume_m3, self.clearance_volume_m3 + swept, v_l, v_r

    def _delivers_at_full_stroke(self) -> bool:
        v_min, v_max, v_l, v_r = self._full_stroke_volumes()
        return v_max / v_l > v_min / v_r

    def _delivery_expectation(self) -> str:
        v_min, v_max, v_l, v_r = self._full_stroke_volumes()
        limit = (v_max - v_min) / (v_l / v_r - 1.0)
        return f"a clearance below {limit:.3g} m^3, so that the compressor delivers at full stroke"


def _num(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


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


class Compressor(DeviceModel):
    """Variable-angle swash-plate compressor with clutch and stroke control."""

    name = "compressor"
    belt_key = "compressor"
    inputs = ("ac_clutch", "ac_duty", "ac_cooling_demand", "ac_torque_limit_nm")
    outputs: ClassVar[Mapping[str, str]] = {
        "ac_torque_nm": "Nm",
        "ac_swash_angle_deg": "deg",
        "ac_mass_flow_kg_s": "kg/s",
        "ac_fluid_power_w": "W",
        "ac_shaft_speed_rpm": "rpm",
        "ac_stroke": "0..1",
        "ac_stroke_command": "0..1",
        "ac_discharge_flow_kg_s": "kg/s",
        "ac_indicated_power_w": "W",
    }
    torque_output = "ac_torque_nm"

    def __init__(self, params: CompressorParams, fidelity: Fidelity) -> None:
        super().__init__(fidelity)
        p = params
        self.params = p
        self.max_step_s = p.mil_max_step_s if fidelity == "mil" else math.inf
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
        # sum over cylinders of exp(-2 j phi_i): the inertia torque's second harmonic
        self._s2 = complex(sum(complex(math.cos(2 * f), -math.sin(2 * f)) for f in self.phases))
        xg, wg = np.polynomial.legendre.leggauss(p.hil_friction_points)
        self._quad = tuple(zip((0.5 * (xg + 1.0)).tolist(), (0.5 * wg).tolist()))
        self._duty: list[float] = [float(d) for d in p.duty_points]
        self._stroke: list[float] = [float(v) for v in p.stroke_points]
        self._omg = 1.0 - self.gamma
        #: the internal controller's 100 %: fluid power at full stroke and the reference speed, W
        self.max_fluid_power_w = self.fluid_power_w(
            self.alpha_of_stroke(1.0), p.control_reference_speed_rpm * RPM_TO_RAD_S
        )
        self._build_torque_table()

    # -- geometry and steady-state relations -------------------------------

    def alpha_of_stroke(self, stroke: float) -> float:
        """Swash angle of a stroke share ``tan(alpha) / tan(alpha_max)``, rad."""
        return math.atan(stroke * self.tan_max)

    def stroke_of_alpha(self, alpha: float) -> float:
        """Stroke share of a swash angle, 0..1."""
        return math.tan(alpha) / self.tan_max

    def _v_off(self, tan_a: float) -> float:
        k = self.area_m2 * self.r * tan_a
        if self.params.pivot == "fixed_tdc":
            return self.params.clearance_volume_m3 + k
        return self.params.clearance_volume_m3 + self.area_m2 * self.r * self.tan_max

    def volumes_m3(self, theta: float, alpha: float) -> np.ndarray:
        """Cylinder volumes at shaft angle ``theta`` and swash angle ``alpha``, m^3 ((4.7) + V_c)."""
        tan_a = math.tan(alpha)
        k = self.area_m2 * self.r * tan_a
        psi = theta - np.asarray(self.phases)
        return self._v_off(tan_a) + k * np.cos(psi)

    def volume_range_m3(self, alpha: float) -> tuple[float, float]:
        """Smallest and largest cylinder volume at swash angle ``alpha``, m^3."""
        tan_a = math.tan(alpha)
        k = self.area_m2 * self.r * tan_a
        v_off = self._v_off(tan_a)
        return v_off - k, v_off + k

    def pressures_pa(self, x: CompressorState) -> np.ndarray:
        """Cylinder pressures of state ``x``, Pa (specific volume V/m on (4.14), valves (4.15))."""
        vol = self.volumes_m3(x.theta_rad, x.alpha_rad)
        m = np.clip(np.asarray(x.mass_kg), vol / self.v_l, vol / self.v_r)
        return np.clip(self.C * (vol / m) ** (-self.gamma), self.p_l, self.p_r)

    def delivered_mass_kg(self, alpha: float) -> float:
        """Mass one cylinder delivers per revolution at a constant swash angle, kg (corrected (4.20))."""
        v_min, v_max = self.volume_range_m3(alpha)
        return max(0.0, v_max / self.v_l - v_min / self.v_r)

    def mass_flow_kg_s(self, alpha: float, shaft_speed: float) -> float:
        """Mean delivered mass flow, kg/s (corrected (4.21): N m_d w / 2 pi)."""
        return self.n * self.delivered_mass_kg(alpha) * shaft_speed / TWO_PI

    def fluid_power_w(self, alpha: float, shaft_speed: float) -> float:
        """The thesis's fluid power (p_r - p_l) Q, Q the delivered volume flow at suction state, W."""
        return (self.p_r - self.p_l) * self.mass_flow_kg_s(alpha, shaft_speed) * self.v_l

    def indicated_power_w(self, alpha: float, shaft_speed: float) -> float:
        """Mean power the pistons put into the gas, W (mdot times int v dp along the polytrope)."""
        return self.mass_flow_kg_s(alpha, shaft_speed) * self.w_t

    def mean_gas_torque_nm(self, alpha: float) -> float:
        """Mean gas torque over a revolution at constant angle and speed, Nm (speed-independent)."""
        return self.n * self.delivered_mass_kg(alpha) * self.w_t / TWO_PI

    def _steady_profile(self, alpha: np.ndarray, psi: np.ndarray) -> np.ndarray:
        """Steady periodic pressure of one cylinder over its phase ``psi``; rows = angles ``alpha``."""
        tan_a = np.tan(alpha)[:, None]
        k = self.area_m2 * self.r * tan_a
        if self.params.pivot == "fixed_tdc":
            v_off = self.params.clearance_volume_m3 + k
        else:
            v_off = self.params.clearance_volume_m3 + self.area_m2 * self.r * self.tan_max + 0.0 * k
        vol = v_off + k * np.cos(psi)[None, :]
        v_min, v_max = v_off - k, v_off + k
        m_bdc = v_max / self.v_l
        m_tdc = np.minimum(m_bdc, v_min / self.v_r)
        comp = (psi % TWO_PI < PI)[None, :]
        m = np.where(comp, m_bdc, m_tdc)
        return np.clip(self.C * (vol / m) ** (-self.gamma), self.p_l, self.p_r)

    def _build_torque_table(self) -> None:
        """Mean torque (gas + friction) over a revolution on a stroke x speed grid, for the torque limit."""
        p = self.params
        strokes = np.linspace(0.0, 1.0, p.torque_table_points)
        speeds = np.linspace(0.0, p.torque_table_max_speed_rpm * RPM_TO_RAD_S, 9)
        alpha = np.arctan(strokes * self.tan_max)
        psi = np.linspace(0.0, TWO_PI, 720, endpoint=False)
        pres = self._steady_profile(alpha, psi)  # (S, P)
        gas = np.array([self.mean_gas_torque_nm(a) for a in alpha])
        rt = self.r * np.tan(alpha)
        table = np.empty((len(speeds), len(strokes)))
        for j, w in enumerate(speeds):
            q = self.area_m2 * (pres - self.p_cc) + (p.piston_mass_kg * rt * w * w)[:, None] * np.cos(psi)[None, :]
            # Coulomb friction: the w = 0 row is the limit w -> 0+ (a turning shaft always has it)
            fric = p.friction_coefficient * self.r / np.cos(alpha) * self.n * np.mean(np.abs(q), axis=1)
            table[j] = np.maximum.accumulate(gas + fric)
        self._stroke_grid: list[float] = strokes.tolist()
        self._table_speeds: list[float] = speeds.tolist()
        self._table_rows: list[list[float]] = table.tolist()

    def mean_torque_nm(self, stroke: float, shaft_speed: float) -> float:
        """Steady mean shaft torque (gas + friction) at a stroke share and shaft speed, Nm (the table)."""
        return float(np.interp(stroke, self._stroke_grid, self._table_row(shaft_speed)))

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
        if not torque_limit_nm < math.inf:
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
        vol = self.volumes_m3(0.0, alpha)
        mass = tuple(float(v) / self.v_l for v in vol)
        return CompressorState(0.0, mass, alpha, float(shaft_speed), 1.0 if engaged else 0.0, engaged, 0.0)

    # -- the in-cycle kernel -----------------------------------------------

    def sweep(
        self, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float, average: bool
    ) -> tuple[tuple[float, ...], float, float]:
        """Advance the cylinders from ``theta`` by ``dtheta`` at swash angle ``alpha``.

        Returns ``(mass_next, torque, discharged)``: the trapped masses at
        ``theta + dtheta``, the shaft torque (its mean over the swept angle when
        ``average``, else its instantaneous value at ``theta``) and the mass that
        left through the discharge valves, kg.  ``w``, ``wdot``: shaft speed and
        acceleration (piston inertia and friction direction).
        """
        if average and dtheta > _MAX_SWEEP_RAD:
            n = math.ceil(dtheta / _MAX_SWEEP_RAD)
            d = dtheta / n
            total_t = 0.0
            total_d = 0.0
            for i in range(n):
                mass, t_i, d_i = self._sweep(theta + i * d, d, mass, alpha, w, wdot, True)
                total_t += t_i
                total_d += d_i
            return mass, total_t / n, total_d
        return self._sweep(theta, dtheta, mass, alpha, w, wdot, average)

    def _sweep(
        self, theta: float, dtheta: float, mass: tuple[float, ...], alpha: float, w: float, wdot: float, average: bool
    ) -> tuple[tuple[float, ...], float, float]:
        cos = math.cos
        sin = math.sin
        C = self.C
        g = self.gamma
        omg = self._omg
        v_l = self.v_l
        v_r = self.v_r
        p_l = self.p_l
        p_r = self.p_r
        p_cc = self.p_cc
        A = self.area_m2
        tan_a = math.tan(alpha)
        rt = self.r * tan_a
        k = A * rt
        v_off = self._v_off(tan_a)
        mu = self.params.friction_coefficient if w > 0.0 else 0.0
        fr = mu * self.r / math.cos(alpha)
        mp_rt = self.params.piston_mass_kg * rt
        w2 = w * w
        avg = average and dtheta > 1e-12
        new_mass = []
        work = 0.0  # sum of int p dV over the sweep, J
        back = 0.0  # sum of p_cc dV, J
        torque_inst = 0.0
        fric = 0.0
        discharged = 0.0
        quad = self._quad
        for phi, m in zip(self.phases, mass):
            psi = theta - phi
            ca = cos(psi)
            va = v_off + k * ca
            lo = va / v_l
            hi = va / v_r
            if m < lo:
                m = lo
            elif m > hi:
                m = hi
            if not avg:
                sa = sin(psi)
                p_a = C * (va / m) ** (-g)
                if p_a > p_r:
                    p_a = p_r
                elif p_a < p_l:
                    p_a = p_l
                q = A * (p_a - p_cc) + mp_rt * (w2 * ca + wdot * sa)
                torque_inst += q * rt * sa
                fric += abs(q)
            pm = psi % TWO_PI
            comp = pm < PI
            dist = PI - (pm if comp else pm - PI)  # angle to the next dead centre, (0, pi]
            if dtheta > dist:
                vx = v_off - k if comp else v_off + k
                m1, w1, d1 = self._stretch(m, va, vx, comp, C, g, omg, v_l, v_r, p_l, p_r)
                vb = v_off + k * cos(psi + dtheta)
                m2, w2_, d2 = self._stretch(m1, vx, vb, not comp, C, g, omg, v_l, v_r, p_l, p_r)
                work += w1 + w2_
                discharged += d1 + d2
            else:
                m1 = m
                vb = v_off + k * cos(psi + dtheta)
                m2, w1, d1 = self._stretch(m, va, vb, comp, C, g, omg, v_l, v_r, p_l, p_r)
                work += w1
                discharged += d1
            back += p_cc * (vb - va)
            new_mass.append(m2)
            if avg and fr > 0.0:
                for xi, wq in quad:
                    ang = xi * dtheta
                    psq = psi + ang
                    cq = cos(psq)
                    vq = v_off + k * cq
                    mq = m if ang <= dist else m1
                    lo = vq / v_l
                    hi = vq / v_r
                    if mq < lo:
                        mq = lo
                    elif mq > hi:
                        mq = hi
                    pq = C * (vq / mq) ** (-g)
                    if pq > p_r:
                        pq = p_r
                    elif pq < p_l:
                        pq = p_l
                    fric += wq * abs(A * (pq - p_cc) + mp_rt * (w2 * cq + wdot * sin(psq)))
        if avg:
            # inertia: T = m_p r^2 tan^2(a) sum(w^2 sin psi cos psi + wdot sin^2 psi), averaged in closed form
            z = complex(cos(2 * theta), sin(2 * theta)) * self._s2
            e = complex(cos(2 * dtheta) - 1.0, sin(2 * dtheta)) / complex(0.0, 2 * dtheta)
            s2avg = z * e  # mean over the sweep of sum exp(2 j psi_i)
            inertia = mp_rt * rt * (0.5 * w2 * s2avg.imag + wdot * (0.5 * self.n - 0.5 * s2avg.real))
            torque = (back - work) / dtheta + inertia + fr * fric
        else:
            torque = torque_inst + fr * fric
        return tuple(new_mass), torque, discharged

    @staticmethod
    def _stretch(
        m: float, va: float, vb: float, comp: bool, C: float, g: float, omg: float,
        v_l: float, v_r: float, p_l: float, p_r: float,
    ) -> tuple[float, float, float]:
        """One stretch of monotonic volume ``va -> vb``: (mass after, int p dV, mass discharged)."""
        if comp:
            vsw = m * v_r  # volume at which the discharge valve opens
            if vb >= vsw:
                ve, m_end, p_b = vb, m, p_r
            else:
                ve, m_end, p_b = (vsw if vsw < va else va), vb / v_r, p_r
        else:
            vsw = m * v_l  # volume at which the suction valve opens
            if vb <= vsw:
                ve, m_end, p_b = vb, m, p_l
            else:
                ve, m_end, p_b = (vsw if vsw > va else va), vb / v_l, p_l
        if ve != va:
            pv = C * (va / m) ** (-g) * va
            x = math.log(ve / va)
            closed = pv * (math.expm1(omg * x) / omg if abs(omg) > 1e-9 else x)
        else:
            closed = 0.0
        work = closed + p_b * (vb - ve)
        return m_end, work, (m - m_end) if comp else 0.0

    # -- control -----------------------------------------------------------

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

    # -- step --------------------------------------------------------------

    def step(self, t: float, h: float, x: CompressorState, u: Inputs) -> tuple[CompressorState, Outputs]:
        p = self.params
        w_p = u[SHAFT_SPEED]
        a_p = u[SHAFT_ACCEL]
        engage = u["ac_clutch"] >= 0.5
        clutch = x.clutch + h / p.clutch_engage_s if engage else x.clutch - h / p.clutch_engage_s
        clutch = 1.0 if clutch > 1.0 else (0.0 if clutch < 0.0 else clutch)
        t_cap = clutch * p.clutch_torque_capacity_nm
        alpha = x.alpha_rad
        locked = x.locked
        w_s = w_p if locked else x.shaft_speed_rad_s
        wdot = a_p if locked else 0.0
        dtheta = w_s * h
        mass, t_load, discharged = self.sweep(
            x.theta_rad, dtheta, x.mass_kg, alpha, w_s, wdot, self.fidelity == "hil"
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
            if slip > 0.0:
                t_cl = t_cap
            elif slip < 0.0:
                t_cl = -t_cap
            else:
                t_cl = max(-t_cap, min(t_cap, t_load))
            w_next = w_s + h * (t_cl - t_load) / j_s
            if w_next <= 0.0 or (w_s == 0.0 and clutch == 0.0):
                w_next = 0.0
            crossed = (slip >= 0.0) != (w_p - w_next > 0.0) or slip == 0.0
            if clutch > 0.0 and crossed and abs(t_load) <= t_cap and w_p > 0.0:
                locked = True
                w_next = w_p
            t_pulley = t_cl
        # stroke command
        limit = self.stroke_limit(u["ac_torque_limit_nm"], w_s)
        integ = x.integrator
        if p.control == "external":
            cmd = self.stroke_of_duty(u["ac_duty"])
        else:
            err = u["ac_cooling_demand"] - self.fluid_power_w(alpha, w_s) / self.max_fluid_power_w
            if x.locked:
                integ += p.controller_ki_per_s * err * h
                integ = max(0.0, min(limit, integ))
            cmd = max(0.0, p.controller_kp * err + integ)
        cmd = min(cmd, limit, 1.0)
        alpha_cmd = math.atan(cmd * self.tan_max)
        alpha_next = alpha + self._decay(h) * (alpha_cmd - alpha)
        theta_next = (x.theta_rad + dtheta) % TWO_PI
        x_next = CompressorState(theta_next, mass, alpha_next, w_next, clutch, locked, integ)
        mdot = self.mass_flow_kg_s(alpha, w_s)
        y = {
            "ac_torque_nm": t_pulley,
            "ac_swash_angle_deg": math.degrees(alpha),
            "ac_mass_flow_kg_s": mdot,
            "ac_fluid_power_w": (self.p_r - self.p_l) * mdot * self.v_l,
            "ac_shaft_speed_rpm": w_s * RAD_S_TO_RPM,
            "ac_stroke": math.tan(alpha) / self.tan_max,
            "ac_stroke_command": cmd,
            "ac_discharge_flow_kg_s": discharged / h,
            "ac_indicated_power_w": mdot * self.w_t,
        }
        return x_next, y


def _technical_work(C: float, gamma: float, p_l: float, p_r: float) -> float:
    """int_{p_l}^{p_r} v dp along p v^gamma = C, J/kg."""
    e = 1.0 - 1.0 / gamma
    c = C ** (1.0 / gamma)
    if abs(e) < 1e-12:
        return c * math.log(p_r / p_l)
    return c * (p_r**e - p_l**e) / e


def build(config: Config, fidelity: Fidelity) -> Compressor:
    """The compressor model from a checked configuration."""
    from auxhil.plant.base import FIDELITIES

    if fidelity not in FIDELITIES:
        raise ConfigError([f"fidelity: expected 'hil' or 'mil', but got {fidelity!r}"])
    return Compressor(config.section("compressor", CompressorParams), fidelity)


SPEC = DeviceSpec(name="compressor", sections={"compressor": CompressorParams}, build=build)
