"""``replay_bench.py``'s replay and plant-alone jobs in two trees, paired run by run in two live processes.

On a shared virtual machine the speed of one core drifts by up to 2x over
seconds (other guests), so two trees timed one after the other in fresh
processes (``parity.py``) differ by that drift as much as by their code.  Here
each tree gets one worker process that builds its emulated-ECU log once and
then runs one job at a time when told.  The parent alternates the trees in
ABBA order (old, new, new, old, ...), each job a few tenths of a second, so a
drift lasting seconds hits both trees of a pair alike.  Printed per job:

* the median CPU seconds of each tree over the runs, and their ratio;
* the median of the per-pair ratios new / old (one pair: the two runs next
  to each other) with their quartiles: the figure that the drift moves least.

The jobs, as in ``replay_bench.py`` (the trees' own API, so ``6d85dd9`` runs too):

* ``replay``: :func:`auxhil.replay.replay_log` of the ECU-only log (the plant's build included);
* ``plant``: a plant built and stepped with the scenario's inputs for as many steps;
* ``build``: the plant's build alone (what a short log's replay pays once).

``--like-for-like`` and ``--set``/``--old-set`` as in ``parity.py`` (``treeopts``).

Usage: ``.venv/bin/python benchmarks/paired.py --old /tmp/speed_old [--new DIR] [--pairs 20] [--seconds 10]
[--jobs replay,plant] [--like-for-like] [--json]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import IO, Any

# this folder is on sys.path when a benchmark runs as a script; a worker has its tree's auxhil first
from replay_bench import _scenario
from replay_parts import make_recording
from treeopts import add_tree_options, tree_env, trees

from auxhil.config import parse_override
from auxhil.plant.plant import build_plant
from auxhil.replay import replay_log
from auxhil.scenario import scenario_from_data


def _worker(seconds: float, sets: list[str]) -> None:
    """Build the log once, then answer each job name read from stdin with its CPU seconds."""
    sc = scenario_from_data(_scenario(seconds), overrides=dict(parse_override(o) for o in sets))
    config = sc.config
    h = config.runtime.frame_s
    series = list(sc.inputs.items())
    with tempfile.TemporaryDirectory() as tmp:
        log, _ = make_recording(Path(tmp), seconds, sets, ecu_only=True)
        steps = replay_log(log, config).steps
        print(json.dumps({"ready": steps}), flush=True)
        for line in sys.stdin:
            job = line.strip()
            c = time.process_time()
            if job == "replay":
                replay_log(log, config)
            elif job == "build":
                build_plant(config)
            elif job == "plant":
                plant = build_plant(config)
                for tick in range(steps):
                    tt = tick * h
                    plant.step({name: s.at(tt) for name, s in series})
            else:
                raise SystemExit(f"expected a job 'replay', 'plant' or 'build', but got {job!r}")
            print(json.dumps({job: time.process_time() - c}), flush=True)


class _Tree:
    """One tree's live worker process."""

    def __init__(self, path: str | None, sets: list[str], seconds: float) -> None:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--seconds", str(seconds),
               *[f"--set={o}" for o in sets]]
        self._tmp = tempfile.TemporaryDirectory()
        self._proc = subprocess.Popen(cmd, env=tree_env(path), cwd=self._tmp.name, text=True,
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._read()

    def _read(self) -> dict[str, Any]:
        out: IO[str] | None = self._proc.stdout
        line = out.readline() if out else ""
        if not line:
            raise SystemExit(f"expected the worker to answer, but it ended with {self._proc.wait()}")
        return json.loads(line)

    def run(self, job: str) -> float:
        assert self._proc.stdin is not None
        self._proc.stdin.write(job + "\n")
        self._proc.stdin.flush()
        return float(self._read()[job])

    def close(self) -> None:
        if self._proc.stdin:
            self._proc.stdin.close()
        self._proc.wait()
        self._tmp.cleanup()


def _quartiles(xs: list[float]) -> tuple[float, float, float]:
    q = statistics.quantiles(xs, n=4)
    return q[0], statistics.median(xs), q[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_tree_options(parser)
    parser.add_argument("--pairs", type=int, default=20, help="pairs of runs per job (default 20)")
    parser.add_argument("--seconds", type=float, default=10.0, help="length of the drive, s (default 10)")
    parser.add_argument("--jobs", default="replay,plant", help="comma-separated: replay, plant, build")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    jobs = [j for j in args.jobs.split(",") if j]
    spec = trees(args)
    workers = {label: _Tree(path, sets, args.seconds) for label, (path, sets) in spec.items()}
    times: dict[str, dict[str, list[float]]] = {job: {"old": [], "new": []} for job in jobs}
    try:
        for i in range(args.pairs):
            order = ("old", "new") if i % 2 == 0 else ("new", "old")
            for job in jobs:
                for label in order:
                    times[job][label].append(workers[label].run(job))
    finally:
        for w in workers.values():
            w.close()
    result: dict[str, dict[str, Any]] = {}
    for job, t in times.items():
        ratios = [n / o for n, o in zip(t["new"], t["old"])]
        old, new = statistics.median(t["old"]), statistics.median(t["new"])
        result[job] = {"old_cpu_s": old, "new_cpu_s": new, "ratio_of_medians": new / old,
                       "pair_ratio_quartiles": _quartiles(ratios), "runs": t}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"{args.pairs} pairs (ABBA), CPU s      old      new  new/old   pair ratios q1 / median / q3")
    for job, r in result.items():
        q1, q2, q3 = r["pair_ratio_quartiles"]
        print(f"{job:>22} {r['old_cpu_s']:8.3f} {r['new_cpu_s']:8.3f} {r['ratio_of_medians']:8.3f}"
              f"   {q1:.3f} / {q2:.3f} / {q3:.3f}")


if __name__ == "__main__":
    if "--worker" in sys.argv:
        wp = argparse.ArgumentParser()
        wp.add_argument("--worker", action="store_true")
        wp.add_argument("--seconds", type=float, required=True)
        wp.add_argument("--set", action="append", default=[])
        wa = wp.parse_args()
        _worker(wa.seconds, wa.set)
    else:
        main()
