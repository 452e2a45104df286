"""The battery: open-circuit voltage over state of charge, R0, one RC pair.

Equivalent circuit (thesis 2.2 and 5.2.2: the thesis used an existing
battery model, stepped at a slower rate): terminal voltage
``V = OCV(soc) + v_rc + R0 i`` with the current ``i`` positive when
charging; the polarisation ``v_rc`` of one RC pair follows
``tau dv_rc/dt = R1 i - v_rc`` with ``R1`` larger when charging than when
discharging (a lead-acid battery accepts charge less readily than it gives
it); the state of charge counts charge, ``d soc/dt = i / Q``.

The slow states (``soc``, ``v_rc``) are stepped every ``step_s`` with the
charge accumulated since their last step, so that charge counting is exact
whatever the rate; the fast part (``R0``) is the DC link's load every step.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import NamedTuple

from auxhil.params import Checks

AS_PER_AH = 3600.0


@dataclass(frozen=True)
class BatteryParams:
    """Section ``battery``."""

    #: nominal capacity Q, Ah; range [1, 1000] (a motorcycle's 1 Ah to a truck's twin 225 Ah and more)
    capacity_ah: float
    #: state of charge at t = 0, 0..1
    initial_soc: float
    #: RC-pair polarisation voltage at t = 0, V; range [-5, 5]
    initial_polarization_v: float
    #: state-of-charge points of the open-circuit voltage table, 0..1, increasing
    ocv_soc: tuple[float, ...]
    #: open-circuit voltage at those points, V
    ocv_v: tuple[float, ...]
    #: series (ohmic) resistance R0, ohm; range [1e-4, 1] (a healthy 70 Ah battery 5-8 mOhm, a dead one ~0.1)
    series_resistance_ohm: float
    #: RC-pair resistance while charging, ohm; range [0, 10]
    polarization_charge_ohm: float
    #: RC-pair resistance while discharging, ohm; range [0, 10]
    polarization_discharge_ohm: float
    #: RC-pair time constant tau, s; range [1e-3, 1e5]
    polarization_time_constant_s: float
    #: step of the slow battery states, s (thesis 5.2.2: a multiple of the frame)
    step_s: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("capacity_ah", 1.0, 1000.0)
        c.in_range("initial_soc", 0.0, 1.0)
        c.in_range("initial_polarization_v", -5.0, 5.0)
        c.in_range("series_resistance_ohm", 1e-4, 1.0)
        c.in_range("polarization_charge_ohm", 0.0, 10.0)
        c.in_range("polarization_discharge_ohm", 0.0, 10.0)
        c.in_range("polarization_time_constant_s", 1e-3, 1e5)
        c.in_range("step_s", 1e-6, 10.0)
        c.check("ocv_soc", len(self.ocv_soc) >= 2 and len(self.ocv_soc) == len(self.ocv_v),
                "at least two points, as many as ocv_v")
        c.increasing("ocv_soc")
        c.check("ocv_soc", all(0.0 <= s <= 1.0 for s in self.ocv_soc), "values in [0, 1]")
        c.check("ocv_v", all(0.0 < v < 30.0 for v in self.ocv_v), "voltages in (0, 30)")
        c.done()

    def ocv(self, soc: float) -> float:
        """Open-circuit voltage at ``soc`` (linear between points, held outside), V."""
        xs = self.ocv_soc
        ys = self.ocv_v
        if soc <= xs[0]:
            return ys[0]
        if soc >= xs[-1]:
            return ys[-1]
        k = bisect.bisect_right(xs, soc)
        x0, x1 = xs[k - 1], xs[k]
        return ys[k - 1] + (ys[k] - ys[k - 1]) * (soc - x0) / (x1 - x0)


class BatteryState(NamedTuple):
    #: state of charge, 0..1
    soc: float
    #: RC-pair polarisation voltage, V
    v_rc: float
    #: charge into the battery since the slow states last stepped, C
    charge_c: float
    #: time since the slow states last stepped, s
    elapsed_s: float


def initial_battery(p: BatteryParams) -> BatteryState:
    return BatteryState(p.initial_soc, p.initial_polarization_v, 0.0, 0.0)


def source_voltage(p: BatteryParams, x: BatteryState) -> float:
    """The voltage behind R0: ``OCV(soc) + v_rc``, V."""
    return p.ocv(x.soc) + x.v_rc


def accumulate(x: BatteryState, current_a: float, h: float) -> BatteryState:
    """Count the charge of one fast step (current + = charging)."""
    return BatteryState(x.soc, x.v_rc, x.charge_c + current_a * h, x.elapsed_s + h)


def slow_step(p: BatteryParams, x: BatteryState) -> BatteryState:
    """Step ``soc`` and ``v_rc`` over the accumulated interval; reset the counters.

    The state of charge takes the counted charge exactly; the RC pair the
    interval's mean current with the exact exponential of its time constant.
    """
    if x.elapsed_s <= 0.0:
        return x
    soc = x.soc + x.charge_c / (p.capacity_ah * AS_PER_AH)
    soc = 0.0 if soc < 0.0 else (1.0 if soc > 1.0 else soc)
    i_mean = x.charge_c / x.elapsed_s
    r1 = p.polarization_charge_ohm if i_mean >= 0.0 else p.polarization_discharge_ohm
    target = r1 * i_mean
    v_rc = target + (x.v_rc - target) * math.exp(-x.elapsed_s / p.polarization_time_constant_s)
    return BatteryState(soc, v_rc, 0.0, 0.0)
