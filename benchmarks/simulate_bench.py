"""``auxhil simulate`` of a 60 s scenario, whole command, against an older tree.

Runs ``auxhil simulate SCENARIO --out DIR`` (with the plot) and the same with
``--no-plot`` as processes, both trees interleaved (``--old DIR`` runs with
``PYTHONPATH=DIR``), ``--runs`` times; prints medians of CPU seconds (user +
system of the process: the figure that holds on a shared machine) and wall
seconds, the factor faster than real time, and the plot's share (with-plot
minus no-plot, so it includes importing matplotlib).

CPU time adds up both cores (the output worker's included: ``auxhil simulate`` writes its files
in a second process while the plant runs), so the wall time is the figure of that overlap: it
means something only on a machine with a core to spare.  On a loaded machine the figure that holds
is the run's process's own CPU time ("main CPU s": the plant, the start-up, whatever the worker does
not do): with a core to spare the command takes about that long plus the worker's draw after the run.
The trees run compiled to bytecode
(``PYTHONDONTWRITEBYTECODE`` dropped, as an installed package runs), after one warm-up run each.

Usage: ``.venv/bin/python benchmarks/simulate_bench.py [--old /tmp/speed_old] [--runs 5] [--fidelity hil]
[--seconds 60] [--no-plot-only] [--json]``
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

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from replay_bench import _scenario as scenario  # the benchmarks' shared drive

#: runs ``auxhil`` and reports its own CPU time (the worker's is in the total that wait4 gives)
WRAPPER = (
    "import resource, runpy, sys\n"
    "sys.argv = ['auxhil'] + sys.argv[1:]\n"
    "try:\n"
    "    runpy.run_module('auxhil', run_name='__main__')\n"
    "finally:\n"
    "    me = resource.getrusage(resource.RUSAGE_SELF)\n"
    "    sys.stderr.write(f'SELF_CPU={me.ru_utime + me.ru_stime}\\n')\n"
)


def _once(argv: list[str], pythonpath: str | None, cwd: str) -> tuple[float, float, float]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", WRAPPER, *argv], env=env, cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    assert proc.stderr is not None
    err = proc.stderr.read().decode(errors="replace")  # a line or two: they fit the pipe's buffer
    proc.stderr.close()
    if status != 0:
        raise SystemExit(f"{argv} failed with status {status}: {err[-500:]}")
    own = next((float(ln[9:]) for ln in err.splitlines() if ln.startswith("SELF_CPU=")), float("nan"))
    return usage.ru_utime + usage.ru_stime, wall, own


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", help="an older tree to compare with (PYTHONPATH)")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--fidelity", default="hil", choices=("hil", "mil"))
    parser.add_argument("--no-plot-only", action="store_true", help="only the --no-plot runs (the mil figure)")
    parser.add_argument("--json", action="store_true", help="print the medians as one JSON object")
    args = parser.parse_args()
    variants = [("no-plot", ["--no-plot"])] if args.no_plot_only else [("plot", []), ("no-plot", ["--no-plot"])]
    trees = [("new", None)] + ([("old", args.old)] if args.old else [])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "drive.yaml"
        path.write_text(yaml.safe_dump({**scenario(args.seconds), "fidelity": args.fidelity}), encoding="utf-8")
        samples: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
        for _tree, pp in trees:  # bytecode, the stores kept between processes
            root = Path(pp) if pp else Path(__file__).resolve().parent.parent
            subprocess.run([sys.executable, "-m", "compileall", "-q", str(root / "auxhil")], check=True,
                           stdout=subprocess.DEVNULL)
            _once(["simulate", str(path), "--out", str(Path(tmp) / "warm"), "--no-plot"], pp, tmp)
        for _ in range(args.runs):
            for variant, extra in variants:
                for tree, pp in trees:
                    argv = ["simulate", str(path), "--out", str(Path(tmp) / f"{tree}-{variant}"), *extra]
                    samples.setdefault((tree, variant), []).append(_once(argv, pp, tmp))
    result: dict[str, dict[str, float]] = {}
    for (tree, variant), rows in samples.items():
        cpu = statistics.median(r[0] for r in rows)
        wall = statistics.median(r[1] for r in rows)
        own = statistics.median(r[2] for r in rows)
        result[f"{tree} {variant}"] = {"cpu_s": cpu, "wall_s": wall, "main_cpu_s": own,
                                       "x_real_time_cpu": args.seconds / cpu, "x_real_time_wall": args.seconds / wall,
                                       "x_real_time_main_cpu": args.seconds / own}
    if not args.no_plot_only:
        for tree, _ in trees:
            pairs = list(zip(samples[(tree, "plot")], samples[(tree, "no-plot")]))
            result[f"{tree} the plot"] = {"cpu_s": statistics.median(a[0] - b[0] for a, b in pairs),
                                          "wall_s": statistics.median(a[1] - b[1] for a, b in pairs),
                                          "main_cpu_s": statistics.median(a[2] - b[2] for a, b in pairs)}
    if args.json:
        print(json.dumps({**result, "load_average": os.getloadavg()}, indent=2))
        return
    print(f"{args.seconds:g} s {args.fidelity} simulate: median of {args.runs}")
    print(f"{'tree':>4} {'variant':>8} {'CPU s':>7} {'wall s':>7} {'main CPU s':>10}"
          "   x real time: CPU, wall, main CPU")
    for key, fig in result.items():
        tree, variant = key.split(" ", 1)
        if variant == "the plot":
            print(f"{tree:>4} the plot (with - without): {fig['cpu_s']:.3f} s CPU, {fig['wall_s']:.3f} s wall,"
                  f" {fig['main_cpu_s']:.3f} s main CPU")
        else:
            print(f"{tree:>4} {variant:>8} {fig['cpu_s']:7.3f} {fig['wall_s']:7.3f} {fig['main_cpu_s']:10.3f}"
                  f"   {fig['x_real_time_cpu']:.1f}, {fig['x_real_time_wall']:.1f}, {fig['x_real_time_main_cpu']:.1f}")
    print("load average: " + " ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
