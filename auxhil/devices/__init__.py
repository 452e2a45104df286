"""The device registry: one module per device, one line per device here.

Each device module exposes ``SPEC``, a :class:`DeviceSpec` naming the
parameter sections it owns and how to build its model.  Adding a device adds
one module and one line below; it touches no other device.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from auxhil.config import Config
    from auxhil.plant.base import DeviceModel, Fidelity


@dataclass(frozen=True)
class DeviceSpec:
    #: device name (also its main parameter section)
    name: str
    #: parameter sections this device owns: section name -> parameter dataclass
    sections: Mapping[str, type]
    #: builds the model from a checked configuration
    build: Callable[[Config, Fidelity], DeviceModel]


def registry() -> tuple[DeviceSpec, ...]:
    """Every device auxhil has, in belt order."""
    from auxhil.devices import alternator, compressor, pump

    return (compressor.SPEC, alternator.SPEC, pump.SPEC)
