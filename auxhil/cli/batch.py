"""``auxhil batch replay|validate LOG... --out DIR`` and ``auxhil batch sweep SWEEP.yaml --out DIR``: batches on Dask.

One task per log (or per parameter point and log or scenario) on a
``distributed.LocalCluster`` of this machine's cores (127.0.0.1 only), or on
an existing cluster with ``--scheduler tcp://HOST:PORT``.  ``DIR`` gets
``results.csv`` (rows appended as tasks finish), ``results.parquet`` and,
with the plot extra, ``summary.png``.  A log that fails is a row with
``status`` ``error``; the batch goes on, and exits 1 at its end.  Ctrl-C keeps
the rows finished so far (exit 130).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auxhil.cli.options import add_config_options
from auxhil.config import load_config
from auxhil.errors import ConfigError, LogError, MissingExtraError

LOG = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "batch",
        help="replay, validate or sweep many logs on a Dask cluster (batch extra)",
        description="Run batches of replays, validations or parameter sweeps on Dask distributed: a local "
                    "cluster of this machine's cores by default, or an existing one with --scheduler.",
    )
    sub = p.add_subparsers(title="batches", dest="batch_command", metavar="KIND")
    sub.required = True
    for kind, text in (("replay", "statistics of every plant output per log"),
                       ("validate", "MAE, MRE and max error of every measured signal per log")):
        q = sub.add_parser(kind, help=text, description=f"One task per log: {text}.")
        q.add_argument("logs", type=Path, nargs="+", metavar="LOG", help="log files or folders of logs")
        _add_common(q)
        add_config_options(q)
        q.add_argument("--fidelity", choices=("hil", "mil"), default="hil", help="plant fidelity (default hil)")
        q.add_argument("--skip-bad", action="store_true", help="skip bad records (counted) instead of failing")
        if kind == "validate":
            q.add_argument("--signal", action="append", dest="signals", metavar="NAME",
                           help="score only this measured output (repeatable; default: every one mapped)")
            q.add_argument("--shift", default="0", metavar="S|auto",
                           help="time alignment: the measurement lags the simulation by S seconds, or 'auto'")
            q.add_argument("--max-shift", type=float, default=0.5, metavar="S",
                           help="search range of --shift auto, s")
            q.add_argument("--rel-floor", type=float, default=0.01, metavar="F",
                           help="relative error only where |measured| >= F x its maximum (default 0.01)")
        q.set_defaults(func=_run_logs, kind=kind)
    s = sub.add_parser("sweep", help="a grid or Latin hypercube of parameter points on logs or scenarios",
                       description="Run every point of a SWEEP file on each of its logs or scenarios.")
    s.add_argument("sweep", type=Path, metavar="SWEEP", help="sweep YAML file (see docs/batch.md)")
    _add_common(s)
    s.set_defaults(func=_run_sweep)


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="results folder (created)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="use this running Dask cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster: worker processes (default: cores)")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="runs of a task again after its worker was lost or it crashed (default 2)")
    show = p.add_mutually_exclusive_group()
    show.add_argument("--progress", action="store_true", help="a progress line on stderr (default on a terminal)")
    show.add_argument("--dashboard", action="store_true", help="print the Dask dashboard's link (needs bokeh)")


def _check_common(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise ConfigError([f"--workers: expected an integer >= 1, but got {args.workers!r}"])
    if args.retries < 0:
        raise ConfigError([f"--retries: expected an integer >= 0, but got {args.retries!r}"])
    if args.scheduler is not None and args.workers is not None:
        raise ConfigError([f"--workers {args.workers}: expected no --workers with --scheduler (the cluster "
                           f"has its own), but got both"])


def _options(args: argparse.Namespace) -> Any:
    from auxhil.batch.tasks import TaskOptions

    if args.kind == "replay":
        return TaskOptions(fidelity=args.fidelity, skip_bad=args.skip_bad)
    shift: float | str = "auto"
    if args.shift != "auto":
        try:
            shift = float(args.shift)
        except ValueError as err:
            raise ConfigError([f"--shift: expected a number of seconds or 'auto', but got {args.shift!r}"]) from err
    if not 0.0 <= args.rel_floor < 1.0:
        raise ConfigError([f"--rel-floor: expected a number in [0, 1), but got {args.rel_floor!r}"])
    return TaskOptions(fidelity=args.fidelity, skip_bad=args.skip_bad, shift=shift, max_shift_s=args.max_shift,
                       rel_floor=args.rel_floor, signals=tuple(args.signals) if args.signals else None)


def _run_logs(args: argparse.Namespace) -> int:
    from auxhil.batch.results import columns_for
    from auxhil.batch.tasks import ConfigSpec, Task
    from auxhil.replay import log_files

    _check_common(args)
    config = load_config(args.config, args.set)
    options = _options(args)
    logs = log_files(args.logs)
    if not logs:
        raise LogError(f"{', '.join(map(str, args.logs))}: expected log files, but found none")
    spec = ConfigSpec.of(config)
    tasks = [Task(i, args.kind, str(log), spec, options) for i, log in enumerate(logs)]
    return _execute(args, tasks, columns_for(args.kind), [spec], args.fidelity, params=None)


def _run_sweep(args: argparse.Namespace) -> int:
    from auxhil.batch.results import columns_for
    from auxhil.batch.sweep import load_sweep

    _check_common(args)
    sweep = load_sweep(args.sweep)
    tasks = sweep.tasks()
    what = "scenarios" if sweep.kind == "simulate" else "logs"
    sys.stderr.write(f"sweep {sweep.source}: {len(sweep.points)} points ({sweep.design}) x {len(sweep.paths)} "
                     f"{what} = {len(tasks)} tasks\n")
    specs = [sweep.base] if sweep.base is not None else []
    return _execute(args, tasks, columns_for(sweep.kind, sweep.params), specs, sweep.options.fidelity or "hil",
                    params=sweep.params)


def _execute(args: argparse.Namespace, tasks: Sequence[Any], columns: Sequence[str], specs: Sequence[Any],
             fidelity: Any, params: Sequence[str] | None) -> int:
    from auxhil.batch import cluster
    from auxhil.batch.results import ResultWriter

    writer = ResultWriter(args.out, columns)
    show = args.progress or (sys.stderr.isatty() and not args.dashboard)
    report = None
    try:
        start = time.perf_counter()
        quiet = logging.INFO if LOG.isEnabledFor(logging.INFO) else logging.WARNING
        with cluster.open_client(args.scheduler, args.workers, quiet) as client:
            LOG.info("cluster up in %.2f s: scheduler %s, dashboard %s, workers %s", time.perf_counter() - start,
                     cluster.scheduler_address(client), client.dashboard_link, " ".join(sorted(client.nthreads())))
            cluster.register_plugin(client, specs, fidelity)
            LOG.info("workers warm in %.2f s", time.perf_counter() - start)
            if args.dashboard:
                if cluster.dashboard_available():
                    sys.stderr.write(f"dashboard: {client.dashboard_link}\n")
                else:
                    sys.stderr.write("no dashboard: expected the optional package 'bokeh', but it is not "
                                     "installed: pip install bokeh\n")
            n_workers = cluster.worker_count(client)
            report = cluster.run_batch(client, tasks, writer, retries=args.retries,
                                       progress=cluster.ProgressLine() if show else None)
            LOG.info("batch done in %.2f s", time.perf_counter() - start)
    finally:
        files = writer.finish()
    kind = tasks[0].kind if tasks else args.kind
    summary = _summary(writer.rows, kind, args.out, params)
    LOG.info("results written in %.2f s", time.perf_counter() - start)
    sys.stdout.write(
        f"{report.done} of {report.tasks} tasks ({report.errors} failed) on {n_workers} workers in "
        f"{report.wall_s:.2f} s (tasks' own time {report.task_s:.2f} s, {report.task_cpu_s:.2f} s CPU; "
        f"{report.cached} from the config cache, {report.plants_cached} on a kept plant)\n"
        f"wrote {files.parquet} and {files.csv} ({files.rows} rows){summary}\n"
    )
    if report.interrupted:
        sys.stderr.write(f"interrupted: kept the rows of the {report.done} tasks finished\n")
        return 130
    return 1 if report.errors else 0


def _summary(rows: Sequence[dict[str, Any]], kind: Any, out: Path, params: Sequence[str] | None) -> str:
    from auxhil.batch.plot import write_summary

    try:
        path = write_summary(rows, kind, out / "summary.png", params)
    except MissingExtraError as err:
        sys.stderr.write(f"no summary.png: {err}\n")
        return ""
    return f" and {path}" if path is not None else ""
