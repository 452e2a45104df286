"""Fixtures of the bus-layer tests: the default config, its plant's outputs, a codec."""

from __future__ import annotations

import pytest

from auxhil.bus.codec import Codec
from auxhil.config import Config, load_config
from auxhil.plant.plant import Plant, build_plant


@pytest.fixture(scope="module")
def config() -> Config:
    return load_config()


@pytest.fixture(scope="module")
def plant_outputs(config: Config) -> tuple[str, ...]:
    return build_plant(config).output_names


@pytest.fixture
def plant(config: Config) -> Plant:
    return build_plant(config)


@pytest.fixture
def codec(config: Config, plant_outputs: tuple[str, ...]) -> Codec:
    return Codec.from_config(config, plant_outputs)
