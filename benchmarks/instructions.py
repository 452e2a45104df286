"""This tree against an older one in machine instructions (valgrind's callgrind): ratios a noisy machine cannot move.

On a shared virtual machine the same job's time varies by up to 2x from run to run, so a goal of 10 %
cannot be judged by time alone.  The number of instructions a job executes does not depend on the
machine's load: callgrind counts them (to about 1 % between runs of the same tree: hash seeds, garbage
collection).  This script counts, per tree, the instructions of

* ``plant``: stepping the hil plant through ``replay_bench.py``'s drive (the scenario's inputs, nothing
  else): ``replay_bench.py``'s "plant alone";
* ``replay``: ``replay_log`` of that drive's emulated-ECU log (written by the tree's own ECU emulator and
  codec): ``replay_bench.py``'s "replay", its plant and codec built inside as there;
* ``frame``: the daemon's frame as ``auxhil bench`` runs it (the built-in ECU's sends on python-can's
  virtual bus, decoding, the plant, encoding, the loop's bookkeeping), on a simulated clock so that
  callgrind's slowness makes no frame late, with the warm-up off in both trees;
* ``startup``: the whole process of ``startup.py``'s ``auxhil replay`` and ``simulate`` jobs (a log of two
  frames, a one-step scenario) and of ``auxhil run --duration 0.0016`` (the daemon's start-up, one frame
  and its stop: its frames follow the clock, which callgrind slows 50x, so it runs one), after one run
  without callgrind has filled the stores kept between processes.

Each job runs twice under callgrind, once without the measured part (imports, build, log written) and
once with it; the difference, divided by the steps, is the figure.  Instructions are not seconds (a
cache miss or a libm call costs more than its count says), so this completes ``parity.py``'s timings;
it does not replace them.

The trees' processes run two at a time (the counts do not depend on it); under callgrind Python runs
about 50x slower: ``--seconds 4`` (plant) and ``12`` (replay) take about 2 and 7 minutes on 2 cores.
Needs valgrind (Debian: ``apt-get install valgrind``).

Usage: ``.venv/bin/python benchmarks/instructions.py --old /tmp/speed_old [--jobs plant,replay,frame]
[--like-for-like] [--set K=V]``
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from replay_bench import _scenario
from treeopts import add_tree_options, tree_env, trees

#: the measured job, run by ``python -c`` with the tree on PYTHONPATH; argv: job, seconds, passes, drive, overrides
JOB = r'''
import json, sys, tempfile
from pathlib import Path
from auxhil.plant.plant import build_plant
from auxhil.scenario import scenario_from_data
job, seconds, passes = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
drive = json.loads(sys.argv[4])
sets = sys.argv[5:]
from auxhil.config import parse_override
if sets:
    sc = scenario_from_data(drive, overrides=dict(parse_override(o) for o in sets))
else:
    sc = scenario_from_data(drive)
config = sc.config
h = config.runtime.frame_s
plant = build_plant(config)
if job == "plant":
    series = list(sc.inputs.items())
    rows = [{name: s.at(tick * h) for name, s in series} for tick in range(int(round(seconds / h)))]
    for _ in range(passes):
        for u in rows:
            plant.step(u)
    print("STEPS", len(rows))
elif job == "frame":
    import os
    from auxhil.runtime.clock import FakeClock
    from auxhil.runtime.daemon import Daemon
    from auxhil.runtime.notify import Notifier
    from auxhil.config import load_config
    ov = dict(parse_override(o) for o in sets) if sets else {}
    ov.update({"bus.interface": "virtual", "bus.channel": f"auxhil-cg-{os.getpid()}"})
    daemon = Daemon(load_config(None, ov), ecu=sc, clock=FakeClock(), notifier=Notifier({}))
    daemon.loop.warm = None  # simulated time: nothing to warm (either tree)
    frames = int(round(seconds / h))
    daemon.start()
    daemon.step_frames(frames * passes)
    daemon.close()
    print("STEPS", frames)
else:
    import can
    from auxhil.bus.codec import Codec
    from auxhil.ecu import EcuEmulator
    from auxhil.replay import replay_log
    codec = Codec.from_config(config, plant.output_names)
    ecu = EcuEmulator(sc, codec)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "ecu.blf"
        with can.Logger(str(log)) as w:
            for tick in range(ecu.ticks(h)):
                for _role, msg in ecu.frames_due(tick, h):
                    w.on_message_received(msg)
        steps = 0
        for _ in range(passes):
            steps = replay_log(log, config).steps
    print("STEPS", steps)
'''


def count(tree: str | None, job: str, seconds: float, passes: int, sets: list[str]) -> tuple[int, int]:
    """(instructions, steps) of one run of ``job`` under callgrind."""
    with tempfile.TemporaryDirectory() as tmp:
        proc = _callgrind([sys.executable, "-c", JOB, job, str(seconds), str(passes), json.dumps(_scenario(seconds)),
                           *sets], tree_env(tree), tmp, f"{job} in {tree or 'this tree'}")
    steps = next(int(ln.split()[1]) for ln in proc.stdout.splitlines() if ln.startswith("STEPS"))
    return _collected(proc), steps


def _callgrind(cmd: list[str], env: dict[str, str], cwd: str, what: str) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={Path(cwd) / 'callgrind.out'}",
                           *cmd], env=env, capture_output=True, text=True, cwd=cwd, check=False)
    if proc.returncode != 0:  # the job's own lines, not valgrind's (==PID==)
        said = [ln for ln in proc.stderr.splitlines() if not ln.startswith("==")]
        raise SystemExit(f"{what} failed: {said[-1] if said else proc.returncode}")
    return proc


def _collected(proc: subprocess.CompletedProcess[str]) -> int:
    return next(int(ln.split()[-1].replace(",", "")) for ln in proc.stderr.splitlines() if "Collected" in ln)


def count_startup(tree: str | None, command: str) -> int:
    """Instructions of one whole ``auxhil replay``, ``simulate`` or ``run`` (one frame) process."""
    env = tree_env(tree, bytecode=True)
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "one.yaml"
        scenario.write_text("duration_s: 0.0016\ninputs:\n  engine_speed_rpm: 800\n", encoding="utf-8")
        log = Path(tmp) / "two.blf"
        subprocess.run([sys.executable, "-c", TWO_FRAMES, str(log)], env=env, check=True)
        argv = {
            "replay": ["replay", str(log), "--csv", str(Path(tmp) / "rep")],
            "simulate": ["simulate", str(scenario), "--out", str(Path(tmp) / "sim"), "--no-plot"],
            "run": ["run", "--duration", "0.0016", "--quiet", "-c", f"instructions-{Path(tmp).name}"],
        }[command]
        cmd = [sys.executable, "-m", "auxhil", *argv]
        subprocess.run(cmd, env=env, cwd=tmp, check=True, capture_output=True)  # fills the stores
        return _collected(_callgrind(cmd, env, tmp, f"{command} in {tree or 'this tree'}"))


#: writes startup.py's log of two frames to argv[1]
TWO_FRAMES = (
    "import sys, can\n"
    "with can.Logger(sys.argv[1]) as w:\n"
    "    for i in range(2):\n"
    "        w.on_message_received(can.Message(arbitration_id=0x7FF, data=bytes(8), timestamp=i * 0.01))\n"
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_tree_options(parser)
    parser.add_argument("--jobs", default="plant,replay", help="comma-separated: plant, replay, frame, startup")
    parser.add_argument("--plant-seconds", type=float, default=4.0, help="the drive for plant (default 4 s)")
    parser.add_argument("--replay-seconds", type=float, default=12.0, help="the drive for replay (default 12 s)")
    parser.add_argument("--frame-seconds", type=float, default=4.0, help="the drive for frame (default 4 s)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("expected valgrind on PATH (Debian: apt-get install valgrind), but found none")
    both = trees(args)
    jobs = [j for j in args.jobs.split(",") if j]
    for j in jobs:
        if j not in ("plant", "replay", "frame", "startup"):
            raise SystemExit(f"--jobs: expected plant, replay, frame or startup, but got {j!r}")
    seconds = {"plant": args.plant_seconds, "replay": args.replay_seconds, "frame": args.frame_seconds}
    stepped = [j for j in jobs if j != "startup"]
    runs = [(label, job, passes) for job in stepped for label in both for passes in (0, 1)]
    starts = [(label, command) for command in ("replay", "simulate", "run") if "startup" in jobs for label in both]
    with ThreadPoolExecutor(max_workers=2) as pool:
        counted = dict(zip(runs, pool.map(
            lambda r: count(both[r[0]][0], r[1], seconds[r[1]], r[2], both[r[0]][1]), runs)))
        started = dict(zip(starts, pool.map(lambda r: count_startup(both[r[0]][0], r[1]), starts)))
    result: dict[str, dict[str, float]] = {}
    for command in ("replay", "simulate", "run"):
        if (("old", command)) in started:
            fig = {label: float(started[(label, command)]) for label in both}
            fig["new_over_old"] = fig["new"] / fig["old"]
            result[f"startup_{command}_instructions"] = fig
    for job in stepped:
        fig: dict[str, float] = {}
        for label in both:
            (base, _), (total, steps) = counted[(label, job, 0)], counted[(label, job, 1)]
            fig[label] = (total - base) / steps
        fig["new_over_old"] = fig["new"] / fig["old"]
        result[f"{job}_instructions_per_step"] = fig
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print("instructions (callgrind)                     old          new   new/old")
    for key, fig in result.items():
        print(f"{key:>32} {fig['old']:12.0f} {fig['new']:12.0f} {fig['new_over_old']:8.3f}")


if __name__ == "__main__":
    main()
