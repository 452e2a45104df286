"""The LIN voltage regulator: PI on the B+ voltage, PWM duty, LRC, limits, flags.

The semantics of LIN alternator regulators (thesis 2.2.4: the internal
regulator is subordinate to the engine ECU, which sends it parameters over
LIN):

* **set point** ``alternator_setpoint_v``: quantised to ``setpoint_step_v``
  (0.1 V) and clamped to ``[setpoint_min_v, setpoint_max_v]`` (10.6 to
  16.0 V); each new out-of-range request is counted (``alt_setpoint_clamps``);
* **load-response control (LRC)**: with a ramp time ``alternator_lrc_s > 0``
  the duty rises by at most ``h / lrc_s`` per step (0 to 100 % in
  ``lrc_s``), so after a load increase the torque on the engine rises over
  that time; decreases are immediate; disabled at rotor speeds above the
  cut-off ``alternator_lrc_cutoff_rpm`` (LIN frame 0x29 carries it);
* **excitation current limit** ``alternator_exc_limit_a``: the duty is
  capped at the value that holds the field current at the limit (feed
  forward from ``R_r`` at the winding's present temperature, which the
  regulator sees as the ratio of its duty to the current it measures), and
  pulled down further if the measured current exceeds it;
* **LIN timeout**: when the last master frame is older than
  ``lin_timeout_s`` (``alternator_lin_age_s``), the regulator falls back to
  ``default_setpoint_v``, ``default_lrc_s`` and ``default_exc_limit_a`` and
  raises the timeout flag;
* **pre-excitation**: below ``mechanical_flag_rotor_rpm`` (no rotation) the
  duty is held at or below ``preexcitation_duty``;
* **status** reported back (LIN frame 0x11): the duty (DFM), the field
  current, and the flags *electrical* (the duty is at its ceiling and the
  voltage stays more than ``electrical_flag_margin_v`` below the set point
  for ``electrical_flag_delay_s``), *mechanical* (no rotation: belt or
  standstill) and *LIN timeout*.  Temperature is not modelled.

The PI acts on the B+ voltage filtered with ``voltage_filter_s`` (in the mil
model that also removes the six-pulse ripple); its integrator (kept within
0..1) holds while a limit holds the duty and the error pushes further into
it, so the ramp and the limits do not wind it up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, NamedTuple

from mypy_extensions import mypyc_attr

from auxhil.params import Checks
from auxhil.signals import RAD_S_TO_RPM


@mypyc_attr(native_class=False)
@dataclass(frozen=True)
class RegulatorParams:
    """Section ``regulator``."""

    #: excitation PWM frequency, Hz (thesis 5.2.2: 400 Hz)
    pwm_frequency_hz: float
    #: proportional gain, duty per V
    proportional_gain_per_v: float
    #: integral gain, duty per (V s)
    integral_gain_per_v_s: float
    #: time constant of the voltage measurement filter, s
    voltage_filter_s: float
    #: lowest LIN set point, V
    setpoint_min_v: float
    #: highest LIN set point, V
    setpoint_max_v: float
    #: LIN set-point resolution, V
    setpoint_step_v: float
    #: regulation voltage after a LIN timeout, V
    default_setpoint_v: float
    #: LRC ramp time after a LIN timeout, s (0 = off)
    default_lrc_s: float
    #: excitation current limit after a LIN timeout, A
    default_exc_limit_a: float
    #: LIN master frames older than this are a timeout, s
    lin_timeout_s: float
    #: LRC cut-off after a LIN timeout: LRC is disabled above this rotor speed, rpm
    default_lrc_cutoff_rotor_rpm: float
    #: gain pulling the duty down when the field current exceeds its limit, duty per A
    exc_limit_gain_per_a: float
    #: duty ceiling while the rotor does not turn, 0..1
    preexcitation_duty: float
    #: below this rotor speed the mechanical (no rotation) flag is raised, rpm
    mechanical_flag_rotor_rpm: float
    #: electrical flag: voltage this far below the set point ..., V
    electrical_flag_margin_v: float
    #: ... for this long with the duty at its ceiling, s
    electrical_flag_delay_s: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("pwm_frequency_hz", 1.0, 100000.0)
        c.in_range("proportional_gain_per_v", 0.0, 100.0)
        c.in_range("integral_gain_per_v_s", 0.0, 1e4, low_open=True)
        c.in_range("voltage_filter_s", 1e-6, 1.0)
        c.in_range("setpoint_min_v", 0.0, 30.0)
        c.in_range("setpoint_max_v", 0.0, 30.0)
        c.check("setpoint_max_v", self.setpoint_max_v > self.setpoint_min_v, "a value above setpoint_min_v")
        c.in_range("setpoint_step_v", 0.0, 1.0, low_open=True)
        c.check("default_setpoint_v",
                math.isfinite(self.default_setpoint_v)
                and self.setpoint_min_v <= self.default_setpoint_v <= self.setpoint_max_v,
                "a voltage within [setpoint_min_v, setpoint_max_v]")
        c.in_range("default_lrc_s", 0.0, 60.0)
        c.in_range("default_exc_limit_a", 0.0, 50.0)
        c.in_range("lin_timeout_s", 1e-3, 60.0)
        c.in_range("default_lrc_cutoff_rotor_rpm", 0.0, 30000.0)
        c.in_range("exc_limit_gain_per_a", 0.0, 100.0)
        c.in_range("preexcitation_duty", 0.0, 1.0)
        c.in_range("mechanical_flag_rotor_rpm", 0.0, 30000.0)
        c.in_range("electrical_flag_margin_v", 0.0, 10.0)
        c.in_range("electrical_flag_delay_s", 0.0, 60.0)
        c.done()

    def quantise(self, request_v: float) -> tuple[float, bool]:
        """The set point a LIN request gives, and whether it had to be clamped."""
        step = self.setpoint_step_v
        q = round(request_v / step) * step
        lo, hi = self.setpoint_min_v, self.setpoint_max_v
        if q < lo - 1e-9:
            return lo, True
        if q > hi + 1e-9:
            return hi, True
        return min(max(q, lo), hi), False


class RegulatorState(NamedTuple):
    #: filtered B+ voltage, V
    v_meas: float
    #: PI integrator, duty
    integral: float
    #: duty of the last step, 0..1
    duty: float
    #: time the electrical-flag condition has held, s
    electrical_s: float
    #: number of clamped set-point requests so far
    clamps: int
    #: the last set-point request, V (to count each new clamped request once)
    last_request_v: float


class RegulatorInputs(NamedTuple):
    """What the regulator senses and what the LIN master asks of it, for one step."""

    #: B+ voltage, V
    v_bplus: float
    #: field current, A
    i_f: float
    #: rotor speed, rad/s
    omega_m: float
    #: LIN set-point request, V (NaN: none received)
    setpoint_request_v: float
    #: LIN load-response ramp time, s (0 = off)
    lrc_s: float
    #: LIN excitation current limit, A
    exc_limit_a: float
    #: age of the last LIN master frame, s
    lin_age_s: float
    #: LIN LRC cut-off rotor speed, rpm
    lrc_cutoff_rpm: float
    #: the field winding's resistance now (it follows the winding's temperature), ohm; NaN = as built
    field_resistance_ohm: float = math.nan


class RegulatorOutput(NamedTuple):
    #: excitation duty, 0..1
    duty: float
    #: the set point in force (after clamping or LIN fallback), V
    setpoint_v: float
    #: electrical error flag, 0/1
    flag_electrical: float
    #: mechanical error flag (no rotation), 0/1
    flag_mechanical: float
    #: LIN timeout flag, 0/1
    flag_lin_timeout: float
    #: the duty is held by the excitation limit, 0/1
    exc_limited: float


def initial_regulator(p: RegulatorParams, v0: float) -> RegulatorState:
    return RegulatorState(v0, 0.0, 0.0, 0.0, 0, p.default_setpoint_v)


def regulate(
    p: RegulatorParams,
    x: RegulatorState,
    h: float,
    u: RegulatorInputs,
    field_resistance_ohm: float,
    freewheel_drop_v: float,
) -> tuple[RegulatorState, RegulatorOutput]:
    """One regulator step: new state and the duty for the coming step.

    A convenience for one-off steps; a model that steps the regulator every
    frame keeps a :class:`Regulator` (the same arithmetic, with its constants
    and memos kept between steps).
    """
    return Regulator(p, field_resistance_ohm, freewheel_drop_v).step(x, h, u)


#: ``tuple.__new__``: builds a NamedTuple without the Python-level ``__new__`` frame (hot path)
_new_tuple: Final = tuple.__new__


@mypyc_attr(allow_interpreted_subclasses=True)
class Regulator:
    """The regulator of one model: :func:`regulate` with its per-step costs hoisted.

    Everything that depends on the parameters alone is read once here; the
    measurement filter's coefficient (a function of the step) and the last
    quantised set point (a function of the request) are memoised, since both
    rarely change between steps.  The memos are pure caches: the results are
    exactly those of recomputing every step, and the state ``x`` is never
    mutated.
    """

    def __init__(self, p: RegulatorParams, field_resistance_ohm: float, freewheel_drop_v: float) -> None:
        self.params = p
        self._field_r = field_resistance_ohm
        self._fw_drop = freewheel_drop_v
        self._lin_timeout = p.lin_timeout_s
        self._filter_s = p.voltage_filter_s
        self._kp = p.proportional_gain_per_v
        self._ki = p.integral_gain_per_v_s
        self._exc_gain = p.exc_limit_gain_per_a
        self._preexc = p.preexcitation_duty
        self._mech_rpm = p.mechanical_flag_rotor_rpm
        self._el_margin = p.electrical_flag_margin_v
        self._el_delay = p.electrical_flag_delay_s
        self._fallback = (p.default_setpoint_v, p.default_lrc_s, p.default_lrc_cutoff_rotor_rpm,
                          p.default_exc_limit_a)
        #: memo (h, 1 - exp(-h / voltage_filter_s)); one tuple, so it is replaced atomically
        self._alpha: tuple[float, float] = (math.nan, math.nan)
        #: memo (request, quantised set point, clamped) of the last finite request
        self._quantised: tuple[float, float, bool] = (math.nan, math.nan, False)

    def step(self, x: RegulatorState, h: float, u: RegulatorInputs) -> tuple[RegulatorState, RegulatorOutput]:
        """One regulator step of ``h``: the new state and the duty for the coming step."""
        v_meas0, integral0, duty0, electrical_s0, clamps, last_request_v = x
        v_bplus, i_f, omega_m, setpoint_request_v, lrc_s, exc_limit_a, lin_age_s, lrc_cutoff_rpm, r_field = u
        timeout = lin_age_s > self._lin_timeout
        if timeout or not math.isfinite(setpoint_request_v):
            v_set, lrc, cutoff, limit = self._fallback
            request = last_request_v
        else:
            q = self._quantised
            if q[0] != setpoint_request_v:
                q = (setpoint_request_v, *self.params.quantise(setpoint_request_v))
                self._quantised = q
            v_set = q[1]
            if q[2] and setpoint_request_v != last_request_v:
                clamps += 1
            request = setpoint_request_v
            lrc = lrc_s
            cutoff = lrc_cutoff_rpm
            limit = exc_limit_a
        memo = self._alpha
        if memo[0] != h:
            memo = (h, 1.0 - math.exp(-h / self._filter_s))
            self._alpha = memo
        alpha = memo[1]
        v_meas = v_meas0 + alpha * (v_bplus - v_meas0)
        err = v_set - v_meas
        raw = self._kp * err + integral0
        rotor_rpm = omega_m * RAD_S_TO_RPM
        ceiling = 1.0
        # excitation current limit: feed forward of the duty that holds i_f at the limit
        fw = self._fw_drop
        v_on = v_bplus if v_bplus > 0.1 else 0.1
        if not r_field > 0.0:  # NaN: the resistance it was built with
            r_field = self._field_r
        cap = (limit * r_field + fw) / (v_on + fw)
        if i_f > limit:
            cap -= self._exc_gain * (i_f - limit)
        cap = 0.0 if cap < 0.0 else cap
        exc_limited = cap < ceiling
        if exc_limited:
            ceiling = cap
        standstill = rotor_rpm < self._mech_rpm
        if standstill and self._preexc < ceiling:
            ceiling = self._preexc
        upper = ceiling
        if lrc > 0.0 and rotor_rpm < cutoff:
            ramp = duty0 + h / lrc
            upper = ramp if ramp < upper else upper  # min(upper, ramp)
        # duty = max(min(raw, upper), 0.0), written out (the same results, NaN included)
        duty = upper if upper < raw else raw
        duty = 0.0 if duty < 0.0 else duty
        # conditional integration: hold the integrator while a limit holds the duty and the
        # error pushes further into it (no wind-up through the LRC ramp or the ceilings)
        if (duty < raw and err > 0.0) or (duty > raw and err < 0.0):
            integral = integral0
        else:
            integral = integral0 + self._ki * err * h
            integral = 0.0 if integral < 0.0 else (1.0 if integral > 1.0 else integral)
        at_ceiling = duty >= ceiling - 1e-6
        if at_ceiling and err > self._el_margin and not standstill:
            electrical_s = electrical_s0 + h
        else:
            electrical_s = 0.0
        flag_el = electrical_s >= self._el_delay and electrical_s > 0.0
        # RegulatorState(v_meas, integral, duty, electrical_s, clamps, request), built positionally
        state = _new_tuple(RegulatorState, (v_meas, integral, duty, electrical_s, clamps, request))
        # RegulatorOutput(...), built positionally
        out = _new_tuple(RegulatorOutput, (
            duty,
            v_set,
            1.0 if flag_el else 0.0,
            1.0 if standstill else 0.0,
            1.0 if timeout else 0.0,
            1.0 if (exc_limited and duty >= cap - 1e-6) else 0.0,
        ))
        return state, out
