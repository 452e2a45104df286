"""One batch task: one log (or one parameter point on one log or scenario), run where a worker runs it.

A :class:`Task` is small and picklable: the log or scenario path, the base
parameter data with its dotted overrides (:class:`ConfigSpec`), the swept
point and the options of ``replay``/``validate``.  :func:`run_task` turns it
into result rows (plain dicts, the columns of :mod:`auxhil.batch.results`):

* ``validate``: one row per measured signal (:func:`auxhil.validate.validate_log`);
* ``replay``: one row per plant output with its mean, minimum, maximum and
  final value over the replay (:func:`auxhil.replay.replay_log`);
* ``simulate``: the same statistics for a scenario run offline
  (:func:`auxhil.simulate.run`).

A log or scenario that is refused (:class:`~auxhil.errors.AuxhilError`) gives
one row with ``status`` ``error`` and the message, so the batch goes on.

Workers keep state between tasks (:data:`CACHE`): checked parameter sets by
the hash of their data and overrides, built plants by that hash and fidelity
(reset to ``t = 0`` by each replay; a plant a task changed, by a fault that
replaced a device or slipped the belt, is not used again), and scenarios by
path, so a task pays for its own replay only.  The alternator's bridge map is
cached per process by :mod:`auxhil.devices.alternator.hilmap` itself; a worker
builds it once (:meth:`WorkerCache.warm`), not once per task.  The codec is
built per task (about 30 ms): its decoder and send schedules hold the last
log's state.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from auxhil.config import Config, config_from_data
from auxhil.errors import AuxhilError
from auxhil.plant.base import Fidelity
from auxhil.plant.plant import Plant, build_plant
from auxhil.replay import replay_log
from auxhil.scenario import Scenario, load_scenario
from auxhil.signals import OUTPUTS
from auxhil.simulate import run as simulate_run
from auxhil.validate import validate_log

Kind = Literal["validate", "replay", "simulate"]

#: ``status`` of a row: scored, a measured signal without samples in the log, the task failed
STATUSES = ("ok", "missing", "error")


@dataclass(frozen=True)
class ConfigSpec:
    """A parameter set as data: the base file's raw sections plus dotted overrides (checked on the worker)."""

    #: where the base data came from, for messages
    source: str
    #: the raw sections (as :attr:`auxhil.config.Config.raw`)
    raw: Mapping[str, Any]
    #: dotted key -> value, applied on top of ``raw``
    overrides: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, config: Config, overrides: Mapping[str, Any] | None = None) -> ConfigSpec:
        return cls(config.source, dict(config.raw), tuple(sorted((overrides or {}).items())))

    def with_point(self, point: Mapping[str, Any]) -> ConfigSpec:
        """This spec with ``point``'s overrides layered on top (a point's value wins)."""
        merged = {**dict(self.overrides), **point}
        return ConfigSpec(self.source, self.raw, tuple(sorted(merged.items())))

    @property
    def key(self) -> str:
        """A hash of the data and the overrides: equal parameter sets share a worker's cached config."""
        text = json.dumps([self.source, self.raw, self.overrides], sort_keys=True, default=repr)
        return hashlib.sha1(text.encode(), usedforsecurity=False).hexdigest()

    def build(self) -> Config:
        return config_from_data(self.raw, dict(self.overrides), source=self.source)


@dataclass(frozen=True)
class TaskOptions:
    """The options of ``replay`` and ``validate`` a task runs with."""

    #: plant fidelity; None for a scenario = the scenario's own
    fidelity: Fidelity | None = "hil"
    #: skip bad log records (counted) instead of refusing the log
    skip_bad: bool = False
    #: validate: time alignment in s, or "auto"
    shift: float | str = 0.0
    #: validate: search range of the automatic alignment, s
    max_shift_s: float = 0.5
    #: validate: relative error only where |measured| >= this share of its maximum
    rel_floor: float = 0.01
    #: validate: the measured signals to score (None = every one mapped)
    signals: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Task:
    """One unit of work of a batch."""

    #: position in the batch; rows are sorted by it
    index: int
    kind: Kind
    #: the log (validate, replay) or scenario (simulate)
    path: str
    #: the parameter set; None for a scenario without a swept point (its own parameters)
    config: ConfigSpec | None
    options: TaskOptions = TaskOptions()
    #: sweep point number, None outside sweeps
    point_index: int | None = None
    #: swept dotted key -> value at this point
    point: tuple[tuple[str, Any], ...] = ()

    @property
    def source_column(self) -> str:
        """The column naming the task's input: ``scenario`` for scenarios, else ``log``."""
        return "scenario" if self.kind == "simulate" else "log"


@dataclass(frozen=True)
class TaskOutcome:
    """What a task gives back to the client."""

    index: int
    rows: list[dict[str, Any]]
    #: the task's own wall time on the worker, s
    run_s: float
    #: True when its parameter set came from the worker's cache
    config_cached: bool
    #: the worker process
    pid: int
    #: True when it ran on a plant kept from an earlier task (or the worker's warm-up)
    plant_cached: bool = False
    #: the task's CPU time on the worker, s (against ``run_s``: what the machine's load took)
    cpu_s: float = math.nan
    #: a unit of several tasks (:class:`auxhil.batch.vector.ChunkTask`): each task's index and rows
    parts: tuple[tuple[int, list[dict[str, Any]]], ...] = ()


class WorkerCache:
    """Per-process state kept between tasks: checked configs by :attr:`ConfigSpec.key`, scenarios by path."""

    def __init__(self, size: int = 64, plants: int = 8) -> None:
        self.size = size
        #: how many built plants are kept
        self.plant_size = plants
        #: False: rebuild every task's parameter set and plant (for measuring what the cache saves)
        self.enabled = True
        self._configs: OrderedDict[str, Config] = OrderedDict()
        #: (config key, fidelity) -> the plant and the devices it was built with
        self._plants: OrderedDict[tuple[str, str], tuple[Plant, tuple[Any, ...]]] = OrderedDict()
        self._scenarios: dict[str, Scenario] = {}
        self.hits = 0
        self.misses = 0
        self.plant_hits = 0
        self.plant_misses = 0

    def config(self, spec: ConfigSpec) -> tuple[Config, bool]:
        """The checked parameter set of ``spec`` and whether it was cached."""
        if not self.enabled:
            self.misses += 1
            return spec.build(), False
        key = spec.key
        hit = self._configs.get(key)
        if hit is not None:
            self._configs.move_to_end(key)
            self.hits += 1
            return hit, True
        built = spec.build()
        self._configs[key] = built
        if len(self._configs) > self.size:
            self._configs.popitem(last=False)
        self.misses += 1
        return built, False

    def plant(self, spec: ConfigSpec, config: Config, fidelity: Fidelity) -> Plant:
        """A plant of ``config`` (the checked ``spec``) at ``fidelity``: the one kept from an earlier task when it
        is as built (same devices, no belt fault), else a new one, kept for the next task."""
        if not self.enabled:
            self.plant_misses += 1
            return build_plant(config, fidelity)
        key = (spec.key, fidelity)
        hit = self._plants.get(key)
        if hit is not None and _as_built(*hit):
            self._plants.move_to_end(key)
            self.plant_hits += 1
            return hit[0]
        plant = build_plant(config, fidelity)
        self._plants[key] = (plant, tuple(plant.devices))
        if len(self._plants) > self.plant_size:
            self._plants.popitem(last=False)
        self.plant_misses += 1
        return plant

    def scenario(self, path: str) -> Scenario:
        """A scenario file, loaded and checked once per worker."""
        hit = self._scenarios.get(path) if self.enabled else None
        if hit is None:
            hit = load_scenario(path)
            if self.enabled:
                self._scenarios[path] = hit
        return hit

    def warm(self, spec: ConfigSpec, fidelity: Fidelity = "hil") -> None:
        """Check ``spec`` and build its plant once, so the process-wide maps exist before the first task."""
        config, _ = self.config(spec)
        self.plant(spec, config, fidelity)

    def clear(self) -> None:
        self._configs.clear()
        self._plants.clear()
        self._scenarios.clear()


def _as_built(plant: Plant, devices: tuple[Any, ...]) -> bool:
    """The plant has the devices it was built with and no belt fault (what a replay's reset does not undo)."""
    same = len(plant.devices) == len(devices) and all(a is b for a, b in zip(plant.devices, devices))
    return same and not any(plant.slip) and plant.free_shafts is None


#: the worker process's cache (a worker runs one task at a time: ``threads_per_worker=1``)
CACHE = WorkerCache()


def run_task(task: Task, cache: WorkerCache | None = None) -> TaskOutcome:
    """Run ``task``; a refused log or scenario becomes an error row, never an exception."""
    cache = CACHE if cache is None else cache
    start = time.perf_counter()
    cpu = time.process_time()
    cached = False
    plant_hits = cache.plant_hits
    try:
        if task.kind == "simulate":
            rows, cached = _simulate(task, cache)
        else:
            if task.config is None:
                raise ValueError(f"expected a parameter set for a {task.kind} task, but got none")
            config, cached = cache.config(task.config)
            plant = cache.plant(task.config, config, task.options.fidelity or "hil")
            rows = _validate(task, config, plant) if task.kind == "validate" else _replay(task, config, plant)
    except AuxhilError as err:
        rows = error_rows(task, str(err))
    return TaskOutcome(task.index, rows, time.perf_counter() - start, cached, os.getpid(),
                       cache.plant_hits > plant_hits, time.process_time() - cpu)


def base_row(task: Task) -> dict[str, Any]:
    """The columns every row of ``task`` starts with: point, swept parameters, log or scenario."""
    row: dict[str, Any] = {}
    if task.point_index is not None:
        row["point"] = task.point_index
        row.update(dict(task.point))
    row[task.source_column] = task.path
    return row


def error_rows(task: Task, message: str) -> list[dict[str, Any]]:
    """The one row of a failed task."""
    return [{**base_row(task), "signal": None, "unit": None, "samples": 0, "status": "error",
             "error": " ".join(message.split())}]


def _validate(task: Task, config: Config, plant: Plant) -> list[dict[str, Any]]:
    o = task.options
    v = validate_log(task.path, config, shift_s=o.shift, max_shift_s=o.max_shift_s, rel_floor=o.rel_floor,
                     skip_bad=o.skip_bad, signals=o.signals, fidelity=o.fidelity or "hil", plant=plant)
    head = base_row(task)
    rows = [{**head, "signal": s.name, "unit": s.unit, "samples": s.samples, "mae": s.mae, "mre": s.mre,
             "max_error": s.max_error, "status": "ok", "error": None} for s in v.scores]
    rows.extend({**head, "signal": name, "unit": _unit(name), "samples": 0, "status": "missing",
                 "error": "no measured samples in the log"} for name in v.missing)
    return rows


def _replay(task: Task, config: Config, plant: Plant) -> list[dict[str, Any]]:
    o = task.options
    result = replay_log(task.path, config, fidelity=o.fidelity or "hil", skip_bad=o.skip_bad, keep=True, plant=plant)
    if result.data is None:
        raise ValueError("expected the replay's kept rows, but got none")
    return stats_rows(task, result.columns, result.data)


def _simulate(task: Task, cache: WorkerCache) -> tuple[list[dict[str, Any]], bool]:
    scenario = cache.scenario(task.path)
    cached = False
    if task.point:
        spec = ConfigSpec.of(scenario.config).with_point(dict(task.point))
        config, cached = cache.config(spec)
        scenario = dataclasses.replace(scenario, config=config)
    result = simulate_run(scenario, fidelity=task.options.fidelity)
    return stats_rows(task, result.columns, result.data, result.units), cached


def stats_rows(task: Task, columns: Sequence[str], data: np.ndarray,
               units: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Mean, minimum, maximum and final value of every output column but ``time_s``."""
    head = base_row(task)
    rows = []
    for i, name in enumerate(columns):
        if name == "time_s":
            continue
        col = data[:, i]
        finite = col[np.isfinite(col)]
        nan = math.nan
        rows.append({
            **head, "signal": name, "unit": units[i] if units is not None else _unit(name), "samples": int(col.size),
            "mean": float(finite.mean()) if finite.size else nan, "min": float(finite.min()) if finite.size else nan,
            "max": float(finite.max()) if finite.size else nan, "final": float(col[-1]) if col.size else nan,
            "status": "ok", "error": None,
        })
    return rows


def _unit(name: str) -> str:
    return OUTPUTS[name].unit if name in OUTPUTS else ""


def task_label(task: Task) -> str:
    """``log`` or ``log @ point 3`` for messages."""
    name = Path(task.path).name
    return name if task.point_index is None else f"{name} @ point {task.point_index}"
