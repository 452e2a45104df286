"""The plant's guards: inputs clamped and counted, faulted devices reset, outputs always finite."""

from __future__ import annotations

import math

import pytest

from auxhil.config import load_config
from auxhil.plant.plant import STATE_CHECK_TICKS, Plant

from .toys import HiddenNanDevice, NanAtDevice, ViscousDevice


def test_non_finite_output_resets_the_device_and_the_others_keep_running() -> None:
    cfg = load_config()
    bad = NanAtDevice({3}, belt_key="pump", name="bad")
    good = ViscousDevice(belt_key="alternator", name="good")
    plant = Plant(cfg, [bad, good], 0.0016, "hil")
    rows = [plant.step({"engine_speed_rpm": 1000.0}) for _ in range(6)]
    assert all(math.isfinite(v) for row in rows for v in row.values())
    assert plant.counters.device_faults == {"bad": 1}
    assert [r["bad_steps"] for r in rows] == [1, 2, 0, 1, 2, 3]  # reset to the initial state at step 3
    assert [r["good_steps"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert rows[2]["pump_torque_nm"] == 0.0  # idle output while faulted


def test_out_of_range_and_non_finite_inputs_are_clamped_or_replaced_and_counted() -> None:
    cfg = load_config()
    plant = Plant(cfg, [ViscousDevice()], 0.0016, "hil")
    u = plant.complete_inputs({"engine_speed_rpm": 1e9, "ac_duty": -0.5, "electrical_load_w": float("nan"),
                               "ac_torque_limit_nm": float("inf")})
    assert u["engine_speed_rpm"] == 8000.0
    assert u["ac_duty"] == 0.0
    assert u["electrical_load_w"] == cfg.inputs.electrical_load_w
    assert u["ac_torque_limit_nm"] == math.inf  # "no limit" is a legal value
    assert plant.counters.clamped == {"engine_speed_rpm": 1, "ac_duty": 1}
    assert plant.counters.non_finite_inputs == {"electrical_load_w": 1}


@pytest.mark.parametrize("position", [0, 1, 2])
@pytest.mark.parametrize("divider", [1, 3])
def test_a_non_finite_state_the_outputs_hide_is_found_within_the_check_period(position: int, divider: int) -> None:
    """Each device's whole state is checked once every STATE_CHECK_TICKS of its runs (one device per tick)."""
    cfg = load_config()
    devices: list = [ViscousDevice(belt_key="pump", name=f"ok{i}") for i in range(2)]
    devices.insert(position, HiddenNanDevice(5, belt_key="alternator", name="hidden", rate_divider=divider))
    plant = Plant(cfg, devices, 0.0016, "hil")
    runs = 0
    for tick in range(divider * (5 + 2 * STATE_CHECK_TICKS)):
        plant.step({"engine_speed_rpm": 1000.0})
        if tick % divider == 0:
            runs += 1
        if plant.counters.device_faults:
            break
    assert plant.counters.device_faults == {"hidden": 1}
    assert 5 <= runs < 5 + STATE_CHECK_TICKS  # found within one check period after it turned NaN


def _reference_inputs(blank: dict, limits: dict, given: dict, clamped: dict, non_finite: dict) -> dict:
    """The guard's contract written plainly: every given value checked at every step."""
    u = dict(blank)
    for name, value in given.items():
        lo, hi = limits[name]
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (v > 0 and math.isinf(hi))):
            non_finite[name] = non_finite.get(name, 0) + 1
        elif v < lo or v > hi:
            clamped[name] = clamped.get(name, 0) + 1
            u[name] = lo if v < lo else hi
        else:
            u[name] = v
    return u


def test_repeated_and_changing_inputs_are_checked_and_counted_at_every_step() -> None:
    """A value that stays out of range or non-finite is counted at every step it is given, a name no
    longer given is back at its default, and neither depends on the order of the names."""
    cfg = load_config()
    plant = Plant(cfg, [ViscousDevice()], 0.0016, "hil")
    blank = plant.complete_inputs({})
    limits = {"engine_speed_rpm": (0.0, 8000.0), "ac_duty": (0.0, 1.0), "electrical_load_w": (0.0, 5000.0),
              "ac_torque_limit_nm": (0.0, math.inf)}
    nan, inf = float("nan"), float("inf")
    steps = [
        {"engine_speed_rpm": 900.0, "ac_duty": 0.5, "electrical_load_w": 600.0},
        {"engine_speed_rpm": 900.0, "ac_duty": 0.5, "electrical_load_w": 600.0},
        {"engine_speed_rpm": 1e9, "ac_duty": 0.5, "electrical_load_w": 600.0},
        {"engine_speed_rpm": 1e9, "ac_duty": 0.5, "electrical_load_w": 600.0},  # still clamped: counted again
        {"engine_speed_rpm": 1e9, "ac_duty": 0.5, "electrical_load_w": nan},
        {"engine_speed_rpm": 1e9, "ac_duty": 0.5, "electrical_load_w": nan},  # still NaN: counted again
        {"engine_speed_rpm": 1000.0, "ac_duty": -1.0, "electrical_load_w": 700.0},
        {"ac_duty": -1.0, "engine_speed_rpm": 1000.0, "electrical_load_w": 700.0},  # another order
        {"ac_duty": 0.25, "engine_speed_rpm": 1000.0},  # a name no longer given: its default again
        {"ac_duty": 0.25, "engine_speed_rpm": 1000.0, "ac_torque_limit_nm": inf},
        {"ac_duty": 0.25, "engine_speed_rpm": 1000.0, "ac_torque_limit_nm": inf},
        {"ac_duty": 1, "engine_speed_rpm": 1000, "ac_torque_limit_nm": -inf},  # ints; -inf is not finite
        {"ac_duty": 1, "engine_speed_rpm": 1000, "ac_torque_limit_nm": -inf},
        {},
    ]
    clamped: dict = {}
    non_finite: dict = {}
    for i, given in enumerate(steps):
        u = plant.complete_inputs(given)
        want = _reference_inputs(blank, limits, given, clamped, non_finite)
        assert u == want, f"step {i}"
        assert all(type(v) is float for v in u.values())
        u["engine_speed_rpm"] = -1.0  # the caller's copy: changing it changes nothing in the guard
    assert plant.counters.clamped == clamped == {"engine_speed_rpm": 4, "ac_duty": 2}
    assert plant.counters.non_finite_inputs == non_finite == {"electrical_load_w": 2, "ac_torque_limit_nm": 2}
