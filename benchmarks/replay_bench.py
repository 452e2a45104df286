"""Offline replay speed: a 60 s emulated-ECU log replayed through the hil plant.

Reports, in one run:

* the replay's factor faster than real time (goal: >= 20),
* the floor: merely reading and decoding the same log with python-can and
  cantools (``LogReader`` + ``Database.decode_message`` of every known id),
* the ratio replay time / floor time, and the plant-only time (the plant
  stepped with the same inputs, no bus layer), which shows where the time goes.

``--set KEY=VALUE`` (repeatable) overrides a parameter, e.g.
``compressor.piston_clearance_m=0`` to measure what the blow-by costs.

Usage: ``.venv/bin/python benchmarks/replay_bench.py [--seconds 60] [--format .blf] [--set K=V] [--json]``
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import can
import cantools

from auxhil.bus.codec import Codec
from auxhil.config import parse_override
from auxhil.ecu import EcuEmulator
from auxhil.plant.plant import build_plant
from auxhil.replay import replay_log
from auxhil.scenario import scenario_from_data


def _scenario(seconds: float) -> dict:
    return {
        "duration_s": seconds,
        "inputs": {
            "engine_speed_rpm": [[0, 800], [seconds * 0.3, 3000], [seconds * 0.6, 1500], [seconds, 2500]],
            "electrical_load_w": [[0, 600], [seconds * 0.5, 600], [seconds * 0.5, 1800]],
            "ac_clutch": [[0, 0], [seconds * 0.2, 0], [seconds * 0.2, 1]],
            "ac_duty": 0.7,
            "pump_valve_duty": [[0, 0.1], [seconds, 0.9]],
            "steering_torque_nm": [[0, 0], [seconds * 0.4, 4], [seconds * 0.8, -4]],
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--format", default=".blf")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="parameter override")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    sc = scenario_from_data(_scenario(args.seconds), overrides=dict(parse_override(o) for o in args.set))
    config = sc.config
    plant = build_plant(config)
    codec = Codec.from_config(config, plant.output_names)
    ecu = EcuEmulator(sc, codec)
    h = config.runtime.frame_s
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / f"ecu60{args.format}"
        with can.Logger(str(log)) as w:
            for tick in range(ecu.ticks(h)):
                for _role, msg in ecu.frames_due(tick, h):
                    w.on_message_received(msg)

        # floor: read + decode with python-can and cantools
        # (the LIN schedule's LDF is not a cantools format: its few frames count as unknown ids here)
        dbs = [cantools.database.load_file(str(p)) for p in codec.database_paths if p.suffix.lower() != ".ldf"]
        t = time.perf_counter()
        n_frames = 0
        for msg in can.LogReader(str(log)):
            n_frames += 1
            for db in dbs:
                try:
                    db.decode_message(msg.arbitration_id, msg.data)
                    break
                except (KeyError, cantools.database.DecodeError):
                    continue
        floor_s = time.perf_counter() - t

        t = time.perf_counter()
        c = time.process_time()
        res = replay_log(log, config)
        replay_s = time.perf_counter() - t
        replay_cpu_s = time.process_time() - c

        # plant only: the same steps with the scenario's inputs (auxhil simulate's loop, no bus layer)
        plant2 = build_plant(config)
        series = list(sc.inputs.items())
        t = time.perf_counter()
        c = time.process_time()
        for tick in range(res.steps):
            tt = tick * h
            plant2.step({name: s.at(tt) for name, s in series})
        plant_s = time.perf_counter() - t
        plant_cpu_s = time.process_time() - c

    figures = {
        "log_seconds": res.duration_s,
        "frames": n_frames,
        "steps": res.steps,
        "replay_s": replay_s,
        "faster_than_real_time": res.duration_s / replay_s,
        "floor_read_decode_s": floor_s,
        "replay_over_floor": replay_s / floor_s,
        "plant_only_s": plant_s,
        # CPU seconds of this process: the figures that hold on a shared machine
        "replay_cpu_s": replay_cpu_s,
        "plant_only_cpu_s": plant_cpu_s,
        "bus_layer_s": replay_s - plant_s,
        "plant_step_us": plant_s / res.steps * 1e6,
    }
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for k, v in figures.items():
            print(f"{k:>24}: {v:.4g}" if isinstance(v, float) else f"{k:>24}: {v}")


if __name__ == "__main__":
    main()
