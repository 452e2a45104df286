"""Vectorised batch plant: hil plants per core in real time, against the same plants stepped one by one.

Plants of belt + hil compressor + hil pump (``array`` rows), or the whole hil plant with the alternator
(``whole`` rows, ``--alternator``), parameters varied per plant (compressor bore, pump relief pressure,
alternator stator resistance: 100 distinct points, repeated beyond 100 plants to keep the set-up short; the
step's cost does not depend on whether the points differ).  For each ``N``: one ``VectorPlant`` of ``N``
plants stepped ``--steps`` times with array inputs; CPU seconds per step (median of ``--runs``) and
``plants in real time per core = N * h / (CPU seconds per step)``.  The reference is ``--singles`` single
``Plant`` objects of the same devices stepped one after the other (their cost is linear in their number,
so one count gives the rate; ``ratio`` = cost per plant-step of the singles over the vector plant's).

``--old DIR`` (a tree of the package, e.g. ``git archive main | tar -x -C DIR``) measures the vector rows
of both trees instead, interleaved run by run in fresh processes (``PYTHONPATH=DIR`` for the old one), and
gives the medians and ``old / new``.

Usage: ``.venv/bin/python benchmarks/vector_bench.py [--steps 300] [--runs 5] [--alternator] [--sizes N ...]
[--old DIR] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence

import numpy as np

from auxhil.config import Config, config_from_data, load_config
from auxhil.devices.compressor import Compressor, CompressorParams
from auxhil.devices.pump import PumpHil, PumpParams
from auxhil.devices.vector import ALL_DEVICES, build_vector_plant
from auxhil.plant.plant import Plant, build_plant

SIZES = (1, 100, 1000, 5000)
ARRAY_DEVICES = ("compressor", "pump")


def _configs(n: int, points: int = 100) -> list[Config]:
    """``n`` parameter sets cycling over ``points`` distinct ones (compressor bore, pump relief pressure)."""
    base = load_config(None)
    if n == 1:
        return [base]
    m = min(n, points)
    distinct = [config_from_data(base.raw, {"compressor.bore_m": 0.026 + 0.005 * k / (m - 1),
                                            "pump.relief_pressure_bar": 70.0 + 40.0 * k / (m - 1),
                                            "alternator.stator_resistance_ohm": 0.015 + 0.01 * k / (m - 1)},
                                 base.source)
                for k in range(m)]
    return [distinct[k % m] for k in range(n)]


def _inputs(n: int, steps: int) -> list[dict[str, np.ndarray]]:
    k = np.arange(n)
    return [{
        "engine_speed_rpm": 800.0 + 2500.0 * np.sin(0.001 * i + k) ** 2,
        "ac_clutch": np.ones(n),
        "ac_duty": 0.5 + 0.4 * np.sin(0.002 * i + k),
        "pump_valve_duty": 0.5 + 0.4 * np.sin(0.003 * i + k),
        "steering_torque_nm": 6.0 * np.sin(0.002 * i - k),
        "electrical_load_w": 600.0 + 300.0 * np.sin(0.001 * i + k),
    } for i in range(steps)]


def vector_cost(n: int, steps: int, runs: int, devices: Sequence[str]) -> float:
    """CPU seconds per step of a vector plant of ``n`` plants (median of ``runs``)."""
    plant = build_vector_plant(_configs(n), devices=devices)
    inputs = _inputs(n, steps)
    times = []
    for _ in range(runs):
        plant.reset()
        for u in inputs[:10]:  # past the first steps (belt start, clutch engaging)
            plant.step(u)
        t = time.process_time()
        for u in inputs:
            plant.step(u)
        times.append((time.process_time() - t) / steps)
    return statistics.median(times)


def _single(config: Config, whole: bool) -> Plant:
    if whole:
        return build_plant(config)
    devices = [Compressor(config.section("compressor", CompressorParams), "hil"),
               PumpHil(config.section("pump", PumpParams), config.inputs.pump_valve_duty)]
    return Plant(config, devices, config.runtime.frame_s, "hil")


def single_cost(n: int, steps: int, runs: int, whole: bool = False) -> float:
    """CPU seconds per step of ``n`` single plants stepped one by one (median of ``runs``)."""
    plants = [_single(c, whole) for c in _configs(n)]
    inputs = [[{name: float(v[k]) for name, v in u.items()} for k in range(n)] for u in _inputs(n, steps)]
    times = []
    for _ in range(runs):
        for p in plants:
            p.reset()
        t = time.process_time()
        for row in inputs:
            for p, u in zip(plants, row):
                p.step(u)
        times.append((time.process_time() - t) / steps)
    return statistics.median(times)


def _row(kind: str, n: int, cost: float, h: float, single_per_plant: float) -> dict[str, object]:
    per_plant = cost / n
    return {"kind": kind, "plants": n, "us_per_step": cost * 1e6, "us_per_plant_step": per_plant * 1e6,
            "plants_in_real_time": h / per_plant, "ratio_vs_singles": single_per_plant / per_plant}


def _one_run(n: int, steps: int, whole: bool, old: str | None) -> float:
    """One run (median of one) of ``vector_cost`` in a fresh process, on the old tree when ``old`` is given."""
    env = dict(os.environ)
    if old is not None:
        env["PYTHONPATH"] = old + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, os.path.abspath(__file__), "--measure", str(n), "--steps", str(steps)]
    if whole:
        cmd.append("--alternator")
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env, cwd="/").stdout
    return float(out.strip().splitlines()[-1])


def compare(old: str, sizes: Sequence[int], steps: int, runs: int, whole: bool, h: float) -> list[dict[str, object]]:
    """The vector rows of both trees, interleaved run by run: medians and old / new."""
    rows: list[dict[str, object]] = []
    for n in sizes:
        new_t: list[float] = []
        old_t: list[float] = []
        for _ in range(runs):
            new_t.append(_one_run(n, steps, whole, None))
            old_t.append(_one_run(n, steps, whole, old))
        new_c, old_c = statistics.median(new_t), statistics.median(old_t)
        rows.append({"kind": "whole" if whole else "array", "plants": n, "new_us_per_plant_step": new_c / n * 1e6,
                     "old_us_per_plant_step": old_c / n * 1e6, "new_plants_in_real_time": h * n / new_c,
                     "old_plants_in_real_time": h * n / old_c, "old_over_new": old_c / new_c})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--singles", type=int, default=50)
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--alternator", action="store_true", help="the whole plant, the alternator included")
    parser.add_argument("--old", metavar="DIR", help="compare with the package tree in DIR, interleaved")
    parser.add_argument("--measure", type=int, metavar="N", help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    devices = ALL_DEVICES if args.alternator else ARRAY_DEVICES
    if args.measure is not None:  # one run, for --old
        print(vector_cost(args.measure, args.steps, 1, devices))
        return
    h = load_config().runtime.frame_s
    if args.old is not None:
        rows = compare(args.old, args.sizes, args.steps, args.runs, args.alternator, h)
        load = os.getloadavg()
        if args.json:
            print(json.dumps({"frame_s": h, "load_average": load, "rows": rows}, indent=1))
            return
        print(f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}; frame {h * 1e3:.1f} ms; CPU time, "
              f"medians of {args.runs} interleaved runs")
        print(f"{'kind':>6} {'plants':>7} {'new us/plant-step':>18} {'old':>8} {'new plants RT':>14} {'old':>7} "
              f"{'old/new':>8}")
        for r in rows:
            print(f"{r['kind']:>6} {r['plants']:7d} {r['new_us_per_plant_step']:18.3f} "
                  f"{r['old_us_per_plant_step']:8.3f} {r['new_plants_in_real_time']:14.0f} "
                  f"{r['old_plants_in_real_time']:7.0f} {r['old_over_new']:8.2f}")
        return
    single = single_cost(args.singles, max(50, args.steps // 3), args.runs, whole=args.alternator) / args.singles
    kind = "whole" if args.alternator else "array"
    rows = [_row(f"single {kind}", args.singles, single * args.singles, h, single)]
    for n in args.sizes:
        rows.append(_row(f"vector {kind}", n, vector_cost(n, args.steps, args.runs, devices), h, single))
    load = os.getloadavg()
    if args.json:
        print(json.dumps({"frame_s": h, "load_average": load, "rows": rows}, indent=1))
        return
    print(f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}; frame {h * 1e3:.1f} ms; CPU time")
    print(f"{'kind':>13} {'plants':>7} {'us/step':>10} {'us/plant-step':>14} {'plants in RT/core':>18} {'ratio':>7}")
    for r in rows:
        print(f"{r['kind']:>13} {r['plants']:7d} {r['us_per_step']:10.1f} {r['us_per_plant_step']:14.3f} "
              f"{r['plants_in_real_time']:18.0f} {r['ratio_vs_singles']:7.1f}")


if __name__ == "__main__":
    main()
