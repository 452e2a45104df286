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

Usage: ``.venv/bin/python benchmarks/batch_bench.py [--logs 8] [--seconds 60] [--repeat 3] [--logs-dir DIR] [--json]``
"""

from __future__ import annotations

import argparse
import json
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
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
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
