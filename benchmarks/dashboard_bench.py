"""The dashboard in headless Chromium against a real daemon: render rate, and what the open page costs the frame.

1. Render rate: the page with 20 signals in 4 plots (5 each, 10 s window),
   streamed at 50 Hz; the frames the browser paints (requestAnimationFrame
   callbacks) are counted over 5 s.  Goal: >= 30 per second.
2. The daemon's frame p99 with the page open against without it, in
   interleaved phases of one daemon (so drifting machine load hits both
   alike): each phase waits until the loop's ring of recent frames (4096
   frames, 6.6 s) holds only frames of that phase, then reads
   ``recent_p99_us`` from ``GET /api/v1/status``.  Goal: the median with the
   page within 1.1x of the median without.

The daemon is ``auxhil run --control 127.0.0.1:0`` with its built-in ECU on a
private virtual channel, holding one operating point (``steady_drive.yaml``);
Chromium is Debian's (``/usr/bin/chromium``).

On a 2-core machine the browser's own CPU competes with the daemon's.  ``--method``
says how the daemon is shielded from it, the same in both phases:

* ``plain``: nothing (the browser and the daemon share every core);
* ``pin``: the daemon on CPU ``--daemon-cpu`` (``taskset``), this script, its
  Playwright driver and Chromium on the other CPUs;
* ``rt``: the daemon's frame thread at ``runtime.realtime_priority`` 50
  (SCHED_FIFO, needs root), the browser anywhere.

Usage (one command; ``--json`` for a machine-readable summary)::

    .venv/bin/python benchmarks/dashboard_bench.py --runs 5 --method pin --method rt
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[1]
#: the built-in ECU holds one operating point, so that phases do not differ by the drive's part they cover
STEADY = Path(__file__).resolve().parent / "steady_drive.yaml"
ARGS = ["--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]

FPS = """async (seconds) => {
  const plots = window.auxhil.state.plots;
  const redraws0 = plots.redraws;
  let frames = 0;
  const t0 = performance.now();
  await new Promise((done) => {
    const tick = (t) => { frames++; if (t - t0 < seconds * 1000) requestAnimationFrame(tick); else done(); };
    requestAnimationFrame(tick);
  });
  const dt = (performance.now() - t0) / 1000;
  return { fps: frames / dt, redraws: (plots.redraws - redraws0) / dt, samples: plots.history.t.length };
}"""


def start_daemon(method: str, daemon_cpu: int, sets: list[str]) -> tuple[subprocess.Popen[str], str, str]:
    prefix = ["taskset", "-c", str(daemon_cpu)] if method == "pin" else []
    extra = ["--set", "runtime.realtime_priority=50"] if method == "rt" else []
    for item in sets:
        extra += ["--set", item]
    proc = subprocess.Popen(
        [*prefix, sys.executable, "-m", "auxhil", "run", "--control", "127.0.0.1:0", "--quiet",
         "--set", f"bus.channel=dash-bench-{os.getpid()}", "--scenario", str(STEADY), *extra],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    assert proc.stderr is not None
    m = re.fullmatch(r"control: (http://127\.0\.0\.1:\d+)/\?token=(\S+)\n", proc.stderr.readline())
    assert m, "the daemon did not announce its control server"
    return proc, m.group(1), m.group(2)


def open_page(browser: Any, url: str, layout: dict[str, Any] | None) -> Any:
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(url)
    page.wait_for_selector("body[data-ready]", timeout=20000)
    if layout is not None:
        page.evaluate("(layout) => window.auxhil.applyLayout(layout)", layout)
    return page


def p99_us(http: httpx.Client) -> float:
    return float(http.get("/status").json()["loop"]["frame"]["recent_p99_us"])


def measure(method: str, runs: int, phase_s: float, daemon_cpu: int, sets: list[str]) -> dict[str, Any]:
    """One daemon: the render rate, then ``runs`` interleaved phase pairs without and with the page."""
    all_cpus = set(os.sched_getaffinity(0))
    if method == "pin":  # this process and what it starts (the Playwright driver, Chromium) off the daemon's CPU
        os.sched_setaffinity(0, (all_cpus - {daemon_cpu}) or all_cpus)
    proc, base, token = start_daemon(method, daemon_cpu, sets)
    http = httpx.Client(base_url=base + "/api/v1", headers={"Authorization": f"Bearer {token}"}, timeout=10)
    try:
        meta = http.get("/meta").json()
        outputs = [o["name"] for o in meta["outputs"]]
        names = (outputs + [i["name"] for i in meta["inputs"] if i["name"] not in outputs])[:20]
        layout = {"plots": [{"signals": names[i:i + 5], "window_s": 10} for i in range(0, 20, 5)]}
        args_ = (["--no-sandbox"] if os.geteuid() == 0 else []) + ARGS
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=args_)
            page = open_page(browser, f"{base}/?token={token}", layout)
            page.wait_for_timeout(2000)  # the stream is up, the history fills
            render = page.evaluate(FPS, 5)
            page.close()
            without: list[float] = []
            with_page: list[float] = []
            for _ in range(runs):
                time.sleep(phase_s)
                without.append(p99_us(http))
                page = open_page(browser, f"{base}/?token={token}", layout)
                time.sleep(phase_s)
                with_page.append(p99_us(http))
                page.close()
            browser.close()
    finally:
        http.close()
        proc.terminate()
        proc.communicate(timeout=20)
        os.sched_setaffinity(0, all_cpus)
    a, b = statistics.median(without), statistics.median(with_page)
    return {"render": render, "p99_without_us": without, "p99_with_us": with_page,
            "median_without_us": a, "median_with_us": b, "ratio": b / a}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", "--pairs", type=int, default=5, dest="runs",
                    help="interleaved phase pairs (without, with the page); default 5")
    ap.add_argument("--phase-s", type=float, default=7.5, help="length of one phase, s (> 6.6 s, the ring)")
    ap.add_argument("--method", action="append", choices=("plain", "pin", "rt"),
                    help="how the daemon is shielded from the browser (repeatable; default plain)")
    ap.add_argument("--daemon-cpu", type=int, default=sorted(os.sched_getaffinity(0))[-1],
                    help="the daemon's CPU with --method pin")
    ap.add_argument("--daemon-set", action="append", default=[], metavar="KEY=VALUE",
                    help="a parameter override for the daemon, e.g. runtime.cpu_affinity=[1]")
    ap.add_argument("--json", action="store_true", help="print one JSON summary instead of lines")
    args = ap.parse_args()
    load0 = os.getloadavg()
    summary: dict[str, Any] = {"runs": args.runs, "phase_s": args.phase_s, "daemon_set": args.daemon_set,
                               "methods": {}}
    for method in args.method or ["plain"]:
        res = measure(method, args.runs, args.phase_s, args.daemon_cpu, args.daemon_set)
        res["loadavg"] = os.getloadavg()
        summary["methods"][method] = res
        if not args.json:
            r = res["render"]
            print(f"[{method}] render: 20 signals in 4 plots at 50 Hz: {r['fps']:.1f} frames/s over 5 s "
                  f"(requestAnimationFrame), plots redrawn {r['redraws']:.1f} times/s, "
                  f"{r['samples']} samples in the history")
            print(f"[{method}] frame p99 without the page: {', '.join(f'{v:.0f}' for v in res['p99_without_us'])} us, "
                  f"median {res['median_without_us']:.0f} us")
            print(f"[{method}] frame p99 with the page:    {', '.join(f'{v:.0f}' for v in res['p99_with_us'])} us, "
                  f"median {res['median_with_us']:.0f} us")
            print(f"[{method}] ratio with/without: {res['ratio']:.2f} (goal <= 1.1); load average "
                  f"{res['loadavg'][0]:.1f}", flush=True)
    summary["loadavg"] = {"start": load0, "end": os.getloadavg()}
    if args.json:
        print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
