"""How much slower the same plant step is when the process sleeps between frames.

Runs the hil plant of every device four ways, 4000 frames each, and prints
the median and p99 compute time of one step: back to back (``hot``), after a
busy-wait to each absolute 1.6 ms deadline (``spin``), after sleeping to it
(``sleep``) and after the daemon's warm-up (``warm``: sleep to 0.3 ms before
the deadline, :meth:`Plant.rehearse`, spin the rest; ``runtime.warmup_s``).
On a shared VM the ``sleep`` figure is a multiple of the others: that is the
platform, not the frame's work.

    .venv/bin/python benchmarks/sleep_penalty.py [--frames 4000]
"""

from __future__ import annotations

import argparse
import json
import time

from auxhil.config import load_config
from auxhil.plant.plant import build_plant

#: the daemon's default warm-up lead (config/default.yaml runtime.warmup_s), s
WARMUP_S = 0.0003

INPUTS = {"engine_speed_rpm": 2000.0, "steering_torque_nm": 2.0, "pump_valve_duty": 0.3, "ac_clutch": 1.0,
          "ac_duty": 0.6, "electrical_load_w": 1200.0}


def _quantiles_us(xs: list[float]) -> dict[str, float]:
    xs = sorted(xs)
    return {"median": round(xs[len(xs) // 2] * 1e6, 1), "p99": round(xs[int(len(xs) * 0.99)] * 1e6, 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=4000)
    args = ap.parse_args()
    config = load_config()
    plant = build_plant(config, "hil")
    frame_s = config.runtime.frame_s
    for _ in range(2000):
        plant.step(INPUTS)
    figures = {}
    for mode in ("hot", "spin", "sleep", "warm"):
        times = []
        start = time.perf_counter()
        for k in range(args.frames):
            deadline = start + k * frame_s
            if mode == "spin":
                while time.perf_counter() < deadline:
                    pass
            elif mode == "sleep":
                remaining = deadline - time.perf_counter()
                if remaining > 0:
                    time.sleep(remaining)
            elif mode == "warm":
                remaining = deadline - WARMUP_S - time.perf_counter()
                if remaining > 0:
                    time.sleep(remaining)
                plant.rehearse()
                while time.perf_counter() < deadline:
                    pass
            t0 = time.perf_counter()
            plant.step(INPUTS)
            times.append(time.perf_counter() - t0)
        figures[mode] = _quantiles_us(times)
    figures["sleep_over_hot_median"] = round(figures["sleep"]["median"] / figures["hot"]["median"], 2)
    figures["warm_over_hot_median"] = round(figures["warm"]["median"] / figures["hot"]["median"], 2)
    print(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
