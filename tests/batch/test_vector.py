"""Scenario sweeps in chunks on the vector plant give the rows of the single-plant tasks.

Tolerance: the vector kernels equal the scalar plants to rtol 1e-12 (absolute 1e-9 where a signal passes
through zero, tests/plant/test_vector.py); the mean here is a compensated running sum, numpy's a pairwise
one, so the means agree to rtol 1e-12 of the largest |value| as well.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from auxhil.batch.sweep import load_sweep
from auxhil.batch.tasks import Task, run_task
from auxhil.batch.vector import ChunkTask, chunk_sizes, run_chunk, run_unit, single_count
from auxhil.errors import ConfigError


def test_chunks_are_even_at_most_the_size_and_two_or_more() -> None:
    assert chunk_sizes(1, 512) == [1]
    assert chunk_sizes(2, 512) == [1, 1]
    assert chunk_sizes(40, 512) == [20, 20]
    assert chunk_sizes(1025, 512) == [342, 342, 341]
    assert chunk_sizes(7, 1) == [1] * 7


def _scenario(tmp_path: Path, name: str, extra: dict[str, Any] | None = None) -> Path:
    """0.4 s of a drive that moves every device: engine speed ramps, clutch, load and steering steps,
    a LIN set-point change."""
    path = tmp_path / name
    path.write_text(yaml.safe_dump({
        "duration_s": 0.4,
        "inputs": {
            "engine_speed_rpm": [[0.0, 800.0], [0.2, 3000.0], [0.4, 1500.0]],
            "ac_clutch": [[0.0, 0.0], [0.05, 1.0]],
            "ac_duty": 0.7,
            "electrical_load_w": [[0.0, 400.0], [0.15, 400.0], [0.16, 2500.0]],
            "alternator_setpoint_v": [[0.0, 14.3], [0.25, 14.3], [0.26, 13.2]],
            "steering_torque_nm": [[0.0, 0.0], [0.1, 5.0], [0.3, -4.0]],
        },
        **(extra or {}),
    }))
    return path


def _sweep(tmp_path: Path, scenarios: list[str], points: int, chunk: int | None = None) -> Path:
    options: dict[str, Any] = {} if chunk is None else {"chunk_points": chunk}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({
        "scenarios": scenarios,
        "lhs": {"points": points, "seed": 4, "params": {
            "alternator.stator_resistance_ohm": [0.015, 0.03], "battery.initial_soc": [0.2, 0.95],
            "compressor.bore_m": [0.026, 0.031], "pump.relief_pressure_bar": [70.0, 110.0],
            "belt.alternator_speed_ratio": [2.5, 3.2]}},
        **({"options": options} if options else {}),
    }))
    return path


def _close(a: float, b: float, scale: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= 1e-12 * abs(b) + 1e-9 + 1e-12 * scale


def test_a_chunk_gives_the_rows_of_its_single_tasks(tmp_path: Path) -> None:
    _scenario(tmp_path, "drive.yaml")
    sweep = load_sweep(_sweep(tmp_path, ["drive.yaml"], 12))
    units = sweep.tasks()
    assert [type(u) for u in units] == [ChunkTask, ChunkTask] and single_count(units) == 12
    assert [t.index for u in units if isinstance(u, ChunkTask) for t in u.members] == list(range(12))
    for unit in units:
        assert isinstance(unit, ChunkTask)
        outcome = run_chunk(unit)
        assert [i for i, _ in outcome.parts] == [t.index for t in unit.members]
        for task, (_, rows) in zip(unit.members, outcome.parts):
            ref = run_task(task).rows
            assert [(r["signal"], r["unit"], r["samples"], r["point"], r["status"]) for r in rows] == \
                [(r["signal"], r["unit"], r["samples"], r["point"], r["status"]) for r in ref]
            assert all(r[k] == q[k] for r, q in zip(rows, ref) for k in sweep.params)
            for r, q in zip(rows, ref):
                scale = max(abs(q["min"]), abs(q["max"]))
                for col in ("mean", "min", "max", "final"):
                    assert _close(r[col], q[col], scale), (task.point_index, r["signal"], col, r[col], q[col])


def test_mil_faulted_or_chunk_size_one_sweeps_run_point_by_point(tmp_path: Path) -> None:
    _scenario(tmp_path, "mil.yaml", {"fidelity": "mil", "duration_s": 0.01})
    _scenario(tmp_path, "hil.yaml", {"duration_s": 0.01})
    sweep = load_sweep(_sweep(tmp_path, ["mil.yaml", "hil.yaml"], 4))
    kinds = [(type(u).__name__, Path(u.path).name) for u in sweep.tasks()]
    assert kinds == [("ChunkTask", "hil.yaml")] * 2 + [("Task", "mil.yaml")] * 4
    assert all(isinstance(u, Task) for u in load_sweep(_sweep(tmp_path, ["hil.yaml"], 4, chunk=1)).tasks())


def test_a_chunk_the_vector_plant_cannot_take_runs_its_points_alone(tmp_path: Path) -> None:
    # torque mode (the engine model) is not vectorised: the chunk steps each point's own plant
    _scenario(tmp_path, "torque.yaml", {"duration_s": 0.01, "overrides": {"belt.mode": "torque"}})
    sweep = load_sweep(_sweep(tmp_path, ["torque.yaml"], 4))
    unit = sweep.tasks()[0]
    assert isinstance(unit, ChunkTask)
    outcome = run_unit(unit)
    assert [rows for _, rows in outcome.parts] == [run_task(t).rows for t in unit.members]


def test_a_refused_chunk_gives_each_point_an_error_row(tmp_path: Path) -> None:
    path = _scenario(tmp_path, "gone.yaml", {"duration_s": 0.01})
    sweep = load_sweep(_sweep(tmp_path, ["gone.yaml"], 4))
    path.write_text("duration_s: -1\n")
    unit = sweep.tasks()[0]
    assert isinstance(unit, ChunkTask)
    outcome = run_chunk(unit)
    assert [(i, len(rows), rows[0]["status"]) for i, rows in outcome.parts] == [(0, 1, "error"), (1, 1, "error")]
    assert "duration_s" in outcome.parts[0][1][0]["error"]


@pytest.mark.parametrize("bad", [0, -3, True, "many"])
def test_a_bad_chunk_size_is_refused_in_one_line(tmp_path: Path, bad: Any) -> None:
    _scenario(tmp_path, "drive.yaml")
    with pytest.raises(ConfigError, match=r"options\.chunk_points: expected an integer >= 1, but got"):
        load_sweep(_sweep(tmp_path, ["drive.yaml"], 4, chunk=bad))
