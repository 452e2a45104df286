"""Receive path: decode to plant units, timeouts and alive counters, LIN age, clamping."""

from __future__ import annotations

import math
import random

import can
import pytest

from auxhil.bus.codec import DIAG_INPUT_CLAMPED, Codec
from auxhil.bus.decoder import Decoder
from auxhil.plant.plant import build_plant
from auxhil.signals import INPUTS, InRangeInputs

from .helpers import frame

H = 0.0016


def test_decoded_inputs_equal_the_sent_values_within_quantisation(codec: Codec) -> None:
    codec.feed(frame(codec, "ECU_EngineData", EngineSpeed=2345.6, EngineTorque=-123.45, EngineData_Alive=1), 0.0)
    codec.feed(frame(codec, "ECU_AcCommand", AcClutch=1, AcValveDuty=0.4567, AcCommand_Counter=1), 0.0)
    codec.feed(frame(codec, "AltControl", AltTargetVoltage=14.1, AltControl_Alive=3), 0.0, role="lin")
    u = codec.inputs(0.001)
    assert u["engine_speed_rpm"] == pytest.approx(2345.6, abs=0.25 / 2)  # 0.25 rpm per bit
    assert u["engine_torque_nm"] == pytest.approx(-123.45, abs=0.1 / 2)
    assert u["ac_clutch"] == 1.0
    assert u["ac_duty"] == pytest.approx(0.4567, abs=0.001 / 2)
    assert u["alternator_setpoint_v"] == pytest.approx(14.1, abs=0.025 / 2)
    assert u["alternator_lin_age_s"] == pytest.approx(0.001)
    assert all(isinstance(v, float) and math.isfinite(v) for v in u.values())


def test_silent_input_falls_back_after_its_timeout_and_flags(codec: Codec, config) -> None:
    codec.feed(frame(codec, "ECU_EngineData", EngineSpeed=3000, EngineData_Alive=1), 0.0)
    timeout = 3 * 0.010
    assert codec.inputs(timeout - 1e-6)["engine_speed_rpm"] == 3000.0
    assert "engine_speed_rpm" not in codec.timed_out
    assert not codec.timeout_flags & codec.timeout_bit("engine_speed_rpm")
    u = codec.inputs(timeout + 1e-6)
    assert u["engine_speed_rpm"] == config.inputs.engine_speed_rpm  # the inputs section's value
    assert "engine_speed_rpm" in codec.timed_out
    assert codec.timeout_flags & codec.timeout_bit("engine_speed_rpm")
    # frames again: the flag clears
    codec.feed(frame(codec, "ECU_EngineData", EngineSpeed=2000, EngineData_Alive=2), 0.05)
    assert codec.inputs(0.051)["engine_speed_rpm"] == 2000.0
    assert not codec.timeout_flags & codec.timeout_bit("engine_speed_rpm")


def test_configured_fallback_value_is_used(config, plant_outputs) -> None:
    cfg = config.with_overrides({"mapping.inputs.pump_valve_duty.fallback": 1.0})
    codec = Codec.from_config(cfg, plant_outputs)
    assert codec.inputs(1.0)["pump_valve_duty"] == 1.0


def test_frozen_alive_counter_times_out_although_frames_keep_coming(codec: Codec, config) -> None:
    for k in range(40):  # every 10 ms for 0.4 s, counter stuck at 5, a changed speed
        codec.feed(frame(codec, "ECU_EngineData", EngineSpeed=1000 + k, EngineData_Alive=5), k * 0.010)
    u = codec.inputs(0.40)
    assert u["engine_speed_rpm"] == config.inputs.engine_speed_rpm
    assert "engine_speed_rpm" in codec.timed_out
    assert codec.counters.stale_alive == 39
    assert codec.counters.accepted == 1


def test_incrementing_alive_counter_keeps_the_input_fresh(codec: Codec) -> None:
    for k in range(40):
        codec.feed(frame(codec, "ECU_EngineData", EngineSpeed=1000 + k, EngineData_Alive=k % 16), k * 0.010)
    assert codec.inputs(0.395)["engine_speed_rpm"] == 1039.0
    assert "engine_speed_rpm" not in codec.timed_out


def test_lin_inputs_hold_their_last_value_and_report_their_age(codec: Codec, config) -> None:
    codec.feed(frame(codec, "AltControl", AltTargetVoltage=13.5, AltControl_Alive=1), 1.0, role="lin")
    u = codec.inputs(3.0)  # long after the 60 ms timeout
    assert u["alternator_setpoint_v"] == pytest.approx(13.5, abs=0.0125)  # held, the regulator times out itself
    assert u["alternator_lin_age_s"] == pytest.approx(2.0)
    assert "alternator_setpoint_v" in codec.timed_out  # still reported


def test_lin_age_counts_from_start_when_no_master_frame_came(codec: Codec, config) -> None:
    codec.inputs(10.0)
    u = codec.inputs(10.5)
    assert u["alternator_lin_age_s"] == pytest.approx(0.5)
    assert u["alternator_setpoint_v"] == config.inputs.alternator_setpoint_v


def test_out_of_range_value_is_clamped_counted_and_flagged(codec: Codec) -> None:
    msg = codec.message("ECU_EngineData")
    raw = msg.encode({"EngineSpeed": 0, "EngineTorque": 0, "EngineData_Alive": 1}, scaling=True)
    data = bytearray(raw)
    data[0] = data[1] = 0xFF  # raw 65535 = 16383.75 rpm, beyond the DBC's 8000
    codec.feed(can.Message(arbitration_id=msg.frame_id, is_extended_id=False, data=data), 0.0)
    assert codec.inputs(0.0)["engine_speed_rpm"] == 8000.0
    assert codec.counters.clamped == 1
    assert codec.counters.clamped_by_input == {"engine_speed_rpm": 1}
    assert codec.diag_flags & DIAG_INPUT_CLAMPED


def test_physical_range_is_tighter_than_the_dbc_range(config, plant_outputs) -> None:
    """A factor maps the signal beyond the physical range: the physical limit clamps."""
    cfg = config.with_overrides({"mapping.inputs.ac_duty.factor": 2.0})  # duty 0.7 -> 1.4 -> clamped to 1
    codec = Codec.from_config(cfg, plant_outputs)
    codec.feed(frame(codec, "ECU_AcCommand", AcValveDuty=0.7, AcCommand_Counter=1), 0.0)
    assert codec.inputs(0.0)["ac_duty"] == 1.0
    assert codec.counters.clamped_by_input == {"ac_duty": 1}


@pytest.mark.parametrize(
    ("kind", "make"),
    [
        ("error_frames", lambda f: can.Message(is_error_frame=True, arbitration_id=f.arbitration_id)),
        ("remote", lambda f: can.Message(is_remote_frame=True, arbitration_id=f.arbitration_id, dlc=8,
                                         is_extended_id=False)),
        ("wrong_length", lambda f: can.Message(arbitration_id=f.arbitration_id, data=bytes(f.data[:5]),
                                               is_extended_id=False)),
        ("wrong_length", lambda f: can.Message(arbitration_id=f.arbitration_id, data=f.data, dlc=15,
                                               is_extended_id=False, check=False)),  # a classic frame, DLC 15
        ("fd_on_classic", lambda f: can.Message(arbitration_id=f.arbitration_id, data=f.data, is_fd=True,
                                                is_extended_id=False)),
        ("unknown_id", lambda f: can.Message(arbitration_id=0x7AB, data=f.data, is_extended_id=False)),
        ("unknown_id", lambda f: can.Message(arbitration_id=f.arbitration_id, data=f.data, is_extended_id=True)),
    ],
)
def test_each_malformed_kind_is_counted_and_ignored(codec: Codec, kind: str, make) -> None:
    good = frame(codec, "ECU_EngineData", EngineSpeed=1234, EngineData_Alive=1)
    codec.feed(make(good), 0.0)
    assert getattr(codec.counters, kind) == 1
    assert codec.counters.accepted == 0
    assert "engine_speed_rpm" in codec.timed_out or codec.inputs(0.0)["engine_speed_rpm"] != 1234


def test_lin_frame_on_the_wrong_role_is_an_unknown_id(codec: Codec) -> None:
    codec.feed(frame(codec, "AltControl", AltTargetVoltage=15.0, AltControl_Alive=1), 0.0, role="main")
    assert codec.counters.unknown_id == 1


def test_refused_frames_are_logged_at_most_every_ten_seconds(codec: Codec, caplog: pytest.LogCaptureFixture) -> None:
    bad = can.Message(arbitration_id=0x100, is_extended_id=False, data=b"\x00")
    with caplog.at_level("WARNING", logger="auxhil.bus.codec"):
        for k in range(2000):  # 20 s of one bad frame every 10 ms
            codec.feed(bad, k * 0.01)
            codec.inputs(k * 0.01)
    warnings = [r for r in caplog.records if "receive path" in r.getMessage()]
    assert 1 <= len(warnings) <= 2
    assert "wrong length" in warnings[0].getMessage()
    assert codec.counters.wrong_length == 2000


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_incremental_inputs_equal_a_full_recompute_at_every_tick(config, plant_outputs, seed: int) -> None:
    """Frames arriving, pausing past their timeouts and coming back: the cached inputs (updated in place
    by each frame) equal the inputs recomputed from scratch, with the same timeout flags."""
    rng = random.Random(seed)
    fast = Codec.from_config(config, plant_outputs)
    full = Codec.from_config(config, plant_outputs)
    alive = 0
    silent_until = 0.0
    for tick in range(3000):
        now = tick * H
        if now >= silent_until and rng.random() < 0.01:
            silent_until = now + rng.uniform(0.0, 0.1)  # the ECU goes quiet, often past the 30 ms timeout
        if now >= silent_until and rng.random() < 0.3:
            alive = (alive + 1) % 16
            kind = rng.choice(["ECU_EngineData", "ECU_AcCommand"])
            if kind == "ECU_EngineData":
                msg = frame(fast, kind, EngineSpeed=rng.uniform(600, 6000), EngineData_Alive=alive)
            else:
                msg = frame(fast, kind, AcClutch=rng.choice([0, 1]), AcValveDuty=rng.random(), AcCommand_Counter=alive)
            fast.feed(msg, now)
            full.feed(msg, now)
        full._dirty = True  # the reference: every input recomputed from its slot and freshness
        assert fast.inputs(now) == full.inputs(now), tick
        assert fast.timeout_flags == full.timeout_flags
        assert fast.timed_out == full.timed_out


def test_a_decoder_runs_on_the_resolved_specs_alone(codec: Codec) -> None:
    """The Decoder needs no Codec: the resolved command specs are enough; its counters are its own."""
    dec = Decoder(codec.resolved.commands)
    assert dec.input_names == codec.input_names
    dec.feed(frame(codec, "ECU_PumpCommand", PumpValveDuty=0.25, PumpCommand_Alive=1), 0.0)
    dec.feed(frame(codec, "ECU_PumpCommand", PumpValveDuty=0.5, PumpCommand_Alive=1), 0.01)  # stale counter
    dec.feed(can.Message(arbitration_id=0x7FF, data=bytes(8)), 0.01)
    assert dec.inputs(0.015)["pump_valve_duty"] == pytest.approx(0.25, abs=1e-3)
    assert (dec.counters.accepted, dec.counters.stale_alive, dec.counters.unknown_id) == (1, 1, 1)
    assert codec.counters.frames == 0
    assert dec.receive_filters("lin") == codec.decoder.receive_filters("lin")


@pytest.mark.parametrize("overrides", [{}, {
    "mapping.inputs.ac_duty.factor": 2.0,
    "mapping.inputs.pump_valve_duty.factor": -1.0,
}])
def test_the_inputs_are_floats_in_range_whatever_the_frames_carry(
    config, plant_outputs, overrides: dict[str, float]
) -> None:
    """The decoder's inputs reach the plant as InRangeInputs, which the plant does not check again:
    after any frame (random payloads, with the E2E CRC made right or left wrong) and any timeout,
    every value is a float within its physical range (+inf only where that is unbounded), and the
    plant's full check of the same values changes nothing and counts nothing."""
    cfg = config.with_overrides(overrides)
    codec = Codec.from_config(cfg, plant_outputs)
    plant = build_plant(cfg)
    rng = random.Random(7)
    now = 0.0
    for _ in range(600):
        rx = rng.choice(codec.resolved.commands)
        msg = rx.message
        data = bytes(rng.getrandbits(8) for _ in range(msg.length))
        e2e = codec.resolved.e2e.get(msg.name)
        if e2e is not None and rng.random() < 0.8:
            data = e2e.apply(data, e2e.counter_of(data))
        sent = can.Message(arbitration_id=msg.frame_id, is_extended_id=msg.is_extended_frame, data=data,
                           is_fd=msg.is_fd)
        now += rng.choice([0.0, 0.001, 0.01, 0.2])  # some gaps beyond the timeouts: the fallbacks
        codec.feed(sent, now, role=rx.role)
        u = codec.inputs(now)
        assert type(u) is InRangeInputs
        for name, v in u.items():
            assert type(v) is float and (math.isfinite(v) or v == INPUTS[name].maximum == math.inf), (name, v)
            assert INPUTS[name].minimum <= v <= INPUTS[name].maximum, (name, v)
        assert plant.complete_inputs(u) == plant.complete_inputs(dict(u))
    assert plant.counters.clamped == {} and plant.counters.non_finite_inputs == {}
    assert codec.counters.accepted > 100  # the values reached the slots, not only refusals
    assert codec.counters.clamped > 0  # and some were beyond the ranges
