"""The control plane in the daemon: a real daemon on a virtual bus, its server over real HTTP on 127.0.0.1."""

from __future__ import annotations

import io
import json
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from auxhil.config import load_config
from auxhil.errors import ConfigError
from auxhil.runtime.control import (
    CONTROL_SWITCH_INTERVAL_S,
    ControlOptions,
    ControlPart,
    events_path_of,
    parse_address,
    server_cpus,
    server_priority,
)
from auxhil.runtime.daemon import Daemon
from auxhil.scenario import load_scenario

from .procs import auxhil

DRIVE = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "drive_cycle.yaml"


def test_addresses_parse_as_host_and_port() -> None:
    assert parse_address("0") == ("127.0.0.1", 0)
    assert parse_address("8765") == ("127.0.0.1", 8765)
    assert parse_address("localhost:9") == ("localhost", 9)
    assert parse_address("[::1]:80") == ("::1", 80)
    for bad in ("x", "1:70000", "host:"):
        with pytest.raises(ConfigError, match="expected \\[HOST:\\]PORT"):
            parse_address(bad)


def test_the_events_sidecar_sits_beside_the_record() -> None:
    assert events_path_of(Path("/r/run.blf")) == Path("/r/run.events.jsonl")
    assert events_path_of(Path("/r/run.asc.gz")) == Path("/r/run.events.jsonl")


class _Running:
    """A daemon on a private virtual channel with the built-in ECU, run in a thread until closed."""

    def __init__(self, tmp_path: Path) -> None:
        config = load_config(None, {"bus.channel": f"ctl-{id(self)}", "runtime.status_interval_s": 0.0})
        self.stream = io.StringIO()
        self.record = tmp_path / "run.asc"
        self.daemon = Daemon(
            config, ecu=load_scenario(DRIVE), record=self.record, summary_stream=self.stream,
            control=ControlOptions(port=0),
        )
        self.thread = threading.Thread(target=self.daemon.run, kwargs={"install_signals": False}, daemon=True)
        self.thread.start()
        end = time.monotonic() + 20
        while "control:" not in self.stream.getvalue():
            assert time.monotonic() < end, "the daemon did not announce its control server"
            time.sleep(0.01)
        line = next(s for s in self.stream.getvalue().splitlines() if s.startswith("control:"))
        m = re.fullmatch(r"control: (http://127\.0\.0\.1:\d+)/\?token=(\S+)", line)
        assert m, line
        self.base, self.token = m.group(1), m.group(2)
        self.http = httpx.Client(base_url=self.base, headers={"Authorization": f"Bearer {self.token}"}, timeout=10)

    def signals(self) -> dict:
        r = self.http.get("/api/v1/signals")
        assert r.status_code == 200, r.text
        return r.json()

    def close(self) -> None:
        self.http.close()
        self.daemon.loop.request_stop()
        self.thread.join(20)


@pytest.fixture
def running(tmp_path: Path) -> Iterator[_Running]:
    r = _Running(tmp_path)
    try:
        yield r
    finally:
        r.close()


def test_an_override_holds_the_input_from_the_tick_it_answers(running: _Running) -> None:
    r = running.http.put("/api/v1/overrides/engine_speed_rpm", json={"value": 3000})
    assert r.status_code == 200, r.text
    applied = r.json()["applied_tick"]
    s = running.signals()
    assert s["tick"] >= applied
    assert s["inputs"]["engine_speed_rpm"] == 3000.0
    # the belt follows the held crank speed: within a few filter time constants it is there
    end = time.monotonic() + 5
    while abs(running.signals()["outputs"]["engine_speed_rpm"] - 3000.0) > 1.0:
        assert time.monotonic() < end
        time.sleep(0.05)
    r = running.http.delete("/api/v1/overrides/engine_speed_rpm")
    assert r.status_code == 200
    end = time.monotonic() + 5
    while running.signals()["inputs"]["engine_speed_rpm"] == 3000.0:  # the ECU's value again
        assert time.monotonic() < end
        time.sleep(0.05)


def test_a_parameter_write_takes_effect_at_a_frame_boundary_and_a_refusal_changes_nothing(running: _Running) -> None:
    before = running.daemon.plant
    r = running.http.put("/api/v1/params", json={"pump.vanes": -3})
    assert r.status_code == 422
    body = r.json()
    assert body["path"] == "pump.vanes" and body["range"] == [4.0, 24.0]
    assert running.daemon.plant is before
    tick_before = running.signals()["tick"]
    r = running.http.put("/api/v1/params", json={"pump.vanes": 12})
    assert r.status_code == 200, r.text
    assert r.json()["applied_tick"] > tick_before
    assert running.daemon.plant is not before
    assert running.daemon.config.raw["pump"]["vanes"] == 12
    # the state was carried over: simulated time goes on from where it was, not from 0
    assert running.daemon.plant.time_s >= tick_before * running.daemon.frame_s - 1e-9


def test_status_reports_the_loop_and_the_bus(running: _Running) -> None:
    time.sleep(0.3)  # at least one status refresh (every 0.1 s)
    r = running.http.get("/api/v1/status")
    assert r.status_code == 200
    loop = r.json()["loop"]
    assert loop["frame"]["frames"] > 0 and loop["frame"]["budget_us"] == 1600.0
    assert loop["bus_up"] is True and "main" in loop["bus"]


def test_applied_commands_are_events_beside_the_record(running: _Running) -> None:
    running.http.put("/api/v1/overrides/electrical_load_w", json={"value": 1500})
    running.http.delete("/api/v1/overrides/electrical_load_w")
    running.close()
    lines = [json.loads(s) for s in events_path_of(running.record).read_text().splitlines()]
    kinds = [e["kind"] for e in lines]
    assert kinds[:2] == ["override", "release"], kinds
    assert lines[0]["args"]["value"] == 1500.0 and lines[0]["source"] == "api"
    assert lines[0]["tick"] <= lines[1]["tick"]


def test_auxhil_run_prints_the_token_url_and_serves_it() -> None:
    proc = auxhil("run", "--control", "127.0.0.1:0", "--duration", "4", "--quiet",
                  "--set", "bus.channel=ctl-process")
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        m = re.fullmatch(r"control: (http://127\.0\.0\.1:\d+)/\?token=(\S+)\n", line)
        assert m, line
        end = time.monotonic() + 20
        while True:  # served from the start; the first frame's snapshot follows (tick null until then)
            r = httpx.get(m.group(1) + "/api/v1/signals", params={"token": m.group(2)}, timeout=10)
            assert r.status_code == 200
            if r.json()["tick"] is not None or time.monotonic() > end:
                break
            time.sleep(0.05)
        assert r.json()["tick"] >= 0
        assert httpx.get(m.group(1) + "/api/v1/signals", timeout=10).status_code == 401
    finally:
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "auxhil stopped" in err


def test_control_flags_without_control_are_refused() -> None:
    proc = auxhil("run", "--control-allow-remote", "--duration", "1")
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1
    assert err.strip().splitlines()[-1].startswith("error: --control-*: expected --control")


def _ctl(running: _Running, *args: str) -> tuple[int, str, str]:
    url = f"{running.base}/?token={running.token}"
    proc = auxhil("ctl", "--url", url, *args)
    out, err = proc.communicate(timeout=60)
    return proc.returncode, out, err


def test_auxhil_ctl_sets_gets_and_releases_an_input(running: _Running) -> None:
    code, out, err = _ctl(running, "--json", "set", "engine_speed_rpm", "2500")
    assert code == 0, err
    assert json.loads(out)["applied_tick"] >= 0
    code, out, err = _ctl(running, "get", "engine_speed_rpm")
    assert code == 0, err
    assert out.split() == ["engine_speed_rpm", "2500.0"]
    code, out, err = _ctl(running, "release", "engine_speed_rpm")
    assert code == 0, err
    code, _, err = _ctl(running, "set", "engine_speed_rpm", "99999")
    assert code == 1
    assert err.startswith("error: 422: ") and "8000" in err and "Traceback" not in err


def test_auxhil_ctl_captures_to_a_csv_with_the_chosen_columns(running: _Running, tmp_path: Path) -> None:
    out_file = tmp_path / "cap.csv"
    code, _, err = _ctl(running, "capture", "alt_current_a", "battery_voltage_v", "--post", "0.05",
                        "--out", str(out_file))
    assert code == 0, err
    rows = out_file.read_text().splitlines()
    header = rows[0].split(",")
    assert "alt_current_a" in header and "battery_voltage_v" in header
    assert len(rows) - 1 == pytest.approx(0.05 / 0.0016, abs=2)


def test_auxhil_ctl_without_a_server_is_one_line() -> None:
    proc = auxhil("ctl", "--url", "http://127.0.0.1:9/?token=x", "get")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert err.count("\n") == 1 and err.startswith("error: http://127.0.0.1:9/?token=x: expected the control")


DESIGN_FAULTS = {
    "alternator.battery_disconnect", "alternator.diode_open", "alternator.diode_short", "alternator.phase_open",
    "alternator.field_open", "regulator.lin_lost", "regulator.stuck_full_field", "compressor.clutch_stuck_engaged",
    "compressor.clutch_stuck_open", "compressor.valve_stuck", "pump.valve_stuck", "belt.slip", "belt.break",
    "bus.stop", "bus.cycle", "bus.freeze_counter", "bus.corrupt_crc", "bus.hold",
}


def test_the_api_offers_the_physics_catalogue_with_a_default_for_every_argument(running: _Running) -> None:
    body = running.http.get("/api/v1/faults").json()
    names = {f["name"] for f in body["catalogue"]}
    assert names >= DESIGN_FAULTS
    assert all(a["default"] is not None for f in body["catalogue"] for a in f["args"])
    r = running.http.post("/api/v1/faults", json={"fault": "alternator.diode_open", "args": {"diode": 9}})
    assert r.status_code == 422 and r.json()["path"] == "args.diode"
    r = running.http.post("/api/v1/faults", json={"fault": "alternator.diode_opn"})
    assert r.status_code == 404 and "alternator.diode_open" in r.json()["nearest"]


def test_a_load_dump_through_the_api_lifts_the_b_plus_terminal_and_clearing_it_reconnects(running: _Running) -> None:
    """At 2000 rpm and 1500 W the bridge carries ~100 A: cutting the battery off leaves it on the DC link and the
    loads, the terminal voltage rises far above the 14.3 V set point (the open-circuit EMF at the field current,
    tens of volts) and falls back as the regulator cuts the field (L_f/R_f ~ 0.1 s)."""
    running.http.put("/api/v1/overrides/engine_speed_rpm", json={"value": 2000})
    running.http.put("/api/v1/overrides/electrical_load_w", json={"value": 1500})
    running.http.put("/api/v1/overrides/alternator_lin_age_s", json={"value": 0.0})
    time.sleep(1.5)
    r = running.http.post("/api/v1/faults", json={"fault": "alternator.battery_disconnect"})
    assert r.status_code == 200, r.text
    fid = r.json()["id"]
    peak = 0.0
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        s = running.signals()
        assert "alt_voltage_v" in s["outputs"], s  # the whole answer: its tick says whether a frame was read
        peak = max(peak, s["outputs"]["alt_voltage_v"])
    assert peak > 20.0, peak
    active = running.http.get("/api/v1/faults").json()["active"]
    assert [f["fault"] for f in active] == ["alternator.battery_disconnect"]
    assert running.http.delete(f"/api/v1/faults/{fid}").status_code == 200
    time.sleep(1.0)
    out = running.signals()["outputs"]
    assert out["alt_voltage_v"] == pytest.approx(out["battery_voltage_v"], abs=0.05)  # B+ is the battery again
    assert running.http.get("/api/v1/faults").json()["active"] == []


def test_the_server_runs_off_the_frame_threads_cpus() -> None:
    cpus = sorted(os.sched_getaffinity(0))
    assert server_cpus(()) == ()  # no runtime.cpu_affinity: nothing pinned
    assert server_cpus((cpus[0],)) == tuple(cpus[1:])
    assert server_cpus(tuple(cpus)) == ()  # no CPU left for it: not pinned either


def test_with_a_real_time_loop_the_server_runs_one_priority_below_it() -> None:
    assert server_priority(0) == 0  # a normal loop: a normal server
    assert server_priority(1) == 0  # no real-time priority below 1
    assert server_priority(50) == 49


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root (CAP_SYS_NICE)")
def test_the_server_process_takes_its_real_time_priority() -> None:
    config = load_config(None, {"runtime.realtime_priority": 20})
    part = ControlPart(ControlOptions(port=0), config, ("time_s",))
    part.start()
    try:
        assert part.server is not None and part.server.process is not None
        pid = part.server.process.pid
        tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
        assert len(tids) >= 2  # the link's reader and uvicorn's thread at least: all of them inherit it
        for tid in tids:
            assert os.sched_getscheduler(tid) == os.SCHED_FIFO
            assert os.sched_getparam(tid).sched_priority == 19
        assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the caller is the daemon's to set
    finally:
        part.stop()


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs to split them")
def test_with_a_pinned_frame_the_server_process_takes_the_other_cpus() -> None:
    cpus = sorted(os.sched_getaffinity(0))
    config = load_config(None, {"runtime.cpu_affinity": [cpus[0]]})
    part = ControlPart(ControlOptions(port=0), config, ("time_s",))
    before = sys.getswitchinterval()
    part.start()
    try:
        assert part.server is not None and part.server.process is not None
        pid = part.server.process.pid
        assert pid != os.getpid()  # the server is a process of its own
        assert os.sched_getaffinity(pid) == set(cpus[1:])  # the server alone: the daemon keeps its CPUs
        assert os.sched_getaffinity(0) == set(cpus)
        # a link thread waiting for the GIL makes the frame drop it within 1 ms, not the default 5 ms
        assert sys.getswitchinterval() == pytest.approx(min(before, CONTROL_SWITCH_INTERVAL_S))
        assert httpx.get(part.server.url + "/api/v1/signals",
                         headers={"Authorization": f"Bearer {part.server.token}"}).status_code == 200
    finally:
        part.stop()
    assert sys.getswitchinterval() == before


def _children(pid: int) -> set[int]:
    kids: set[int] = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        kids |= {int(k) for k in (task / "children").read_text().split()}
    return kids


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # ended; a zombie until init reaps it


@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGKILL], ids=["stopped", "killed"])
def test_the_server_process_ends_with_the_daemon(how: signal.Signals) -> None:
    proc = auxhil("run", "--control", "127.0.0.1:0", "--duration", "60", "--quiet",
                  "--set", f"bus.channel=ctl-orphan-{how.value}")
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        assert line.startswith("control: "), line
        servers = _children(proc.pid)
        assert len(servers) == 1  # the server's process, and nothing else
        server = servers.pop()
        proc.send_signal(how)
        proc.communicate(timeout=30)
        end = time.monotonic() + 10
        while not _gone(server):
            assert time.monotonic() < end, "the server's process outlived the daemon"
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
