"""Under load: the daemon for 20 s beside two CPU burners, at normal priority and at SCHED_FIFO 80.

Each run is a fresh child process (``--child CASE``) running the daemon with
the built-in ECU (drive cycle) on a virtual bus; an observer on the same
channel stamps the 10 ms ``SIM_Torques`` frames.  Two burner processes
(``while True``) run at normal priority meanwhile, one per core of this
2-core machine.  The cases (``--cases``, runs interleaved, ``--runs`` of
each, medians reported):

* ``normal``: ``runtime.realtime_priority: 0``;
* ``fifo``: ``runtime.realtime_priority: 80``;
* ``fifo_gil_loop``: at 80, with a thread in the daemon that takes the GIL
  like the control server or the recorder's writer do (1 ms of Python every
  10 ms), started before the loop: it runs at the loop's priority (what
  :func:`auxhil.runtime.realtime.apply_realtime` gives every Python thread);
* ``fifo_gil_normal``: the same thread put back to normal scheduling (what
  such a thread had before): the burners preempt it while it holds the GIL
  and the real-time loop waits for it, a priority inversion;
* ``fifo_reload``: at 80, a SIGHUP-style reload every 4 s (the reload's
  thread at the loop's priority, its child process at normal priority).

Reported per case: frame compute p99 (and as a share of the 1.6 ms budget; over every frame and, as
``steady_p99_us``, after the first 2 s of start-up), what the slowest 1 % of the frames are made of
(``by_frames_sent``: per number of frames the frame sent, its share of all frames, of the slowest 1 % and
its median compute time, read by the observer between frames),
start lateness max, overruns, skipped frames, the ``SIM_Torques`` period
(mean, p99, max) and the 1-minute load average.  SCHED_FIFO needs root or
CAP_SYS_NICE (the systemd unit grants it); without it the daemon logs a
warning and runs at normal priority, which ``sched`` in the figures shows.

    .venv/bin/python benchmarks/loaded.py [--seconds 20] [--runs 5] [--burners 2] [--cases ...] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import multiprocessing
import os
import statistics
import subprocess
import sys
import threading
import time
from typing import Any

import can

from auxhil.cli.run import DRIVE_CYCLE
from auxhil.config import load_config
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier
from auxhil.scenario import load_scenario

CASES = ("normal", "fifo", "fifo_gil_loop", "fifo_gil_normal", "fifo_reload")
KEYS = ("compute_p99_us", "p99_share_of_budget", "steady_p99_us", "steady_p99_share", "lateness_max_us", "overruns",
        "skipped",
        "torques_period_mean_ms", "torques_period_p99_ms", "torques_period_max_ms", "load_1min")
#: the GIL-taking thread: this long of pure Python every period, s
GIL_BURST_S = 0.001
GIL_PERIOD_S = 0.010
#: frames before this (s) are start-up: left out of the steady-state p99 and of the composition
STEADY_AFTER_S = 2.0


def burn() -> None:
    while True:
        pass


def gil_thread(stop: threading.Event, normal: bool) -> None:
    """Python work in bursts, like a server or a writer thread; ``normal``: back to SCHED_OTHER each burst."""
    while not stop.is_set():
        if normal and os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        end = time.perf_counter() + GIL_BURST_S
        x = 0
        while time.perf_counter() < end:
            x += 1
        stop.wait(GIL_PERIOD_S)


def child(case: str, seconds: float) -> dict[str, object]:
    priority = 0 if case == "normal" else 80
    channel = f"loaded-{os.getpid()}"
    overrides = {"bus.interface": "virtual", "bus.channel": channel, "runtime.realtime_priority": priority}
    daemon = Daemon(
        load_config(None, overrides), overrides=overrides, ecu=load_scenario(DRIVE_CYCLE), duration_s=seconds,
        notifier=Notifier({}), status_stream=None,
    )
    torques = daemon.codec.message("SIM_Torques").frame_id
    observer = can.Bus(interface="virtual", channel=channel)
    stamps: list[float] = []
    next_reload = [4.0]
    # what each frame was made of, read between frames (never inside the measured compute): its compute time
    # and the frames it sent, after the first STEADY_AFTER_S (start-up: cold caches, the first schedule)
    frames: list[tuple[float, int]] = []
    port = daemon.buses.ports[0]
    sent_before = [0]
    steady_tick = round(STEADY_AFTER_S / daemon.frame_s)

    def observe(tick: int, now: float) -> None:
        compute = daemon.loop.stats.last_compute_s  # the frame that just ran (observers run after every frame)
        sent = port.sent - sent_before[0]
        sent_before[0] = port.sent
        if tick >= steady_tick:
            frames.append((compute, sent))
        while True:
            m = observer.recv(0.0)
            if m is None:
                break
            if m.arbitration_id == torques:
                stamps.append(m.timestamp)
        if case == "fifo_reload" and daemon.plant.time_s >= next_reload[0]:
            next_reload[0] += 4.0
            daemon.request_reload()

    daemon.add_observer(observe)
    stop = threading.Event()
    worker = None
    if case.startswith("fifo_gil"):  # started before the loop, like the control server
        worker = threading.Thread(target=gil_thread, args=(stop, case == "fifo_gil_normal"), daemon=True)
        worker.start()
    try:
        result = daemon.run(install_signals=False)
    finally:
        stop.set()
        observer.shutdown()
    s = result.stats
    intervals = sorted((b - a) * 1e3 for a, b in itertools.pairwise(stamps))
    return {**_composition(frames, s.budget_us),
        "case": case,
        "sched": os.sched_getscheduler(0),
        "compute_p99_us": s.compute_p99_us,
        "p99_share_of_budget": s.compute_p99_us / s.budget_us,
        "lateness_max_us": s.lateness_max_us,
        "overruns": s.overruns,
        "skipped": s.skipped,
        "torques_period_mean_ms": statistics.fmean(intervals) if intervals else None,
        "torques_period_p99_ms": intervals[int(0.99 * (len(intervals) - 1))] if intervals else None,
        "torques_period_max_ms": intervals[-1] if intervals else None,
        "reloads": result.reloads,
        "load_1min": os.getloadavg()[0],
    }


def _composition(frames: list[tuple[float, int]], budget_us: float) -> dict[str, object]:
    """The steady-state p99 and what the slowest 1 % of the frames sent, against all frames."""
    if not frames:
        return {}
    computes = sorted(c for c, _ in frames)
    p99 = computes[min(len(computes) - 1, math.ceil(0.99 * len(computes)) - 1)]
    tail = [n for c, n in frames if c >= p99]
    by_sent: dict[str, object] = {}
    for n in sorted({n for _, n in frames}):
        group = sorted(c for c, k in frames if k == n)
        by_sent[str(n)] = {"share": round(len(group) / len(frames), 4),
                           "tail_share": round(tail.count(n) / len(tail), 3),
                           "median_us": round(group[len(group) // 2] * 1e6, 1)}
    return {"steady_p99_us": round(p99 * 1e6, 1), "steady_p99_share": round(p99 * 1e6 / budget_us, 4),
            "by_frames_sent": by_sent}


def _fifo_80() -> None:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(80))


def run_child(case: str, seconds: float) -> dict[str, Any]:
    # a real-time case runs at its priority from the start: on a machine loaded many times over the child's
    # imports and plant build would otherwise take minutes (the daemon applies the same priority again)
    proc = subprocess.run(
        [sys.executable, __file__, "--child", case, "--seconds", str(seconds)],
        capture_output=True, text=True, timeout=seconds * 3 + 600, check=True,
        preexec_fn=None if case == "normal" else _fifo_80,  # this process runs no threads: preexec_fn is safe
    )
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--runs", type=int, default=5, help="runs of each case, interleaved")
    ap.add_argument("--burners", type=int, default=2, help="CPU-bound processes beside the daemon")
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {', '.join(CASES)}")
    ap.add_argument("--json", action="store_true", help="only the JSON summary on stdout")
    ap.add_argument("--child", choices=CASES, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        sys.stdout.write(json.dumps(child(args.child, args.seconds)) + "\n")
        return 0
    cases = [c for c in args.cases.split(",") if c]
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        ap.error(f"--cases: expected names of {', '.join(CASES)}, but got {', '.join(unknown)}")
    burners = [multiprocessing.Process(target=burn, daemon=True) for _ in range(args.burners)]
    for b in burners:
        b.start()
    time.sleep(1.0)
    runs: dict[str, list[dict[str, Any]]] = {c: [] for c in cases}
    try:
        for i in range(args.runs):
            for c in cases:
                r = run_child(c, args.seconds)
                runs[c].append(r)
                if not args.json:
                    sys.stderr.write(f"run {i + 1} {c}: {json.dumps(r)}\n")
    finally:
        for b in burners:
            b.terminate()
            b.join()
    medians = {
        c: {k: statistics.median(float(r[k]) for r in rs if r[k] is not None) for k in KEYS} for c, rs in runs.items()
    }
    base = medians.get("fifo")
    ratios = (
        {c: round(m["compute_p99_us"] / base["compute_p99_us"], 2) for c, m in medians.items()} if base else {}
    )
    summary = {"runs": args.runs, "seconds": args.seconds, "burners": args.burners, "medians": medians,
               "p99_ratio_to_fifo": ratios, "all": runs}
    sys.stdout.write(json.dumps(summary, indent=None if args.json else 2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
