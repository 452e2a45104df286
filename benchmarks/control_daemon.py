"""The daemon's frame with its control server busy, against the same run without the server.

(The daemon's server runs in a process of its own; ``--old`` runs another tree's daemon, e.g. one whose
server ran in the daemon's process, in the same arms.)

Each run is ``auxhil run`` (virtual bus on a private channel, built-in ECU
holding one operating point, ``steady_drive.yaml``: the frame's compute time
depends on the operating point, so a drive cycle would make arms that cover
different parts of it differ by that alone) for ``--seconds``; the frame
figures are the daemon's own summary line.  In the arm with the server:

* a client process polls ``GET /api/v1/signals`` at 50 Hz;
* a client process holds ``WS /api/v1/stream`` of 20 signals at 100 Hz and
  records the gaps between two messages;
* once a second the polling client ``PUT``s an override (the steady drive's own
  electrical load: the plant's work stays the same) and records
  ``applied_tick`` minus the answer's ``request_tick`` (the last frame published when the server
  received the request: write-to-effect, frames), and minus the tick it read just before (the same
  with the client's own round trip);
* in a run of its own (arm ``bad``), after ``--seconds`` of quiet, 1000 bad
  requests in a row (unknown names, out of range, no token); the frame
  statistics before and after them are compared;
* with ``--idle-arm``, a run of its own (arm ``idle``) with the server on and no client: the frame's own
  share of serving (the board written every frame, the command socket polled) apart from what the
  server's and the clients' work on the other CPU does to the frame.

Arms alternate run by run (without, with, bad, [idle], [with and bad on the ``--old``
tree]) so that drifting machine load hits them alike; medians of ``--runs``
are quoted.

``--method`` says how the daemon is shielded from the rest of a shared machine
(the same in every arm):

* ``plain``: nothing;
* ``pin``: the daemon on CPU ``--daemon-cpu`` (``taskset``), the clients on
  the others: they compete for the machine, not for the daemon's core;
* ``rt``: the frame thread at ``runtime.realtime_priority`` 50 (SCHED_FIFO; the
  server's process at 49), as a bench PC runs it (needs root).

``--client-rt PRIO`` runs the clients at SCHED_FIFO PRIO (below the daemon's 50): on a loaded machine
the write-to-effect figure is otherwise mostly the clients' own wait for a CPU between their read and
their write.

``--gap-s 60`` adds one run in the arm with the server whose stream is held
that long: its largest gap, and the gaps over 50 ms, are reported.

Usage (one command; ``--json`` for a machine-readable summary)::

    .venv/bin/python benchmarks/control_daemon.py --runs 5 --seconds 20 --method pin --method rt --gap-s 60
    .venv/bin/python benchmarks/control_daemon.py --old /tmp/ctl_old     # the same arms on an older tree too
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
#: the built-in ECU's drive in every arm: an operating point held (see the file)
STEADY = Path(__file__).resolve().parent / "steady_drive.yaml"
#: the override the poller writes: the steady drive's own load, so that the plant's work does not change
OVERRIDE_W = 1200.0

POLLER = r"""
import httpx, json, sys, time
base, token, seconds, value = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
lat, seen, n = [], [], 0
with httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"}, timeout=5) as c:
    end = time.monotonic() + seconds
    nxt = time.monotonic()
    last_write = 0.0
    while time.monotonic() < end:
        s = c.get("/api/v1/signals").json()
        n += 1
        now = time.monotonic()
        if now - last_write > 1.0 and s["tick"] is not None:
            last_write = now
            a = c.put("/api/v1/overrides/electrical_load_w", json={"value": value}).json()
            if a.get("request_tick") is not None:  # the server's stamp (an older tree has none)
                lat.append(a["applied_tick"] - a["request_tick"])
            seen.append(a["applied_tick"] - s["tick"])
        nxt += 0.02
        time.sleep(max(0.0, nxt - time.monotonic()))
print(json.dumps({"polls": n, "latency_frames": lat, "read_to_effect_frames": seen}))
"""

BAD = r"""
import httpx, json, sys, time
base, token, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
anon = httpx.Client(base_url=base, timeout=5)  # the no-token requests, on a kept-alive connection too
with httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"}, timeout=5) as c:
    time.sleep(seconds)  # the ring of recent frames holds only frames without requests
    before = c.get("/api/v1/status").json()["loop"]["frame"]
    bad = 0
    t0 = time.monotonic()
    for i in range(1000):
        r = [lambda: c.put("/api/v1/overrides/no_such_input", json={"value": 1}),
             lambda: c.put("/api/v1/overrides/engine_speed_rpm", json={"value": 1e9}),
             lambda: anon.get("/api/v1/signals")][i % 3]()
        bad += r.status_code >= 400
    bad_s = time.monotonic() - t0
    time.sleep(1.1)  # the status is refreshed once a second
    after = c.get("/api/v1/status").json()["loop"]["frame"]
print(json.dumps({"bad": bad, "bad_s": bad_s, "before": before, "after": after}))
"""

STREAMER = r"""
import json, sys, time
from websockets.sync.client import connect
url, seconds = sys.argv[1], float(sys.argv[2])
names = ",".join(["engine_speed_rpm", "crank_load_torque_nm", "ac_torque_nm", "alt_torque_nm", "pump_torque_nm",
                  "alt_current_a", "alt_exc_current_a", "alt_duty", "battery_voltage_v", "battery_current_a",
                  "battery_soc", "ac_swash_angle_deg", "ac_mass_flow_kg_s", "pump_pressure_bar", "pump_flow_l_min",
                  "alt_voltage_v", "electrical_load_w", "ac_clutch", "ac_duty", "pump_valve_duty"])
gaps, n, closed = [], 0, None
with connect(url.replace("http", "ws", 1).replace("/?token=", f"/api/v1/stream?signals={names}&rate_hz=100&token="),
             additional_headers={"Origin": url.split("/?")[0]}) as ws:
    end = time.monotonic() + seconds
    last = None
    while time.monotonic() < end:
        try:
            ws.recv(timeout=5)
        except Exception as err:  # the stream ended before its time: reported, the run goes on
            closed = f"after {n} messages: {err!r}"
            break
        now = time.monotonic()
        if last is not None:
            gaps.append(now - last)
        last = now
        n += 1
print(json.dumps({"messages": n, "seconds": seconds, "max_gap_ms": max(gaps) * 1e3 if gaps else None,
                  "gaps_over_50ms": sum(g > 0.05 for g in gaps), "closed": closed}))
"""

SUMMARY = re.compile(r"compute median/p99/max (\d+)/(\d+)/(\d+) us .*? late max (\d+) us overruns (\d+)")


def _cpus() -> list[int]:
    return sorted(os.sched_getaffinity(0))


#: the clients' SCHED_FIFO priority (``--client-rt``; 0 = normal)
CLIENT_RT = [0]


def prefixes(method: str, daemon_cpu: int) -> tuple[list[str], list[str]]:
    """The command prefixes of the daemon and of the clients for ``method``."""
    rt = ["chrt", "-f", str(CLIENT_RT[0])] if CLIENT_RT[0] > 0 else []
    if method != "pin":
        return [], rt
    others = [c for c in _cpus() if c != daemon_cpu] or [daemon_cpu]
    return ["taskset", "-c", str(daemon_cpu)], [*rt, "taskset", "-c", ",".join(map(str, others))]


#: further ``--set KEY=VALUE`` for the daemon in every arm (``--daemon-set``)
DAEMON_SETS: list[str] = []


def one_run(seconds: float, arm: str, method: str, daemon_cpu: int, tree: Path | None = None,
            stream_s: float | None = None) -> dict[str, Any]:
    """One daemon run of ``arm``: ``without`` the server; ``with`` it, the poller and the stream for
    ``stream_s`` (default ``seconds - 1.5``); ``bad``: 1000 bad requests after ``seconds`` of quiet."""
    d_pre, c_pre = prefixes(method, daemon_cpu)
    client_s = stream_s if stream_s is not None else seconds - 1.5
    control = arm != "without"
    args = [*d_pre, sys.executable, "-m", "auxhil", "run", "--quiet",
            "--duration", str(seconds + 60 if control else seconds),  # with the server: SIGTERM when done
            "--set", f"bus.channel=ctl-bench-{os.getpid()}", "--scenario", str(STEADY)]
    if method == "rt":
        args += ["--set", "runtime.realtime_priority=50"]
    for item in DAEMON_SETS:
        args += ["--set", item]
    if control:
        args += ["--control", "127.0.0.1:0"]
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    daemon = subprocess.Popen(args, cwd=tree or ROOT, stderr=subprocess.PIPE, text=True, env=env)
    assert daemon.stderr is not None
    result: dict[str, Any] = {}
    if control:
        line = daemon.stderr.readline()
        while not line.startswith("control: "):
            assert line, "the daemon ended before it announced its control server"
            line = daemon.stderr.readline()
        url = line.split()[1]
        base, token = url.split("/?token=")
        time.sleep(0.5)
        if arm == "idle":
            time.sleep(client_s)
        elif arm == "bad":
            bad = subprocess.Popen([*c_pre, sys.executable, "-c", BAD, base, token, str(seconds)],
                                   stdout=subprocess.PIPE, text=True)
            result["bad"] = json.loads(bad.communicate(timeout=seconds + 120)[0])
        else:
            poller = subprocess.Popen([*c_pre, sys.executable, "-c", POLLER, base, token, str(client_s),
                                       str(OVERRIDE_W)], stdout=subprocess.PIPE, text=True)
            streamer = subprocess.Popen([*c_pre, sys.executable, "-c", STREAMER, url, str(client_s)],
                                        stdout=subprocess.PIPE, text=True)
            result["poller"] = json.loads(poller.communicate(timeout=client_s + 120)[0])
            result["stream"] = json.loads(streamer.communicate(timeout=client_s + 120)[0])
        daemon.send_signal(signal.SIGTERM)  # the clients are done: stop it (summary on stderr)
    err = daemon.communicate(timeout=seconds + 120)[1]
    m = SUMMARY.search(err)
    assert m, err
    result.update(median_us=int(m.group(1)), p99_us=int(m.group(2)), max_us=int(m.group(3)),
                  late_max_us=int(m.group(4)), overruns=int(m.group(5)))
    return result


def _arm_summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {
        "p99_us": [r["p99_us"] for r in runs],
        "median_us": [r["median_us"] for r in runs],
        "overruns": [r["overruns"] for r in runs],
        "p99_median_us": statistics.median(r["p99_us"] for r in runs),
        "median_median_us": statistics.median(r["median_us"] for r in runs),
    }
    if runs and "poller" in runs[0]:
        for key, name in (("latency_frames", "write_to_effect_frames"),
                          ("read_to_effect_frames", "read_to_effect_frames")):
            lat = [x for r in runs for x in r["poller"].get(key, [])]
            if lat:
                out[name] = {"median": statistics.median(lat), "max": max(lat), "writes": len(lat)}
        out["stream_max_gap_ms"] = max(r["stream"]["max_gap_ms"] or 0.0 for r in runs)
        out["streams_closed_early"] = [r["stream"]["closed"] for r in runs if r["stream"].get("closed")]
    if runs and "bad" in runs[0]:
        out["bad_requests"] = [{
            "refused": r["bad"]["bad"], "seconds": round(r["bad"]["bad_s"], 2),
            "overruns": [r["bad"]["before"]["overruns"], r["bad"]["after"]["overruns"]],
            "recent_p99_us": [r["bad"]["before"]["recent_p99_us"], r["bad"]["after"]["recent_p99_us"]],
        } for r in runs]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="interleaved runs per arm (default 5)")
    ap.add_argument("--seconds", type=float, default=20.0, help="length of one run, s (default 20)")
    ap.add_argument("--method", action="append", choices=("plain", "pin", "rt"),
                    help="how the daemon is shielded (repeatable; default plain)")
    ap.add_argument("--daemon-cpu", type=int, default=_cpus()[-1], help="the daemon's CPU with --method pin")
    ap.add_argument("--gap-s", type=float, default=0.0, help="one more run with the stream held this long (60)")
    ap.add_argument("--old", type=Path, metavar="DIR", help="an older tree (git archive): its daemon as a third arm")
    ap.add_argument("--daemon-set", action="append", default=[], metavar="KEY=VALUE",
                    help="a parameter override for the daemon in every arm, e.g. runtime.cpu_affinity=[1]")
    ap.add_argument("--client-rt", type=int, default=0, metavar="PRIO",
                    help="run the clients at SCHED_FIFO PRIO (root): on a loaded machine, the write-to-effect "
                         "figure without the clients' own wait for a CPU (default 0: normal priority)")
    ap.add_argument("--idle-arm", action="store_true",
                    help="one more arm: the server on and no client (the frame's own share of serving)")
    ap.add_argument("--json", action="store_true", help="print one JSON summary instead of lines")
    a = ap.parse_args()
    DAEMON_SETS.extend(a.daemon_set)
    CLIENT_RT[0] = a.client_rt
    load0 = os.getloadavg()
    summary: dict[str, Any] = {"runs": a.runs, "seconds": a.seconds, "daemon_set": a.daemon_set,
                               "client_rt": a.client_rt, "methods": {}}
    for method in a.method or ["plain"]:
        arms: dict[str, list[dict[str, Any]]] = {"without": [], "with": [], "bad": []}
        if a.old is not None:
            arms.update(with_old=[], bad_old=[])
        if a.idle_arm:
            arms["idle"] = []
        for i in range(a.runs):
            arms["without"].append(one_run(a.seconds, "without", method, a.daemon_cpu))
            arms["with"].append(one_run(a.seconds, "with", method, a.daemon_cpu))
            arms["bad"].append(one_run(a.seconds, "bad", method, a.daemon_cpu))
            if a.idle_arm:
                arms["idle"].append(one_run(a.seconds, "idle", method, a.daemon_cpu))
            if a.old is not None:
                arms["with_old"].append(one_run(a.seconds, "with", method, a.daemon_cpu, tree=a.old))
                arms["bad_old"].append(one_run(a.seconds, "bad", method, a.daemon_cpu, tree=a.old))
            if not a.json:
                print(f"[{method}] run {i + 1}: p99 without {arms['without'][-1]['p99_us']} us, with "
                      f"{arms['with'][-1]['p99_us']} us" + (f", with (old) {arms['with_old'][-1]['p99_us']} us"
                                                           if a.old is not None else "")
                      + f"; load {os.getloadavg()[0]:.1f}", flush=True)
        res = {arm: _arm_summary(runs) for arm, runs in arms.items()}
        res["ratio_p99"] = res["with"]["p99_median_us"] / res["without"]["p99_median_us"]
        if a.idle_arm:
            res["ratio_p99_idle"] = res["idle"]["p99_median_us"] / res["without"]["p99_median_us"]
        if a.old is not None:
            res["ratio_p99_old"] = res["with_old"]["p99_median_us"] / res["without"]["p99_median_us"]
        if a.gap_s > 0:
            long = one_run(a.gap_s + 1.5, "with", method, a.daemon_cpu, stream_s=a.gap_s)
            res["long_stream"] = {**long["stream"], "p99_us": long["p99_us"], "overruns": long["overruns"]}
        summary["methods"][method] = res
        if not a.json:
            _print(method, res, a)
    summary["loadavg"] = {"start": load0, "end": os.getloadavg()}
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"load average (1, 5, 15 min): start {', '.join(f'{v:.1f}' for v in load0)}; "
              f"end {', '.join(f'{v:.1f}' for v in summary['loadavg']['end'])}")


def _print(method: str, res: dict[str, Any], a: argparse.Namespace) -> None:
    w, o = res["with"], res["without"]
    print(f"[{method}] frame compute p99, medians of {a.runs} interleaved runs: without the server "
          f"{o['p99_median_us']:.0f} us, with it (50 Hz polling + 20 signals streamed at 100 Hz) "
          f"{w['p99_median_us']:.0f} us: ratio {res['ratio_p99']:.2f} (goal <= 1.1)")
    if "idle" in res:
        print(f"[{method}] the server on and no client: {res['idle']['p99_median_us']:.0f} us: ratio "
              f"{res['ratio_p99_idle']:.2f} (the frame's own share of serving)")
    if "with_old" in res:
        print(f"[{method}] the old tree with the server: {res['with_old']['p99_median_us']:.0f} us: ratio "
              f"{res['ratio_p99_old']:.2f}")
    print(f"[{method}] frame compute median: without {o['median_median_us']:.0f} us, "
          f"with {w['median_median_us']:.0f} us; overruns without {o['overruns']}, with {w['overruns']}")
    for name, what in (("write_to_effect_frames", "applied_tick - request_tick"),
                       ("read_to_effect_frames", "applied_tick - tick the client read just before")):
        if name in w:
            lat = w[name]
            print(f"[{method}] write-to-effect ({what}): median {lat['median']} frames, "
                  f"max {lat['max']} over {lat['writes']} writes")
    print(f"[{method}] stream: largest gap between messages {w['stream_max_gap_ms']:.1f} ms over {a.runs} x "
          f"{a.seconds - 1.5:.0f} s at 100 Hz; streams that ended early: {len(w['streams_closed_early'])}")
    for closed in w["streams_closed_early"]:
        print(f"[{method}]   a stream ended {closed}")
    for arm in ("bad", "bad_old"):
        for b in res.get(arm, {}).get("bad_requests", []):
            print(f"[{method}] {'old tree: ' if arm == 'bad_old' else ''}1000 bad requests ({b['refused']} refused "
                  f"in {b['seconds']} s): overruns {b['overruns'][0]} -> {b['overruns'][1]}, recent p99 "
                  f"{b['recent_p99_us'][0]:.0f} -> {b['recent_p99_us'][1]:.0f} us")
    if "long_stream" in res:
        s = res["long_stream"]
        print(f"[{method}] {s['seconds']:.0f} s stream at 100 Hz: {s['messages']} messages, largest gap "
              f"{s['max_gap_ms']:.1f} ms, {s['gaps_over_50ms']} gaps over 50 ms (goal: none)")


if __name__ == "__main__":
    main()
