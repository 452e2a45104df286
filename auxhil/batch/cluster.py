"""Running batch tasks on Dask distributed (the batch extra).

:func:`open_client` gives a :class:`distributed.Client`: on a
:class:`distributed.LocalCluster` started (and stopped) here, one worker
process per core with one thread each, scheduler and dashboard bound to
127.0.0.1 (Dask's own defaults listen on every interface); or on an existing
cluster at ``tcp://HOST:PORT`` (``dask scheduler`` / ``dask worker`` on any
number of machines, dask-jobqueue, Kubernetes).

:class:`BatchPlugin` is registered on every worker, also on workers that join
later: it imports auxhil on the worker once and builds the batch's parameter
set and plant, so the worker's caches (:data:`auxhil.batch.tasks.CACHE` and
the process-wide alternator map) are warm before the first task.

:func:`run_batch` submits one future per task with ``retries``: a task whose
worker dies is run again elsewhere (Dask reschedules the tasks of a lost
worker, and recomputes finished results that only it held), so a killed
worker loses no row.  Rows are handed to the :class:`ResultWriter` as each
task finishes; on Ctrl-C the remaining futures are cancelled and the rows so
far are kept.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import os
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO, TYPE_CHECKING, Any

from auxhil.batch.tasks import CACHE, ConfigSpec, Task, TaskOutcome
from auxhil.batch.vector import ChunkTask, run_unit, unit_error_parts
from auxhil.errors import AuxhilError, ConfigError, MissingExtraError
from auxhil.plant.base import Fidelity

try:
    import distributed
    from distributed import Client, LocalCluster, WorkerPlugin, as_completed
except ImportError as err:  # pragma: no cover - depends on the install
    raise MissingExtraError("distributed", "batch") from err

if TYPE_CHECKING:  # the workers import this module too: they need no pyarrow
    from auxhil.batch.results import ResultWriter

#: how long to wait for an existing scheduler to answer, s
CONNECT_TIMEOUT_S = 10.0


class BatchPlugin(WorkerPlugin):
    """Warms a worker's caches with the batch's parameter sets (see the module doc)."""

    name = "auxhil-batch"

    def __init__(self, specs: Sequence[ConfigSpec] = (), fidelity: Fidelity = "hil") -> None:
        self.specs = tuple(specs)
        self.fidelity = fidelity

    def setup(self, worker: Any) -> None:
        for spec in self.specs:
            try:
                CACHE.warm(spec, self.fidelity)
            except AuxhilError:  # a refused parameter set is reported by the tasks that use it
                continue


@contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None,
                silence_logs: int = logging.WARNING) -> Iterator[Client]:
    """A client on ``scheduler``, or on a LocalCluster of ``workers`` processes (default: one per core);
    the local cluster's log records below ``silence_logs`` are dropped (Dask logs its start-up at INFO)."""
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as err:
            raise ConfigError([f"--scheduler {scheduler}: expected a reachable Dask scheduler (tcp://HOST:PORT), "
                               f"but got {type(err).__name__}: {err}"]) from err
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", silence_logs=silence_logs)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def dashboard_available() -> bool:
    """Dask's dashboard needs bokeh, which the batch extra does not bring."""
    return importlib.util.find_spec("bokeh") is not None


@dataclass
class BatchReport:
    """What a batch did."""

    tasks: int
    done: int = 0
    #: tasks that gave an error row
    errors: int = 0
    interrupted: bool = False
    #: wall time from submission to the last row, s
    wall_s: float = 0.0
    #: the tasks' own time on the workers, summed, s
    task_s: float = 0.0
    #: tasks whose parameter set came from the worker's cache
    cached: int = 0
    #: tasks that ran on a plant the worker kept
    plants_cached: int = 0
    #: the tasks' CPU time on the workers, summed, s
    task_cpu_s: float = 0.0
    #: worker processes that ran tasks
    pids: set[int] | None = None


#: called with (tasks done, tasks in all, tasks failed) after each task
Progress = Callable[[int, int, int], None]


class ProgressLine:
    """A plain progress line (``[#####     ] 5/10 tasks, 1 error, 3.2 s``) on a stream."""

    def __init__(self, stream: IO[str] | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.start = clock()

    def __call__(self, done: int, total: int, errors: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        err = f", {errors} error{'s' if errors != 1 else ''}" if errors else ""
        self.stream.write(f"\r[{bar:<30}] {done}/{total} tasks{err}, {self.clock() - self.start:.1f} s")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def _outcome(future: Any, task: Task | ChunkTask) -> TaskOutcome:
    try:
        result: TaskOutcome = future.result()
    # a lost worker (KilledWorker after its retries) or a crash of the task itself: a row, not the end of the batch
    except Exception as err:
        parts = unit_error_parts(task, f"{type(err).__name__}: {err}")
        return TaskOutcome(task.index, [r for _, rows in parts for r in rows], math.nan, False, 0, parts=parts)
    return result


def run_batch(
    client: Client,
    tasks: Sequence[Task | ChunkTask],
    writer: ResultWriter,
    *,
    retries: int = 2,
    progress: Progress | None = None,
    on_outcome: Callable[[TaskOutcome], None] | None = None,
) -> BatchReport:
    """Run ``tasks`` on ``client``'s cluster, every task's rows to ``writer`` as it finishes."""
    report = BatchReport(tasks=len(tasks), pids=set())
    token = uuid.uuid4().hex[:12]
    start = time.perf_counter()
    futures = {
        client.submit(run_unit, t, retries=retries, key=f"auxhil-{t.kind}-{token}-{i}", pure=False): t
        for i, t in enumerate(tasks)
    }
    try:
        for future in as_completed(futures):
            outcome = _outcome(future, futures[future])
            for index, rows in outcome.parts or ((outcome.index, outcome.rows),):
                writer.add(index, rows)
            future.release()
            report.done += 1
            report.errors += any(r.get("status") == "error" for r in outcome.rows)
            if math.isfinite(outcome.run_s):
                report.task_s += outcome.run_s
            report.cached += outcome.config_cached
            report.plants_cached += outcome.plant_cached
            if math.isfinite(outcome.cpu_s):
                report.task_cpu_s += outcome.cpu_s
            if outcome.pid and report.pids is not None:
                report.pids.add(outcome.pid)
            if on_outcome is not None:
                on_outcome(outcome)
            if progress is not None:
                progress(report.done, report.tasks, report.errors)
    except KeyboardInterrupt:
        report.interrupted = True
        client.cancel(list(futures))
    report.wall_s = time.perf_counter() - start
    return report


def register_plugin(client: Client, specs: Sequence[ConfigSpec], fidelity: Fidelity = "hil") -> None:
    """:class:`BatchPlugin` on every worker of ``client`` (and on those that join later)."""
    client.register_plugin(BatchPlugin(specs, fidelity), name=BatchPlugin.name)


def scheduler_address(client: Client) -> str:
    return str(client.scheduler_info(n_workers=0)["address"])


def worker_count(client: Client) -> int:
    return len(client.nthreads())


__all__ = ["BatchPlugin", "BatchReport", "ProgressLine", "distributed", "open_client", "register_plugin",
           "run_batch", "scheduler_address", "worker_count"]
