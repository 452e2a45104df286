"""Frame statistics while a heavy reload runs, against a window without one (and the old tree's reload).

Each run is a fresh process (``--child MODE``) running the daemon in real
time with the built-in ECU (drive cycle) on a virtual bus, with an empty map
store (``AUXHIL_CACHE_DIR`` in a temporary folder: the map is generated, not
read).  After ``--settle`` seconds a SIGHUP-style reload is requested of a
file whose alternator bridge map is ``--map A B`` points (default 200 x 50,
about 36 times the shipped 40 x 7: a valid file that is expensive to build);
the window lasts until the new plant is swapped in.  A run without a reload
measures a window as long as the reload's window of the same round (or
``--window`` seconds) after the same settling: the maximum of a longer
window meets more of the machine's rare slow frames, so windows of equal
length are compared, and the frames above 1 ms are also given per minute.  Per
window: the compute time of every frame that ran (p50, p99, max), the frames
skipped (the share of the wall-clock grid that did not run) and the
overruns.  Runs are interleaved (reload, none, and with ``--old DIR`` the
reload of another tree, e.g. ``git archive main | tar -x -C DIR``, run with
``PYTHONPATH=DIR``), each at every ``--priorities`` value of
``runtime.realtime_priority`` (0: normal; 80: SCHED_FIFO, needs root or
CAP_SYS_NICE), and with ``--nices`` at each niceness of this tree's reload
child; the medians over ``--runs`` are reported.

    .venv/bin/python benchmarks/reload_bench.py [--map 200 50] [--runs 5] [--old /tmp/reload_old] [--json]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

KEYS = ("window_s", "p50_us", "p99_us", "max_us", "over_1ms_per_min", "skipped_pct", "overruns")


def heavy_file(folder: Path, a: int, b: int) -> Path:
    from auxhil.config import DEFAULT_CONFIG  # noqa: PLC0415 - the tree under test is chosen by PYTHONPATH

    text = DEFAULT_CONFIG.read_text(encoding="utf-8")
    lines = []
    for line in text.splitlines():
        if line.strip().startswith("hil_map_points_a:"):
            line = f"  hil_map_points_a: {a}"
        elif line.strip().startswith("hil_map_points_b:"):
            line = f"  hil_map_points_b: {b}"
        elif line.strip().startswith("databases:"):
            line = f"  databases: [{(DEFAULT_CONFIG.parent / '../dbc/auxhil.dbc').resolve()}]"
        elif line.strip().startswith("lin: {ldf:"):
            line = line.replace("../dbc/", f"{(DEFAULT_CONFIG.parent / '../dbc').resolve()}/")
        lines.append(line)
    path = folder / "heavy.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def one_run(
    a: int, b: int, reload: bool, settle: float, window: float, priority: int, nice: int | None
) -> dict[str, Any]:
    """In the child: the daemon, a window with or without the heavy reload."""
    # imported here: the tree under test is chosen by the child's PYTHONPATH
    from auxhil.cli.run import DRIVE_CYCLE  # noqa: PLC0415
    from auxhil.config import load_config  # noqa: PLC0415
    from auxhil.runtime.daemon import Daemon  # noqa: PLC0415
    from auxhil.runtime.notify import Notifier  # noqa: PLC0415
    from auxhil.scenario import load_scenario  # noqa: PLC0415

    refusals: list[str] = []
    handler = logging.Handler(logging.ERROR)
    handler.emit = lambda record: refusals.append(record.getMessage()[:300])  # type: ignore[method-assign]
    logging.getLogger("auxhil").addHandler(handler)
    folder = Path(tempfile.mkdtemp(prefix="reload_bench_"))
    path = heavy_file(folder, a, b)
    channel = f"reload-{os.getpid()}"
    overrides = {"bus.interface": "virtual", "bus.channel": channel, "runtime.realtime_priority": priority}
    daemon = Daemon(
        load_config(None, overrides), config_path=path, overrides=overrides, ecu=load_scenario(DRIVE_CYCLE),
        duration_s=settle + window + 600.0, notifier=Notifier({}), status_stream=None,
    )
    computes: list[float] = []
    state: dict[str, float] = {"start": 0.0, "t0": 0.0, "t1": 0.0, "tick0": 0, "tick1": 0, "ov0": 0, "ov1": 0}

    def watch(tick: int, now: float) -> None:
        stats = daemon.loop.stats
        if not state["start"]:
            state["start"] = now
        if not state["t0"]:
            if now - state["start"] >= settle:
                state.update(t0=now, tick0=tick, ov0=stats.overruns)
                if reload:
                    daemon.request_reload()
                stats.take_interval_max()
            return
        computes.append(stats.take_interval_max())  # the compute time of the frame that just ran
        done = daemon.reloads + daemon.reloads_refused > 0 if reload else now - state["t0"] >= window
        if done:
            state.update(t1=now, tick1=tick, ov1=stats.overruns)
            daemon.loop.request_stop()

    if nice is not None:  # this tree's reload child niceness (the old tree has none)
        from auxhil.runtime.reloader import ReloadLimits  # noqa: PLC0415

        daemon.reloader.limits = ReloadLimits(nice=nice)
    daemon.add_observer(watch)
    daemon.run(install_signals=False)
    grid = max(1, int(state["tick1"] - state["tick0"]))
    us = sorted(v * 1e6 for v in computes) or [0.0]
    return {
        "reload": reload,
        "applied": daemon.reloads,
        "refused": daemon.reloads_refused,
        "errors": refusals,
        "window_s": round(state["t1"] - state["t0"], 2),
        "p50_us": round(statistics.median(us), 1),
        "p99_us": round(us[min(len(us) - 1, int(0.99 * len(us)))], 1),
        "max_us": round(us[-1], 1),
        # a long window meets the machine's rare slow frames more often: compare the rate, not the max alone
        "over_1ms": sum(1 for v in us if v > 1000.0),
        "over_1ms_per_min": round(60.0 * sum(1 for v in us if v > 1000.0) / max(state["t1"] - state["t0"], 1e-9), 2),
        "skipped_pct": round(100.0 * (1.0 - len(computes) / grid), 2),
        "overruns": int(state["ov1"] - state["ov0"]),
    }


def run_child(
    tree: str | None, mode: str, priority: int, nice: int | None, args: argparse.Namespace, cache: str, window: float
) -> dict[str, Any]:
    env = dict(os.environ, AUXHIL_CACHE_DIR=cache)
    if tree is not None:
        env["PYTHONPATH"] = tree
    cmd = [sys.executable, __file__, "--child", mode, "--map", *map(str, args.map), "--settle", str(args.settle),
           "--window", str(window), "--priority", str(priority)]
    if nice is not None:
        cmd += ["--nice", str(nice)]
    # run outside any checkout: ``python -c`` children (the reload's) put the working folder first on sys.path
    done = subprocess.run(
        cmd, capture_output=True, text=True, env=env, timeout=600, check=False, cwd=tempfile.gettempdir()
    )
    if done.returncode != 0:
        raise SystemExit(f"child {mode} ({tree or 'this tree'}) failed:\n{done.stderr[-2000:]}")
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--map", nargs=2, type=int, default=(200, 50), metavar=("A", "B"))
    ap.add_argument("--runs", type=int, default=5, help="interleaved runs of each case")
    ap.add_argument("--settle", type=float, default=2.0, help="s of running before the window")
    ap.add_argument("--window", type=float, default=0.0,
                    help="s of the window without a reload; 0 = as long as the reload's window of the same round")
    ap.add_argument("--old", help="another tree (PYTHONPATH) whose reload is measured beside this one")
    ap.add_argument("--priorities", default="0,80", help="runtime.realtime_priority values, comma-separated")
    ap.add_argument("--priority", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--nices", default="", help="this tree's reload child niceness values to compare, e.g. 0,5")
    ap.add_argument("--nice", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true", help="only the JSON summary on stdout")
    ap.add_argument("--child", choices=("reload", "none"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        result = one_run(
            args.map[0], args.map[1], args.child == "reload", args.settle, args.window, args.priority, args.nice
        )
        sys.stdout.write(json.dumps(result) + "\n")
        return 0
    cases: list[tuple[str, str | None, str, int, int | None]] = []
    nices: list[int | None] = [int(n) for n in args.nices.split(",") if n] or [None]
    for priority in (int(p) for p in args.priorities.split(",")):
        for nice in nices:
            name = f"reload_p{priority}" + ("" if nice is None else f"_nice{nice}")
            cases.append((name, None, "reload", priority, nice))
        cases.append((f"none_p{priority}", None, "none", priority, None))
        if args.old:
            cases.append((f"old_reload_p{priority}", str(Path(args.old).resolve()), "reload", priority, None))
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name, *_ in cases}
    for i in range(args.runs):
        reload_window: dict[int, float] = {}
        for name, tree, mode, priority, nice in cases:
            window = args.window or reload_window.get(priority, 10.0)
            with tempfile.TemporaryDirectory(prefix="reload_bench_cache_") as cache:  # an empty map store
                r = run_child(tree, mode, priority, nice, args, cache, window)
            if mode == "reload" and tree is None:
                reload_window.setdefault(priority, float(r["window_s"]))
            runs[name].append(r)
            if not args.json:
                sys.stderr.write(f"run {i + 1} {name}: {json.dumps(r)}\n")
    medians = {name: {k: statistics.median(float(r[k]) for r in rs) for k in KEYS} for name, rs in runs.items()}
    summary = {
        "map": list(args.map), "runs": args.runs, "load_1min": round(os.getloadavg()[0], 2),
        "time": time.strftime("%H:%M:%S"), "medians": medians, "all": runs,
    }
    sys.stdout.write(json.dumps(summary, indent=None if args.json else 2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
