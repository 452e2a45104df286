"""``auxhil bench``: real-time figures of this machine.

Runs the daemon in-process for ``--seconds`` on a private python-can
``virtual`` channel with the built-in ECU emulator playing the bundled drive
cycle: the hil plant of every registered device, the DBC codec, virtual-bus
receive and send, i.e. exactly the frame ``auxhil run`` computes.  Reports
the frame compute time (median, p99, max over every frame), start lateness,
overruns, the resident memory of the running daemon and, where the
alternator module offers it, the cost of its high-resolution (mil) model at
the 0.16 ms substep per 1.6 ms frame.

``frame_compute_us`` is measured in the real-time loop (sleeping until
each deadline, with the configured warm-up ``runtime.warmup_s`` before it).
``frame_compute_hot_us`` runs the same frame back to back without sleeping:
the difference is the wake-up penalty of the platform (cold caches, idle
vCPU), which ``runtime.warmup_s`` and ``runtime.spin_s`` trade against CPU
time.  ``warm_late`` counts the warm-ups that ran into their deadline.

``--json`` prints one JSON object; without it, a few lines for humans.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import logging
import os
import sys
import time
from typing import Any

from auxhil.cli.options import add_set_option
from auxhil.cli.run import DRIVE_CYCLE
from auxhil.compiled import build_name
from auxhil.config import load_config, parse_override
from auxhil.errors import ConfigError
from auxhil.runtime.clock import Clock
from auxhil.scenario import load_scenario

LOG = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "bench",
        help="measure the frame compute time and memory of the daemon on this machine",
        description="Run the daemon on a virtual bus with the built-in ECU and report real-time figures.",
    )
    p.add_argument("--seconds", type=float, default=10.0, metavar="S", help="how long to run (default 10)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_set_option(p)
    p.add_argument("--no-mil", action="store_true", help="skip the alternator mil-model figure")
    p.set_defaults(func=_run)


def _alternator_mil_cost(frame_s: float) -> dict[str, Any] | None:
    """The alternator's mil model (0.16 ms substeps) cost per 1.6 ms frame, if its module offers it."""
    try:
        module = importlib.import_module("auxhil.devices.alternator")
    except ImportError:
        return None
    fn = getattr(module, "bench_mil_frame_us", None)
    if fn is None:
        return None
    out: dict[str, Any] = {"per_frame_us": round(float(fn(frame_s=frame_s)), 1)}
    out["share_of_budget"] = round(out["per_frame_us"] / (frame_s * 1e6), 3)
    hil = getattr(module, "bench_hil_step_us", None)
    if hil is not None:
        out["hil_step_us"] = round(float(hil(frame_s=frame_s)), 1)
    return out


class HotClock(Clock):
    """A monotonic clock that never sleeps: frames run back to back on a hot CPU."""

    wall_clock = False  # it never waits: there is no idle time a warm-up could use

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline: float) -> None:
        return None


def _hot_compute(config: Any, scenario: Any, frames: int) -> dict[str, float]:
    """The same frame run back to back (no sleep between frames): compute without the wake-up penalty."""
    from auxhil.runtime.daemon import Daemon  # lazily, as in auxhil.cli.run
    from auxhil.runtime.notify import Notifier

    daemon = Daemon(config, ecu=scenario, clock=HotClock(), notifier=Notifier({}))
    frozen = gc.isenabled()
    try:
        daemon.start()
        gc.collect()
        gc.freeze()
        gc.disable()
        daemon.step_frames(frames)
    finally:
        if frozen:
            gc.enable()
        gc.unfreeze()
        daemon.close()
    st = daemon.loop.stats
    return {
        "median": st.percentile_us(0.5),
        "p99": st.percentile_us(0.99),
        "max": round(st.compute_max_s * 1e6, 1),
        "frames": st.frames,
    }


def measure(seconds: float, overrides: dict[str, Any] | None = None, mil: bool = True) -> dict[str, Any]:
    """Run the daemon for ``seconds`` and return the figures (the ``--json`` object)."""
    from auxhil.runtime.daemon import Daemon  # lazily, as in auxhil.cli.run
    from auxhil.runtime.notify import Notifier
    from auxhil.runtime.realtime import rss_bytes

    ov = dict(overrides or {})
    ov.setdefault("bus.interface", "virtual")
    ov.setdefault("bus.channel", f"auxhil-bench-{os.getpid()}")
    config = load_config(None, ov)
    scenario = load_scenario(DRIVE_CYCLE)
    rss_before = rss_bytes()
    rss_running = [0]
    every = max(1, round(1.0 / config.runtime.frame_s))

    def sample_rss(tick: int, _now: float) -> None:
        if (tick + 1) % every == 0:  # once a second, between frames
            rss_running[0] = max(rss_running[0], rss_bytes())

    daemon = Daemon(
        config, ecu=scenario, duration_s=seconds, notifier=Notifier({}), status_stream=None, observers=[sample_rss]
    )
    t0 = time.monotonic()
    result = daemon.run(install_signals=True)
    wall = time.monotonic() - t0
    rss_running[0] = max(rss_running[0], rss_bytes())  # a run shorter than one status interval
    s = result.stats
    out: dict[str, Any] = {
        "frame_budget_us": round(s.budget_us, 3),
        "frame_compute_us": {
            "median": s.compute_median_us,
            "p99": s.compute_p99_us,
            "max": round(s.compute_max_us, 1),
        },
        "p99_share_of_budget": round(s.compute_p99_us / s.budget_us, 4),
        "lateness_us": {"mean": round(s.lateness_mean_us, 1), "max": round(s.lateness_max_us, 1)},
        "frames": s.frames,
        "warmup_s": config.runtime.warmup_s,
        "warm_late": s.warm_late,
        "overruns": s.overruns,
        "skipped": s.skipped,
        "seconds": round(wall, 3),
        "devices": [d.name for d in daemon.plant.devices],
        "bus": result.bus,
        "rss_mb": round(rss_running[0] / 2**20, 1),
        "rss_before_daemon_mb": round(rss_before / 2**20, 1),
        "histogram_resolution_us": 1.0,
        "build": build_name(),
    }
    out["frame_compute_hot_us"] = _hot_compute(config, scenario, frames=max(625, min(s.frames, 12_500)))
    cost = _alternator_mil_cost(config.runtime.frame_s) if mil else None
    if cost is not None:
        out["alternator_mil_0_16ms"] = cost
    return out


def _run(args: argparse.Namespace) -> int:
    if not args.seconds > 0:
        raise ConfigError([f"--seconds: expected a number > 0, but got {args.seconds!r}"])
    figures = measure(args.seconds, dict(parse_override(s) for s in args.set), mil=not args.no_mil)
    if args.json:
        sys.stdout.write(json.dumps(figures, indent=2) + "\n")
        return 0
    sys.stdout.write(format_table(figures))
    return 0


def format_table(figures: dict[str, Any]) -> str:
    """The figures as a two-column table (what, value with its unit)."""
    c = figures["frame_compute_us"]
    hot = figures["frame_compute_hot_us"]
    rows = [
        ("build", figures.get("build", "")),
        ("devices", ", ".join(figures["devices"])),
        ("frames", f"{figures['frames']} in {figures['seconds']} s"),
        ("frame budget", f"{figures['frame_budget_us']:.0f} us"),
        ("frame compute median / p99 / max", f"{c['median']:.0f} / {c['p99']:.0f} / {c['max']:.0f} us"),
        ("p99 share of the budget", f"{100 * figures['p99_share_of_budget']:.1f} %"),
        ("back to back (hot CPU) median / p99", f"{hot['median']:.0f} / {hot['p99']:.0f} us"),
        ("lateness mean / max", f"{figures['lateness_us']['mean']:.0f} / {figures['lateness_us']['max']:.0f} us"),
        ("overruns / skipped frames", f"{figures['overruns']} / {figures['skipped']}"),
        ("warm-ups that ran late", f"{figures['warm_late']}"),
        ("resident memory of the daemon", f"{figures['rss_mb']} MB"),
    ]
    mil = figures.get("alternator_mil_0_16ms")
    if mil is not None:
        rows.append(("alternator mil at 0.16 ms per frame",
                     f"{mil['per_frame_us']} us ({100 * mil['share_of_budget']:.1f} % of the budget)"))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows) + "\n"
