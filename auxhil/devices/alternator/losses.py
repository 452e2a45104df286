"""Iron (core) and stray load losses of the claw-pole machine, as braking torques on the shaft.

* **Iron losses**, Steinmetz form with the classical eddy term (Bertotti 1998,
  *Hysteresis in Magnetism*, ch. 12): per kilogram of stator core,
  ``p_h = k_h f B^alpha`` (hysteresis) and ``p_e = k_e f^2 B^2`` (eddy
  currents), at the electrical frequency ``f = (P/2) omega_m / (2 pi)`` and
  the peak flux density of the stator teeth ``B = psi / (N A)``: the rotor's
  peak flux linkage of a phase over the phase's effective series turns
  (winding factor included) and the core cross-section that carries one
  pole's flux.  The hysteresis loss fades below the friction's smoothing speed
  (``tanh(omega_m / omega_s)``) so that, like friction, its torque does not
  jump at standstill.
* **Stray load losses** (eddy currents that the stator's slot and MMF harmonics
  drive in the solid claw poles, and the copper's AC resistance): an equivalent
  series resistance that grows with frequency, ``P_st = k_st omega_e <sum i^2>``,
  so that they scale with the load current squared, as IEC 60034-2-1's
  allowance for additional load losses does.

Both are drawn from the shaft: ``T_fe = P_fe / omega_m`` and
``T_st = P_st / omega_m`` are written so that nothing divides by the speed,
and they heat the stator node of :mod:`.thermal`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from auxhil.params import Checks

TWO_PI = 2.0 * math.pi

#: ``tuple.__new__``: builds a NamedTuple without its Python-level ``__new__`` frame (hot path)
_new_tuple = tuple.__new__


@dataclass(frozen=True)
class LossParams:
    """Section ``alternator.losses``: iron and stray load losses."""

    #: effective series turns per phase N (winding factor included), -; [1, 200]; estimate: psi / N = 0.6 mWb,
    #: one pole's flux of a 95 mm bore, 30 mm stack claw-pole stator at 0.8 T in the air gap
    stator_turns_per_phase: float
    #: core cross-section A carrying one pole's flux (the stator teeth under a pole), m^2; [1e-5, 1e-2];
    #: estimate: 3 teeth of 4 mm x 30 mm stack, so that full field gives ~1.6 T (the lamination's knee)
    core_area_m2: float
    #: stator core (lamination) mass m_fe, kg; [0, 20]; estimate: a 130 / 95 mm x 30 mm stator core, ~1 kg
    core_mass_kg: float
    #: hysteresis coefficient k_h of p_h = k_h f B^alpha, W/(kg Hz T^alpha); [0, 1]; data sheet: EN 10106
    #: M800-50A non-oriented steel (<= 8 W/kg at 1.5 T, 50 Hz) split 80 / 20 into hysteresis and eddy
    hysteresis_coefficient_w_kg_hz: float
    #: Steinmetz exponent alpha, -; [1, 3]; Bertotti 1998: 1.6-2.2 for non-oriented silicon steel
    steinmetz_exponent: float
    #: eddy-current coefficient k_e of p_e = k_e f^2 B^2, W/(kg Hz^2 T^2); [0, 0.01]; Bertotti 1998 classical
    #: loss pi^2 d^2 sigma / (6 rho): 0.5 mm, 4 MS/m, 7650 kg/m^3 give 2.2e-4
    eddy_coefficient_w_kg_hz2: float
    #: stray load loss coefficient k_st of P_st = k_st omega_e <sum i^2>, ohm s; [0, 1e-4]; IEC 60034-2-1 (2014)
    #: assigned additional load losses, ~2.3 % of the input of a 2 kW machine at rated load (~90 W at 6000 rpm)
    stray_loss_coefficient_ohm_s: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("stator_turns_per_phase", 1.0, 200.0)
        c.in_range("core_area_m2", 1e-5, 1e-2)
        c.in_range("core_mass_kg", 0.0, 20.0)
        c.in_range("hysteresis_coefficient_w_kg_hz", 0.0, 1.0)
        c.in_range("steinmetz_exponent", 1.0, 3.0)
        c.in_range("eddy_coefficient_w_kg_hz2", 0.0, 0.01)
        c.in_range("stray_loss_coefficient_ohm_s", 0.0, 1e-4)
        c.done()

    def flux_density_t(self, psi: float) -> float:
        """Peak flux density of the stator teeth ``B = psi / (N A)``, T."""
        return psi / (self.stator_turns_per_phase * self.core_area_m2)


class LossTorques(NamedTuple):
    """The iron and stray load losses of one step, as shaft torques."""

    #: hysteresis plus eddy torque, Nm
    iron_nm: float
    #: stray load loss torque, Nm
    stray_nm: float


class IronLoss:
    """:class:`LossParams` of one machine, its per-step constants read once (the model's hot path).

    ``None`` for the parameters is a machine without these losses (every torque 0).
    """

    def __init__(self, p: LossParams | None, pole_pairs: float, smoothing_rad_s: float) -> None:
        self.params = p
        if p is None:
            # no loss: zero mass and coefficients, the geometry any value in range
            p = LossParams(1.0, 1e-3, 0.0, 0.0, 2.0, 0.0, 0.0)
        self._inv_na = 1.0 / (p.stator_turns_per_phase * p.core_area_m2)
        self._alpha = p.steinmetz_exponent
        # T_h = m k_h B^alpha (P/2) / (2 pi) tanh(w / w_s): P_h / w_m with f = (P/2) w_m / (2 pi)
        self._hyst = p.core_mass_kg * p.hysteresis_coefficient_w_kg_hz * pole_pairs / TWO_PI
        # T_e = m k_e B^2 ((P/2) / (2 pi))^2 w_m: P_e / w_m
        self._eddy = p.core_mass_kg * p.eddy_coefficient_w_kg_hz2 * (pole_pairs / TWO_PI) ** 2
        # T_st = k_st (P/2) <sum i^2>: P_st / w_m with omega_e = (P/2) w_m
        self._stray = p.stray_loss_coefficient_ohm_s * pole_pairs
        self._inv_smooth = 1.0 / smoothing_rad_s
        #: memo (omega_m, tanh(omega_m / omega_s))
        self._fade: tuple[float, float] = (math.nan, 0.0)

    @property
    def constants(self) -> tuple[float, float, float, float, float]:
        """``(1/(N A), alpha, m k_h (P/2)/(2 pi), m k_e ((P/2)/(2 pi))^2, k_st P/2)``: what :meth:`torques` uses
        (for a caller that writes the torques out on its hot path)."""
        return self._inv_na, self._alpha, self._hyst, self._eddy, self._stray

    def torques(self, omega_m: float, psi: float, current_sq: float) -> LossTorques:
        """Iron and stray torques at rotor speed ``omega_m`` (>= 0), flux linkage ``psi`` and ``<sum i^2>``."""
        if not omega_m > 0.0:
            return _new_tuple(LossTorques, (0.0, 0.0))
        fade = self._fade
        if fade[0] != omega_m:  # tanh(w / w_s), memoised on the speed (often held from frame to frame)
            fade = (omega_m, math.tanh(omega_m * self._inv_smooth))
            self._fade = fade
        b = psi * self._inv_na
        iron = (self._hyst * b**self._alpha * fade[1] + self._eddy * b * b * omega_m) if b > 0.0 else 0.0
        return _new_tuple(LossTorques, (iron, self._stray * current_sq))


def iron_loss_w(p: LossParams, pole_pairs: float, smoothing_rad_s: float, omega_m: float, psi: float) -> float:
    """Iron loss power ``m (k_h f B^alpha tanh(w/w_s) + k_e f^2 B^2)``, W (the readable form of :class:`IronLoss`)."""
    f = pole_pairs * omega_m / TWO_PI
    b = p.flux_density_t(psi)
    if not (f > 0.0 and b > 0.0):
        return 0.0
    hyst = p.hysteresis_coefficient_w_kg_hz * f * b**p.steinmetz_exponent * math.tanh(omega_m / smoothing_rad_s)
    return p.core_mass_kg * (hyst + p.eddy_coefficient_w_kg_hz2 * f * f * b * b)


__all__ = ["IronLoss", "LossParams", "LossTorques", "iron_loss_w"]
