"""What the control server's thread costs in CPU (and so in GIL held): per request and per stream message.

A :class:`~auxhil.control.ControlServer` over a hub whose snapshot is
republished at the frame rate by a thread (a real plant's inputs and
outputs; nothing steps).  A client in another process makes ``--requests``
``GET /api/v1/signals`` on one kept-alive connection, then holds
``WS /api/v1/stream`` of 20 signals at 100 Hz for ``--stream-s``.  The server
thread's own CPU time (``/proc/self/task/TID/stat``, user + system) is taken
before and after each part: CPU per request and per message, in µs.  Every
microsecond of it is a microsecond in which the server holds the GIL.

Usage: ``.venv/bin/python benchmarks/control_cpu.py [--requests 2000] [--stream-s 10] [--json]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from typing import Any

from auxhil.config import load_config
from auxhil.control import ControlServer, Hub
from auxhil.plant.plant import build_plant

CLIENT = r"""
import httpx, json, sys, time
from websockets.sync.client import connect
base, token, n, stream_s = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
with httpx.Client(base_url=base, headers={"Authorization": f"Bearer {token}"}, timeout=5) as c:
    c.get("/api/v1/signals")
    print("go", flush=True); sys.stdin.readline()
    for _ in range(n):
        c.get("/api/v1/signals")
print("requests done", flush=True); sys.stdin.readline()
names = ",".join(["engine_speed_rpm", "crank_load_torque_nm", "ac_torque_nm", "alt_torque_nm", "pump_torque_nm",
                  "alt_current_a", "alt_exc_current_a", "alt_duty", "battery_voltage_v", "battery_current_a",
                  "battery_soc", "ac_swash_angle_deg", "ac_mass_flow_kg_s", "pump_pressure_bar", "pump_flow_l_min",
                  "alt_voltage_v", "electrical_load_w", "ac_clutch", "ac_duty", "pump_valve_duty"])
url = base.replace("http", "ws", 1) + f"/api/v1/stream?signals={names}&rate_hz=100&token={token}"
m = 0
with connect(url, additional_headers={"Origin": base}) as ws:
    ws.recv(timeout=5)
    print("stream up", flush=True); sys.stdin.readline()
    end = time.monotonic() + stream_s
    while time.monotonic() < end:
        ws.recv(timeout=5)
        m += 1
    print(f"stream done {m}", flush=True); sys.stdin.readline()
"""


def thread_cpu_s(tid: int) -> float:
    """User + system CPU time of one thread of this process, s."""
    with open(f"/proc/self/task/{tid}/stat", encoding="ascii") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=2000)
    ap.add_argument("--stream-s", type=float, default=10.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    config = load_config()
    plant = build_plant(config)
    inputs = dict(config.inputs.as_dict())
    outputs = plant.step(inputs)
    hub = Hub(config.runtime.frame_s, plant.output_names, inputs)
    stop = threading.Event()

    def publish() -> None:  # the loop's side: a new snapshot every frame
        tick = 0
        while not stop.is_set():
            hub.begin_frame(tick, tick * plant.h, inputs)
            hub.end_frame(tick, tick * plant.h, inputs, outputs)
            tick += 1
            time.sleep(plant.h)

    pub = threading.Thread(target=publish, daemon=True)
    pub.start()
    server = ControlServer(hub)
    server.start()
    assert server._thread is not None and server._thread.native_id is not None
    tid = server._thread.native_id
    client = subprocess.Popen([sys.executable, "-c", CLIENT, server.url, server.token, str(a.requests),
                               str(a.stream_s)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert client.stdin is not None and client.stdout is not None

    def step(expect: str) -> str:
        line = client.stdout.readline()  # type: ignore[union-attr]
        assert line.startswith(expect), line
        return line

    try:
        step("go")
        c0, w0 = thread_cpu_s(tid), time.monotonic()
        client.stdin.write("\n")
        client.stdin.flush()
        step("requests done")
        c1, w1 = thread_cpu_s(tid), time.monotonic()
        client.stdin.write("\n")
        client.stdin.flush()
        step("stream up")
        c2 = thread_cpu_s(tid)
        client.stdin.write("\n")
        client.stdin.flush()
        messages = int(step("stream done").split()[-1])
        c3 = thread_cpu_s(tid)
        client.stdin.write("\n")
        client.stdin.flush()
        client.wait(10)
    finally:
        server.stop()
        stop.set()
    try:  # uvicorn's "auto" takes httptools where it is installed, else h11
        import httptools  # noqa: F401, PLC0415
        http = "httptools"
    except ImportError:
        http = "h11"
    result: dict[str, Any] = {
        "http_parser": http,
        "request_cpu_us": (c1 - c0) / a.requests * 1e6,
        "request_wall_us": (w1 - w0) / a.requests * 1e6,
        "stream_messages": messages,
        "stream_cpu_us_per_message": (c3 - c2) / max(1, messages) * 1e6,
        "server_cpu_share_50hz_poll_100hz_stream": ((c1 - c0) / a.requests * 50 + (c3 - c2) / a.stream_s),
        "loadavg": os.getloadavg(),
    }
    if a.json:
        print(json.dumps(result, indent=2))
        return
    print(f"GET /api/v1/signals ({http}): {result['request_cpu_us']:.0f} us of server-thread CPU per request "
          f"({result['request_wall_us']:.0f} us round trip), {a.requests} requests")
    print(f"stream of 20 signals at 100 Hz: {result['stream_cpu_us_per_message']:.0f} us per message "
          f"({messages} messages in {a.stream_s:.0f} s)")
    print(f"50 Hz polling + the stream: the server thread busy {result['server_cpu_share_50hz_poll_100hz_stream']:.1%}"
          f" of a core; load average {result['loadavg'][0]:.1f}")


if __name__ == "__main__":
    main()
