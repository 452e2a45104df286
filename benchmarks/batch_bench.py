"""Batch speed-up on a LocalCluster: 8 x 60 s logs on 2 workers against 1 worker, and the per-task overhead.

Reports, as medians over ``--repeat`` runs:

* ``batch``: the batch alone (submission to the last row, the cluster up and
  its workers warm), 1 and 2 workers, and the ratio (goal >= 1.8);
* ``command``: the whole ``auxhil batch replay LOGS --out DIR --workers N``
  (imports, cluster start and stop, results and summary.png), and the ratio
  (goal >= 1.6);
* the per-task overhead on one warm worker, with a 0.1 s log whose own work is
  small: a task's time on the worker with the worker's config cache and
  without it (every task re-checks its parameter set), the round trip
  (submit to result) of a task, and one task run in a fresh process as
  ``replay --jobs`` workers pay it (imports, map, config).

The batch rows also give the tasks' CPU seconds (summed over the workers) and how many tasks ran on a plant
the worker kept: on a loaded machine the CPU seconds stay put while the wall times grow.

``--sweep POINTS`` measures a scenario sweep instead: the batch alone (as ``batch`` above, on one
LocalCluster of ``--workers`` workers, default 2) with a Latin hypercube of ``POINTS`` points over four parameters of a
``--seconds`` hil scenario, its points in chunks on the vector plant (the default) against one task per
point (``options.chunk_points: 1``), interleaved, medians of ``--repeat``; and the largest difference of
the two ``results.csv`` (the CSV's 9 significant digits apart, they agree).

Usage: ``.venv/bin/python benchmarks/batch_bench.py [--logs 8] [--seconds 60] [--repeat 3] [--logs-dir DIR] [--json]``
or ``.venv/bin/python benchmarks/batch_bench.py --sweep 200 --seconds 10 [--workers 2] [--repeat 3] [--json]``
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import can

from auxhil.batch import cluster
from auxhil.batch.results import ResultWriter, columns_for
from auxhil.batch.tasks import ConfigSpec, Task, TaskOptions, run_task
from auxhil.bus.codec import Codec
from auxhil.config import load_config
from auxhil.ecu import EcuEmulator
from auxhil.plant.plant import build_plant
from auxhil.scenario import scenario_from_data


def _scenario(seconds: float, k: int) -> dict[str, Any]:
    top = 3000 - 100 * k
    return {
        "duration_s": seconds,
        "inputs": {
            "engine_speed_rpm": [[0, 800], [seconds * 0.3, top], [seconds * 0.6, 1500], [seconds, 2500]],
            "electrical_load_w": [[0, 600], [seconds * 0.5, 600], [seconds * 0.5, 1000 + 100 * k]],
            "ac_clutch": [[0, 0], [seconds * 0.2, 0], [seconds * 0.2, 1]],
            "ac_duty": 0.7,
            "pump_valve_duty": [[0, 0.1], [seconds, 0.9]],
        },
    }


def write_log(path: Path, seconds: float, k: int) -> Path:
    sc = scenario_from_data(_scenario(seconds, k))
    codec = Codec.from_config(sc.config, build_plant(sc.config).output_names)
    ecu = EcuEmulator(sc, codec)
    h = sc.config.runtime.frame_s
    with can.Logger(str(path)) as writer:
        for tick in range(ecu.ticks(h)):
            for _role, msg in ecu.frames_due(tick, h):
                writer.on_message_received(msg)
    return path


def _tasks(logs: list[Path]) -> list[Task]:
    spec = ConfigSpec.of(load_config())
    return [Task(i, "replay", str(p), spec, TaskOptions()) for i, p in enumerate(logs)]


#: per batch run: (the tasks' CPU seconds summed, tasks that ran on a plant the worker kept)
BATCH_DETAILS: list[tuple[int, float, int]] = []


def batch_time(logs: list[Path], workers: int, out: Path) -> float:
    """The batch alone on a fresh LocalCluster of ``workers``, caches warm (submission to the last row)."""
    tasks = _tasks(logs)
    with cluster.open_client(None, workers) as client:
        cluster.register_plugin(client, [tasks[0].config] if tasks[0].config else [])
        writer = ResultWriter(out, columns_for("replay"))
        report = cluster.run_batch(client, tasks, writer)
        writer.finish()
    BATCH_DETAILS.append((workers, round(report.task_cpu_s, 2), report.plants_cached))
    return report.wall_s


def command_time(logs: list[Path], workers: int, out: Path) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "auxhil", "batch", "replay", *map(str, logs), "--out", str(out),
                    "--workers", str(workers)], check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def sweep_time(client: Any, sweep: Path, out: Path) -> tuple[float, float]:
    """The sweep's batch alone on a running cluster (submission to the last row): wall and the tasks' CPU s."""
    from auxhil.batch.sweep import load_sweep  # noqa: PLC0415  (only this mode needs it)

    sw = load_sweep(sweep)
    writer = ResultWriter(out, columns_for(sw.kind, sw.params))
    report = cluster.run_batch(client, sw.tasks(), writer)
    writer.finish()
    return report.wall_s, report.task_cpu_s


def _max_difference(a: Path, b: Path) -> float:
    """The largest relative difference of the numeric cells of two ``results.csv`` (same rows)."""
    with a.open() as fa, b.open() as fb:
        worst = 0.0
        for ra, rb in zip(csv.DictReader(fa), csv.DictReader(fb)):
            for key in ("mean", "min", "max", "final"):
                x, y = float(ra[key] or "nan"), float(rb[key] or "nan")
                if x != y and not (math.isnan(x) and math.isnan(y)):
                    worst = max(worst, abs(x - y) / max(abs(y), 1e-9))
    return worst


def sweep_figures(points: int, seconds: float, workers: int, repeat: int, root: Path) -> dict[str, Any]:
    """A scenario sweep's command in chunks on the vector plant against one task per point."""
    (root / "drive.yaml").write_text(json.dumps(_scenario(seconds, 0)))
    params = {"alternator.stator_resistance_ohm": [0.015, 0.03], "battery.initial_soc": [0.3, 0.95],
              "compressor.bore_m": [0.026, 0.031], "pump.relief_pressure_bar": [70.0, 110.0]}
    files = {}
    for label, chunk in (("vector", None), ("single", 1)):
        data: dict[str, Any] = {"scenarios": ["drive.yaml"], "lhs": {"points": points, "params": params}}
        if chunk is not None:
            data["options"] = {"chunk_points": chunk}
        files[label] = root / f"sweep-{label}.yaml"
        files[label].write_text(json.dumps(data))
    times: dict[str, list[float]] = {"vector": [], "single": []}
    cpu: dict[str, list[float]] = {"vector": [], "single": []}
    load: list[float] = []
    with cluster.open_client(None, workers) as client:
        for r in range(repeat):
            for label in ("vector", "single"):
                load.append(round(os.getloadavg()[0], 2))
                wall, task_cpu = sweep_time(client, files[label], root / f"out-{label}-{r}")
                times[label].append(round(wall, 2))
                cpu[label].append(round(task_cpu, 2))
    med = {k: statistics.median(v) for k, v in times.items()}
    med_cpu = {k: statistics.median(v) for k, v in cpu.items()}
    return {"points": points, "seconds": seconds, "workers": workers, "vector_s": med["vector"],
            "single_s": med["single"], "speedup": med["single"] / med["vector"], "vector_task_cpu_s": med_cpu["vector"],
            "single_task_cpu_s": med_cpu["single"], "runs": times, "load": load,
            "max_relative_difference": _max_difference(root / "out-vector-0" / "results.csv",
                                                       root / "out-single-0" / "results.csv")}


def _set_cache(enabled: bool) -> None:
    from auxhil.batch import tasks  # noqa: PLC0415  (the worker's module (a name pickled by reference, not the client's CACHE)

    tasks.CACHE.enabled = enabled
    tasks.CACHE.clear()


def overhead(tiny: Path, n: int = 15) -> dict[str, float]:
    """Per-task figures on one warm worker (medians, s)."""
    task = _tasks([tiny])[0]
    out: dict[str, float] = {}
    with cluster.open_client(None, 1) as client:
        cluster.register_plugin(client, [task.config] if task.config else [])
        for label, enabled in (("cached", True), ("uncached", False)):
            client.run(_set_cache, enabled)
            runs, trips = [], []
            for i in range(n):
                start = time.perf_counter()
                outcome = client.submit(run_task, Task(i, task.kind, task.path, task.config, task.options),
                                        pure=False).result()
                trips.append(time.perf_counter() - start)
                runs.append(outcome.run_s)
            out[f"task_{label}_s"] = statistics.median(runs)
            out[f"round_trip_{label}_s"] = statistics.median(trips)
    fresh = []
    code = ("import sys; from auxhil.batch.tasks import *; from auxhil.config import load_config; "
            "run_task(Task(0, 'replay', sys.argv[1], ConfigSpec.of(load_config()), TaskOptions()))")
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code, str(tiny)], check=True)
        fresh.append(time.perf_counter() - start)
    out["fresh_process_s"] = statistics.median(fresh)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--logs", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--logs-dir", type=Path, default=None,
                        help="use the .blf logs of this folder (written there by an earlier run when it is empty)")
    parser.add_argument("--sweep", type=int, metavar="POINTS", help="a scenario sweep of POINTS points instead")
    parser.add_argument("--workers", type=int, default=2, help="workers of the --sweep runs")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.sweep is not None:
        with tempfile.TemporaryDirectory() as tmp:
            f = sweep_figures(args.sweep, args.seconds, args.workers, args.repeat, Path(tmp))
        if args.json:
            print(json.dumps(f, indent=2))
            return
        print(f"sweep of {f['points']} points x {f['seconds']} s on {f['workers']} workers: vector chunks "
              f"{f['vector_s']:.2f} s, one task per point {f['single_s']:.2f} s, {f['speedup']:.2f} x; "
              f"runs {f['runs']}, load before each {f['load']}; results differ by {f['max_relative_difference']:.2g}")
        return
    figures: dict[str, Any] = {"cores": os.cpu_count(), "logs": args.logs, "seconds": args.seconds}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        folder = args.logs_dir or root
        folder.mkdir(parents=True, exist_ok=True)
        logs = [p if p.exists() else write_log(p, args.seconds, k)
                for k, p in enumerate(folder / f"log{k}.blf" for k in range(args.logs))]
        tiny = write_log(root / "tiny.blf", 0.1, 0)
        for kind, fn in (("batch", batch_time), ("command", command_time)):
            times: dict[int, list[float]] = {1: [], 2: []}
            load: list[float] = []  # the machine's 1-min load average before each run (it is shared)
            for r in range(args.repeat):
                for n in (1, 2):
                    load.append(round(os.getloadavg()[0], 2))
                    times[n].append(round(fn(logs, n, root / f"out-{kind}-{n}-{r}"), 2))
            med = {n: statistics.median(v) for n, v in times.items()}
            best = {n: min(v) for n, v in times.items()}
            figures[kind] = {"1_worker_s": med[1], "2_workers_s": med[2], "speedup": med[1] / med[2],
                             "speedup_of_best": best[1] / best[2], "runs": times, "load": load}
        figures["batch"]["task_cpu_s_and_kept_plants"] = {
            str(n): [(cpu, kept) for w, cpu, kept in BATCH_DETAILS if w == n] for n in (1, 2)}
        figures["per_task"] = overhead(tiny)
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    for kind, goal in (("batch", 1.8), ("command", 1.6)):
        f = figures[kind]
        print(f"{kind:8s}: 1 worker {f['1_worker_s']:.2f} s, 2 workers {f['2_workers_s']:.2f} s, "
              f"speed-up {f['speedup']:.2f} x (goal >= {goal}), of the best runs {f['speedup_of_best']:.2f} x; "
              f"runs {f['runs']}, load before each {f['load']}")
    print(f"batch runs' task CPU seconds and tasks on a kept plant: {figures['batch']['task_cpu_s_and_kept_plants']}")
    t = figures["per_task"]
    print(f"per task (0.1 s log, one warm worker): {1e3 * t['task_cached_s']:.1f} ms with the config cache, "
          f"{1e3 * t['task_uncached_s']:.1f} ms without; round trip {1e3 * t['round_trip_cached_s']:.1f} / "
          f"{1e3 * t['round_trip_uncached_s']:.1f} ms; in a fresh process {t['fresh_process_s']:.2f} s")


if __name__ == "__main__":
    main()
