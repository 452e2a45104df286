"""Offline simulation of a scenario: the plant stepped as fast as it goes.

:func:`run` steps the plant ``round(duration_s / h)`` times (time ``tick * h``),
keeping every ``every``-th row, into an array of its own or one a :class:`RowSink` gives
(:mod:`auxhil.simwriter` writes the outputs from it while the plant runs); :func:`write_csv`
writes ``signals.csv``; :func:`write_plot` (plot extra, :mod:`auxhil.simplot`) one panel per device.
"""

from __future__ import annotations

import json
import logging
import math
import operator
import struct
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from auxhil.errors import ConfigError, ScenarioError
from auxhil.faults.catalogue import FaultError
from auxhil.faults.schedule import SchedulePlayer
from auxhil.faults.session import FaultEvent, FaultSession
from auxhil.lazynumpy import np
from auxhil.plant.base import Fidelity
from auxhil.plant.plant import Plant, build_plant
from auxhil.scenario import PiecewiseLinear, Scenario
from auxhil.signals import INPUTS, InRangeInputs
from auxhil.simplot import PANELS, PLOT_BUCKETS, envelope, write_plot  # noqa: F401  (this module's plot names)

LOG = logging.getLogger(__name__)

#: called as ``progress(done_steps, total_steps)`` every few thousand steps
Progress = Callable[[int, int], None]
#: ticks whose inputs are evaluated at once
_INPUT_CHUNK = 4096


class RowSink(Protocol):
    """Where a run's rows go as they are made: the array to fill, then how many rows are filled."""

    def open(self, columns: tuple[str, ...], units: tuple[str, ...], n_rows: int) -> np.ndarray:
        """The ``(n_rows, len(columns))`` float array the run fills, row by row in time order."""
        ...

    def filled(self, rows: int) -> None:
        """The first ``rows`` rows are final (called after every chunk of ticks, the last with all rows)."""
        ...


@dataclass(frozen=True)
class SimResult:
    #: column names, ``time_s`` first
    columns: tuple[str, ...]
    #: unit of each column
    units: tuple[str, ...]
    #: one row per kept step
    data: np.ndarray
    #: base step used, s
    step_s: float
    #: fidelity used
    fidelity: Fidelity
    #: every fault applied or cleared, in order
    events: tuple[FaultEvent, ...] = ()

    def column(self, name: str) -> np.ndarray:
        """One output as an array."""
        return self.data[:, self.columns.index(name)]


def run(
    scenario: Scenario,
    fidelity: Fidelity | None = None,
    step_s: float | None = None,
    every: int = 1,
    progress: Progress | None = None,
    sink: RowSink | None = None,
) -> SimResult:
    """Run ``scenario`` offline; the arguments override the scenario's own choices."""
    if every < 1:
        raise ConfigError([f"--every: expected an integer >= 1, but got {every!r}"])
    fid: Fidelity = fidelity or scenario.fidelity
    h = step_s if step_s is not None else scenario.step_s
    plant = build_plant(scenario.config, fid, h)
    return run_plant(plant, scenario, every=every, progress=progress, sink=sink)


def _player(plant: Plant, scenario: Scenario) -> SchedulePlayer | None:
    """The scenario's faults on ``plant``; bus faults refused by name before anything runs (no frames here)."""
    if not scenario.faults:
        return None
    player = SchedulePlayer(FaultSession(plant), scenario.faults)
    try:
        player.check()
    except FaultError as err:
        raise ScenarioError(err.problems, scenario.source) from err
    return player


def run_plant(plant: Plant, scenario: Scenario, every: int = 1, progress: Progress | None = None,
              sink: RowSink | None = None) -> SimResult:
    """Step an already built plant through ``scenario`` from its current state (rows into ``sink``'s array)."""
    h = plant.h
    n_steps = max(1, round(scenario.duration_s / h))
    columns = plant.output_names
    units = tuple(plant.unit_of(c) for c in columns)
    n_rows = (n_steps + every - 1) // every
    if sink is None:
        data = np.empty((n_rows, len(columns)), dtype=float)
    else:
        data = sink.open(columns, units, n_rows)
    names = list(scenario.inputs)
    report_every = max(1, n_steps // 200)
    row = 0
    player = _player(plant, scenario)
    next_fault = player.next_tick if player is not None else math.inf
    step = plant.step
    get = operator.itemgetter(*columns)
    pack, buf, row_bytes = _row_packer(data)
    for start in range(0, n_steps, _INPUT_CHUNK):
        ticks = range(start, min(n_steps, start + _INPUT_CHUNK))
        cols = input_columns(scenario.inputs, np.arange(ticks.start, ticks.stop) * h)
        # a chunk whose every value lies within its input's range (nearly always: the scenario's points
        # do, and the interpolation between them) goes to the plant as checked; else the plant's guard
        # clamps what is off (an interpolation that rounds past a range's end) and counts it
        wrap: Callable[..., Mapping[str, float]] = InRangeInputs if all(
            _within(name, col) for name, col in zip(names, cols)) else dict
        for tick, values in zip(ticks, _rows(cols, len(ticks))):
            if player is not None and (tick >= next_fault or player.session.active()):
                player.at_boundary()
                next_fault = player.next_tick
            out = step(wrap(zip(names, values)))
            if tick % every == 0:
                pack(buf, row * row_bytes, *get(out))
                row += 1
            if progress is not None and tick % report_every == 0:
                progress(tick, n_steps)
        if sink is not None:
            sink.filled(row)
    if progress is not None:
        progress(n_steps, n_steps)
    return SimResult(
        columns=columns,
        units=units,
        data=data,
        step_s=h,
        fidelity=plant.fidelity,
        events=tuple(player.session.events) if player is not None else (),
    )


def _row_packer(data: np.ndarray) -> tuple[Callable[..., None], object, int]:
    """``(pack, buf, row_bytes)``: ``pack(buf, row * row_bytes, *values)`` writes one row of ``data``.

    Packed with :mod:`struct` into the array's own buffer: 2.3x faster than
    ``data[row] = [out[c] for c in columns]`` (43 columns: 3.7-4.5 against 9.4-10.3 us a row on a
    loaded 2-core machine, timeit, best of 5; the row write was most of the run's time beside the
    plant steps). An array that is not C-contiguous float64 (a sink's own) takes the plain assignment.
    """
    n = data.shape[1]
    if data.dtype == np.float64 and data.flags.c_contiguous and data.flags.writeable:
        return struct.Struct(f"{n}d").pack_into, data.data.cast("B"), 8 * n

    def assign(_buf: object, offset: int, *values: float) -> None:
        data[offset // (8 * n)] = values

    return assign, None, 8 * n


def write_events(result: SimResult, path: str | Path) -> Path:
    """``events.jsonl``: one JSON object per applied or cleared fault (tick, time_s, source, args)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", encoding="utf-8", newline="\n") as fh:
        for event in result.events:
            fh.write(json.dumps(event.as_json(), sort_keys=True) + "\n")
    return p


def input_table(inputs: Mapping[str, PiecewiseLinear], times: np.ndarray) -> list[list[float]]:
    """Every series of ``inputs`` at every time of ``times``: one row per time, as Python floats.

    :meth:`PiecewiseLinear.at` evaluated with numpy (:func:`input_columns`), so every value is
    identical to the scalar one.
    """
    return _rows(input_columns(inputs, times), len(times))


def input_columns(inputs: Mapping[str, PiecewiseLinear], times: np.ndarray) -> list[np.ndarray]:
    """Every series of ``inputs`` at every time of ``times``: one float64 array per series.

    :meth:`PiecewiseLinear.at` evaluated with numpy, operation for operation (the
    same interval by ``bisect_right``, the same ``v0 + (v1 - v0) (t - t0) / (t1 - t0)``
    in float64), so every value is identical to the scalar one; it takes 0.4 s off
    a 60 s hil simulation (``simulate.run``: 2.17 s -> 1.79 s CPU, see ``docs/speed.md``).
    """
    cols = []
    for series in inputs.values():
        tk = np.asarray(series.times, dtype=float)
        vk = np.asarray(series.values, dtype=float)
        i = np.searchsorted(tk, times, side="right") - 1
        last = len(tk) - 1
        j = np.clip(i, 0, max(0, last - 1))
        if last == 0:
            col = np.full(times.shape, vk[0])
        else:
            t0, t1, v0, v1 = tk[j], tk[j + 1], vk[j], vk[j + 1]
            with np.errstate(invalid="ignore", divide="ignore"):  # the held ends take no interpolation
                col = v0 + (v1 - v0) * (times - t0) / (t1 - t0)
            col = np.where(i < 0, vk[0], np.where(i >= last, vk[-1], col))
        cols.append(col)
    return cols


def _rows(cols: list[np.ndarray], n: int) -> list[list[float]]:
    """The columns as ``n`` rows of Python floats."""
    if not cols:
        return [[] for _ in range(n)]
    table: list[list[float]] = np.column_stack(cols).tolist()
    return table


def _within(name: str, col: np.ndarray) -> bool:
    """Whether every value of ``col`` lies within input ``name``'s physical range (NaN does not)."""
    sig = INPUTS[name]
    return bool(np.all((col >= sig.minimum) & (col <= sig.maximum)))


#: rows formatted by one ``%`` operation in :func:`csv_rows`
_CSV_CHUNK = 2048


def csv_text(values: Sequence[float], columns: int) -> str:
    """Rows of ``columns`` floats (``values`` flat, row after row) as ``np.savetxt(fmt="%.9g", delimiter=",")``
    writes them, character for character, formatted by one ``%`` instead of one per row (~15 % less time)."""
    line = ",".join(["%.9g"] * columns) + "\n"
    return (line * (len(values) // columns)) % tuple(values)


def csv_rows(data: np.ndarray) -> Iterator[str]:
    """The CSV text of ``data``'s rows (:func:`csv_text`), a chunk of rows at a time."""
    for start in range(0, len(data), _CSV_CHUNK):
        yield csv_text(data[start : start + _CSV_CHUNK].ravel().tolist(), data.shape[1])


def write_csv(result: SimResult, path: str | Path) -> Path:
    """``signals.csv``: a header of output names (``time_s`` first), one row per kept step."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(result.columns) + "\n")
        fh.writelines(csv_rows(result.data))
    return p
