"""The electrical system in the plant: registry, belt, rates, scenarios."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from auxhil.config import load_config
from auxhil.devices import registry
from auxhil.plant.base import MultiRate
from auxhil.plant.plant import build_plant
from auxhil.scenario import load_scenario
from auxhil.simulate import run

SCENARIOS = Path(__file__).resolve().parents[3] / "config" / "scenarios"
ALT_SCENARIOS = ("fig6_2_alternator", "fig6_3_alternator", "alternator_current_vs_speed", "alternator_lin_setpoint")


def _alternator(plant: object) -> object:
    return next(d for d in plant.devices if d.name == "alternator")  # type: ignore[attr-defined]


def test_registered_with_its_four_sections() -> None:
    spec = next(s for s in registry() if s.name == "alternator")
    assert set(spec.sections) == {"alternator", "regulator", "battery", "loads"}


def test_plant_outputs_are_finite_and_the_crank_sees_three_times_the_torque() -> None:
    config = load_config(overrides={"belt.inertia_enabled": False})
    plant = build_plant(config, "hil")
    for _ in range(300):
        out = plant.step({"engine_speed_rpm": 1500.0, "electrical_load_w": 1200.0})
    assert all(math.isfinite(v) for v in out.values())
    alt_share = out["crank_load_torque_nm"] - sum(
        config.belt.ratio(d.belt_key) * out[d.torque_output] for d in plant.devices if d.name != "alternator"
    )
    np.testing.assert_allclose(alt_share, 3.0 * out["alt_torque_nm"], rtol=1e-9)
    assert out["alt_torque_nm"] > 1.0


@pytest.mark.parametrize(("fidelity", "h", "substeps"), [("mil", 1.6e-3, 10), ("mil", 2e-5, 1), ("hil", 1.6e-3, 1)])
def test_rates(fidelity: str, h: float, substeps: int) -> None:
    plant = build_plant(load_config(), fidelity, h)  # type: ignore[arg-type]
    alt = _alternator(plant)
    assert MultiRate.for_model(alt, h).substeps == substeps  # type: ignore[arg-type]
    if fidelity == "mil":
        assert alt.max_step_s == pytest.approx(1.6e-4)  # type: ignore[attr-defined]
    assert alt.battery_schedule(h * 1.0 / substeps).divider == round(0.016 / (h / substeps))  # type: ignore[attr-defined]


@pytest.mark.parametrize("name", ALT_SCENARIOS)
def test_bundled_scenarios_load_and_run(name: str) -> None:
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    short = dataclasses.replace(scenario, duration_s=0.3)
    result = run(short)
    assert np.isfinite(result.data).all()
    assert "alt_torque_nm" in result.columns
