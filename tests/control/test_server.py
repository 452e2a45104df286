"""The control server over real HTTP on 127.0.0.1, driving a real plant stepping in a background thread."""

from __future__ import annotations

import json
import re
import threading
from typing import Any

import httpx
import pytest

from auxhil.control import ControlRequestError, JsonLinesSink
from auxhil.signals import INPUTS

BODY_KEYS = {"error", "path", "nearest", "range"}


def call(bench: Any, method: str, path: str, body: Any = None, raw: bytes | None = None) -> httpx.Response:
    headers = {"Authorization": f"Bearer {bench.token}"}
    content = raw if raw is not None else (None if body is None else json.dumps(body))
    return httpx.request(method, f"{bench.url}/api/v1/{path}", content=content, headers=headers, timeout=10.0)


def test_an_override_takes_effect_at_the_next_frame_and_says_which(bench: Any) -> None:
    nxt = bench.runner.pause()
    answers: list[httpx.Response] = []
    t = threading.Thread(target=lambda: answers.append(call(bench, "PUT", "overrides/electrical_load_w",
                                                            {"value": 2500.0})))
    t.start()
    bench.runner.wait_ticks(0)
    # the command is queued while no frame runs: it is not applied yet
    deadline = 200
    while bench.hub.status()["control"]["queued"] == 0 and deadline:
        threading.Event().wait(0.01)
        deadline -= 1
    assert bench.hub.snapshot.inputs["electrical_load_w"] == 600.0
    bench.runner.resume()
    t.join(10.0)
    assert answers[0].status_code == 200, answers[0].text
    assert answers[0].json()["applied_tick"] == nxt
    # the request came while frame nxt - 1 was the last one published: one frame from request to effect
    assert answers[0].json()["request_tick"] == nxt - 1
    sig = bench.client.signals()
    assert sig.tick >= nxt
    assert sig.inputs["electrical_load_w"] == 2500.0
    events = bench.client.events()
    assert [(e["tick"], e["kind"], e["args"]) for e in events] == [
        (nxt, "override", {"name": "electrical_load_w", "value": 2500.0})
    ]
    assert events[0]["time_s"] == pytest.approx(nxt * bench.h, rel=1e-12)


def test_release_gives_the_input_back(bench: Any) -> None:
    on = bench.client.set_override("engine_speed_rpm", 3000.0)
    off = bench.client.release("engine_speed_rpm")
    assert off > on
    assert bench.client.signals().inputs["engine_speed_rpm"] == 800.0
    assert bench.hub.view.overrides == {}


@pytest.mark.parametrize(
    ("method", "path", "body", "status", "path_field", "nearest", "rng"),
    [
        ("PUT", "overrides/engine_sped_rpm", {"value": 1000}, 404, "engine_sped_rpm", "engine_speed_rpm", None),
        ("PUT", "overrides/alternator_setpoint_v", {"value": 20.0}, 422, "value", None, [10.6, 16.0]),
        ("PUT", "overrides/ac_torque_limit_nm", {"value": -1.0}, 422, "value", None, [0.0, None]),
        ("PUT", "overrides/ac_duty", {"value": "half"}, 400, "value", None, None),
        ("PUT", "overrides/ac_duty", {"valu": 0.5}, 400, "body", None, None),
        ("DELETE", "overrides/ac_duty", None, 404, "ac_duty", None, None),
        ("PUT", "params", {"pump.vane": 12}, 404, "pump.vane", "pump.vanes", None),
        ("PUT", "params", {"pump.vanes": -3}, 422, "pump.vanes", None, [4.0, 24.0]),
        ("PUT", "params", [1, 2], 400, "body", None, None),
        ("POST", "faults", {"fault": "input.frez"}, 404, "fault", "input.freeze", None),
        ("POST", "faults", {"fault": "input.gain", "args": {"gain": 11}}, 422, "args.gain", None, [0.0, 10.0]),
        ("POST", "faults", {"fault": "input.gain", "args": {"gian": 1}}, 404, "args.gian", "gain", None),
        ("POST", "faults", {"fault": "input.gain", "args": {"signal": "ac_dut"}}, 404, "args.signal", "ac_duty",
         None),
        ("POST", "faults", {"fault": "input.freeze", "duration_s": -1}, 422, "duration_s", None, [0.0, None]),
        ("DELETE", "faults/f99", None, 404, "id", None, None),
        ("GET", "signal", None, 404, "/api/v1/signal", "/api/v1/signals", None),
    ],
)
def test_every_refusal_has_its_status_and_body(
    bench: Any, method: str, path: str, body: Any, status: int, path_field: str, nearest: str | None, rng: Any
) -> None:
    r = call(bench, method, path, body)
    assert r.status_code == status, r.text
    got = r.json()
    assert set(got) == BODY_KEYS
    assert got["path"] == path_field
    assert got["error"]
    if nearest is None:
        assert not got["nearest"]
    else:
        assert nearest in got["nearest"]
    assert got["range"] == rng


@pytest.mark.parametrize("raw", [b"{", b"\xff\xfe", b'{"value": NaN}', b'{"value": Infinity}', b"x" * (1 << 21)])
def test_malformed_bodies_are_400(bench: Any, raw: bytes) -> None:
    r = call(bench, "PUT", "overrides/ac_duty", raw=raw)
    assert r.status_code == 400
    assert r.json()["path"] == "body"


def test_a_range_error_names_the_range_in_the_message(bench: Any) -> None:
    with pytest.raises(ControlRequestError) as err:
        bench.client.set_override("alternator_setpoint_v", 9.0)
    assert err.value.status == 422
    assert "expected a value in [10.6, 16.0] V, but got 9.0" in err.value.error
    assert err.value.range == (10.6, 16.0)


def test_a_full_queue_answers_503_and_the_queued_commands_still_apply(bench_factory: Any) -> None:
    bench = bench_factory(queue_size=2)
    nxt = bench.runner.pause()
    answers: list[httpx.Response] = []
    threads = [
        threading.Thread(target=lambda n=n: answers.append(call(bench, "PUT", f"overrides/{n}", {"value": 0.5})))
        for n in ("ac_duty", "pump_valve_duty")
    ]
    for t in threads:
        t.start()
    for _ in range(500):
        if bench.hub.status()["control"]["queued"] == 2:
            break
        threading.Event().wait(0.01)
    r = call(bench, "PUT", "overrides/ac_clutch", {"value": 1})
    assert r.status_code == 503
    assert set(r.json()) == BODY_KEYS
    assert bench.hub.stats.rejected_full == 1
    bench.runner.resume()
    for t in threads:
        t.join(10.0)
    assert sorted(a.status_code for a in answers) == [200, 200]
    assert {a.json()["applied_tick"] for a in answers} == {nxt}
    assert bench.hub.view.overrides == {"ac_duty": 0.5, "pump_valve_duty": 0.5}


def test_a_command_the_loop_does_not_take_in_time_is_503_and_never_applied(bench_factory: Any) -> None:
    bench = bench_factory(answer_timeout_s=0.3)
    bench.runner.pause()
    r = call(bench, "PUT", "overrides/ac_duty", {"value": 0.5})
    assert r.status_code == 503
    bench.runner.resume()
    bench.runner.wait_ticks(5)
    assert bench.hub.stats.cancelled == 1
    assert bench.hub.view.overrides == {}
    assert bench.hub.snapshot.inputs["ac_duty"] == 0.0


def test_a_thousand_bad_requests_change_nothing(bench: Any) -> None:
    before_inputs = dict(bench.hub.snapshot.inputs)
    plant_counters = (dict(bench.runner.plant.counters.clamped), dict(bench.runner.plant.counters.non_finite_inputs))
    stats = bench.hub.stats
    before = (stats.commands, stats.rejected_full, stats.cancelled, stats.events)
    tick0 = bench.hub.snapshot.tick
    bad = [
        ("PUT", "overrides/engine_speed_rpm", {"value": 1e9}),
        ("PUT", "overrides/no_such_input", {"value": 1}),
        ("PUT", "overrides/ac_duty", {"value": None}),
        ("PUT", "params", {"pump.vanes": 1000}),
        ("POST", "faults", {"fault": "input.gain", "args": {"gain": -1}}),
        ("POST", "stimuli", {"signal": "ac_duty", "kind": "ramp", "args": {"initial": 2, "rate_per_s": 1}}),
        ("POST", "captures", {"signals": ["nope"]}),
    ]
    with httpx.Client(base_url=f"{bench.url}/api/v1/", timeout=10.0) as http:
        codes = set()
        for i in range(1000):
            method, path, body = bad[i % len(bad)]
            token = bench.token if i % 10 else "wrong"
            r = http.request(method, path, content=json.dumps(body), headers={"Authorization": f"Bearer {token}"})
            codes.add(r.status_code)
    assert codes == {400, 401, 404, 422}
    assert (stats.commands, stats.rejected_full, stats.cancelled, stats.events) == before
    assert bench.hub.view.overrides == {} and bench.hub.view.faults == () and bench.hub.view.stimuli == ()
    assert bench.runner.plant.counters.clamped == plant_counters[0]
    assert bench.runner.plant.counters.non_finite_inputs == plant_counters[1]
    snap = bench.hub.snapshot
    assert snap.tick > tick0  # the loop kept running
    assert snap.inputs == before_inputs


def test_faults_catalogue_inject_effect_expiry_and_clear(bench: Any) -> None:
    view = bench.client.faults()
    names = [f["name"] for f in view["catalogue"]]
    assert names == ["input.freeze", "input.gain", "input.lin_silence"]
    for spec in view["catalogue"]:
        for arg in spec["args"]:
            assert set(arg) >= {"name", "unit", "min", "max", "default"}
    gain = bench.client.inject("input.gain", {"signal": "electrical_load_w", "gain": 2.0})
    sig = bench.client.signals()
    assert sig.tick >= gain.applied_tick
    assert sig.inputs["electrical_load_w"] == 1200.0
    assert bench.client.faults()["active"] == [
        {"id": gain.id, "fault": "input.gain", "args": {"signal": "electrical_load_w", "gain": 2.0},
         "applied_tick": gain.applied_tick}
    ]
    cleared = bench.client.clear(gain.id)
    assert cleared > gain.applied_tick
    assert bench.client.signals().inputs["electrical_load_w"] == 600.0
    # a timed fault ends by itself, with an event from the timer
    lin = bench.client.inject("input.lin_silence", duration_s=0.5)
    age = bench.client.signals()
    assert age.time_s < (lin.applied_tick * bench.h) + 0.5
    assert age.inputs["alternator_lin_age_s"] == pytest.approx(age.time_s - lin.applied_tick * bench.h, abs=1e-9)
    bench.runner.wait_ticks(round(0.5 / bench.h) + 3)
    assert bench.client.faults()["active"] == []
    kinds = [(e["kind"], e["source"]) for e in bench.client.events()]
    assert kinds == [("fault", "api"), ("fault_clear", "api"), ("fault", "api"), ("fault_clear", "timer")]
    assert bench.client.signals().inputs["alternator_lin_age_s"] == 0.0


def test_a_parameter_write_answers_once_built_with_the_tick_it_took_effect(bench: Any) -> None:
    before = bench.hub.snapshot.tick
    old_plant = bench.runner.plant
    tick = bench.client.set_params({"pump.vanes": 12})
    assert tick > before
    assert bench.runner.plant is not old_plant
    assert bench.runner.plant.config.raw["pump"]["vanes"] == 12
    events = bench.client.events()
    assert [(e["tick"], e["kind"], e["args"]) for e in events] == [(tick, "params", {"pump.vanes": 12})]
    # all or nothing: one bad key refuses the whole write
    with pytest.raises(ControlRequestError) as err:
        bench.client.set_params({"pump.vanes": 10, "alternator.poles": 0})
    assert err.value.status == 422
    assert bench.runner.plant.config.raw["pump"]["vanes"] == 12


def test_events_go_to_the_json_lines_sink(bench_factory: Any, tmp_path: Any) -> None:
    path = tmp_path / "run.events.jsonl"
    bench = bench_factory(sink=JsonLinesSink(path))
    on = bench.client.set_override("ac_clutch", 1.0)
    off = bench.client.release("ac_clutch")
    bench.sink.close()
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert lines == [
        {"tick": on, "time_s": pytest.approx(on * bench.h), "source": "api", "kind": "override",
         "args": {"name": "ac_clutch", "value": 1.0}},
        {"tick": off, "time_s": pytest.approx(off * bench.h), "source": "api", "kind": "release",
         "args": {"name": "ac_clutch"}},
    ]


def test_signals_and_status_are_json_with_infinities_as_null(bench: Any) -> None:
    r = call(bench, "GET", "signals")
    assert r.status_code == 200
    body = r.json()
    assert set(body) == {"tick", "time_s", "inputs", "outputs"}
    assert set(body["inputs"]) == set(INPUTS)
    assert body["inputs"]["ac_torque_limit_nm"] is None  # no limit: +inf
    assert "alt_current_a" in body["outputs"]
    st = call(bench, "GET", "status").json()
    assert st["loop"]["frames"] >= 1
    assert st["control"]["queue_size"] == 64


def test_the_page_at_root_needs_no_token(bench: Any) -> None:
    r = httpx.get(f"{bench.url}/")
    assert r.status_code == 200
    assert "<title>auxhil dashboard</title>" in r.text
    assert "access-control-allow-origin" not in r.headers
    # the page loads its own files only: no CDN, no inline script
    assert "default-src 'self'" in r.headers["content-security-policy"]
    for src in re.findall(r'(?:src|href)="(/[^"]+)"', r.text):
        asset = httpx.get(f"{bench.url}{src}")
        assert asset.status_code == 200, src
    assert "uPlot" in httpx.get(f"{bench.url}/static/vendor/uplot/uPlot.esm.js").text
    assert "MIT" in httpx.get(f"{bench.url}/static/vendor/uplot/LICENSE").text
    assert httpx.get(f"{bench.url}/static/nothing.js").status_code == 404


def test_meta_lists_every_input_with_its_range_and_every_output_with_its_unit(bench: Any) -> None:
    body = call(bench, "GET", "meta").json()
    assert body["frame_s"] == bench.h
    inputs = {i["name"]: i for i in body["inputs"]}
    assert list(inputs) == list(INPUTS)
    assert inputs["alternator_setpoint_v"] == {"name": "alternator_setpoint_v", "unit": "V", "min": 10.6, "max": 16.0,
                                               "description": "LIN target voltage"}
    assert inputs["ac_torque_limit_nm"]["max"] is None  # +inf on the wire
    outputs = {o["name"]: o["unit"] for o in body["outputs"]}
    assert list(outputs) == list(bench.hub.output_names)
    assert outputs["battery_voltage_v"] == "V" and outputs["pump_pressure_bar"] == "bar"
    assert httpx.get(f"{bench.url}/api/v1/meta").status_code == 401


def test_params_lists_the_writable_keys_with_their_current_values(bench: Any) -> None:
    params = call(bench, "GET", "params").json()["params"]
    assert set(params) == set(bench.hub.params.keys())
    assert params["pump.vanes"] == bench.config.raw["pump"]["vanes"]
    assert call(bench, "PUT", "params", {"pump.vanes": 12}).status_code == 200
    assert call(bench, "GET", "params").json()["params"]["pump.vanes"] == 12
    assert call(bench, "PUT", "params", {"pump.vanes": -3}).status_code == 422
    assert call(bench, "GET", "params").json()["params"]["pump.vanes"] == 12  # a refusal changed nothing
