"""The ``belt`` parameter section: the devices' speed ratios, the belt's mode and the torque mode's engine.

Kept apart from :mod:`.belt`, whose step the compiled build compiles: the configuration reads these
fields' annotations, which a compiled class does not keep as written.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from auxhil.params import Checks
from auxhil.plant.engine import EngineParams


@dataclass(frozen=True)
class BeltParams:
    #: compressor speed / crank speed, - (thesis 5.2.1: pulley 1.5 x crank); range (0, 10]
    compressor_speed_ratio: float
    #: alternator speed / crank speed, - (thesis 5.2.2: 3); range (0, 10]
    alternator_speed_ratio: float
    #: steering pump speed / crank speed, - (thesis Chapter 5: 2); range (0, 10]
    pump_speed_ratio: float
    #: ``speed``: driven by engine_speed_rpm; ``torque``: by engine_torque_nm (thesis 8.1)
    mode: Literal["speed", "torque"]
    #: add the device rotors' inertial torque J dw/dt to their shaft torque
    inertia_enabled: bool
    #: crankshaft, flywheel and engine inertia seen by the belt, kg m^2 (torque mode); range (0, 5]
    engine_inertia_kg_m2: float
    #: time constant of the filtered speed derivative, s (speed mode); range (0, 1]
    speed_filter_s: float
    #: crank speed at t = 0 in torque mode, rpm; range [0, 8000]
    initial_speed_rpm: float
    #: friction and rev limiter of the engine in torque mode
    engine: EngineParams

    def __post_init__(self) -> None:
        c = Checks(self)
        for name in ("compressor_speed_ratio", "alternator_speed_ratio", "pump_speed_ratio"):
            c.in_range(name, 0.0, 10.0, low_open=True)
        c.in_range("engine_inertia_kg_m2", 0.0, 5.0, low_open=True)
        c.in_range("speed_filter_s", 0.0, 1.0, low_open=True)
        c.in_range("initial_speed_rpm", 0.0, 8000.0)
        c.done()

    def ratio(self, belt_key: str) -> float:
        """Speed ratio of the device whose belt key is ``belt_key``."""
        value: float = getattr(self, f"{belt_key}_speed_ratio")
        return value
