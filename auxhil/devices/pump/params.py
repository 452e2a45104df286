"""Parameters of the hydraulic power steering vane pump (thesis 2.3, 4.3).

One frozen dataclass, :class:`PumpParams`, the ``pump:`` section of the
parameter file.  Every field carries its unit in its name (or its comment for
counts and ratios); ``config/default.yaml`` gives each value's source.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Literal

from auxhil.params import MAX_ROTOR_INERTIA_KG_M2, Checks

LOG = logging.getLogger(__name__)

#: highest pressure of the steering circuit, bar gauge (physical range: passenger-car HPAS relief valves
#: 90-150 bar; 250 bar is above any of their gears and hoses)
MAX_PRESSURE_BAR = 250.0


@dataclass(frozen=True)
class PumpParams:
    #: number of vanes N, - (thesis 2.3.2: usually 10); even N puts both chambers in phase; range [4, 24]
    vanes: int
    #: efficiency eta of (4.38), - in (0, 1]; lumps the losses the model does not resolve
    efficiency: float
    #: vane/chamber friction coefficient mu_f of (4.46), -; 0 disables friction; range [0, 1]
    friction_coefficient: float
    #: rotor (vane house) radius L_1, m; also the chamber's semi-minor axis (thesis 4.3.2); range [0.001, 0.2]
    rotor_radius_m: float
    #: chamber's semi-major axis L_2, m (thesis 4.3.2); range [0.001, 0.2]
    chamber_major_radius_m: float
    #: depth b_l of rotor and chamber, m; range [1e-4, 0.2]
    chamber_depth_m: float
    #: radial vane length L_v, m (thesis (4.42)); range [1e-4, 0.2]
    vane_length_m: float
    #: mass of one vane m_v, kg (thesis (4.46)); range (0, 0.1]
    vane_mass_kg: float
    #: inlet port's leading edge phi_1, deg from the minor axis (the second chamber's ports: +180); range [0, 180]
    inlet_open_deg: float
    #: inlet port's trailing edge phi_2, deg; range [0, 180]
    inlet_close_deg: float
    #: outlet port's leading edge phi_3, deg; range [0, 180]
    outlet_open_deg: float
    #: outlet port's trailing edge phi_4, deg; range [0, 180]
    outlet_close_deg: float
    #: full opening area A_b of one port to one seal, m^2 (thesis (4.56)); range (0, 1e-3]
    port_area_m2: float
    #: orifice discharge coefficient C_d, - (thesis (4.56)); range (0, 1]
    discharge_coefficient: float
    #: oil density rho, kg/m^3; range [100, 2000]
    oil_density_kg_m3: float
    #: oil bulk modulus beta, Pa (thesis (4.54)); range [1e7, 1e11]
    oil_bulk_modulus_pa: float
    #: intake pressure p_l at the pump inlet, bar gauge (<= 0: the reservoir is vented); range [-0.9, 0]
    intake_pressure_bar: float
    #: lowest pressure a seal can reach (vapour/air release), bar gauge; range [-1.01325, 0]
    cavitation_pressure_bar: float
    #: discharge pressure with the wheel released, at the regulated flow, bypass closed, bar gauge; range (0, 250]
    standby_pressure_bar: float
    #: boost curve abscissa: |steering-wheel torque|, Nm (thesis 2.3.1), strictly increasing; range [0, 100]
    boost_torque_nm: tuple[float, ...]
    #: boost curve ordinate: assist pressure at those torques, bar, non-decreasing; range [0, 250]
    boost_pressure_bar: tuple[float, ...]
    #: relief valve setting: the discharge pressure never exceeds it, bar gauge; range (0, 250]
    relief_pressure_bar: float
    #: flow-control valve: largest flow let out of the pump, L/min; range (0, 100]
    flow_limit_l_min: float
    #: area of the ECU bypass valve when fully open (duty 0), m^2 (thesis 2.3.2); range [0, 1e-3]
    bypass_area_m2: float
    #: time constant of the bypass solenoid's first-order lag, s (thesis 2.3.2); range (0, 10]
    valve_time_constant_s: float
    #: rotor, vanes and pulley, kg m^2 (belt inertia term); range [0, 0.1]
    inertia_kg_m2: float
    #: mil seal pressures: ``ode`` = (4.57) per seal, ``profile`` = the prescribed profile (4.58)
    pressure_model: Literal["ode", "profile"]
    #: mil: largest rotor angle advanced per internal substep, deg; range [0.01, 10]
    mil_max_angle_step_deg: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.check("vanes", isinstance(self.vanes, int) and 4 <= self.vanes <= 24, "an integer in [4, 24]")
        c.in_range("efficiency", 0.0, 1.0, low_open=True)
        c.in_range("friction_coefficient", 0.0, 1.0)
        c.in_range("rotor_radius_m", 1e-3, 0.2)
        c.in_range("chamber_major_radius_m", 1e-3, 0.2)
        c.check(
            "chamber_major_radius_m",
            _num(self.chamber_major_radius_m) and _num(self.rotor_radius_m)
            and self.chamber_major_radius_m > self.rotor_radius_m,
            "a number > rotor_radius_m",
        )
        c.in_range("chamber_depth_m", 1e-4, 0.2)
        c.in_range("vane_length_m", 1e-4, 0.2)
        if _num(self.vane_length_m) and _num(self.rotor_radius_m) and _num(self.chamber_major_radius_m):
            stroke = self.chamber_major_radius_m - self.rotor_radius_m
            c.check(
                "vane_length_m",
                stroke < self.vane_length_m <= self.rotor_radius_m,
                f"a length between the vane stroke L_2 - L_1 = {stroke:g} m and rotor_radius_m",
            )
        c.in_range("vane_mass_kg", 0.0, 0.1, low_open=True)
        for name in ("inlet_open_deg", "inlet_close_deg", "outlet_open_deg", "outlet_close_deg"):
            c.in_range(name, 0.0, 180.0)
        phis = (self.inlet_open_deg, self.inlet_close_deg, self.outlet_open_deg, self.outlet_close_deg)
        if all(_num(p) for p in phis) and isinstance(self.vanes, int) and self.vanes >= 4:
            pitch = 360.0 / self.vanes
            p1, p2, p3, p4 = phis
            c.check("inlet_close_deg", p2 > p1, "an angle > inlet_open_deg")
            c.check("outlet_close_deg", p4 > p3, "an angle > outlet_open_deg")
            # a land narrower than one vane pitch would short-circuit inlet and outlet
            c.check(
                "outlet_open_deg",
                p3 - p2 >= pitch - 1e-9,
                f"an angle >= inlet_close_deg + one vane pitch ({p2 + pitch:g} deg)",
            )
            c.check(
                "inlet_open_deg",
                p1 + 180.0 - p4 >= pitch - 1e-9,
                f"an angle >= outlet_close_deg + one vane pitch - 180 ({p4 + pitch - 180.0:g} deg)",
            )
        c.in_range("port_area_m2", 0.0, 1e-3, low_open=True)
        c.in_range("discharge_coefficient", 0.0, 1.0, low_open=True)
        c.in_range("oil_density_kg_m3", 100.0, 2000.0)
        c.in_range("oil_bulk_modulus_pa", 1e7, 1e11)
        c.in_range("intake_pressure_bar", -0.9, 0.0)
        c.in_range("cavitation_pressure_bar", -1.01325, 0.0)
        if _num(self.cavitation_pressure_bar) and _num(self.intake_pressure_bar):
            c.check(
                "cavitation_pressure_bar",
                self.cavitation_pressure_bar < self.intake_pressure_bar,
                "a pressure below intake_pressure_bar",
            )
        c.in_range("standby_pressure_bar", 0.0, MAX_PRESSURE_BAR, low_open=True)
        c.check(
            "boost_torque_nm",
            len(self.boost_torque_nm) >= 2 and all(_num(v) and 0 <= v <= 100.0 for v in self.boost_torque_nm),
            "a list of at least 2 torques in [0, 100]",
        )
        c.increasing("boost_torque_nm")
        c.check(
            "boost_pressure_bar",
            len(self.boost_pressure_bar) == len(self.boost_torque_nm)
            and all(_num(v) and 0 <= v <= MAX_PRESSURE_BAR for v in self.boost_pressure_bar),
            f"a list of {len(self.boost_torque_nm)} pressures in [0, {MAX_PRESSURE_BAR:g}] (one per boost_torque_nm)",
        )
        c.increasing("boost_pressure_bar", strict=False)
        c.in_range("relief_pressure_bar", 0.0, MAX_PRESSURE_BAR, low_open=True)
        if _num(self.relief_pressure_bar) and _num(self.standby_pressure_bar):
            c.check(
                "relief_pressure_bar",
                self.relief_pressure_bar > self.standby_pressure_bar,
                "a pressure > standby_pressure_bar",
            )
        c.in_range("flow_limit_l_min", 0.0, 100.0, low_open=True)
        c.in_range("bypass_area_m2", 0.0, 1e-3)
        c.in_range("valve_time_constant_s", 0.0, 10.0, low_open=True)
        c.in_range("inertia_kg_m2", 0.0, MAX_ROTOR_INERTIA_KG_M2)
        c.in_range("mil_max_angle_step_deg", 0.01, 10.0)
        c.done()

    @property
    def pitch_rad(self) -> float:
        """Angle between two vanes, Delta_N = 2 pi / N, rad."""
        return 2.0 * math.pi / self.vanes


def _num(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
