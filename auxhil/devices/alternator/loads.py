"""The electrical consumers: constant power, resistive below a voltage floor.

``electrical_load_w`` is the power the consumers draw at or above
``voltage_floor_v``; below the floor they behave as the resistance that
draws that power at the floor (``R = V_floor^2 / P``), so the current goes
to zero with the voltage and nothing divides by zero.
"""

from __future__ import annotations

from dataclasses import dataclass

from auxhil.params import Checks


@dataclass(frozen=True)
class LoadParams:
    """Section ``loads``."""

    #: voltage below which the constant-power load turns resistive, V
    voltage_floor_v: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("voltage_floor_v", 0.1, 14.0)
        c.done()


def load_current(p: LoadParams, power_w: float, v: float) -> tuple[float, float]:
    """Load current (A) and its derivative with respect to the voltage (A/V)."""
    if power_w <= 0.0:
        return 0.0, 0.0
    floor = p.voltage_floor_v
    if v >= floor:
        i = power_w / v
        return i, -i / v
    g = power_w / (floor * floor)
    return (g * v if v > 0.0 else 0.0), g
