"""Vectorised plants for sweeps: which devices have an ``N``-plant kernel, and the builder.

Vectorised (one numpy step for all ``N`` plants): the belt in speed mode, the
hil compressor (:class:`~auxhil.devices.compressor.vector.VectorCompressorHil`),
the hil electrical system
(:class:`~auxhil.devices.alternator.vector.VectorAlternatorHil`) and the hil
pump (:class:`~auxhil.devices.pump.vector.VectorPumpHil`).  A device without an
array kernel would run as ``N`` scalar models stepped one by one inside the
same :meth:`VectorPlant.step` (:class:`~auxhil.plant.vector.LoopedDevice`), at
the cost of a single plant's device each; ``looped=`` asks for that path by
name (the reference the kernels are measured against).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from auxhil.config import Config
from auxhil.devices import registry
from auxhil.devices.alternator import max_rotor_speed_rad_s, params_from_config
from auxhil.devices.alternator.vector import VectorAlternatorHil
from auxhil.devices.compressor.params import CompressorParams
from auxhil.devices.compressor.vector import VectorCompressorHil
from auxhil.devices.pump.params import PumpParams
from auxhil.devices.pump.vector import VectorPumpHil
from auxhil.errors import ModelError
from auxhil.plant.vector import LoopedDevice, VectorDevice, VectorPlant

#: device name -> builds its vectorised hil kernel for ``N`` configurations
VECTOR_DEVICES: dict[str, Callable[[Sequence[Config]], VectorDevice]] = {
    "compressor": lambda configs: VectorCompressorHil([c.section("compressor", CompressorParams) for c in configs]),
    "alternator": lambda configs: VectorAlternatorHil(
        [params_from_config(c) for c in configs],
        [max_rotor_speed_rad_s(c.belt.alternator_speed_ratio) for c in configs],
    ),
    "pump": lambda configs: VectorPumpHil(
        [c.section("pump", PumpParams) for c in configs], [c.inputs.pump_valve_duty for c in configs]
    ),
}

#: every device a vector plant can hold, in belt order
ALL_DEVICES: tuple[str, ...] = tuple(spec.name for spec in registry())


def build_vector_plant(configs: Sequence[Config], devices: Sequence[str] = ("pump",),
                       step_s: float | None = None, looped: Sequence[str] = ()) -> VectorPlant:
    """``len(configs)`` hil plants of the named devices, one per configuration, as arrays.

    The devices are put in belt order (the scalar plant's); the ones of :data:`VECTOR_DEVICES` are
    stepped as arrays, the others (and those named in ``looped``) as ``N`` scalar models one by one
    (:class:`LoopedDevice`).
    """
    unknown = [d for d in devices if d not in ALL_DEVICES]
    if unknown:
        raise ModelError(f"expected device names ({', '.join(ALL_DEVICES)}), but got {', '.join(unknown)}")
    if not configs:
        raise ModelError("expected at least one configuration, but got none")
    h = configs[0].runtime.frame_s if step_s is None else step_s
    specs = {spec.name: spec for spec in registry()}
    kernels: list[VectorDevice] = []
    for name in (d for d in ALL_DEVICES if d in devices):
        if name in VECTOR_DEVICES and name not in looped:
            kernels.append(VECTOR_DEVICES[name](configs))
        else:
            kernels.append(LoopedDevice([specs[name].build(c, "hil") for c in configs], h))
    return VectorPlant(configs, kernels, h)


def looped_devices(plant: VectorPlant) -> list[str]:
    """The devices of ``plant`` stepped one plant after the other (no array kernel)."""
    return [d.name for d in plant.devices if isinstance(d, LoopedDevice)]
