"""The belt: crank speed to device speeds, device torques back to the crank.

Thesis 4.1 (Figure 4.1) and Chapter 8 (Figure 8.1), with one correction: the
thesis's ``p_ratio`` is a speed ratio ``w_dev / w_eng``; the torque a device
reflects to the crank is ``speed_ratio * T_dev`` (power balance, stiff belt).

Two modes:

* ``speed``: the crank follows ``engine_speed_rpm``.  The rotor inertias need
  the crank acceleration, which is taken from a first-order filtered
  derivative of the speed input (time constant ``speed_filter_s``).
* ``torque``: ``engine_torque_nm`` (indicated) drives the crank, whose speed is a
  state: ``(J_eng + sum r_i^2 J_i) dw/dt = T_eng - T_f(w) - sum r_i T_i``
  (Figure 8.1), with the engine friction ``T_f`` and the rev limiter of
  :mod:`.engine` (``belt.engine``).

``inertia_enabled: false`` removes every device inertia: the rotors' ``J dw/dt``
here and, because the devices then see no shaft acceleration, the inertial
terms inside the devices (the compressor's clutch-shaft ``j_s a``, its pistons'
``m_p s''`` acceleration part).
"""

from __future__ import annotations

import math
from typing import Final, NamedTuple

from mypy_extensions import mypyc_attr

from auxhil.plant.beltparams import BeltParams
from auxhil.plant.engine import crank_torque_nm, fuel_cut
from auxhil.signals import RPM_TO_RAD_S

_new_tuple: Final = tuple.__new__


class BeltState(NamedTuple):
    """The belt's state (immutable; :class:`Belt` returns a new one each step)."""

    #: crank speed, rad/s (torque mode: the integrated state; speed mode: the filter state)
    crank_speed_rad_s: float
    #: crank acceleration from the last step, rad/s^2
    crank_accel_rad_s2: float
    #: the rev limiter cuts fuel (torque mode)
    fuel_cut: bool = False


@mypyc_attr(allow_interpreted_subclasses=True)  # compiled: still copyable and picklable (reloads, batches)
class Belt:
    """Stiff belt.  Pure: ``crank(...)`` and ``advance(...)`` return new states."""

    def __init__(self, params: BeltParams, ratios: tuple[float, ...], inertias: tuple[float, ...]) -> None:
        self.params = params
        self.ratios = ratios
        self.inertias = inertias if params.inertia_enabled else tuple(0.0 for _ in inertias)
        #: total inertia reflected to the crank, kg m^2 (torque mode)
        self.reflected_inertia_kg_m2 = params.engine_inertia_kg_m2 + sum(
            r * r * j for r, j in zip(ratios, self.inertias)
        )
        self._alpha_h = math.nan
        self._alpha_value = math.nan
        #: the mode, resolved once (both methods run every step)
        self._torque_mode = params.mode == "torque"

    def initial_state(self, engine_speed_rpm: float) -> BeltState:
        if self.params.mode == "torque":
            return BeltState(self.params.initial_speed_rpm * RPM_TO_RAD_S, 0.0)
        return BeltState(engine_speed_rpm * RPM_TO_RAD_S, 0.0)

    def crank(self, x: BeltState, h: float, engine_speed_rpm: float) -> tuple[float, float]:
        """Crank speed (rad/s) and acceleration (rad/s^2) the devices see this step.

        In speed mode the acceleration is the rate of change of the filtered
        speed over this step, so that on a steady ramp it equals the slope.
        """
        if self._torque_mode:
            return x.crank_speed_rad_s, x.crank_accel_rad_s2
        w_in = engine_speed_rpm * RPM_TO_RAD_S
        # self._alpha(h) written out (every step)
        alpha = self._alpha_value if h == self._alpha_h else self._alpha(h)
        return w_in, alpha * (w_in - x.crank_speed_rad_s) / h

    def _alpha(self, h: float) -> float:
        # exact discretisation of the first-order filter: stable for any h (cached: h rarely changes)
        if h != self._alpha_h:
            self._alpha_h = h
            self._alpha_value = 1.0 - math.exp(-h / self.params.speed_filter_s)
        return self._alpha_value

    def advance(
        self,
        x: BeltState,
        h: float,
        engine_speed_rpm: float,
        engine_torque_nm: float,
        device_torques: tuple[float, ...],
    ) -> BeltState:
        """The belt state after a step of ``h`` with the devices' own torques."""
        if self._torque_mode:
            load = sum(r * t for r, t in zip(self.ratios, device_torques))
            w0 = x.crank_speed_rad_s
            cut = fuel_cut(self.params.engine, w0, x.fuel_cut)
            drive = crank_torque_nm(self.params.engine, w0, engine_torque_nm, cut)
            accel = (drive - load) / self.reflected_inertia_kg_m2
            w = w0 + h * accel
            if w < 0.0:  # an engine does not run backwards through the belt
                w, accel = 0.0, 0.0
            return BeltState(w, accel, cut)
        w_in = engine_speed_rpm * RPM_TO_RAD_S
        alpha = self._alpha_value if h == self._alpha_h else self._alpha(h)  # self._alpha(h) written out
        w_f = x.crank_speed_rad_s + alpha * (w_in - x.crank_speed_rad_s)
        # tuple.__new__: BeltState(w_f, ...) without the Python call of its generated __new__ (every step)
        return _new_tuple(BeltState, (w_f, (w_f - x.crank_speed_rad_s) / h, False))
