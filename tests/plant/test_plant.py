"""build_plant: the plant knows no device; it builds what registered itself, in belt order."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from auxhil.config import Config, load_config
from auxhil.devices import registry
from auxhil.errors import ModelError
from auxhil.plant import plant as plant_module
from auxhil.plant.base import Fidelity
from auxhil.plant.plant import build_plant, register_device

from .toys import ViscousDevice


@pytest.fixture
def restore_devices() -> Iterator[None]:
    before = dict(plant_module._DEVICES)
    yield
    plant_module._DEVICES.clear()
    plant_module._DEVICES.update(before)


def test_the_shipped_devices_are_registered_in_belt_order() -> None:
    plant = build_plant(load_config())
    assert [d.name for d in plant.devices] == [spec.name for spec in registry()] == ["compressor", "alternator", "pump"]


def test_a_registered_device_is_built_into_every_later_plant(restore_devices: None) -> None:
    built: list[Fidelity] = []

    def toy(config: Config, fidelity: Fidelity) -> ViscousDevice:
        built.append(fidelity)
        return ViscousDevice(belt_key="pump", c=0.02, t0=0.5, name="extra")

    register_device("extra", toy)
    plant = build_plant(load_config(), "hil")
    assert built == ["hil"]
    assert [d.name for d in plant.devices][-1] == "extra"
    assert "extra_steps" in plant.output_names
    out = plant.step({"engine_speed_rpm": 1500.0})
    out = plant.step({"engine_speed_rpm": 1500.0})
    assert out["extra_steps"] == 2.0  # stepped with the others, every tick
    register_device("extra", toy)  # registering again replaces it in place: still one of it
    assert sum(d.name == "extra" for d in build_plant(load_config()).devices) == 1


def test_a_step_that_is_not_positive_is_a_model_error() -> None:
    with pytest.raises(ModelError, match=r"expected a step > 0, but got -0\.001"):
        build_plant(load_config(), "hil", -1e-3)


@pytest.mark.parametrize("fidelity", ["hil", "mil"])
def test_a_step_returns_each_devices_outputs_as_its_step_gave_them(fidelity: Fidelity) -> None:
    # the step's outputs start as a full-size mapping: each key must be one a device step wrote
    plant = build_plant(load_config(), fidelity)
    for k in range(4):
        out = plant.step({"engine_speed_rpm": 1500.0 + 100.0 * k, "ac_clutch": 1.0, "electrical_load_w": 900.0})
        assert list(out) == ["time_s", "engine_speed_rpm",
                             *(name for d in plant.devices for name in d.outputs), "crank_load_torque_nm"]
        for device, y in zip(plant.devices, plant.held):
            assert list(y) == list(device.outputs)
            mine = {name: v for name, v in out.items() if name in y and name != device.torque_output}
            assert mine == {name: v for name, v in y.items() if name != device.torque_output}
