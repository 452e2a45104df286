"""Per-device step time inside the hil plant: median and p99 of each model's ``step``.

The compressor's hil kernel is the largest single cost of the daemon's frame
(7 pistons, 2 friction Gauss points, about 0.5 rad per frame at 2000 rpm).
Each device's ``step`` is timed where the plant calls it, between the other
devices (caches as in the real frame), after a warm-up; garbage collection
off while timing.

Usage: ``.venv/bin/python benchmarks/compressor_bench.py [--steps 5000] [--json]``
"""

from __future__ import annotations

import argparse
import gc
import json
import time
from typing import Any

import numpy as np

from auxhil.config import load_config
from auxhil.plant.plant import build_plant

#: a steady drive: compressor engaged at 60 % duty, alternator loaded, pump working
INPUTS = {
    "engine_speed_rpm": 2000.0,
    "steering_torque_nm": 2.0,
    "pump_valve_duty": 0.3,
    "ac_clutch": 1.0,
    "ac_duty": 0.6,
    "electrical_load_w": 1200.0,
}


def measure(steps: int, warmup: int = 2000) -> dict[str, dict[str, float]]:
    """Device name -> {"median_us", "p99_us"} of its step over ``steps`` plant steps."""
    plant = build_plant(load_config(), "hil")
    for _ in range(warmup):
        plant.step(INPUTS)
    clock = time.perf_counter
    times: dict[str, list[float]] = {}
    for dev in plant.devices:
        step = dev.step
        acc = times.setdefault(dev.name, [])

        def timed(t: float, h: float, x: Any, u: Any, step: Any = step, acc: list[float] = acc) -> Any:
            t0 = clock()
            result = step(t, h, x, u)
            acc.append(clock() - t0)
            return result

        dev.step = timed  # type: ignore[method-assign]
    gc.disable()
    try:
        for _ in range(steps):
            plant.step(INPUTS)
    finally:
        gc.enable()
    return {
        name: {"median_us": float(np.median(v) * 1e6), "p99_us": float(np.percentile(v, 99) * 1e6)}
        for name, v in times.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="timed plant steps (default 5000)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()
    result = measure(args.steps)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for name, r in result.items():
        print(f"{name:12s} median {r['median_us']:6.1f} us   p99 {r['p99_us']:6.1f} us")


if __name__ == "__main__":
    main()
