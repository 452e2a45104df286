"""Recording's cost on the frame: frame compute p99 with recording (blf, asc, mf4) against none, in one run.

Each run is a fresh child process (``--child FORMAT``) running the daemon with
the built-in ECU (drive cycle) on a virtual bus for ``--seconds``, recording
every frame to a file of that format (``none``: no recording).  The formats'
runs are interleaved (``--runs`` rounds) and the medians reported: frame
compute median / p99 / max, start lateness max, overruns, skipped frames, the
recorder's counters (queued, written, dropped, write errors), the time the stop
took (an ``.mf4`` is converted from its spool then), the file's size, and the
child's resident memory at 2 s and at the end (its growth in MB per minute:
memory must stay flat however long the recording runs).  The ratio of each
format's p99 to the no-recording p99 is the figure to quote (goal: <= 1.2),
with the machine's load average.

``--old DIR`` runs the same children on another tree (``git archive main |
tar -x -C DIR``; its ``auxhil`` first on PYTHONPATH) after this tree's, for a
before/after comparison.  ``--priority N`` sets ``runtime.realtime_priority``.

    .venv/bin/python benchmarks/recording.py [--seconds 10] [--runs 5] [--formats none,blf,asc,mf4] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SUFFIX = {"none": None, "blf": ".blf", "asc": ".asc", "mf4": ".mf4", "csv": ".csv", "trc": ".trc", "log": ".log"}


def _rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


def child(fmt: str, seconds: float, priority: int, folder: Path) -> dict[str, Any]:
    # imported here so that ``--old DIR`` children import the other tree's auxhil (PYTHONPATH)
    from auxhil.cli.run import DRIVE_CYCLE  # noqa: PLC0415
    from auxhil.config import load_config  # noqa: PLC0415
    from auxhil.runtime.daemon import Daemon  # noqa: PLC0415
    from auxhil.runtime.notify import Notifier  # noqa: PLC0415
    from auxhil.scenario import load_scenario  # noqa: PLC0415

    channel = f"recbench-{os.getpid()}"
    config = load_config(
        None, {"bus.interface": "virtual", "bus.channel": channel, "runtime.realtime_priority": priority}
    )
    suffix = SUFFIX[fmt]
    record = folder / f"rec{suffix}" if suffix else None
    daemon = Daemon(config, ecu=load_scenario(DRIVE_CYCLE), duration_s=seconds, record=record,
                    notifier=Notifier({}), status_stream=None)
    rss: list[tuple[float, float]] = []
    t0 = time.monotonic()

    last_frame = [0.0]

    def sample(_tick: int, _now: float) -> None:
        t = time.monotonic()
        last_frame[0] = t
        if not rss or t - t0 - rss[-1][0] >= 1.0:
            rss.append((t - t0, _rss_mb()))

    daemon.add_observer(sample)
    result = daemon.run(install_signals=False)
    closed = time.monotonic()
    s = result.stats
    start = next((m for t, m in rss if t >= 2.0), rss[0][1] if rss else 0.0)
    t_start = next((t for t, _ in rss if t >= 2.0), 0.0)
    end_t, end_m = rss[-1] if rss else (0.0, 0.0)
    recording = getattr(result, "recording", None) or {"written": result.recorded}
    size = record.stat().st_size if record is not None and record.exists() else 0
    return {
        "format": fmt,
        "compute_median_us": s.compute_median_us,
        "compute_p99_us": s.compute_p99_us,
        "compute_max_us": s.compute_max_us,
        "lateness_max_us": s.lateness_max_us,
        "overruns": s.overruns,
        "skipped": s.skipped,
        "frames": s.frames,
        "recording": recording,
        "stop_s": closed - last_frame[0],  # from the last frame to the file finished (an .mf4 converted)
        "file_bytes": size,
        "rss_start_mb": start,
        "rss_end_mb": end_m,
        "rss_growth_mb_per_min": (end_m - start) / (end_t - t_start) * 60 if end_t > t_start else 0.0,
        "load_1min": os.getloadavg()[0],
    }


def run_child(fmt: str, seconds: float, priority: int, tree: Path | None) -> dict[str, Any]:
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree) + os.pathsep + env.get("PYTHONPATH", "")
    folder = Path(tempfile.mkdtemp(prefix="recbench-"))
    try:
        proc = subprocess.run(
            [sys.executable, __file__, "--child", fmt, "--seconds", str(seconds), "--priority", str(priority),
             "--folder", str(folder)],
            capture_output=True, text=True, timeout=seconds * 4 + 120, check=False, env=env,
            cwd=tree if tree is not None else ROOT,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"child {fmt} failed:\n{proc.stderr[-2000:]}")
        return json.loads(proc.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]
    finally:
        shutil.rmtree(folder, ignore_errors=True)


KEYS = ("compute_median_us", "compute_p99_us", "compute_max_us", "lateness_max_us", "overruns", "skipped",
        "stop_s", "file_bytes", "rss_start_mb", "rss_end_mb", "rss_growth_mb_per_min", "load_1min")


def _medians(rs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {k: statistics.median(float(r[k]) for r in rs if r[k] is not None) for k in KEYS
                           if any(r[k] is not None for r in rs)}
    for k in ("enqueued", "written", "dropped", "write_errors"):
        vals = [r["recording"].get(k) for r in rs if r["recording"].get(k) is not None]
        if vals:
            out[k] = statistics.median(vals)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--runs", type=int, default=5, help="rounds of every format, interleaved")
    ap.add_argument("--formats", default="none,blf,asc,mf4", help="comma-separated: none, blf, asc, mf4, csv, ...")
    ap.add_argument("--priority", type=int, default=0, help="runtime.realtime_priority of the daemon")
    ap.add_argument("--old", type=Path, metavar="DIR", help="also run the children on the tree in DIR")
    ap.add_argument("--json", action="store_true", help="print only the JSON result")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        sys.stdout.write(json.dumps(child(args.child, args.seconds, args.priority, args.folder)) + "\n")
        return 0
    formats = args.formats.split(",")
    trees: dict[str, Path | None] = {"new": None}
    if args.old is not None:
        trees["old"] = args.old.resolve()
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {t: {f: [] for f in formats} for t in trees}
    for i in range(args.runs):
        for tree, where in trees.items():
            for fmt in formats:
                r = run_child(fmt, args.seconds, args.priority, where)
                runs[tree][fmt].append(r)
                if not args.json:
                    sys.stderr.write(f"run {i + 1} {tree} {fmt}: p99 {r['compute_p99_us']:.0f} us, "
                                     f"overruns {r['overruns']}, skipped {r['skipped']}, {r['recording']}\n")
    result: dict[str, Any] = {"runs": args.runs, "seconds": args.seconds, "priority": args.priority,
                              "load_average": os.getloadavg()}
    for tree in trees:
        medians = {f: _medians(rs) for f, rs in runs[tree].items()}
        base = medians.get("none", {}).get("compute_p99_us")
        ratios = {f: m["compute_p99_us"] / base for f, m in medians.items() if base and f != "none"}
        result[tree] = {"medians": medians, "p99_ratio_to_none": ratios}
    sys.stdout.write(json.dumps(result, indent=2) + "\n")
    if not args.json:
        for tree in trees:
            for f, ratio in result[tree]["p99_ratio_to_none"].items():
                sys.stderr.write(f"{tree} {f}: p99 {ratio:.2f} x no recording\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
