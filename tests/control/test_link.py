"""The server in its own process: commands over the link, the frame through shared memory, its life and death.

A loop thread drives a :class:`LinkedHub` the way the daemon's frame does
(begin_frame, a "plant" whose outputs are functions of the tick, end_frame);
the server is the real one in its process, over real HTTP on 127.0.0.1.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from auxhil.config import load_config
from auxhil.runtime.control import ControlOptions, ControlPart

OUTPUTS = ("time_s", "alt_current_a")


class FakeLoop:
    """Frames every ``period_s``: alt_current_a = tick + 0.5; the tick each overridden value was first used."""

    def __init__(self, part: ControlPart, period_s: float = 0.001) -> None:
        self.part = part
        self.hub = part.hub
        self.period_s = period_s
        self.defaults = dict(self.hub.defaults)
        self.tick = 0
        self.first_seen: dict[float, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        hub = self.hub
        while not self._stop.is_set():
            tick = self.tick
            t = tick * 1.6e-3
            u = hub.begin_frame(tick, t, self.defaults)
            self.first_seen.setdefault(u["electrical_load_w"], tick)
            hub.end_frame(tick, t, u, {"time_s": t, "alt_current_a": tick + 0.5},
                          {"frame": {"frames": tick}} if tick % 100 == 0 else None)
            self.tick = tick + 1
            time.sleep(self.period_s)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


@pytest.fixture
def linked() -> Iterator[tuple[ControlPart, FakeLoop, httpx.Client]]:
    part = ControlPart(ControlOptions(port=0), load_config(None, {}), OUTPUTS)
    part.start()
    loop = FakeLoop(part)
    assert part.server is not None
    http = httpx.Client(base_url=part.server.url, headers={"Authorization": f"Bearer {part.server.token}"},
                        timeout=10)
    try:
        yield part, loop, http
    finally:
        http.close()
        loop.stop()
        part.stop()


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # a zombie: ended, its parent (or init) not yet reaped it


def test_the_frame_read_over_http_is_the_loops_own(linked: tuple[ControlPart, FakeLoop, httpx.Client]) -> None:
    part, loop, http = linked
    end = time.monotonic() + 10
    while (s := http.get("/api/v1/signals").json())["tick"] is None:
        assert time.monotonic() < end
        time.sleep(0.01)
    assert s["outputs"]["alt_current_a"] == s["tick"] + 0.5  # the outputs of the tick it names, not another
    assert s["outputs"]["time_s"] == pytest.approx(s["tick"] * 1.6e-3, rel=1e-12)
    assert s["inputs"]["electrical_load_w"] == loop.defaults["electrical_load_w"]
    assert part.server is not None and part.server.process is not None
    assert part.server.process.pid != os.getpid()


def test_a_command_round_trip_answers_the_tick_that_applied_it(
        linked: tuple[ControlPart, FakeLoop, httpx.Client]) -> None:
    _part, loop, http = linked
    for value in (1234.0, 2345.0):
        r = http.put("/api/v1/overrides/electrical_load_w", json={"value": value})
        assert r.status_code == 200, r.text
        applied = r.json()["applied_tick"]
        assert loop.first_seen[value] == applied  # the frame that drained it is the one answered
        # the request's tick is a frame published before the one that applied it
        assert r.json()["request_tick"] is not None and r.json()["request_tick"] < applied
        s = http.get("/api/v1/signals").json()
        assert s["tick"] >= applied and s["inputs"]["electrical_load_w"] == value
    time.sleep(0.05)  # what is active and the events come back after the frame
    status = http.get("/api/v1/status").json()
    assert status["overrides"] == {"electrical_load_w": 2345.0}
    assert status["control"]["commands"] == 2
    events = http.get("/api/v1/events").json()["events"]
    assert [e["args"]["value"] for e in events] == [1234.0, 2345.0]


def test_a_refused_request_never_crosses_to_the_daemon(linked: tuple[ControlPart, FakeLoop, httpx.Client]) -> None:
    part, _loop, http = linked
    assert part.server is not None
    anon = httpx.Client(base_url=part.server.url, timeout=10)
    codes = set()
    for i in range(100):
        r = [lambda: http.put("/api/v1/overrides/no_such_input", json={"value": 1}),
             lambda: http.put("/api/v1/overrides/engine_speed_rpm", json={"value": 1e9}),
             lambda: http.put("/api/v1/overrides/engine_speed_rpm", content=b"{"),
             lambda: http.delete("/api/v1/overrides/engine_speed_rpm"),  # not overridden: 404 from the mirror
             lambda: anon.get("/api/v1/signals")][i % 5]()
        codes.add(r.status_code)
    anon.close()
    assert codes == {400, 401, 404, 422}
    assert part.server.received == 0 and part.hub.stats.commands == 0
    assert http.put("/api/v1/overrides/engine_speed_rpm", json={"value": 900}).status_code == 200
    assert part.server.received == 1 and part.hub.stats.commands == 1


def test_a_capture_crosses_with_the_loops_rows(linked: tuple[ControlPart, FakeLoop, httpx.Client]) -> None:
    _part, _loop, http = linked
    r = http.post("/api/v1/captures", json={"signals": ["alt_current_a"], "pre_s": 0, "post_s": 0.016})
    assert r.status_code == 200, r.text
    cid, first = r.json()["id"], r.json()["applied_tick"]
    end = time.monotonic() + 10
    while http.get(f"/api/v1/captures/{cid}").json()["state"] != "done":
        assert time.monotonic() < end
        time.sleep(0.02)
    lines = http.get(f"/api/v1/captures/{cid}/data.csv").text.splitlines()
    assert lines[0] == "tick,time_s,alt_current_a"
    rows = [line.split(",") for line in lines[1:]]
    assert [int(r[0]) for r in rows] == list(range(first, first + 11))  # 10 frames after the trigger row
    assert all(float(r[2]) == int(r[0]) + 0.5 for r in rows)


def test_when_the_server_process_dies_the_loop_runs_on_and_says_so_once(
        linked: tuple[ControlPart, FakeLoop, httpx.Client], caplog: pytest.LogCaptureFixture) -> None:
    part, loop, _http = linked
    assert part.server is not None and part.server.process is not None
    with caplog.at_level(logging.ERROR, logger="auxhil.control.link"):
        os.kill(part.server.process.pid, signal.SIGKILL)
        end = time.monotonic() + 10
        while part.hub.link is not None:
            assert time.monotonic() < end
            time.sleep(0.01)
        tick = loop.tick
        time.sleep(0.1)
        assert loop.tick > tick + 10  # the frames go on
        errors = [r for r in caplog.records if r.levelno == logging.ERROR]
    assert len(errors) == 1 and "server's process ended" in errors[0].getMessage()


def test_stopping_leaves_no_server_process() -> None:
    part = ControlPart(ControlOptions(port=0), load_config(None, {}), OUTPUTS)
    part.start()
    assert part.server is not None and part.server.process is not None
    pid = part.server.process.pid
    assert not _gone(pid)
    part.stop()
    assert _gone(pid)
