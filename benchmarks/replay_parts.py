"""Offline replay of a 60 s daemon recording, split into its three parts, against an older tree.

The recording holds the ECU's frames and the simulator's (a replay of the
emulated ECU's log with ``out=``, which is what ``auxhil run --record`` writes:
inputs as received plus every frame sent).  Each tree replays its own recording
of the same drive, made by its own ECU and simulator (a tree decodes only its
own frame layouts: an older tree without E2E refuses this one's protected AC
commands and would replay a drive with the compressor at rest).  Measured, in CPU seconds of this
process (``time.process_time``: the figure that holds on a shared machine):

* ``replay``: :func:`auxhil.replay.replay_log` of the recording, no outputs
  (what ``auxhil validate`` and ``replay --csv`` pay before writing);
* ``read_decode``: the same log read by :class:`auxhil.logread.LogSource` and
  every frame fed to the codec's decoder (``Codec.feed``), nothing else;
* ``plant``: the plant stepped with the very inputs the replay gave it
  (recorded once from ``Codec.inputs``), nothing else;
* ``overhead`` = replay - read_decode - plant: the tick grid, the inputs
  lookup, the bookkeeping (goal <= 50 % of replay);
* ``x_real_time`` = 60 s / replay (goal >= 50 per core).

``--ecu-only`` replays the emulated ECU's log alone instead (``replay_bench.py``'s replay, in parts).

Each figure is the median of ``--runs`` runs, the trees interleaved
(``--old DIR`` runs this very script again in a subprocess with
``PYTHONPATH=DIR``).

``--set KEY=VALUE`` (repeatable) overrides a parameter in this tree's runs,
``--old-set`` in the old tree's: the like-for-like comparison with a tree that
lacks a feature switches the feature off here; ``--like-for-like`` switches off all that the
pre-refactor tree lacks (:func:`treeopts.like_for_like`).

Usage: ``.venv/bin/python benchmarks/replay_parts.py [--old /tmp/speed_old] [--runs 5] [--seconds 60]
[--like-for-like] [--ecu-only] [--set K=V] [--json]``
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

# the same 60 s drive as replay_bench.py (this folder is on sys.path when a benchmark runs as a script)
from replay_bench import _scenario as drive
from treeopts import like_for_like

from auxhil.bus.codec import Codec
from auxhil.config import parse_override
from auxhil.ecu import EcuEmulator
from auxhil.logread import LogSource
from auxhil.plant.plant import build_plant
from auxhil.replay import TICK_SLACK_FRAMES, replay_log
from auxhil.scenario import scenario_from_data


def make_recording(folder: Path, seconds: float, sets: list[str] | None = None,
                   ecu_only: bool = False) -> tuple[Path, object]:
    """The emulated ECU's log, then a replay of it writing ECU + simulator frames: the daemon recording.

    ``sets``: the parameter overrides of the runs, the recording's too (``mapping.e2e={}``: a
    recording without E2E protection).  ``ecu_only``: the ECU's log itself (``replay_bench.py``'s).
    """
    sc = scenario_from_data(drive(seconds), overrides=dict(parse_override(o) for o in sets or ()))
    config = sc.config
    plant = build_plant(config)
    codec = Codec.from_config(config, plant.output_names)
    ecu = EcuEmulator(sc, codec)
    h = config.runtime.frame_s
    ecu_log = folder / "ecu.blf"
    with can.Logger(str(ecu_log)) as w:
        for tick in range(ecu.ticks(h)):
            for _role, msg in ecu.frames_due(tick, h):
                w.on_message_received(msg)
    if ecu_only:
        return ecu_log, config
    recording = folder / "daemon.blf"
    replay_log(ecu_log, config, out=recording)
    return recording, config


def _cpu(fn: object) -> float:
    t = time.process_time()
    fn()  # type: ignore[operator]
    return time.process_time() - t


def measure(recording: Path, config: object) -> dict[str, float]:
    """One run of the three parts."""
    plant = build_plant(config)  # type: ignore[arg-type]
    codec = Codec.from_config(config, plant.output_names)  # type: ignore[arg-type]
    h = plant.h

    def read_decode() -> None:
        feed = codec.feed
        t0 = None
        for msg in LogSource(recording):
            if t0 is None:
                t0 = msg.timestamp
            feed(msg, msg.timestamp - t0)

    # the inputs the replay's plant sees, tick by tick (same grid and slack as replay_log)
    codec2 = Codec.from_config(config, plant.output_names)  # type: ignore[arg-type]
    inputs: list[dict[str, float]] = []
    frames = list(LogSource(recording))
    t0 = frames[0].timestamp
    i = 0
    tick = 0
    while i < len(frames):
        limit = t0 + (tick + TICK_SLACK_FRAMES) * h
        while i < len(frames) and frames[i].timestamp <= limit:
            codec2.feed(frames[i], frames[i].timestamp - t0)
            i += 1
        inputs.append(dict(codec2.inputs(tick * h)))
        tick += 1

    def step_plant() -> None:
        step = plant.step
        for u in inputs:
            step(u)

    replay_s = _cpu(lambda: replay_log(recording, config))  # type: ignore[arg-type]
    read_s = _cpu(read_decode)
    plant_s = _cpu(step_plant)
    seconds = len(inputs) * h
    return {
        "log_s": seconds,
        "replay_s": replay_s,
        "read_decode_s": read_s,
        "plant_s": plant_s,
        "overhead_s": replay_s - read_s - plant_s,
        "overhead_share": (replay_s - read_s - plant_s) / replay_s,
        "x_real_time": seconds / replay_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", help="an older tree to compare with (PYTHONPATH)")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter override for this tree's runs (repeatable)")
    parser.add_argument("--old-set", action="append", default=[], metavar="KEY=VALUE",
                        help="parameter override for the old tree's runs (repeatable)")
    parser.add_argument("--like-for-like", action="store_true",
                        help="this tree does the old one's work (treeopts.like_for_like); before the --set overrides")
    parser.add_argument("--ecu-only", action="store_true",
                        help="replay the emulated ECU's log alone (replay_bench.py's) instead of a daemon recording")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--once", type=Path, help=argparse.SUPPRESS)  # one run in this folder, JSON out
    args = parser.parse_args()
    if args.once is not None:  # the recording of this tree (made by the first run), then one measurement
        recording = args.once / ("ecu.blf" if args.ecu_only else "daemon.blf")
        if not recording.exists():
            make_recording(args.once, args.seconds, args.set, ecu_only=args.ecu_only)
        overrides = dict(parse_override(o) for o in args.set)
        config = scenario_from_data(drive(args.seconds), overrides=overrides).config
        print(json.dumps(measure(recording, config)))
        return
    sets = [*like_for_like(None), *args.set] if args.like_for_like else args.set
    trees = [("new", None, sets)] + ([("old", args.old, args.old_set)] if args.old else [])
    with tempfile.TemporaryDirectory() as tmp:
        runs: dict[str, list[dict[str, float]]] = {name: [] for name, _, _ in trees}
        for _ in range(args.runs):
            for name, path, sets in trees:
                env = dict(os.environ)
                if path:
                    env["PYTHONPATH"] = path
                folder = Path(tmp) / name
                folder.mkdir(exist_ok=True)
                out = subprocess.run(
                    [sys.executable, str(Path(__file__).resolve()), "--once", str(folder),
                     "--seconds", str(args.seconds), *(["--ecu-only"] if args.ecu_only else []),
                     *(f"--set={o}" for o in sets)],
                    env=env, cwd=tmp, check=True, capture_output=True, text=True,
                ).stdout
                runs[name].append(json.loads(out.strip().splitlines()[-1]))
    medians = {name: {k: statistics.median(r[k] for r in runs[name]) for k in runs[name][0]} for name in runs}
    if args.json:
        print(json.dumps({"load_average": os.getloadavg(), "medians": medians, "runs": runs}, indent=2))
        return
    print(f"load average at the end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    print(f"{'figure':>15} " + " ".join(f"{name:>9}" for name in medians) + ("  new/old" if args.old else ""))
    for k in medians["new"]:
        ratio = f"  {medians['new'][k] / medians['old'][k]:7.3f}" if args.old and medians["old"][k] else ""
        print(f"{k:>15} " + " ".join(f"{m[k]:9.3f}" for m in medians.values()) + ratio)


if __name__ == "__main__":
    main()
