"""The ``compressor`` parameter section and the refrigerant constants it names."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from auxhil.params import MAX_ROTOR_INERTIA_KG_M2, Checks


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
        c.in_range("C", 100.0, 1e6)
        c.done()


@dataclass(frozen=True)
class CompressorParams:
    """The ``compressor`` section of the parameter file."""

    #: number of pistons N, -; range [1, 12]
    cylinders: int
    #: cylinder bore B, m; range [0.005, 0.1]
    bore_m: float
    #: piston pitch radius r (shaft axis to piston axis), m; range [0.005, 0.2]
    pitch_radius_m: float
    #: largest swash plate angle alpha_max, deg; range (0, 45]
    max_swash_angle_deg: float
    #: clearance volume per cylinder at top dead centre, m^3 (docs/compressor.md: the clearance); range (0, 1e-5]
    clearance_volume_m3: float
    #: ``fixed_tdc``: the hinge keeps the top dead centre for every angle; ``centre``: thesis (4.7)
    pivot: Literal["fixed_tdc", "centre"]
    #: mass of one piston with its slippers, kg; range [0, 1]
    piston_mass_kg: float
    #: slipper-to-plate friction coefficient mu_f of (4.19), - (0 disables friction); range [0, 1]
    friction_coefficient: float
    #: suction (evaporator-side) pressure p_l, Pa absolute; range (0, 5e6]
    suction_pressure_pa: float
    #: discharge (condenser-side) pressure p_r, Pa absolute; range (0, 1.5e7]
    discharge_pressure_pa: float
    #: crankcase pressure behind the pistons, Pa absolute; range [0, discharge_pressure_pa]
    crankcase_pressure_pa: float
    #: name of the refrigerant in ``refrigerants``
    refrigerant: str
    #: refrigerant name -> constants of p v^gamma = C
    refrigerants: Mapping[str, RefrigerantConstants]
    #: ``external``: ac_duty sets the stroke; ``internal``: mass-flow controller on ac_cooling_demand
    control: Literal["external", "internal"]
    #: control-valve duty points of the duty -> stroke characteristic, 0..1; range [0, 1]
    duty_points: tuple[float, ...]
    #: stroke (share of the largest displacement, tan(alpha) / tan(alpha_max)) at the duty points, 0..1; range [0, 1]
    stroke_points: tuple[float, ...]
    #: time constant of the swash angle following its command, s; range (0, 60]
    swash_time_constant_s: float
    #: internal control: proportional gain, stroke per unit of mass-flow error (share of maximum); range [0, 100]
    controller_kp: float
    #: internal control: integral gain, stroke per second per unit of mass-flow error, 1/s; range [0, 1000]
    controller_ki_per_s: float
    #: internal control: compressor shaft speed at which full stroke gives the maximum mass flow, rpm; range (0, 20000]
    control_reference_speed_rpm: float
    #: time for the clutch's torque capacity to rise from 0 to full (and fall back), s; range (0, 2]
    clutch_engage_s: float
    #: torque the fully engaged clutch transmits before it slips, Nm; range (0, 500]
    clutch_torque_capacity_nm: float
    #: inertia of what the clutch drives (armature, shaft, swash plate), kg m^2; range (0, 0.1]
    shaft_inertia_kg_m2: float
    #: inertia of the pulley rotor that always turns with the belt, kg m^2; range [0, 0.1]
    pulley_inertia_kg_m2: float
    #: loss coefficient zeta of a reed valve, dp = zeta rho u^2 / 2 at port velocity u, - (0 = ideal valves)
    #: range [0, 20] (config/default.yaml gives its source)
    valve_loss_coefficient: float
    #: flow area of one cylinder's suction port, m^2; range [1e-7, 1e-3]
    suction_port_area_m2: float
    #: flow area of one cylinder's discharge port, m^2; range [1e-7, 1e-3]
    discharge_port_area_m2: float
    #: radial gap between piston and bore, m (0 = no blow-by); range [0, 1e-4]
    piston_clearance_m: float
    #: length of the piston's sealing land, m; range [1e-3, 0.1]
    piston_seal_length_m: float
    #: dynamic viscosity of the refrigerant vapour in the gap, Pa s; range [1e-6, 1e-4]
    vapour_viscosity_pa_s: float
    #: largest step of the mil (in-cycle) model, s; range [1e-7, 1e-3]
    mil_max_step_s: float
    #: Gauss-Legendre points per frame for the hil friction average, -; range [1, 8]
    hil_friction_points: int
    #: stroke points of the mean-torque table used by the torque limit, -; range [3, 1000]
    torque_table_points: int
    #: highest compressor shaft speed of the mean-torque table, rpm; range (0, 50000]
    torque_table_max_speed_rpm: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.check("cylinders", isinstance(self.cylinders, int) and 1 <= self.cylinders <= 12, "an integer in [1, 12]")
        c.in_range("bore_m", 0.005, 0.1)
        c.in_range("pitch_radius_m", 0.005, 0.2)
        c.in_range("max_swash_angle_deg", 0.0, 45.0, low_open=True)
        c.in_range("clearance_volume_m3", 0.0, 1e-5, low_open=True)
        c.in_range("piston_mass_kg", 0.0, 1.0)
        c.in_range("friction_coefficient", 0.0, 1.0)
        c.in_range("suction_pressure_pa", 0.0, 5e6, low_open=True)
        c.in_range("discharge_pressure_pa", 0.0, 1.5e7, low_open=True)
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
        c.in_range("swash_time_constant_s", 0.0, 60.0, low_open=True)
        c.in_range("controller_kp", 0.0, 100.0)
        c.in_range("controller_ki_per_s", 0.0, 1000.0)
        c.in_range("control_reference_speed_rpm", 0.0, 20000.0, low_open=True)
        c.in_range("clutch_engage_s", 0.0, 2.0, low_open=True)
        c.in_range("clutch_torque_capacity_nm", 0.0, 500.0, low_open=True)
        c.in_range("shaft_inertia_kg_m2", 0.0, MAX_ROTOR_INERTIA_KG_M2, low_open=True)
        c.in_range("pulley_inertia_kg_m2", 0.0, MAX_ROTOR_INERTIA_KG_M2)
        c.in_range("valve_loss_coefficient", 0.0, 20.0)
        c.in_range("suction_port_area_m2", 1e-7, 1e-3)
        c.in_range("discharge_port_area_m2", 1e-7, 1e-3)
        c.in_range("piston_clearance_m", 0.0, 1e-4)
        c.in_range("piston_seal_length_m", 1e-3, 0.1)
        c.in_range("vapour_viscosity_pa_s", 1e-6, 1e-4)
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
