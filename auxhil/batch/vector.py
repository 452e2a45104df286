"""Scenario sweeps on the vector plant: a chunk of a scenario's points per task, one step for all of them.

A scenario sweep of many points runs the same inputs on every point; each
point stepped as its own plant costs a single plant's Python overhead
(:mod:`auxhil.batch.tasks`).  :meth:`auxhil.batch.sweep.Sweep.tasks` groups a
scenario's points into :class:`ChunkTask` units of at most
``options.chunk_points`` points (evenly sized, at least two units when there
are two points or more); a worker runs a chunk as one
:class:`~auxhil.plant.vector.VectorPlant` of those points
(:func:`run_chunk`) and gives back, for each point, the rows the single-plant
task would have given: each output's mean, minimum, maximum and final value
over the run (:func:`auxhil.batch.tasks.stats_rows`).

The vector plant is the hil plant: a chunk whose scenario asks for mil, has
faults, or whose points put the belt in torque mode or at different steps
runs its points one by one instead (:func:`auxhil.batch.tasks.run_task`);
the rows are the same either way.  Equal to the single-plant path to
``rtol = 1e-12`` (the vector kernels' tolerance, absolute 1e-9 where a
signal passes through zero); the mean is summed with compensation here and
pairwise by numpy there, a rounding apart (``tests/batch/test_vector.py``).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auxhil.batch.tasks import (
    CACHE,
    ConfigSpec,
    Kind,
    Task,
    TaskOptions,
    TaskOutcome,
    WorkerCache,
    base_row,
    error_rows,
    run_task,
)
from auxhil.config import Config
from auxhil.devices.vector import ALL_DEVICES, build_vector_plant
from auxhil.errors import AuxhilError
from auxhil.plant.plant import default_step
from auxhil.plant.vector import VectorPlant
from auxhil.signals import OUTPUTS
from auxhil.simulate import input_table

#: points per chunk task by default: large enough that the vector step's fixed cost is spread thin
#: (``benchmarks/vector_bench.py``), small enough for a worker's memory and for balancing the workers
CHUNK_POINTS = 512

#: ticks whose inputs are evaluated at once (as :func:`auxhil.simulate.run_plant`)
_INPUT_CHUNK = 4096

Rows = list[dict[str, Any]]


@dataclass(frozen=True)
class ChunkTask:
    """Several points of one scenario run as one vector plant: the single tasks it stands for, in order."""

    #: position among the submitted units (names its Dask key)
    index: int
    #: the scenario
    path: str
    options: TaskOptions
    #: the single-plant tasks (one per point), whose rows it gives back under their indices
    members: tuple[Task, ...]
    kind: Kind = "simulate"


def chunk_sizes(points: int, chunk_points: int) -> list[int]:
    """``points`` split into evenly sized chunks of at most ``chunk_points``, two or more when ``points >= 2``."""
    n = max(math.ceil(points / max(1, chunk_points)), min(points, 2))
    return [points // n + (1 if k < points % n else 0) for k in range(n)]


def chunk_tasks(tasks: Sequence[Task], chunk_points: int) -> list[Task | ChunkTask]:
    """The single scenario tasks grouped per scenario into chunks (in point order); a chunk of one point
    stays a single task."""
    by_path: dict[str, list[Task]] = {}
    for t in tasks:
        by_path.setdefault(t.path, []).append(t)
    units: list[Task | ChunkTask] = []
    for path, members in by_path.items():
        start = 0
        for size in chunk_sizes(len(members), chunk_points):
            part = tuple(members[start:start + size])
            start += size
            if size == 1:
                units.append(part[0])
            else:
                units.append(ChunkTask(len(units), path, part[0].options, part))
    return units


class _Stats:
    """Running mean (compensated sum), minimum, maximum and final value of the finite samples, per output
    and plant: ``(C, N)`` arrays."""

    def __init__(self, columns: Sequence[str], n: int) -> None:
        self.columns = list(columns)
        shape = (len(columns), n)
        self.n = n
        self.steps = 0
        self.sum = np.zeros(shape)
        self.comp = np.zeros(shape)
        self.count = np.zeros(shape)
        self.min = np.full(shape, math.inf)
        self.max = np.full(shape, -math.inf)
        self.final = np.full(shape, math.nan)

    def add(self, out: Mapping[str, np.ndarray]) -> None:
        n = self.n
        v = np.stack([np.broadcast_to(out[c], (n,)) for c in self.columns])
        self.steps += 1
        self.final = v
        finite = np.isfinite(v)
        if finite.all():
            self.count += 1.0
            low = high = x = v
        else:
            self.count += finite
            x = np.where(finite, v, 0.0)
            low = np.where(finite, v, math.inf)
            high = np.where(finite, v, -math.inf)
        # Neumaier's compensated sum
        s = self.sum
        t = s + x
        self.comp += np.where(np.abs(s) >= np.abs(x), (s - t) + x, (x - t) + s)
        self.sum = t
        np.minimum(self.min, low, out=self.min)
        np.maximum(self.max, high, out=self.max)

    def rows(self, task: Task, k: int, units: Mapping[str, str]) -> Rows:
        """The rows of plant ``k``, as :func:`auxhil.batch.tasks.stats_rows` gives them."""
        head = base_row(task)
        rows = []
        nan = math.nan
        for i, name in enumerate(self.columns):
            count = self.count[i, k]
            seen = count > 0
            rows.append({
                **head, "signal": name, "unit": units[name], "samples": self.steps,
                "mean": float((self.sum[i, k] + self.comp[i, k]) / count) if seen else nan,
                "min": float(self.min[i, k]) if seen else nan, "max": float(self.max[i, k]) if seen else nan,
                "final": float(self.final[i, k]), "status": "ok", "error": None,
            })
        return rows


def _units(plant: VectorPlant) -> dict[str, str]:
    units = {name: sig.unit for name, sig in OUTPUTS.items()}
    for d in plant.devices:
        for name, unit in d.outputs.items():
            units.setdefault(name, unit)
    return units


def _vector_plant(chunk: ChunkTask, cache: WorkerCache) -> tuple[VectorPlant, Any] | None:
    """The chunk's vector plant and scenario, or None where it runs its points one by one."""
    scenario = cache.scenario(chunk.path)
    fidelity = chunk.options.fidelity or scenario.fidelity
    if fidelity != "hil" or scenario.faults:
        return None
    base = ConfigSpec.of(scenario.config)
    configs: list[Config] = [base.with_point(dict(t.point)).build() for t in chunk.members]
    steps = {scenario.step_s if scenario.step_s is not None else default_step(c, "hil") for c in configs}
    if len(steps) != 1 or any(c.belt.mode != "speed" for c in configs):
        return None
    return build_vector_plant(configs, ALL_DEVICES, step_s=steps.pop()), scenario


def _simulate_chunk(chunk: ChunkTask, cache: WorkerCache) -> list[tuple[int, Rows]]:
    built = _vector_plant(chunk, cache)
    if built is None:
        return [(t.index, run_task(t, cache).rows) for t in chunk.members]
    plant, scenario = built
    h = plant.h
    n_steps = max(1, round(scenario.duration_s / h))
    columns = [c for c in plant.output_names if c != "time_s"]
    stats = _Stats(columns, plant.n)
    names = list(scenario.inputs)
    step = plant.step
    for start in range(0, n_steps, _INPUT_CHUNK):
        stop = min(n_steps, start + _INPUT_CHUNK)
        for values in input_table(scenario.inputs, np.arange(start, stop) * h):
            stats.add(step(dict(zip(names, values))))
    units = _units(plant)
    return [(t.index, stats.rows(t, k, units)) for k, t in enumerate(chunk.members)]


def run_chunk(chunk: ChunkTask, cache: WorkerCache | None = None) -> TaskOutcome:
    """Run a chunk; a refused scenario or parameter set gives every point its error row, never an exception."""
    cache = CACHE if cache is None else cache
    start = time.perf_counter()
    cpu = time.process_time()
    try:
        parts = _simulate_chunk(chunk, cache)
    except AuxhilError as err:
        parts = [(t.index, error_rows(t, str(err))) for t in chunk.members]
    return TaskOutcome(chunk.index, [r for _, rows in parts for r in rows], time.perf_counter() - start, False,
                       os.getpid(), False, time.process_time() - cpu, tuple(parts))


def run_unit(unit: Task | ChunkTask) -> TaskOutcome:
    """What a worker runs: a chunk on the vector plant, a single task on its own plant."""
    return run_chunk(unit) if isinstance(unit, ChunkTask) else run_task(unit)


def unit_error_parts(unit: Task | ChunkTask, message: str) -> tuple[tuple[int, Rows], ...]:
    """The error rows of a unit that failed as a whole (a lost worker), per single task."""
    members = unit.members if isinstance(unit, ChunkTask) else (unit,)
    return tuple((t.index, error_rows(t, message)) for t in members)


def single_count(units: Sequence[Task | ChunkTask]) -> int:
    """How many single tasks the units stand for."""
    return sum(len(u.members) if isinstance(u, ChunkTask) else 1 for u in units)


__all__ = ["CHUNK_POINTS", "ChunkTask", "chunk_sizes", "chunk_tasks", "run_chunk", "run_unit", "single_count"]
