"""The typed client against a real server: reads, writes, faults, the WebSocket stream."""

from __future__ import annotations

from typing import Any

import pytest

from auxhil.control import Client, ControlRequestError


def test_get_reads_outputs_then_inputs(bench: Any) -> None:
    assert bench.client.get("electrical_load_w") == 600.0  # an input only
    assert bench.client.get("ac_torque_limit_nm") == float("inf")  # null on the wire: no limit
    v = bench.client.get("battery_voltage_v")
    assert 10.0 < v < 16.0
    with pytest.raises(KeyError):
        bench.client.get("nothing")


def test_the_stream_pushes_the_chosen_signals_with_rising_ticks(bench: Any) -> None:
    bench.client.set_override("electrical_load_w", 1234.0)
    with bench.client.stream(["alt_current_a", "electrical_load_w"], rate_hz=100) as stream:
        samples = [stream.recv(10.0) for _ in range(10)]
    ticks = [s.tick for s in samples]
    assert ticks == sorted(set(ticks))  # a sample only when a new frame was published
    assert all(set(s.values) == {"alt_current_a", "electrical_load_w"} for s in samples)
    assert all(s.values["electrical_load_w"] == 1234.0 for s in samples)
    assert all(s.time_s == pytest.approx(s.tick * bench.h) for s in samples)


@pytest.mark.parametrize(
    ("signals", "rate", "status", "path"),
    [(["alt_curent_a"], 50.0, 404, "signals"), (["alt_current_a"], 5000.0, 422, "rate_hz")],
)
def test_a_refused_stream_says_why(bench: Any, signals: list[str], rate: float, status: int, path: str) -> None:
    with bench.client.stream(signals, rate_hz=rate) as stream, pytest.raises(ControlRequestError) as err:
        stream.recv(10.0)
    assert err.value.status == status
    assert err.value.path == path


def test_a_wrong_token_raises_with_the_body(bench: Any) -> None:
    with Client(bench.url, "wrong-token-wrong-token") as other, pytest.raises(ControlRequestError) as err:
        other.signals()
    assert err.value.status == 401
    assert err.value.path == "token"


def test_inject_clear_and_status(bench: Any) -> None:
    fault = bench.client.inject("input.freeze", {"signal": "engine_speed_rpm"})
    st = bench.client.status()
    assert [f["id"] for f in st["faults"]] == [fault.id]
    assert st["control"]["commands"] == 1
    bench.client.clear(fault.id)
    assert bench.client.status()["faults"] == []
    with pytest.raises(ControlRequestError) as err:
        bench.client.clear(fault.id)
    assert err.value.status == 404


def test_a_stream_the_server_fails_ends_with_a_500_not_a_dropped_connection(bench: Any) -> None:
    with bench.client.stream(["alt_current_a"], rate_hz=100) as stream:
        stream.recv(10.0)
        bench.runner.pause()
        bench.hub.snapshot = object()  # a defect behind the stream: its frame has no tick
        with pytest.raises(ControlRequestError) as err:
            for _ in range(100):
                stream.recv(10.0)
    bench.hub.snapshot = None
    bench.runner.resume()
    assert err.value.status == 500
    assert err.value.path == "stream" and "daemon's log" in err.value.error
