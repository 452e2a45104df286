"""The claw-pole alternator with its LIN regulator, DC link, battery and loads.

One device model for the whole electrical system (they are coupled through
B+): :class:`~auxhil.devices.alternator.model.AlternatorModel`.  Parameter
sections ``alternator``, ``regulator``, ``battery``, ``loads``.
See ``docs/alternator.md``.
"""

from __future__ import annotations

import math
import timeit
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from auxhil.config import DEFAULT_CONFIG, read_yaml
from auxhil.devices.alternator.battery import BatteryParams
from auxhil.devices.alternator.loads import LoadParams
from auxhil.devices.alternator.machine import MachineParams
from auxhil.devices.alternator.model import EXTRA_OUTPUTS, AlternatorModel, ElectricalParams
from auxhil.devices.alternator.regulator import RegulatorParams
from auxhil.devices.spec import DeviceSpec
from auxhil.errors import ConfigError
from auxhil.params import build_into
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED
from auxhil.signals import INPUTS, RPM_TO_RAD_S

if TYPE_CHECKING:
    from auxhil.config import Config
    from auxhil.plant.base import Fidelity

SECTIONS: dict[str, type] = {
    "alternator": MachineParams,
    "regulator": RegulatorParams,
    "battery": BatteryParams,
    "loads": LoadParams,
}


def max_rotor_speed_rad_s(speed_ratio: float) -> float:
    """Highest rotor speed the plant can ask for: the crank's input range times the ratio."""
    return INPUTS["engine_speed_rpm"].maximum * RPM_TO_RAD_S * speed_ratio


def params_from_config(config: Config) -> ElectricalParams:
    return ElectricalParams(
        machine=config.section("alternator", MachineParams),
        regulator=config.section("regulator", RegulatorParams),
        battery=config.section("battery", BatteryParams),
        loads=config.section("loads", LoadParams),
    )


def params_from_data(data: Mapping[str, Any], source: str = "<data>") -> ElectricalParams:
    """The four sections from raw parameter data (e.g. a parsed ``default.yaml``).

    Lets the electrical system be built without the other devices' sections;
    every problem is collected into one :class:`~auxhil.errors.ConfigError`.
    """
    problems: list[str] = []
    built: dict[str, Any] = {}
    for name, cls in SECTIONS.items():
        if name not in data:
            problems.append(f"{name}: expected a section, but it is missing")
            continue
        built[name] = build_into(cls, data[name], name, problems)
    if problems:
        raise ConfigError(problems, source)
    return ElectricalParams(built["alternator"], built["regulator"], built["battery"], built["loads"])


def build(config: Config, fidelity: Fidelity) -> AlternatorModel:
    return AlternatorModel(
        params_from_config(config), fidelity, max_rotor_speed_rad_s(config.belt.alternator_speed_ratio)
    )


SPEC = DeviceSpec(name="alternator", sections=SECTIONS, build=build)


def _bench_inputs(model: AlternatorModel, rotor_rpm: float) -> dict[str, float]:
    u = {name: INPUTS[name].minimum for name in model.inputs}
    u.update(
        {
            "electrical_load_w": 1200.0,
            "alternator_setpoint_v": 14.3,
            "alternator_exc_limit_a": 8.0,
            "underhood_temp_c": 25.0,
            SHAFT_SPEED: rotor_rpm * RPM_TO_RAD_S,
            SHAFT_ACCEL: 0.0,
        }
    )
    return u


def _bench(fidelity: Fidelity, frame_s: float, frames: int, rotor_rpm: float, params: ElectricalParams) -> float:
    """Median cost of one frame (microseconds), over ``frames`` frames after a warm-up."""
    model = AlternatorModel(params, fidelity, max_rotor_speed_rad_s(3.0))
    sub = 1 if fidelity == "hil" else max(1, math.ceil(frame_s / model.max_step_s - 1e-9))
    hs = frame_s / sub
    u = _bench_inputs(model, rotor_rpm)
    x = model.initial_state()
    tick = 0

    def frame() -> None:
        nonlocal x, tick
        for i in range(sub):
            x, _ = model.step(tick * frame_s + i * hs, hs, x, u)
        tick += 1

    for _ in range(200):
        frame()
    runs = [timeit.timeit(frame, number=frames) / frames for _ in range(5)]
    runs.sort()
    return runs[len(runs) // 2] * 1e6


def bench_mil_frame_us(
    params: ElectricalParams | None = None, frame_s: float = 0.0016, frames: int = 500, rotor_rpm: float = 6000.0
) -> float:
    """Compute time of one 1.6 ms frame of the mil model (10 substeps of 0.16 ms), us."""
    return _bench("mil", frame_s, frames, rotor_rpm, params or _default_params())


def bench_hil_step_us(
    params: ElectricalParams | None = None, frame_s: float = 0.0016, frames: int = 2000, rotor_rpm: float = 6000.0
) -> float:
    """Compute time of one hil step at the frame, us."""
    return _bench("hil", frame_s, frames, rotor_rpm, params or _default_params())


def _default_params() -> ElectricalParams:
    return params_from_data(read_yaml(DEFAULT_CONFIG), str(DEFAULT_CONFIG))


__all__ = [
    "EXTRA_OUTPUTS",
    "SECTIONS",
    "SPEC",
    "AlternatorModel",
    "BatteryParams",
    "ElectricalParams",
    "LoadParams",
    "MachineParams",
    "RegulatorParams",
    "bench_hil_step_us",
    "bench_mil_frame_us",
    "build",
    "max_rotor_speed_rad_s",
    "params_from_config",
    "params_from_data",
]
