"""Multi-rate and substep scheduling: counted steps and exact times."""

from __future__ import annotations

import math

import pytest

from auxhil.config import load_config
from auxhil.plant.base import MultiRate
from auxhil.plant.plant import Plant

from .toys import ViscousDevice


@pytest.mark.parametrize(("divider", "substeps"), [(1, 1), (1, 10), (4, 1), (5, 3)])
def test_multirate_counts_and_times(divider: int, substeps: int) -> None:
    h = 0.0016
    sched = MultiRate(divider, substeps)
    ticks = [k for k in range(1000) if sched.due(k)]
    assert len(ticks) == math.ceil(1000 / divider)
    times = [t for k in ticks for t in sched.substep_times(k, h)]
    hs = sched.step_of(h)
    assert hs == pytest.approx(h * divider / substeps, rel=1e-15)
    # substep start times lie on the exact grid j * hs, j = 0, 1, 2, ...
    for j, t in enumerate(times):
        assert t == pytest.approx(j * hs, abs=1e-12)


def test_plant_substeps_a_model_that_needs_a_finer_step() -> None:
    cfg = load_config()
    fine = ViscousDevice(max_step_s=0.0016 / 10)
    plant = Plant(cfg, [fine], 0.0016, "hil")
    for _ in range(7):
        plant.step({})
    assert len(fine.calls) == 70
    assert all(h == pytest.approx(0.00016) for _, h in fine.calls)
    assert fine.calls[-1][0] == pytest.approx(69 * 0.00016, abs=1e-12)


def test_plant_steps_a_slow_model_every_k_frames_and_holds_its_outputs() -> None:
    cfg = load_config()
    slow = ViscousDevice(rate_divider=4)
    plant = Plant(cfg, [slow], 0.0016, "hil")
    steps = [plant.step({})["toy_steps"] for _ in range(10)]
    assert len(slow.calls) == 3  # ticks 0, 4, 8
    assert [t for t, _ in slow.calls] == pytest.approx([0.0, 4 * 0.0016, 8 * 0.0016])
    assert all(h == pytest.approx(4 * 0.0016) for _, h in slow.calls)
    assert steps == [1, 1, 1, 1, 2, 2, 2, 2, 3, 3]


def test_time_is_tick_times_step_never_accumulated() -> None:
    cfg = load_config()
    plant = Plant(cfg, [ViscousDevice()], 0.0016, "hil")
    out = {}
    for _ in range(100_001):
        out = plant.step({})
    assert out["time_s"] == 100_000 * 0.0016  # exactly, as a product


def test_plant_steps_an_angle_bound_model_at_the_step_its_speed_allows() -> None:
    cfg = load_config()
    h = 2e-5
    toy = ViscousDevice()
    toy.max_step_angle_rad = 0.01  # rad per step
    toy.max_step_s = 1e-4  # at most 5 ticks
    plant = Plant(cfg, [toy], h, "mil")
    ratio = cfg.belt.ratio("pump")
    engine_rpm = 1000.0
    w = engine_rpm * ratio * math.pi / 30  # the toy's shaft speed, rad/s
    k = int(0.01 / (w * h))
    assert 1 < k < 5  # the test is where the angle, not the time, sets the step
    steps = [plant.step({"engine_speed_rpm": engine_rpm})["toy_steps"] for _ in range(4 * k)]
    assert [t for t, _ in toy.calls] == pytest.approx([j * k * h for j in range(4)], rel=1e-12)
    assert all(dt == pytest.approx(k * h, rel=1e-12) and w * dt <= 0.01 for _, dt in toy.calls)
    assert steps == [float(1 + j // k) for j in range(4 * k)]  # outputs held between its steps
    toy.calls.clear()
    plant.reset()
    for _ in range(10):
        plant.step({"engine_speed_rpm": 0.0})  # the belt at rest: the longest step
    assert all(dt == pytest.approx(5 * h, rel=1e-12) for _, dt in toy.calls) and len(toy.calls) == 2
