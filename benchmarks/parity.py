"""This tree against an older one: ``auxhil bench`` and ``benchmarks/replay_bench.py``, interleaved.

Each run starts both jobs once per tree (old, new, old, new, ...: a drift of
the machine's load hits both alike), the older tree by ``PYTHONPATH=DIR``
with this venv, and the median of every figure over the runs is printed with
the new/old ratio.  The figures:

* ``replay_s``, ``plant_only_s``: wall seconds of ``replay_bench.py`` (a 60 s
  emulated-ECU log replayed through the hil plant; the plant stepped alone),
  ``replay_cpu_s``, ``plant_only_cpu_s``: the same in CPU seconds of the
  process (the figures that hold on a loaded machine);
* ``frame_median_us``, ``frame_hot_median_us``: ``auxhil bench --no-mil``'s
  frame compute median in the real-time loop and back to back.

``--like-for-like`` gives the new tree the old one's work (``treeopts``: the physics, E2E and LIN
schedule the pre-refactor tree lacks, switched off).  ``--set KEY=VALUE`` applies to the new tree
only, ``--old-set`` to the old one: with ``--old`` and
``--new`` the same tree they give what a feature costs (``--old . --new . --old-set
compressor.piston_clearance_m=0``: the blow-by's cost).

Usage: ``.venv/bin/python benchmarks/parity.py --old /tmp/speed_old [--runs 5] [--seconds 10] [--like-for-like]
[--set K=V] [--json]``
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
from typing import Any

from treeopts import add_tree_options, tree_env, trees

HERE = Path(__file__).resolve().parent


def _json(cmd: list[str], pythonpath: str | None) -> dict[str, Any]:
    env = tree_env(pythonpath)
    # run outside the worktree: ``python -m`` puts its working directory first on sys.path
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=tmp).stdout
    return json.loads(out[out.index("{"):])


def figures(pythonpath: str | None, seconds: float, sets: list[str]) -> dict[str, float]:
    """One run of both jobs in one tree, with the parameter overrides ``sets``."""
    opts = [f"--set={o}" for o in sets]
    replay = _json([sys.executable, str(HERE / "replay_bench.py"), "--json", *opts], pythonpath)
    bench = _json([sys.executable, "-m", "auxhil", "bench", "--no-mil", "--seconds", str(seconds), "--json", *opts],
                  pythonpath)
    return {
        "replay_s": replay["replay_s"],
        "plant_only_s": replay["plant_only_s"],
        "replay_cpu_s": replay.get("replay_cpu_s", float("nan")),
        "plant_only_cpu_s": replay.get("plant_only_cpu_s", float("nan")),
        "frame_median_us": bench["frame_compute_us"]["median"],
        "frame_hot_median_us": bench["frame_compute_hot_us"]["median"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_tree_options(parser)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0, help="auxhil bench --seconds (default 10)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    runs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
    for i in range(args.runs):
        for label, (path, sets) in trees(args).items():
            runs[label].append(figures(path, args.seconds, sets))
            if not args.json:
                print(f"run {i + 1} {label}: {json.dumps(runs[label][-1])}", flush=True)
    result = {
        key: {
            "old": statistics.median(r[key] for r in runs["old"]),
            "new": statistics.median(r[key] for r in runs["new"]),
        }
        for key in runs["old"][0]
    }
    for fig in result.values():
        fig["new_over_old"] = fig["new"] / fig["old"]
    result["load_average"] = dict(zip(("1", "5", "15"), os.getloadavg()))
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"\nmedian of {args.runs} interleaved runs        old        new   new/old")
    for key, fig in result.items():
        if key != "load_average":
            print(f"{key:>28} {fig['old']:10.3f} {fig['new']:10.3f} {fig['new_over_old']:8.3f}")
    print("load average: " + " ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
