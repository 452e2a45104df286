"""N hil compressors as arrays equal N single plants stepped one by one.

Tolerance: rtol 1e-12, and an absolute floor of 1e-12 times the largest value the signal takes in the
run.  The vector kernel does the readable kernel's arithmetic (the scalar plant runs the written-out
copy, tested equal to it at 1e-12), with numpy's exp, log, cos and powers against math's (they may
differ in the last bit) and volumes from the angle-sum identities; outputs that are differences of
large terms (the indicated power at the first frames, the slip speed of a clutch) carry the terms'
rounding as an absolute error, hence the floor.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil.config import load_config
from auxhil.devices.compressor import Compressor, CompressorParams
from auxhil.devices.vector import build_vector_plant
from auxhil.plant.plant import Plant

N = 12


def _configs() -> list:
    rng = np.random.default_rng(3)
    return [load_config(None, {
        "belt.compressor_speed_ratio": float(rng.uniform(1.2, 1.8)),
        "compressor.bore_m": float(rng.uniform(0.025, 0.032)),
        "compressor.pitch_radius_m": float(rng.uniform(0.034, 0.040)),
        "compressor.cylinders": (7, 5, 6, 7)[k % 4],
        "compressor.control": ("external", "internal")[k % 2],
        "compressor.pivot": ("fixed_tdc", "centre")[(k // 2) % 2],
        "compressor.hil_friction_points": 1 + k % 3,
        "compressor.piston_clearance_m": (6e-6, 0.0, 1e-5)[k % 3],
        "compressor.clutch_torque_capacity_nm": float(rng.uniform(20.0, 60.0)),
    }) for k in range(N)]


def _single(config, h: float) -> Plant:
    return Plant(config, [Compressor(config.section("compressor", CompressorParams), "hil")], h, "hil")


def _drive(tick: int, h: float) -> dict[str, np.ndarray]:
    """A start from standstill, speeds per plant, clutch switched on and off, duty, demand, a torque limit."""
    t = tick * h
    k = np.arange(N)
    return {
        "engine_speed_rpm": (800.0 + 2500.0 * np.sin(0.7 * t + k) ** 2) * (t > 0.3 + 0.02 * k),
        "ac_clutch": (np.sin(0.9 * t + k) > -0.3).astype(float),
        "ac_duty": 0.5 + 0.5 * np.sin(1.7 * t + k),
        "ac_cooling_demand": 0.5 + 0.4 * np.sin(0.5 * t - k),
        "ac_torque_limit_nm": np.where(k % 3 == 0, 15.0 + 5.0 * np.sin(t), np.inf),
    }


def _compare(h: float, ticks: int, drive) -> None:
    configs = _configs()
    vec = build_vector_plant(configs, devices=("compressor",), step_s=h)
    singles = [_single(c, h) for c in configs]
    got: dict[str, list] = {name: [] for name in vec.output_names}
    want: dict[str, list] = {name: [] for name in vec.output_names}
    for tick in range(ticks):
        u = drive(tick, h)
        out = vec.step(u)
        refs = [p.step({name: float(v[k]) for name, v in u.items()}) for k, p in enumerate(singles)]
        for name in vec.output_names:
            got[name].append(out[name])
            want[name].append([r[name] for r in refs])
    assert set(vec.output_names) == set(singles[0].output_names)
    for name in vec.output_names:
        ref = np.array(want[name])
        assert_allclose(np.array(got[name]), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max(), err_msg=name)
    assert vec.device_faults == {"compressor": 0}


def test_n_vector_compressors_equal_n_single_plants_over_a_drive() -> None:
    _compare(load_config(None).runtime.frame_s, 2500, _drive)


def test_long_steps_cut_into_passes_equal_the_single_plants() -> None:
    """A 4 ms step at up to 7800 rpm sweeps more than 3 rad: the kernel cuts it into equal passes."""
    def fast(tick: int, h: float) -> dict[str, np.ndarray]:
        k = np.arange(N)
        return {"engine_speed_rpm": 800.0 + 7000.0 * np.sin(0.7 * tick * h + k) ** 2, "ac_clutch": np.ones(N),
                "ac_duty": 0.5 + 0.5 * np.sin(1.7 * tick * h + k)}
    _compare(0.004, 300, fast)


def test_the_drive_covers_the_branches() -> None:
    """The comparison above means something only if the drive visits each branch of the scalar model."""
    configs = _configs()
    vec = build_vector_plant(configs, devices=("compressor",))
    seen = {"rest": False, "slip": False, "locked": False, "internal": False, "limited": False}
    for tick in range(2500):
        u = _drive(tick, vec.h)
        x = vec.states[0]
        seen["rest"] |= bool((x.shaft_speed_rad_s == 0.0).any())
        seen["slip"] |= bool((~x.locked & (x.clutch > 0.0) & (x.shaft_speed_rad_s > 0.0)).any())
        seen["locked"] |= bool(x.locked.any())
        seen["internal"] |= bool((x.integrator > 0.0).any())
        out = vec.step(u)
        seen["limited"] |= bool((out["ac_stroke_command"] < 1.0).any() and (u["ac_torque_limit_nm"] < 20.0).any())
    assert all(seen.values()), seen


def test_a_non_finite_compressor_state_resets_that_plant_only() -> None:
    configs = _configs()
    vec = build_vector_plant(configs, devices=("compressor",))
    twin = build_vector_plant(configs, devices=("compressor",))
    u = {"engine_speed_rpm": np.full(N, 2000.0), "ac_clutch": np.ones(N), "ac_duty": np.full(N, 0.8)}
    for _ in range(100):
        vec.step(u)
        twin.step(u)
    vec.states[0].mass_kg[2, 5] = math.nan
    out = vec.step(u)
    ref = twin.step(u)
    assert vec.device_faults["compressor"] == 1
    assert out["ac_torque_nm"][5] == 0.0 and np.all(np.isfinite(out["ac_torque_nm"]))
    assert vec.states[0].clutch[5] == 0.0 and vec.states[0].clutch[4] == 1.0
    others = np.arange(N) != 5
    assert np.array_equal(out["ac_torque_nm"][others], ref["ac_torque_nm"][others])


@pytest.mark.parametrize("n", [1, 3])
def test_one_and_few_cylinder_banks_keep_their_inertia_harmonic(n: int) -> None:
    """For one or two pistons the inertia torque's second harmonic does not cancel (the closed form keeps it)."""
    configs = [load_config(None, {"compressor.cylinders": n, "compressor.piston_mass_kg": 0.2 + 0.1 * k})
               for k in range(3)]
    h = configs[0].runtime.frame_s
    vec = build_vector_plant(configs, devices=("compressor",))
    singles = [_single(c, h) for c in configs]
    for tick in range(600):
        u = {"engine_speed_rpm": np.full(3, 1000.0 + 2.0 * tick), "ac_clutch": np.ones(3), "ac_duty": np.ones(3)}
        out = vec.step(u)
        for k, p in enumerate(singles):
            ref = p.step({name: float(v[k]) for name, v in u.items()})
            assert_allclose(out["ac_torque_nm"][k], ref["ac_torque_nm"], rtol=1e-12, atol=1e-10)
