"""High-resolution pump model: the in-cycle vane model of thesis 4.3.2-4.3.5.

Per step the rotor turns ``w h``; the ``N`` seals (one per vane pair, named
by their trailing vane ``theta_i = theta + i Delta_N``) carry a pressure
each.  Everything is vectorised over the seals with numpy.

Seal pressure (``pressure_model: ode``): the bulk-modulus ODE (4.55) with
the orifice flow (4.56) through the port the seal faces (note the sign:
``dp/dtheta = beta/V (Q/w - dV/dtheta)``; (4.57) has the ``dV/dtheta`` term
reversed).  ``beta / V`` makes it stiff (time constants of 0.1 us against a
20 us step), so each substep is one implicit step of

    V dp/dt = beta (Q(p) - dV/dt),   Q(p) = G sign(p_b - p) sqrt|p_b - p|,

split in two: the volume change at constant mass (exact:
``p* = p - beta ln(V_new / V_old)``), then a backward-Euler orifice exchange
``p = p* + (beta h / V_mid) Q(p)`` with the port opening of the substep's
midpoint angle and the seal's midpoint volume (a steady seal then passes its
swept volume to second order).  The ports' lands are at least a vane pitch
(checked), so a seal faces at most one port and the implicit equation is a
quadratic in ``z = sqrt|p_b - p|`` with the root::

    z = 2 |d| / (g + sqrt(g^2 + 4 |d|)),  d = p_b - p*,  g = beta h G / V_mid,
    p = p_b - sign(d) z^2.

It lies between ``p*`` and ``p_b`` for any step (unconditionally stable, no
overshoot of its own), and it is exact for a trapped seal (``G = 0``).  A
seal cannot fall below the cavitation pressure (the oil releases air).
The port opening ``A_b`` grows linearly with the arc by which the seal
overlaps the port, up to ``port_area_m2`` at a full pitch.

``pressure_model: profile``: the prescribed profile (4.58): intake pressure
while the seal meets the inlet, a linear ramp over the land, discharge
pressure while it meets the outlet, and (the step (4.58) leaves implicit) a
linear fall over the second land back to the intake pressure.

Torque: (4.61)-(4.63) summed over all ``N`` vanes (both chambers),
``T_p = sum_i b (L_cw^2(theta_i) - L_1^2) / 2 (p_i - p_{i-1})`` with ``p_i``
the seal ahead of vane ``i``; this equals ``-sum_s p_s dV_s/dtheta``, so
its cycle mean is the hydraulic work per radian.  The shaft torque is
``T_p / eta`` plus the vane friction (4.47).
"""

from __future__ import annotations

import logging
import math
from typing import NamedTuple

from auxhil.devices.pump.circuit import CircuitState, valve_lag
from auxhil.devices.pump.geometry import (
    friction_torque_per_w2,
    seal_volume_m3,
    vane_area_moment_m3,
)
from auxhil.devices.pump.hil import PumpBase
from auxhil.devices.pump.milscalar import ScalarSeals
from auxhil.devices.pump.params import PumpParams
from auxhil.lazynumpy import np
from auxhil.plant.base import SHAFT_SPEED, Inputs, Outputs
from auxhil.signals import M3_S_TO_L_MIN, PA_PER_BAR

LOG = logging.getLogger(__name__)

TWO_PI = 2.0 * math.pi
_new_tuple = tuple.__new__
#: most substeps one step takes; beyond, the angle per substep grows (the seal step stays stable)
MAX_SUBSTEPS = 1000
#: longest time the seals wait for their next update, s: it bounds how late the seals (and the pressure
#: torque) see a new discharge pressure at low speed; the circuit follows the bypass valve's lag (20 ms by
#: default, milliseconds for any solenoid), which moves the pressure by under 1 % of a step in 100 us
MAX_HOLD_S = 1e-4


class PumpMilState(NamedTuple):
    #: rotor angle theta of vane 0 at the seals' last update, rad in [0, 2 pi)
    angle_rad: float
    #: pressure of each seal (index i: ahead of vane i) at that angle, Pa gauge; never mutated
    seal_pressure_pa: np.ndarray
    #: bypass valve position, 0 = open, 1 = closed
    valve_closed: float
    #: shaft angle turned since the seals' last update, rad (the rotor is at ``angle_rad + lag_rad``)
    lag_rad: float = 0.0
    #: time since the seals' last update, s
    lag_s: float = 0.0
    #: (pressure torque before the efficiency, Nm; friction torque over w^2, N m s^2) at the seals' last
    #: update, held until the next; None: not known, the next step updates the seals
    held: tuple[float, float] | None = None


class PumpMil(PumpBase):
    """The in-cycle vane model; substeps internally so the rotor turns at most
    ``mil_max_angle_step_deg`` per substep."""

    def __init__(self, params: PumpParams, initial_valve_duty: float, written_out: bool = True,
                 own_step: bool = True) -> None:
        """``written_out``: step the seals with :mod:`.milscalar` (the default, 3x faster) rather than numpy.

        ``own_step``: update the seals only every ``mil_max_angle_step_deg`` of shaft angle (module doc);
        false: on every step (the reference the tests compare with).
        """
        super().__init__(params, "mil", initial_valve_duty)
        p = params
        n = p.vanes
        self.pitch = p.pitch_rad
        #: angle of each trailing vane relative to vane 0, rad
        self.offsets = np.arange(n) * self.pitch
        self.max_angle_rad = math.radians(p.mil_max_angle_step_deg)
        self._own_step = own_step
        #: the seals wait until the shaft has turned half the largest angle since their last update (a hair
        #: under, so that steps of exactly that angle each update): one update then takes one substep of at
        #: most the largest angle while a step turns at most half of it (the 20 us grid below 436 rad/s)
        self._hold_angle = 0.5 * self.max_angle_rad * (1.0 - 1e-9)
        self.beta = p.oil_bulk_modulus_pa
        self.intake_pa = p.intake_pressure_bar * PA_PER_BAR
        self.cavitation_pa = p.cavitation_pressure_bar * PA_PER_BAR
        #: full-port conductance C_d A_b sqrt(2 / rho), m^3/s/sqrt(Pa)
        self.port_g = p.discharge_coefficient * p.port_area_m2 * math.sqrt(2.0 / p.oil_density_kg_m3)
        phi = np.radians([p.inlet_open_deg, p.inlet_close_deg, p.outlet_open_deg, p.outlet_close_deg])
        self.phi = phi
        # profile (4.58) knots in a' = (theta_i - (phi_1 - Delta)) mod pi
        start = phi[0] - self.pitch
        self.profile_x = np.array([0.0, phi[1] - start, phi[2] - self.pitch - start, phi[3] - start, math.pi])
        self.profile_start = start
        self._ode = p.pressure_model == "ode"
        # port conductances are piecewise linear in the seal angle mod pi with kinks where a
        # vane crosses a port edge: tabulated at the kinks, np.interp reproduces them exactly
        edges = np.concatenate([phi, phi - self.pitch])
        knots = np.concatenate([edges - math.pi, edges, edges + math.pi, [0.0, math.pi]])
        self._port_x = np.unique(knots[(knots >= 0.0) & (knots <= math.pi)])
        self._port_in, self._port_out = self.port_conductances(self._port_x)
        # friction of all vanes repeats with the pitch: tabulated over one pitch
        self._fric_x = np.linspace(0.0, self.pitch, 2049)
        self._fric_y = np.sum(friction_torque_per_w2(p, self._fric_x[:, None] + self.offsets[None, :]), axis=1)
        self._scalar = ScalarSeals(self) if written_out and self._ode else None

    # -- geometry at the seals -------------------------------------------

    def port_conductances(self, trailing: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inlet and outlet conductances of each seal, m^3/s/sqrt(Pa)."""
        a = np.mod(trailing, math.pi)
        b = a + self.pitch
        p1, p2, p3, p4 = self.phi
        pi = math.pi
        ov_in = _overlap(a, b, p1, p2) + _overlap(a, b, p1 + pi, p2 + pi)
        ov_out = _overlap(a, b, p3, p4) + _overlap(a, b, p3 + pi, p4 + pi)
        scale = self.port_g / self.pitch
        return (
            np.minimum(ov_in, self.pitch) * scale,
            np.minimum(ov_out, self.pitch) * scale,
        )

    def port_conductances_fast(self, trailing: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`port_conductances` from its exact table (the hot path)."""
        a = np.mod(trailing, math.pi)
        return np.interp(a, self._port_x, self._port_in), np.interp(a, self._port_x, self._port_out)

    def friction_per_w2(self, theta: float) -> float:
        """Friction torque of all vanes at rotor angle ``theta`` over ``w^2``, (4.47), N m s^2."""
        return float(np.interp(math.fmod(theta, self.pitch), self._fric_x, self._fric_y))

    def profile_pressure(self, trailing: np.ndarray, discharge_pa: float) -> np.ndarray:
        """Seal pressures of the prescribed profile (4.58), Pa."""
        a = np.mod(trailing - self.profile_start, math.pi)
        pl = self.intake_pa
        return np.interp(a, self.profile_x, [pl, pl, discharge_pa, discharge_pa, pl])

    def seal_step(
        self,
        trailing_old: np.ndarray,
        trailing_new: np.ndarray,
        p: np.ndarray,
        h: float,
        discharge_pa: float,
        v_old: np.ndarray,
        v_new: np.ndarray,
    ) -> np.ndarray:
        """Seal pressures after a substep of ``h`` (exact backward Euler, see module doc), Pa.

        ``v_old`` and ``v_new`` are the seal volumes at the two angles (4.50).
        """
        p_star = p - self.beta * np.log(v_new / v_old)
        # the port opening over the substep: taken at its midpoint, so that a
        # substep ending exactly on a port edge still sees the opening it crossed
        g_in, g_out = self.port_conductances_fast(0.5 * (trailing_old + trailing_new))
        p_b = np.where(g_in >= g_out, self.intake_pa, discharge_pa)
        # the exchanged volume h Q changes the pressure by beta h Q / V over a seal whose volume
        # goes from v_old to v_new: the midpoint volume makes a steady seal pass exactly its
        # swept volume (h Q = v_new - v_old to second order; v_new alone would be first order)
        g = (self.beta * h / (0.5 * (v_old + v_new))) * (g_in + g_out)
        d = p_b - p_star
        ad = np.abs(d)
        z = 2.0 * ad / (g + np.sqrt(g * g + 4.0 * ad) + 1e-300)
        out = p_b - np.sign(d) * z * z
        return np.maximum(out, self.cavitation_pa)

    def pressure_torque_nm(self, trailing: np.ndarray, p: np.ndarray) -> float:
        """(4.61)-(4.63) over all vanes, before the efficiency, Nm."""
        return float(np.dot(vane_area_moment_m3(self.params, trailing), p - np.roll(p, 1)))

    # -- DeviceModel -------------------------------------------------------

    def initial_state(self) -> PumpMilState:
        n = self.params.vanes
        p = np.full(n, self.intake_pa)
        p.setflags(write=False)
        return PumpMilState(0.0, p, self.initial_valve_closed)

    def step(self, t: float, h: float, x: PumpMilState, u: Inputs) -> tuple[PumpMilState, Outputs]:
        w = u[SHAFT_SPEED]
        if not 0.0 < w < math.inf:  # standing, or no valid speed; the belt never turns it backwards
            w = 0.0
        valve = valve_lag(x.valve_closed, u["pump_valve_duty"], h, self.params.valve_time_constant_s)
        op = self.circuit.solve(w, u["steering_torque_nm"], valve)
        lag = x.lag_rad + w * h
        lag_s = x.lag_s + h
        held = x.held
        if held is not None and self._own_step and lag < self._hold_angle and lag_s < MAX_HOLD_S:
            # the seals wait for the next step: they are resolved to the largest angle (module doc)
            return self._outputs(w, x[0], x[1], held, valve, op, lag, lag_s)
        p_r = op.pressure_pa
        turns = lag / self.max_angle_rad
        # bounded work per step even for an absurd speed (the step is implicit, so still stable)
        n_sub = MAX_SUBSTEPS if not turns < MAX_SUBSTEPS else max(1, math.ceil(turns - 1e-9))
        if x.lag_s == 0.0:  # the seals were updated last step: the step's substeps as such (w hs, h / n)
            hs = h / n_sub
            dtheta = w * hs
        else:
            hs = lag_s / n_sub
            dtheta = lag / n_sub
        theta = x.angle_rad
        p = x.seal_pressure_pa
        scalar = self._scalar
        if scalar is not None:  # the same substeps written out (milscalar's doc)
            theta, seals = scalar.substeps(theta, dtheta, n_sub, hs, p.tolist(), p_r)
            theta = math.fmod(theta, TWO_PI)
            return self._outputs(w, theta, np.array(seals),
                                 (scalar.pressure_torque(theta, seals), scalar.friction_per_w2(theta)), valve, op)
        trailing = theta + self.offsets
        if self._ode:
            params = self.params
            v = seal_volume_m3(params, trailing)
            for _ in range(n_sub):
                theta_new = theta + dtheta
                trailing_new = theta_new + self.offsets
                v_new = seal_volume_m3(params, trailing_new)
                p = self.seal_step(trailing, trailing_new, p, hs, p_r, v, v_new)
                theta, trailing, v = theta_new, trailing_new, v_new
        else:
            theta += n_sub * dtheta
        theta = math.fmod(theta, TWO_PI)
        trailing = theta + self.offsets
        if not self._ode:
            p = self.profile_pressure(trailing, p_r)
        return self._outputs(w, theta, p, (self.pressure_torque_nm(trailing, p), self.friction_per_w2(theta)),
                             valve, op)

    def _outputs(self, w: float, theta: float, p: np.ndarray, held: tuple[float, float], valve: float,
                 op: CircuitState, lag: float = 0.0, lag_s: float = 0.0) -> tuple[PumpMilState, Outputs]:
        """The state and outputs with the seals at ``theta`` (``held``: their pressure and friction terms)."""
        p_r = op.pressure_pa
        friction = held[1] * w * w
        torque = held[0] / self.params.efficiency + friction
        p.setflags(write=False)  # states are never mutated, by anyone
        # PumpMilState(...) without the keyword handling of its generated __new__ (a held step is ~10 us)
        x_next = _new_tuple(PumpMilState, (theta, p, valve, lag, lag_s, held))
        return x_next, {
            "pump_torque_nm": torque,
            "pump_pressure_bar": p_r / PA_PER_BAR,
            "pump_flow_l_min": op.gear_flow_m3_s * M3_S_TO_L_MIN,
            "pump_static_torque_nm": self.static_torque_nm(p_r),
            "pump_friction_torque_nm": friction,
            "pump_bypass_flow_l_min": op.bypass_flow_m3_s * M3_S_TO_L_MIN,
            "pump_valve_closed": valve,
        }


def _overlap(a: np.ndarray, b: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Length of the intersection of the arcs ``[a, b]`` and ``[lo, hi]``, rad."""
    return np.maximum(np.minimum(b, hi) - np.maximum(a, lo), 0.0)
