"""N plants as arrays equal N single plants (pump and belt; the whole plant, the alternator as arrays or looped).

Tolerance rtol 1e-12: the kernels do the scalar arithmetic operation for operation, but numpy's ``exp``
(valve and belt-filter gains) may differ from ``math.exp`` in the last bit, and that bit propagates.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil.config import load_config
from auxhil.devices.pump import PumpHil, PumpParams
from auxhil.devices.vector import ALL_DEVICES, build_vector_plant, looped_devices
from auxhil.errors import ModelError
from auxhil.plant.plant import Plant, build_plant

N = 24


def _configs(mode: str = "speed") -> list:
    rng = np.random.default_rng(7)
    configs = []
    for k in range(N):
        configs.append(load_config(None, {
            "belt.mode": mode,
            "belt.pump_speed_ratio": float(rng.uniform(1.5, 2.5)),
            "belt.speed_filter_s": float(rng.uniform(0.005, 0.05)),
            "pump.valve_time_constant_s": float(rng.uniform(0.01, 0.1)),
            "pump.relief_pressure_bar": float(rng.uniform(70.0, 110.0)),
            "pump.vanes": int(10 + (k % 3)),
            "pump.inertia_kg_m2": float(rng.uniform(1e-4, 1e-3)),
        }))
    return configs


def _single(config) -> Plant:
    pump = PumpHil(config.section("pump", PumpParams), config.inputs.pump_valve_duty)
    return Plant(config, [pump], config.runtime.frame_s, "hil")


def _inputs(tick: int, h: float, mode: str) -> dict[str, np.ndarray]:
    t = tick * h
    k = np.arange(N)
    u = {
        "engine_speed_rpm": 800.0 + 2500.0 * np.sin(0.7 * t + k) ** 2,
        "pump_valve_duty": np.clip(0.5 + 0.6 * np.sin(3.0 * t + 0.3 * k), -0.1, 1.1),  # out of range: clamped
        "steering_torque_nm": 6.0 * np.sin(1.3 * t - k),
    }
    if mode == "torque":
        u["engine_torque_nm"] = 5.0 + 3.0 * np.cos(t + k)
    return u


def test_torque_mode_is_refused_it_has_the_engine_model() -> None:
    with pytest.raises(ModelError, match=r"belt\.mode: expected 'speed'"):
        build_vector_plant(_configs("torque"))


@pytest.mark.parametrize("mode", ["speed"])
def test_n_vector_plants_equal_n_single_plants(mode: str) -> None:
    configs = _configs(mode)
    vec = build_vector_plant(configs)
    singles = [_single(c) for c in configs]
    h = vec.h
    for tick in range(800):
        u = _inputs(tick, h, mode)
        if tick == 400:  # one plant gets a non-finite torque input: its default is used, as in the single plant
            u["steering_torque_nm"][3] = math.nan
        out = vec.step(u)
        for k, plant in enumerate(singles):
            ref = plant.step({name: float(v[k]) for name, v in u.items()})
            for name in vec.output_names:
                assert_allclose(out[name][k], ref[name], rtol=1e-12, atol=1e-12, err_msg=f"{name} {k} {tick}")
    assert vec.clamped["pump_valve_duty"] == sum(p.counters.clamped.get("pump_valve_duty", 0) for p in singles)
    assert vec.non_finite_inputs == {"steering_torque_nm": 1}


def test_a_non_finite_pump_state_resets_that_plant_only() -> None:
    configs = _configs()
    vec = build_vector_plant(configs)
    u = _inputs(0, vec.h, "speed")
    vec.step(u)
    vec.states[0][5] = math.inf
    out = vec.step(u)
    assert vec.device_faults["pump"] == 1
    assert out["pump_torque_nm"][5] == 0.0 and np.all(np.isfinite(out["pump_torque_nm"]))
    assert vec.states[0][5] == vec.devices[0].initial_state()[5]
    assert np.all(out["pump_torque_nm"][np.arange(N) != 5] > 0.0)


def test_unknown_devices_are_refused() -> None:
    with pytest.raises(ModelError, match=r"expected device names \(compressor, alternator, pump\), but got fan"):
        build_vector_plant(_configs()[:2], devices=("pump", "fan"))


@pytest.mark.parametrize("looped", [(), ("alternator",)])
def test_the_whole_plant_equals_single_plants(looped: tuple[str, ...]) -> None:
    """Every device as arrays (or the alternator as N scalar models inside the same step, ``looped``): every
    output of every plant equals ``build_plant``'s: rtol 1e-12, with an absolute 1e-9 for the quantities
    passing through zero (the compressor kernel's tolerance, see tests/devices/test_compressor_vector.py;
    the alternator's, tests/devices/alternator/test_vector_alternator.py); a looped alternator's own outputs
    bit for bit (the same scalar code on the same inputs)."""
    rng = np.random.default_rng(11)
    configs = [load_config(None, {
        "belt.alternator_speed_ratio": float(rng.uniform(2.5, 3.2)),
        "belt.compressor_speed_ratio": float(rng.uniform(1.3, 1.7)),
        "alternator.inertia_kg_m2": float(rng.uniform(0.002, 0.003)),
        "compressor.bore_m": float(rng.uniform(0.026, 0.031)),
        "battery.initial_soc": float(rng.uniform(0.2, 0.95)),
    }) for _ in range(4)]
    vec = build_vector_plant(configs, devices=ALL_DEVICES, looped=looped)
    assert looped_devices(vec) == list(looped)
    singles = [build_plant(c) for c in configs]
    assert vec.output_names == singles[0].output_names
    k = np.arange(4)
    for tick in range(600):
        t = tick * vec.h
        u = {"engine_speed_rpm": 900.0 + 2000.0 * np.sin(0.8 * t + k) ** 2, "ac_clutch": np.ones(4),
             "ac_duty": np.full(4, 0.6), "electrical_load_w": 600.0 + 400.0 * np.sin(2.0 * t + k),
             "pump_valve_duty": np.full(4, 0.5), "steering_torque_nm": 4.0 * np.sin(t - k)}
        out = vec.step(u)
        refs = [plant.step({name: float(v[i]) for name, v in u.items()}) for i, plant in enumerate(singles)]
        for name in vec.output_names:
            ref = [r[name] for r in refs]
            if looped and name.startswith(("alt_", "battery_")):
                assert out[name].tolist() == ref, name
            else:
                assert_allclose(out[name], ref, rtol=1e-12, atol=1e-9, err_msg=f"{name} {tick}")
