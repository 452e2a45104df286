"""Clutch, stroke characteristic, internal fluid-power control and the torque limit (hil)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from .compressor_helpers import inputs, model, run, shaft_speed

FRAME = 0.0016


def _settled_torque(c, x, u, seconds: float = 6.0, window: float = 1.0):  # type: ignore[no-untyped-def]
    """Run ``seconds``; mean torque (and outputs) over the last ``window`` s."""
    n = round(seconds / FRAME)
    x, y = run(c, x, u, FRAME, n)
    tail = slice(n - round(window / FRAME), n)
    return x, {k: float(v[tail].mean()) for k, v in y.items()}


def test_full_stroke_at_1800_rpm_is_a_plausible_car_compressor_torque() -> None:
    """Thesis 6.3: 'the maximum torque, usually about 20 Nm'; a 162 cm^3 compressor at 3 -> 17 bar."""
    c = model("hil")
    _, y = _settled_torque(c, c.initial_state(), inputs(shaft_speed(1800), duty=1.0))
    assert 8.0 < y["ac_torque_nm"] < 20.0
    assert y["ac_stroke"] == pytest.approx(1.0, abs=1e-3)


def test_mean_torque_rises_with_the_stroke_command() -> None:
    c = model("hil")
    duties = [0.0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    torques = []
    for d in duties:
        _, y = _settled_torque(c, c.initial_state(), inputs(shaft_speed(1800), duty=d), seconds=5.0)
        torques.append(y["ac_torque_nm"])
    t = np.array(torques)
    assert np.all(np.diff(t) >= -1e-3 * t.max())  # non-decreasing over the whole characteristic
    active = (np.array(duties) >= 0.3) & (np.array(duties) <= 0.8)  # where the characteristic rises
    assert np.all(np.diff(t[active]) > 0.05 * t.max())


def test_open_clutch_takes_no_torque_and_delivers_nothing() -> None:
    c = model("hil")
    x, y = run(c, c.initial_state(), inputs(shaft_speed(2000), clutch=0.0, duty=1.0), FRAME, 500)
    assert np.all(y["ac_torque_nm"] == 0.0)
    assert np.all(y["ac_mass_flow_kg_s"] == 0.0)
    assert x.shaft_speed_rad_s == 0.0


def test_clutch_engagement_slips_within_capacity_then_locks_and_release_drops_torque() -> None:
    c = model("hil")
    p = c.params
    w = shaft_speed(1800)
    x, y = run(c, c.initial_state(), inputs(w, duty=1.0), FRAME, round(1.0 / FRAME))
    assert y["ac_torque_nm"].max() <= p.clutch_torque_capacity_nm + 1e-9
    # the armature slips up to pulley speed within a few engagement times, then stays locked
    locked_at = np.argmax(np.isclose(y["ac_shaft_speed_rpm"], w * 60 / (2 * math.pi)))
    assert 0 < locked_at * FRAME < 4 * p.clutch_engage_s
    assert x.locked
    # the slip phase takes the armature's kinetic energy plus the load: torque impulse >= J w
    impulse = float(np.sum(y["ac_torque_nm"][: locked_at + 1]) * FRAME)
    assert impulse >= p.shaft_inertia_kg_m2 * w
    # release: the torque is gone once the clutch capacity has ramped down
    x, y = run(c, x, inputs(w, clutch=0.0, duty=1.0), FRAME, round(1.0 / FRAME))
    gone = round(p.clutch_engage_s / FRAME) + 1
    assert np.all(y["ac_torque_nm"][gone:] == 0.0)
    assert y["ac_shaft_speed_rpm"][-1] < y["ac_shaft_speed_rpm"][0]


def test_swash_angle_follows_its_command_with_the_time_constant() -> None:
    c = model("hil", duty_points=[0.0, 1.0], stroke_points=[0.0, 1.0])
    w = shaft_speed(1800)
    tau = c.params.swash_time_constant_s
    _, y = run(c, c.running_state(0.0, w), inputs(w, duty=1.0), FRAME, round(tau / FRAME) + 1)
    alpha_max = c.params.max_swash_angle_deg
    np.testing.assert_allclose(y["ac_swash_angle_deg"][-1], alpha_max * (1 - math.exp(-1)), rtol=0.01)


def _internal(**over: object):  # type: ignore[no-untyped-def]
    return model("hil", control="internal", **over)


def test_internal_control_tracks_cooling_capacity_and_a_demand_step_raises_torque() -> None:
    c = _internal()
    w = shaft_speed(1000)
    x, low = _settled_torque(c, c.initial_state(), inputs(w, demand=0.3))
    x, high = _settled_torque(c, x, inputs(w, demand=0.7))
    for demand, y in ((0.3, low), (0.7, high)):
        np.testing.assert_allclose(y["ac_cooling_capacity_w"], demand * c.max_cooling_capacity_w, rtol=0.01)
    assert high["ac_torque_nm"] > low["ac_torque_nm"] + 1.0


def test_internal_control_higher_engine_speed_at_constant_demand_lowers_torque() -> None:
    """Thesis 6.3: the same cooling capacity (fluid power) at a higher speed needs a smaller stroke."""
    c = _internal()
    x, slow = _settled_torque(c, c.initial_state(), inputs(shaft_speed(1000), demand=0.5))
    x, fast = _settled_torque(c, x, inputs(shaft_speed(2500), demand=0.5))
    np.testing.assert_allclose(fast["ac_cooling_capacity_w"], slow["ac_cooling_capacity_w"], rtol=0.01)
    assert fast["ac_torque_nm"] < 0.8 * slow["ac_torque_nm"]
    assert fast["ac_stroke"] < slow["ac_stroke"]


@pytest.mark.parametrize("control", ["internal", "external"])
@pytest.mark.parametrize("limit", [3.0, 6.0, 9.0])
def test_torque_limit_caps_the_mean_torque(control: str, limit: float) -> None:
    c = model("hil", control=control)
    w = shaft_speed(800)  # idle: full demand needs full stroke (control_reference_speed_rpm)
    _, free = _settled_torque(c, c.initial_state(), inputs(w, duty=1.0, demand=1.0))
    _, capped = _settled_torque(c, c.initial_state(), inputs(w, duty=1.0, demand=1.0, limit=limit))
    assert free["ac_torque_nm"] > limit
    assert capped["ac_torque_nm"] <= limit * 1.005
    assert capped["ac_torque_nm"] >= limit * 0.97  # the limit caps, it does not switch the compressor off


def test_limit_above_the_maximum_changes_nothing() -> None:
    c = model("hil")
    w = shaft_speed(1800)
    _, free = _settled_torque(c, c.initial_state(), inputs(w, duty=1.0), seconds=3.0)
    _, high = _settled_torque(c, c.initial_state(), inputs(w, duty=1.0, limit=100.0), seconds=3.0)
    assert high["ac_torque_nm"] == free["ac_torque_nm"]


@pytest.mark.parametrize("engine_rpm", [1300.0, 2300.0, 4100.0])
def test_torque_limit_holds_between_the_table_speeds(engine_rpm: float) -> None:
    """The mean-torque table is interpolated in speed (piston inertia changes the friction)."""
    c = model("hil")
    _, capped = _settled_torque(c, c.initial_state(), inputs(shaft_speed(engine_rpm), duty=1.0, limit=7.0))
    assert 7.0 * 0.97 <= capped["ac_torque_nm"] <= 7.0 * 1.005


def test_torque_limit_step_from_above_is_followed_with_the_swash_lag() -> None:
    """The command drops at once; the angle, and with it the torque, follows with tau."""
    c = model("hil")
    w = shaft_speed(1800)
    x, _ = _settled_torque(c, c.initial_state(), inputs(w, duty=1.0), seconds=4.0)
    tau = c.params.swash_time_constant_s
    limit = 6.0
    _, y = run(c, x, inputs(w, duty=1.0, limit=limit), FRAME, round(5 * tau / FRAME))
    window = round(0.1 / FRAME)  # 0.1 s means: a dozen revolutions, no ripple left
    means = np.convolve(y["ac_torque_nm"], np.ones(window) / window, mode="valid")
    excess = means - limit
    assert excess[0] > 0.5 * limit  # it starts well above the limit ...
    assert np.all(means >= limit * 0.99)  # ... falls without undershooting the limit ...
    at_3tau = excess[round(3 * tau / FRAME) - window // 2]
    assert at_3tau <= 0.08 * excess[0]  # ... 95 % of the way after 3 tau (first order: e^-3 = 5 %)
    assert abs(excess[-1]) <= 0.01 * limit + 0.01 * excess[0]


def test_the_torque_table_stored_between_processes_is_the_computed_one(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    first = model(losses=True)  # computes and stores it
    assert list((tmp_path / "cache").glob("compressor-torque-table-*.json"))
    again = model(losses=True)  # reads it
    computed = again._torque_table()
    for c in (first, again):
        assert [c._stroke_grid, c._table_speeds, c._table_rows] == computed
        assert c._table_max_nm == max(max(row) for row in computed[2])
    other = model(losses=True, torque_table_points=11)  # other parameters: another entry
    assert len(other._stroke_grid) == 11 and other._table_rows == other._torque_table()[2]
