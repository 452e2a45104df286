"""``auxhil simulate``'s files written while the plant runs, by a worker process on another core.

Writing ``signals.csv`` (formatting every value) and drawing ``signals.png`` (importing matplotlib,
laying the figure out, drawing it) took about as long as a 60 s hil run's plant.  :class:`SimOutputs`
is the run's :class:`~auxhil.simulate.RowSink`: when the run opens it, the rows' array is put in
memory shared with a worker forked then, which

* imports matplotlib, lays the figure out from the outputs' names and units and draws it empty once
  (:class:`~auxhil.simplot.PlotFigure`), while the first rows are computed;
* writes each chunk of rows to ``signals.csv`` as the run reports it final
  (:meth:`SimOutputs.filled`);
* after the last row, gives the figure its data, draws it and writes the PNG.

What is left after the run is the figure's data draw.  The files are those :func:`~auxhil.simulate.write_csv`
and :func:`~auxhil.simplot.write_plot` write, byte for byte and pixel for pixel.  Anything the worker
did not write (it failed, or was killed) is written in this process by :meth:`SimOutputs.close`, which
then raises what writing it raises (:class:`~auxhil.errors.MissingExtraError` without the plot extra).
A short run (fewer than :data:`WORKER_VALUES` values, no plot), or a platform without ``fork``,
writes everything in this process after the run.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import mmap
import os
import signal
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from auxhil.lazyimport import lazy
from auxhil.simplot import PlotFigure, reduced, write_plot
from auxhil.simulate import SimResult, csv_rows, write_csv

if TYPE_CHECKING:
    import multiprocessing
    from multiprocessing.connection import Connection
else:  # executed when a run takes a worker: a short run writes its files without it
    multiprocessing = lazy("multiprocessing")

LOG = logging.getLogger(__name__)

#: rows x columns from which the CSV alone is worth a worker (~0.1 s of formatting; a fork costs ~10 ms)
WORKER_VALUES = 200_000
#: longest wait for the worker after the run, s (its rest is the last rows and the figure's draw: ~0.3 s);
#: a worker still busy then is ended and its files are written by the run's process
WAIT_S = 120.0


@dataclass(frozen=True)
class _Rows:
    """The shared rows, as the plot reads a result."""

    columns: tuple[str, ...]
    units: tuple[str, ...]
    data: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


class SimOutputs:
    """``signals.csv`` (and ``signals.png`` when ``plot_path`` is given) of one run, written as it runs."""

    def __init__(self, csv_path: Path, plot_path: Path | None = None, title: str = "") -> None:
        self.csv_path = csv_path
        self.plot_path = plot_path
        self.title = title
        self._conn: Connection | None = None
        self._worker: Any = None

    def open(self, columns: tuple[str, ...], units: tuple[str, ...], n_rows: int) -> np.ndarray:
        """The rows' array: shared with a worker started now, or this process's own."""
        plot = self.plot_path is not None and importlib.util.find_spec("matplotlib") is not None
        worth = plot or n_rows * len(columns) >= WORKER_VALUES
        if not worth or "fork" not in multiprocessing.get_all_start_methods():
            return np.empty((n_rows, len(columns)), dtype=float)
        shared = mmap.mmap(-1, max(1, n_rows * len(columns) * 8))  # anonymous and shared with a forked child
        data = np.frombuffer(shared, dtype=float).reshape(n_rows, len(columns))
        context = multiprocessing.get_context("fork")
        mine, theirs = context.Pipe()
        rows = _Rows(columns, units, data)
        self._worker = context.Process(
            target=_work, args=(theirs, rows, self.csv_path, self.plot_path if plot else None, self.title),
            name="auxhil-simwriter", daemon=True,
        )
        self._worker.start()
        theirs.close()
        self._conn = mine
        return data

    def __enter__(self) -> SimOutputs:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 tb: TracebackType | None) -> None:
        """A run that raised leaves no worker behind (and no half-written file of it)."""
        if self._worker is not None and self._worker.is_alive():
            self._worker.terminate()
            self._worker.join()
            _part(self.csv_path).unlink(missing_ok=True)
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def filled(self, rows: int) -> None:
        """Tell the worker that the first ``rows`` rows are final."""
        if self._conn is not None:
            with contextlib.suppress(OSError):  # a worker gone: close() writes what it did not
                self._conn.send(rows)

    def close(self, result: SimResult) -> list[Path]:
        """Wait for the worker; write what it did not; the files written."""
        done: set[str] = set()
        if self._conn is not None:
            LOG.debug("run done, waiting for the output worker")
            try:
                if self._conn.poll(WAIT_S):
                    done = set(self._conn.recv())
                else:
                    LOG.warning("the output worker took more than %.0f s; writing its files here", WAIT_S)
            except (EOFError, OSError):
                LOG.debug("the output worker ended before its files were written; writing them here")
            self._conn.close()
            self._conn = None
            if self._worker.is_alive() and not done:
                self._worker.terminate()
            self._worker.join()
        written = [self.csv_path if "csv" in done else write_csv(result, self.csv_path)]
        if self.plot_path is not None:
            written.append(self.plot_path if "plot" in done else write_plot(result, self.plot_path, self.title))
        return written


def _work(conn: Connection, rows: _Rows, csv_path: Path, plot_path: Path | None, title: str) -> None:
    """The worker: figure laid out and drawn empty, CSV chunks as they are final, the plot at the end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it ends this process
    done: list[str] = []
    figure = None
    try:
        if plot_path is not None:
            figure = _prepared(rows, title)
            LOG.debug("output worker: figure laid out and drawn empty")
        _write_csv(conn, rows, csv_path)
        done.append("csv")
        LOG.debug("output worker: wrote %s", csv_path)
        if figure is not None and plot_path is not None:
            figure.fill(reduced(rows))
            figure.save(plot_path)
            done.append("plot")
            LOG.debug("output worker: wrote %s", plot_path)
    except Exception as err:  # whatever failed here is written again by the parent, which raises it there
        LOG.debug("output worker: %s", err)
    with contextlib.suppress(OSError):
        conn.send(done)
    conn.close()


def _prepared(rows: _Rows, title: str) -> PlotFigure | None:
    """The figure laid out and drawn empty, or None (the parent then draws it and raises what fails)."""
    try:
        figure = PlotFigure(rows.columns, rows.units, title)
        figure.warm()
    except Exception as err:  # the CSV is still this worker's to write
        LOG.debug("output worker: no plot (%s)", err)
        return None
    return figure


def _part(path: Path) -> Path:
    """Where the worker writes the CSV until it is complete."""
    return path.with_name(path.name + ".part")


def _write_csv(conn: Connection, rows: _Rows, path: Path) -> None:
    """The rows as they are final, into a file beside ``path`` renamed to it when complete."""
    n_rows = len(rows.data)
    written = 0
    path.parent.mkdir(parents=True, exist_ok=True)
    part = _part(path)
    try:
        with part.open("w", encoding="utf-8", newline="\n") as fh:
            fh.write(",".join(rows.columns) + "\n")
            while written < n_rows:
                final = conn.recv()  # EOFError: the run ended early (its process is gone)
                if final > written:
                    fh.writelines(csv_rows(rows.data[written:final]))
                    written = final
        os.replace(part, path)
    finally:
        part.unlink(missing_ok=True)

