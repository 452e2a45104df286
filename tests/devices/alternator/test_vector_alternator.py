"""N hil electrical systems as arrays equal N scalar ``AlternatorModel`` steps, over drives that take every branch.

Tolerance rtol 1e-12 with an absolute 1e-9 (for quantities passing through zero): the kernel does the
scalar arithmetic operation for operation, but numpy's log, sqrt, tanh, exp and ``**`` may differ from
``math``'s in the last bit, and that bit propagates through the B+ node and the regulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from auxhil.config import load_config
from auxhil.devices.alternator import build, max_rotor_speed_rad_s, params_from_config
from auxhil.devices.alternator.vector import VectorAlternatorHil
from auxhil.errors import ModelError
from auxhil.plant.base import SHAFT_ACCEL, SHAFT_SPEED

N = 12


def _configs() -> list:
    """Parameter points that move what the drive exercises: small batteries (the state of charge reaches
    both ends of the OCV table and its clamps), a fast battery step, small heat capacities (the windings
    heat within the run), a narrow set-point range (requests get clamped), a short LIN timeout, linear and
    saturating fields, plants without a thermal section or losses."""
    rng = np.random.default_rng(3)
    configs = []
    for k in range(N):
        ov = {
            "belt.alternator_speed_ratio": float(rng.uniform(2.5, 3.2)),
            "battery.capacity_ah": 1.0 if k % 3 == 0 else float(rng.uniform(20.0, 90.0)),
            "battery.initial_soc": [1.0, 0.01, 0.3, 0.6][k % 4],
            "battery.initial_polarization_v": float(rng.uniform(-0.2, 0.2)),
            "battery.step_s": [0.016, 0.0016, 0.008][k % 3],
            "regulator.setpoint_max_v": 15.0 if k % 2 else 16.0,
            "regulator.lin_timeout_s": 0.3 + 0.1 * (k % 3),
            "regulator.electrical_flag_delay_s": 0.05,
            "alternator.thermal.stator_heat_capacity_j_k": 10.0 + 5.0 * k,
            "alternator.thermal.rotor_heat_capacity_j_k": 10.0 + 3.0 * k,
            "alternator.thermal.diode_heat_capacity_j_k": 1.0 + k,
            "alternator.thermal.initial_temp_c": float(rng.uniform(-30.0, 90.0)),
        }
        if k == 4:
            ov["alternator.field_saturation_current_a"] = None
        if k == 5:
            ov["alternator.thermal"] = None
        if k == 7:
            ov["alternator.losses"] = None
        configs.append(load_config(None, ov))
    return configs


def _inputs(tick: int, h: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Steps in load (to 0 W and beyond the machine's output), set-point changes (out of a narrow range
    too), LRC on and off, excitation limits, LIN timeouts, rotor speeds from standstill across cut-in."""
    t = tick * h
    k = np.arange(N)
    phase = (tick // 150 + k) % 4
    u = {
        "electrical_load_w": np.choose(phase, [0.0, 800.0, 3500.0, 1600.0]) + 50.0 * k,
        "alternator_setpoint_v": np.choose((tick // 200 + k) % 4, [14.3, 15.6, 12.0, 13.85]),
        "alternator_lrc_s": np.where((tick // 300 + k) % 2 == 0, 0.0, 0.4 + 0.1 * k),
        "alternator_exc_limit_a": np.where(k % 3 == 0, 1.5 + 0.2 * k, 7.5),
        "alternator_lin_age_s": np.where((tick // 250 + k) % 3 == 2, (tick % 250) * h * 4.0, 0.0),
        "alternator_lrc_cutoff_rpm": np.full(N, 3000.0),
        "underhood_temp_c": 25.0 + 10.0 * np.sin(0.5 * t + k),
    }
    rotor_rpm = np.maximum(0.0, 6000.0 * np.sin(0.6 * t + 0.5 * k) ** 2 - 300.0 + 8000.0 * (k % 2) * (t > 1.0))
    return u, rotor_rpm * (math.pi / 30.0)


def test_n_vector_alternators_equal_n_scalar_models() -> None:
    configs = _configs()
    h = configs[0].runtime.frame_s
    models = [build(c, "hil") for c in configs]
    vec = VectorAlternatorHil([params_from_config(c) for c in configs],
                              [max_rotor_speed_rad_s(c.belt.alternator_speed_ratio) for c in configs])
    xs = [m.initial_state() for m in models]
    xv = vec.initial_state()
    seen: dict[str, set[float]] = {}
    soc_range = (1.0, 0.0)
    for tick in range(1500):
        u, w = _inputs(tick, h)
        u[SHAFT_ACCEL] = np.zeros(N)
        xv, yv = vec.step(h, xv, u, w)
        ys = []
        for k, m in enumerate(models):
            uk = {name: float(v[k]) for name, v in u.items()}
            uk[SHAFT_SPEED] = float(w[k])
            xs[k], yk = m.step(tick * h, h, xs[k], uk)
            ys.append(yk)
        for name in vec.outputs:
            assert_allclose(yv[name], [yk[name] for yk in ys], rtol=1e-12, atol=1e-9, err_msg=f"{name} {tick}")
        soc_range = (min(soc_range[0], yv["battery_soc"].min()), max(soc_range[1], yv["battery_soc"].max()))
        for name in ("alt_flag_electrical", "alt_flag_mechanical", "alt_flag_lin_timeout", "alt_flag_exc_limit"):
            seen.setdefault(name, set()).update(yv[name].tolist())
    # the drive took the branches it is meant to: every flag both ways, clamped requests, a full and an
    # empty battery, the bridge off (standstill) and on, windings well away from their initial temperature
    assert all(v == {0.0, 1.0} for v in seen.values()), seen
    assert yv["alt_setpoint_clamps"].max() > 0
    assert soc_range == (0.0, 1.0)
    t0 = np.array([c.section("alternator", type(models[0].params.machine)).initial_temp_c for c in configs])
    assert np.abs(yv["alt_stator_temp_c"] - t0).max() > 20.0


def test_a_non_finite_plant_is_reset_alone() -> None:
    configs = _configs()[:3]
    vec = VectorAlternatorHil([params_from_config(c) for c in configs],
                              [max_rotor_speed_rad_s(c.belt.alternator_speed_ratio) for c in configs])
    x = vec.initial_state()
    x.x[1, 1] = math.inf
    assert vec.finite(x).tolist() == [True, False, True]
    assert np.array_equal(vec.reset_where(~vec.finite(x), x).x, vec.initial_state().x)


def test_mismatched_lengths_are_refused() -> None:
    c = load_config(None)
    with pytest.raises(ModelError, match="expected one rotor speed limit per plant"):
        VectorAlternatorHil([params_from_config(c)], [])
