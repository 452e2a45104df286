"""Start-up of ``auxhil run``, ``replay`` and ``simulate``: wall time and peak RSS of a minimal job.

Each command is run as its own process on the smallest job it takes:

* ``simulate``: a one-step scenario, no plot;
* ``replay``: a log of two frames;
* ``run``: the daemon on the virtual bus with ``--duration 0.2`` (start-up = wall time - 0.2 s; its RSS is
  the daemon's; its CPU includes the frames of those 0.2 s).

Wall time is what a user waits; CPU time (user + system of the process) is the figure that holds on a
shared machine.

``--old DIR`` runs the same jobs with ``PYTHONPATH=DIR`` (an older tree, e.g. ``git archive`` of main)
interleaved with the current one, ``--runs`` times each; medians are printed.  ``--hide-extras`` runs every
process with asammdf and CoolProp made unimportable, as in the default install (no mf4 or refrigerant extra).
``--json`` prints the medians as one JSON object.

The trees are measured as an installed package runs: their modules compiled to bytecode first
(``compileall``; ``PYTHONDONTWRITEBYTECODE`` is dropped from the processes' environment, else every
start-up compiles auxhil's sources again), and after one warm-up run of each job per tree, which fills
the stores kept between processes (the alternator map, the parameter file's data, the LDF's parse tree).

Usage: ``.venv/bin/python benchmarks/startup.py [--old /tmp/speed_old] [--runs 5] [--hide-extras]``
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

import can

RUN_S = 0.2
#: the wrapper every process runs: optionally hides asammdf and CoolProp (the mf4 and refrigerant extras),
#: then reports which extras got imported
WRAPPER = (
    "import sys, runpy\n"
    "if {hide!r}: sys.modules['asammdf'] = sys.modules['CoolProp'] = None\n"
    "sys.argv = ['auxhil'] + sys.argv[1:]\n"
    "try:\n"
    "    runpy.run_module('auxhil', run_name='__main__')\n"
    "finally:\n"
    "    extras = [m for m in ('asammdf', 'pandas', 'matplotlib', 'fmpy', 'CoolProp', 'scipy') if sys.modules.get(m)]\n"
    "    sys.stderr.write('EXTRAS=' + ','.join(extras) + '\\n')\n"
    "    hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')][0].split()[1]\n"
    "    sys.stderr.write('HWM_KB=' + hwm + '\\n')\n"
)


def _jobs(tmp: Path) -> dict[str, tuple[list[str], float]]:
    scenario = tmp / "one.yaml"
    scenario.write_text("duration_s: 0.0016\ninputs:\n  engine_speed_rpm: 800\n", encoding="utf-8")
    log = tmp / "two.blf"
    with can.Logger(str(log)) as w:
        for i in range(2):
            w.on_message_received(can.Message(arbitration_id=0x7FF, data=bytes(8), timestamp=i * 0.01))
    return {
        "simulate": (["simulate", str(scenario), "--out", str(tmp / "sim"), "--no-plot"], 0.0),
        "replay": (["replay", str(log), "--csv", str(tmp / "rep")], 0.0),
        "run": (["run", "--duration", str(RUN_S), "--quiet"], RUN_S),
    }


def _compile(tree: str | None) -> None:
    """Bytecode for a tree's modules, as an installed package has it (pip compiles at install)."""
    root = Path(tree) if tree else Path(__file__).resolve().parent.parent
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(root / "auxhil")], check=True,
                   stdout=subprocess.DEVNULL)


def _once(argv: list[str], pythonpath: str | None, hide: bool, cwd: Path) -> tuple[float, float, float, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    t = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", WRAPPER.format(hide=hide), *argv],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=cwd,
    )
    _, status, usage = os.wait4(proc.pid, 0)  # the child's own CPU time: the machine may be shared
    wall = time.perf_counter() - t
    assert proc.stderr is not None
    err = proc.stderr.read().decode(errors="replace")  # a few lines: they fit the pipe's buffer
    proc.stderr.close()
    cpu = usage.ru_utime + usage.ru_stime
    if status != 0:
        raise SystemExit(f"{argv[0]} failed ({status}): {err[-500:]}")
    extras = next((ln[7:] for ln in err.splitlines() if ln.startswith("EXTRAS=")), "?")
    # the process's own high-water mark (ru_maxrss would include the forked parent's image)
    hwm = next((float(ln[7:]) for ln in err.splitlines() if ln.startswith("HWM_KB=")), float("nan"))
    return wall, cpu, hwm / 1024.0, extras


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", help="an older tree to compare with (PYTHONPATH)")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--hide-extras", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    trees = [("new", None)] + ([("old", args.old)] if args.old else [])
    with tempfile.TemporaryDirectory() as tmp:
        jobs = _jobs(Path(tmp))
        samples: dict[tuple[str, str], list[tuple[float, float, float, str]]] = {}
        for _tree, path in trees:
            _compile(path)
            for argv, _fixed in jobs.values():  # warm-up: fills the stores kept between processes
                _once(argv, path, args.hide_extras, Path(tmp))
        for _ in range(args.runs):
            for name, (argv, fixed) in jobs.items():
                for tree, path in trees:
                    wall, cpu, rss, extras = _once(argv, path, args.hide_extras, Path(tmp))
                    # the daemon's --duration is wall time; of CPU it takes what its frames cost
                    samples.setdefault((name, tree), []).append((wall - fixed, cpu, rss, extras))
    result = {}
    for (name, tree), rows in samples.items():
        wall, cpu, rss = (statistics.median(r[k] for r in rows) for k in range(3))
        result[f"{name} {tree}"] = {"wall_s": wall, "cpu_s": cpu, "rss_mb": rss, "extras": rows[-1][3]}
    if args.json:
        print(json.dumps({**result, "load_average": os.getloadavg()}, indent=2))
        return
    print(f"{'command':>9} {'tree':>4} {'wall s':>7} {'CPU s':>6} {'peak RSS MB':>11}  extras imported (last run)")
    for key, fig in result.items():
        name, tree = key.split()
        extras = fig["extras"] or "-"
        print(f"{name:>9} {tree:>4} {fig['wall_s']:7.3f} {fig['cpu_s']:6.3f} {fig['rss_mb']:11.1f}  {extras}")
    print("load average: " + " ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
