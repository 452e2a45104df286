"""What the slow frames under load are made of: one setting toggled every second inside one run.

A machine shared with other jobs changes its load from one minute to the next, more than most settings
change the frame: separate runs cannot tell them apart.  This script runs the daemon once (SCHED_FIFO 80,
the built-in ECU on a virtual bus, ``--burners`` CPU burners beside it, as ``benchmarks/loaded.py``) and
toggles one thing every ``--period`` seconds, so that both sides see the same machine; it reports the frame
compute p50 / p90 / p99 / max of each side (the first 2 s left out):

* ``affinity``: the loop pinned to CPU 1 against all CPUs (``runtime.cpu_affinity``);
* ``faults``: nothing toggled; the minor page faults of each frame (``getrusage``) are counted, and how many
  of the slowest 1 % of the frames took one (``runtime.lock_memory`` would prefault them);
* ``observer``: a second receiver on the virtual channel (python-can's virtual bus copies each sent frame
  for every receiver, inside the sender's frame) against none.

    .venv/bin/python benchmarks/loaded_ab.py affinity [--seconds 30] [--period 1] [--burners 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import resource
import sys
import time
from typing import Any

import can

from auxhil.cli.run import DRIVE_CYCLE
from auxhil.config import load_config
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier
from auxhil.scenario import load_scenario

KINDS = ("affinity", "faults", "observer")
#: frames before this (s) are start-up, left out
STEADY_AFTER_S = 2.0


def burn() -> None:
    while True:
        pass


def _quantiles(values: list[float]) -> dict[str, float]:
    v = sorted(values)
    n = len(v)
    return {"frames": n, "p50_us": round(v[n // 2] * 1e6, 1), "p90_us": round(v[int(0.9 * n)] * 1e6, 1),
            "p99_us": round(v[int(0.99 * n)] * 1e6, 1), "max_us": round(v[-1] * 1e6, 1)}


def run(kind: str, seconds: float, period: float) -> dict[str, Any]:
    channel = f"loaded-ab-{os.getpid()}"
    overrides = {"bus.interface": "virtual", "bus.channel": channel, "runtime.realtime_priority": 80}
    daemon = Daemon(load_config(None, overrides), overrides=overrides, ecu=load_scenario(DRIVE_CYCLE),
                    duration_s=seconds, notifier=Notifier({}), status_stream=None)
    per_side = max(1, round(period / daemon.frame_s))
    steady = round(STEADY_AFTER_S / daemon.frame_s)
    side = [0]
    computes: tuple[list[float], list[float]] = ([], [])
    faulted: list[tuple[float, int]] = []
    frame = daemon.loop.step
    perf = time.perf_counter

    def timed(tick: int) -> None:  # the probe's own cost (two clock reads, one getrusage) is in both sides
        f0 = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt if kind == "faults" else 0
        t0 = perf()
        frame(tick)
        c = perf() - t0
        if tick >= steady:
            computes[side[0]].append(c)
            if kind == "faults":
                faulted.append((c, resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - f0))

    daemon.loop.step = timed
    every = os.sched_getaffinity(0)
    observer = can.Bus(interface="virtual", channel=channel) if kind == "observer" else None

    def toggle(tick: int, _now: float) -> None:
        s = (tick // per_side) % 2
        if s != side[0]:
            side[0] = s
            if kind == "affinity":
                os.sched_setaffinity(0, {1} if s else every)
            elif observer is not None:  # side 1: no second receiver
                if s:
                    observer.channel.remove(observer.queue)  # type: ignore[attr-defined]
                else:
                    observer.channel.append(observer.queue)  # type: ignore[attr-defined]
        if observer is not None:
            while observer.recv(0.0) is not None:
                pass

    daemon.add_observer(toggle)
    try:
        daemon.run(install_signals=False)
    finally:
        if observer is not None:
            if side[0]:
                observer.channel.append(observer.queue)  # type: ignore[attr-defined]
            observer.shutdown()
    names = {"affinity": ("all CPUs", "pinned to CPU 1"), "faults": ("a", "b"),
             "observer": ("a second receiver", "none")}[kind]
    out: dict[str, Any] = {"kind": kind, "load_1min": round(os.getloadavg()[0], 2),
                           **{names[i]: _quantiles(computes[i]) for i in (0, 1)}}
    if faulted:
        p99 = sorted(c for c, _ in faulted)[int(0.99 * len(faulted))]
        with_fault = [c for c, n in faulted if n]
        out["faults"] = {"frames_with_a_fault": len(with_fault), "frames": len(faulted),
                         "of_the_slowest_1_pct": sum(1 for c, n in faulted if n and c >= p99),
                         "slowest_1_pct": sum(1 for c, _ in faulted if c >= p99)}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kind", choices=KINDS)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--period", type=float, default=1.0, help="s on each side before it toggles")
    ap.add_argument("--burners", type=int, default=2, help="CPU-bound processes beside the daemon")
    ap.add_argument("--json", action="store_true", help="one line of JSON")
    args = ap.parse_args()
    burners = [multiprocessing.Process(target=burn, daemon=True) for _ in range(args.burners)]
    for b in burners:
        b.start()
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(80))  # the imports and build at it too
        result = run(args.kind, args.seconds, args.period)
    finally:
        for b in burners:
            b.terminate()
            b.join()
    sys.stdout.write(json.dumps(result, indent=None if args.json else 2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
