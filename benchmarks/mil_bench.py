"""The mil plant stepped through the benchmarks' drive, in-process, against an older tree.

Each run is a process (``python -c``) that builds the mil plant for the shared
drive of ``replay_bench`` (``--seconds`` of simulated time), steps it with
``auxhil.simulate.run_plant`` and reports the CPU seconds of the stepping
alone (``time.process_time``: start-up and the plant build are left out,
``simulate_bench.py --fidelity mil`` measures the whole command).  Trees are
interleaved (``--old DIR`` runs with ``PYTHONPATH=DIR``), medians of ``--runs``;
``--per-device`` adds each device's share (CPU time inside its ``step``, which
adds a timer call per step).

Usage: ``.venv/bin/python benchmarks/mil_bench.py [--old /tmp/mil_old] [--runs 5] [--seconds 2]
[--per-device] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

_CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import auxhil
print(json.dumps({"tree": auxhil.__file__}))
from replay_bench import _scenario
from auxhil.plant.plant import build_plant
from auxhil.scenario import scenario_from_data
from auxhil.simulate import run_plant
seconds = float(sys.argv[2])
sc = scenario_from_data({**_scenario(seconds), "fidelity": "mil"})
plant = build_plant(sc.config, "mil")
spent = {}
if sys.argv[3] == "1":
    for d in plant.devices:
        def timed(t, h, x, u, step=d.step, name=d.name, clock=time.thread_time):
            c = clock()
            r = step(t, h, x, u)
            spent[name] = spent.get(name, 0.0) + clock() - c
            return r
        d.step = timed
c = time.process_time()
run_plant(plant, sc)
print(json.dumps({"cpu_s": time.process_time() - c, "devices": spent}))
"""


def _once(pythonpath: str | None, seconds: float, per_device: bool) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    here = str(Path(__file__).resolve().parent)
    # cwd: not the worktree, whose auxhil ``python -c`` would import before PYTHONPATH's
    out = subprocess.run([sys.executable, "-c", _CHILD, here, str(seconds), "1" if per_device else "0"],
                         env=env, check=True, capture_output=True, text=True, cwd=tempfile.gettempdir()).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", help="an older tree to compare with (PYTHONPATH)")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds of the drive")
    parser.add_argument("--per-device", action="store_true", help="each device's CPU time inside its step")
    parser.add_argument("--json", action="store_true", help="print the medians as one JSON object")
    args = parser.parse_args()
    trees = [("new", None)] + ([("old", args.old)] if args.old else [])
    samples: dict[str, list[dict]] = {name: [] for name, _ in trees}
    load = [os.getloadavg()[0]]
    for _ in range(args.runs):
        for name, pp in trees:
            samples[name].append(_once(pp, args.seconds, args.per_device))
        load.append(os.getloadavg()[0])
    result: dict[str, object] = {}
    for name, rows in samples.items():
        cpu = statistics.median(r["cpu_s"] for r in rows)
        entry: dict[str, object] = {"cpu_s": cpu, "x_real_time_cpu": args.seconds / cpu}
        if args.per_device:
            entry["devices_cpu_s"] = {d: statistics.median(r["devices"].get(d, 0.0) for r in rows)
                                      for d in rows[0]["devices"]}
        result[name] = entry
    if args.old:
        result["speed-up"] = samples and statistics.median(
            o["cpu_s"] / n["cpu_s"] for n, o in zip(samples["new"], samples["old"]))
    result["load_average"] = {"min": min(load), "max": max(load)}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"{args.seconds:g} s of the mil drive, plant stepping only: median of {args.runs}")
    for name, _ in trees:
        entry = result[name]
        assert isinstance(entry, dict)
        line = f"  {name}: {entry['cpu_s']:.2f} s CPU, {entry['x_real_time_cpu']:.2f}x real time"
        if args.per_device:
            line += "  (" + ", ".join(f"{d} {v:.2f} s" for d, v in entry["devices_cpu_s"].items()) + ")"
        print(line)
    if args.old:
        print(f"  speed-up (median of the per-run ratios): {result['speed-up']:.2f}x")
    print(f"  load average {min(load):.1f}-{max(load):.1f}")


if __name__ == "__main__":
    main()
