"""Vectorised batch plant: hil plants per core in real time, against the same plants stepped one by one.

Plants of belt + hil compressor + hil pump (the devices with an array kernel), parameters varied per plant
(compressor bore, pump relief pressure: 100 distinct points, repeated beyond 100 plants to keep the set-up
short; the step's cost does not depend on whether the points differ).  For each ``N``: one ``VectorPlant``
of ``N`` plants stepped ``--steps`` times with array inputs; CPU seconds per step (median of ``--runs``) and
``plants in real time per core = N * h / (CPU seconds per step)``.  The reference is ``--singles`` single
``Plant`` objects of the same devices stepped one after the other (their cost is linear in their number,
so one count gives the rate; ``ratio`` = cost per plant-step of the singles over the vector plant's).

The alternator has no array kernel: ``--alternator`` adds the rows of the whole plant, the alternator
stepped one by one inside the vector step, and the alternator's own cost per plant-step.

Usage: ``.venv/bin/python benchmarks/vector_bench.py [--steps 300] [--runs 5] [--alternator] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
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
                                            "pump.relief_pressure_bar": 70.0 + 40.0 * k / (m - 1)}, base.source)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--singles", type=int, default=50)
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--alternator", action="store_true", help="also the whole plant, the alternator looped")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    h = load_config().runtime.frame_s
    single = single_cost(args.singles, max(50, args.steps // 3), args.runs) / args.singles
    rows = [_row("single", args.singles, single * args.singles, h, single)]
    for n in args.sizes:
        rows.append(_row("vector", n, vector_cost(n, args.steps, args.runs, ARRAY_DEVICES), h, single))
    if args.alternator:
        whole = single_cost(args.singles, max(50, args.steps // 3), args.runs, whole=True) / args.singles
        rows.append(_row("single+alt", args.singles, whole * args.singles, h, whole))
        for n in (n for n in args.sizes if n <= 1000):
            rows.append(_row("vector+alt", n, vector_cost(n, args.steps // 3, args.runs, ALL_DEVICES), h, whole))
    load = os.getloadavg()
    if args.json:
        print(json.dumps({"frame_s": h, "load_average": load, "rows": rows}, indent=1))
        return
    print(f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}; frame {h * 1e3:.1f} ms; CPU time")
    print(f"{'kind':>11} {'plants':>7} {'us/step':>10} {'us/plant-step':>14} {'plants in RT/core':>18} {'ratio':>7}")
    for r in rows:
        print(f"{r['kind']:>11} {r['plants']:7d} {r['us_per_step']:10.1f} {r['us_per_plant_step']:14.3f} "
              f"{r['plants_in_real_time']:18.0f} {r['ratio_vs_singles']:7.1f}")


if __name__ == "__main__":
    main()
