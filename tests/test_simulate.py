"""Offline simulation: vectorised inputs identical to the scalar series, the plot's envelope exact."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from auxhil.plant.plant import build_plant
from auxhil.scenario import PiecewiseLinear, scenario_from_data
from auxhil.simulate import envelope, input_table, run_plant

SERIES = {
    "ramp": PiecewiseLinear((0.0, 0.3, 1.0), (800.0, 3000.0, 1500.0)),
    "step": PiecewiseLinear((0.0, 0.5, 0.5, 0.9), (0.0, 0.0, 1.0, 0.25)),
    "late": PiecewiseLinear((0.2, 0.4), (1.0, -3.0)),
    "constant": PiecewiseLinear.constant(0.7),
}


def test_the_input_table_is_the_scalar_series_value_for_value() -> None:
    h = 0.0016
    times = np.arange(0, 700) * h  # through every breakpoint, the step at 0.5 and past the last point
    extra = np.array([0.0, 0.2, 0.3, 0.5, 0.9, 1.0, -1.0, 5.0])
    for t in (times, extra):
        table = input_table(SERIES, t)
        expected = [[s.at(float(x)) for s in SERIES.values()] for x in t]
        assert table == expected  # exact: the same operations in float64


def test_a_simulation_steps_the_plant_with_the_scenario_inputs() -> None:
    sc = scenario_from_data({"duration_s": 0.2, "inputs": {
        "engine_speed_rpm": [[0, 800], [0.2, 2400]], "ac_clutch": [[0, 0], [0.05, 0], [0.05, 1]],
        "steering_torque_nm": [[0, 0], [0.2, 5]]}})
    plant = build_plant(sc.config)
    result = run_plant(plant, sc)
    manual = build_plant(sc.config)
    rows = []
    for tick in range(result.data.shape[0]):
        out = manual.step(sc.inputs_at(tick * manual.h))
        rows.append([out[c] for c in result.columns])
    assert_array_equal(result.data, np.asarray(rows))


def test_the_envelope_keeps_each_bucket_minimum_and_maximum_in_time_order() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(10_007) * 0.001
    y = rng.normal(size=t.size)
    keep = envelope(t, 100)
    tk, yk = keep(y)
    k = t.size // 100
    blocks = y[: 100 * k].reshape(100, k)
    assert_array_equal(yk[0:200:2], np.where(blocks.argmin(1) < blocks.argmax(1), blocks.min(1), blocks.max(1)))
    assert_array_equal(np.sort(yk[:200].reshape(100, 2), axis=1), np.column_stack([blocks.min(1), blocks.max(1)]))
    assert np.all(np.diff(tk) > 0)  # time order kept
    assert_array_equal(yk[200:], y[100 * k:])  # the remainder whole
    assert tk[0] >= t[0] and tk[-1] == t[-1]


def test_a_short_series_is_plotted_whole() -> None:
    t = np.arange(150.0)
    y = np.sin(t)
    tk, yk = envelope(t, 100)(y)
    assert tk is t and yk is y


def test_inputs_beyond_their_range_are_clamped_and_counted_as_the_plant_guards_them() -> None:
    """A chunk of inputs that all lie within their ranges reaches the plant as checked; one with a
    value beyond (a series built past the scenario's checks, or an interpolation rounding past a
    range's end) goes through the plant's guard: clamped and counted at every step, NaN replaced."""
    sc = scenario_from_data({"duration_s": 0.016, "inputs": {"engine_speed_rpm": 1000.0}})
    h = 0.0016
    beyond = dataclasses.replace(sc, inputs={
        "engine_speed_rpm": PiecewiseLinear((0.0,), (9000.0,)),  # the range ends at 8000 rpm
        "pump_valve_duty": PiecewiseLinear((0.0, 0.008), (0.5, float("nan"))),
    })
    plant = build_plant(sc.config, step_s=h)
    result = run_plant(plant, beyond)
    assert plant.counters.clamped == {"engine_speed_rpm": 10}
    assert plant.counters.non_finite_inputs == {"pump_valve_duty": 10}  # NaN, and so is every value towards it
    assert_array_equal(result.column("engine_speed_rpm")[1:], 8000.0)  # the belt reaches the clamped speed
    inside = build_plant(sc.config, step_s=h)
    run_plant(inside, sc)
    assert inside.counters.clamped == {} and inside.counters.non_finite_inputs == {}


class _ColumnMajorSink:
    """A sink whose array is not C-contiguous: the rows go in by plain assignment."""

    def __init__(self) -> None:
        self.data: np.ndarray | None = None
        self.filled_rows: list[int] = []

    def open(self, columns: tuple[str, ...], units: tuple[str, ...], n_rows: int) -> np.ndarray:
        self.data = np.empty((n_rows, len(columns)), dtype=float, order="F")
        return self.data

    def filled(self, rows: int) -> None:
        self.filled_rows.append(rows)


def test_the_rows_are_the_same_in_a_packed_and_in_a_column_major_array() -> None:
    sc = scenario_from_data({"duration_s": 0.1, "inputs": {"engine_speed_rpm": [[0, 900], [0.1, 2500]],
                                                           "ac_clutch": 1}})
    packed = run_plant(build_plant(sc.config), sc, every=3)
    sink = _ColumnMajorSink()
    plain = run_plant(build_plant(sc.config), sc, every=3, sink=sink)
    assert sink.data is not None and not sink.data.flags.c_contiguous
    assert packed.data.shape == (21, len(packed.columns))  # 63 steps, every third row kept
    assert_array_equal(plain.data, packed.data)
    assert sink.filled_rows == [21]
    assert np.all(np.isfinite(packed.data))
    # each row at its place with its columns: step 3k at t = 3k h, the engine at the ramp's 900 + 16 000 t rpm
    t = 3 * 0.0016 * np.arange(21)
    assert_allclose(packed.column("time_s"), t, rtol=1e-12, atol=1e-15)
    assert_allclose(packed.column("engine_speed_rpm"), 900.0 + 16_000.0 * t, rtol=1e-12)
