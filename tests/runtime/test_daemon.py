"""The daemon in-process on a virtual bus and a fake clock: cycles, outputs, status, timeouts, bus faults."""

from __future__ import annotations

import math
from typing import Any

import can
import numpy as np
import pytest

from auxhil.config import load_config
from auxhil.runtime.clock import FakeClock
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier
from auxhil.scenario import load_scenario
from auxhil.testing import SimHarness

FRAME = 0.0016


def _harness(**overrides: Any) -> SimHarness:
    return SimHarness(overrides=overrides or None)


def test_cyclic_messages_arrive_at_their_cycle_times_over_simulated_time() -> None:
    with _harness() as sim:
        seconds = 2.0
        sim.run_for(seconds)
        frames = round(seconds / FRAME)
        for tx in sim.codec.sent_messages:
            cycle_s = tx.message.cycle_time / 1000.0
            # sent on the first frame at or after each multiple of the cycle, frame 0 included
            expected = math.floor((frames - 1) * FRAME / cycle_s + 1e-9) + 1
            assert sim.ecu.received.get(tx.message.name, 0) == pytest.approx(expected, abs=1), tx.message.name


def test_decoded_outputs_equal_the_plant_outputs_within_quantisation() -> None:
    with _harness() as sim:
        sim.ecu.set(engine_speed_rpm=2400, ac_clutch=1, ac_duty=0.6, pump_valve_duty=0.3, steering_torque_nm=3.0)
        sim.run_for(0.5)
        # the frame sent at the last frame carries that frame's outputs; compare the 10 ms messages
        sim.run_for(0.0016 * 6)  # land on a frame where SIM_Torques was just sent
        checked = 0
        for tx in sim.codec.sent_messages:
            if tx.kind != "outputs" or tx.message.cycle_time != 10:
                continue
            for slot in tx.slots:
                got = sim.ecu.values.get(slot.output)
                if got is None:
                    continue
                sig = tx.message.get_signal_by_name(slot.signal)
                # the message was encoded at most one 10 ms cycle ago: compare against the plant's
                # value then, which the plant's outputs of the latest frame approach at steady state
                want = min(max(sim.outputs[slot.output], sig.minimum), sig.maximum)
                assert got == pytest.approx(want, abs=abs(sig.scale) + 1e-3 * abs(want)), slot.output
                checked += 1
        assert checked >= 3


def test_commanded_engine_speed_reaches_the_plant_and_comes_back() -> None:
    with _harness() as sim:
        sim.ecu.set(engine_speed_rpm=3100)
        rpm = sim.wait_until("engine_speed_rpm", lambda v: abs(v - 3100) < 1, timeout_s=1.0)
        assert rpm == pytest.approx(3100, abs=1)


def test_silent_sender_times_out_falls_back_and_flags_sim_status() -> None:
    with _harness() as sim:
        default_rpm = sim.config.inputs.engine_speed_rpm
        sim.ecu.set(engine_speed_rpm=2600)
        sim.run_for(0.3)
        assert sim.outputs["engine_speed_rpm"] == pytest.approx(2600, abs=1)
        assert int(sim.ecu.values["TimeoutFlags"]) & sim.codec.timeout_bit("engine_speed_rpm") == 0
        sim.ecu.silence("engine_speed_rpm")
        sim.run_for(0.3)  # timeout: 3 x the 10 ms cycle
        assert sim.outputs["engine_speed_rpm"] == pytest.approx(default_rpm, abs=1)
        assert int(sim.ecu.values["TimeoutFlags"]) & sim.codec.timeout_bit("engine_speed_rpm")


def test_alive_counter_of_every_simulator_message_increments() -> None:
    with _harness() as sim:
        seen: dict[str, list[int]] = {}
        for _ in range(40):
            sim.run_for(0.01)
            for tx in sim.codec.sent_messages:
                if tx.alive is not None and tx.alive.name in sim.ecu.values:
                    seen.setdefault(tx.message.name, []).append(int(sim.ecu.values[tx.alive.name]))
        assert seen
        for name, values in seen.items():
            distinct = sorted(set(values))
            assert len(distinct) >= 3, name


def test_overruns_and_worst_compute_time_reach_sim_status() -> None:
    with _harness() as sim:
        sim.run_for(0.2)
        plant_step = sim.daemon.plant.step
        clock = sim.clock

        def slow_step(inputs: dict[str, float]) -> dict[str, float]:
            clock.advance(2.5 * FRAME)  # a frame computing 2.5 frames long
            return plant_step(inputs)

        sim.daemon.plant.step = slow_step  # type: ignore[method-assign]
        sim.step(1)
        sim.daemon.plant.step = plant_step  # type: ignore[method-assign]
        sim.run_for(0.3)
        stats = sim.daemon.loop.stats
        assert stats.compute_overruns == 1 and stats.skipped == 2
        assert sim.ecu.values["OverrunCount"] == 1
        # WorstComputeTime is the worst since the previous status refresh: back to ~0 on a fake clock
        assert sim.ecu.values["WorstComputeTime"] == 0


def test_plant_keeps_its_frame_while_the_bus_is_lost_and_reopened(busdouble: Any) -> None:
    opener = busdouble.Opener()
    config = load_config(None, {"bus.lost_after_failures": 5, "bus.reopen_backoff_s": 0.05})
    clock = FakeClock()
    daemon = Daemon(config, clock=clock, opener=opener, notifier=Notifier({}))
    try:
        daemon.step_frames(100)
        first = opener.current
        sent_before = len(first.sent)
        assert sent_before > 0
        first.fail_sends = 10**9  # the interface stops taking frames
        tick0 = daemon.plant.tick
        daemon.step_frames(200)
        port = daemon.buses.ports[0]
        assert port.losses == 1
        assert port.reopens >= 1  # reopened after the backoff, on a fresh bus
        assert opener.current is not first
        assert len(opener.current.sent) > 0
        assert daemon.plant.tick == tick0 + 200  # the plant stepped every frame meanwhile
        assert daemon.loop.stats.overruns == 0
        assert daemon.status.bus_errors == port.errors > 0
    finally:
        daemon.close()


def test_one_interface_failing_logs_each_side_once_by_its_own_name(
    busdouble: Any, tmp_path: Any, caplog: pytest.LogCaptureFixture
) -> None:
    """The simulator's and the built-in ECU's ports both lose the interface: one line each, told apart."""
    path = tmp_path / "ecu.yaml"
    path.write_text(
        f"duration_s: 1.0\nfidelity: hil\nconfig: {load_config().source}\ninputs:\n  engine_speed_rpm: 1700\n",
        encoding="utf-8",
    )
    opener = busdouble.Opener()
    config = load_config(None, {"bus.lost_after_failures": 3, "bus.reopen_backoff_s": 2.0})
    daemon = Daemon(config, clock=FakeClock(), ecu=load_scenario(path), opener=opener, notifier=Notifier({}))
    try:
        daemon.step_frames(20)
        assert len(opener.buses) == 2  # the simulator's main bus and the ECU emulator's
        for bus in opener.buses:
            bus.fail_sends = 10**9  # the interface stops taking frames on both sides
        with caplog.at_level("WARNING", logger="auxhil.runtime.busio"):
            daemon.step_frames(200)
        lost = [r.getMessage() for r in caplog.records if " bus lost " in r.getMessage()]
        assert daemon.buses.ports[0].losses == 1
        # (before, both said "main bus lost": one failure read as the simulator's bus lost twice)
        assert sorted(m.split(" (")[0] for m in lost) == ["ECU emulator main bus lost", "main bus lost"]
    finally:
        daemon.close()


def test_received_frames_go_through_the_codec_and_unknown_ids_are_counted(busdouble: Any) -> None:
    opener = busdouble.Opener()
    config = load_config()
    daemon = Daemon(config, clock=FakeClock(), opener=opener, notifier=Notifier({}))
    try:
        daemon.step_frames(1)
        for i in range(700):  # more than one frame's drain cap (512)
            opener.current.inject(can.Message(arbitration_id=0x7A0 + (i % 3), data=bytes(8)))
        daemon.step_frames(1)
        assert daemon.codec.counters.unknown_id == 512
        assert daemon.buses.ports[0].rx_dropped == 700 - 512  # beyond the cap: shed, counted, never late
        daemon.step_frames(1)
        assert daemon.codec.counters.unknown_id == 512
    finally:
        daemon.close()


@pytest.mark.parametrize(
    "lin_overrides",
    [{}, {"bus.lin_interface": "virtual", "bus.lin_channel": "x"}],
    ids=["lin-on-main-bus", "lin-on-own-interface"],
)
def test_lin_master_frame_reaches_the_regulator_and_the_lin_status_comes_back(lin_overrides: dict[str, str]) -> None:
    with SimHarness(overrides=lin_overrides or None) as sim:
        assert len(sim.daemon.buses.ports) == (2 if lin_overrides else 1)
        sim.ecu.set(alternator_setpoint_v=13.2, engine_speed_rpm=2000)
        sim.run_for(0.3)
        assert sim.codec.inputs(sim.clock.now())["alternator_setpoint_v"] == pytest.approx(13.2, abs=0.05)
        assert "alternator_setpoint_v" not in sim.codec.timed_out
        assert sim.codec.counters.unknown_id == 0
        assert sim.ecu.received.get("AltStatus", 0) > 0


def test_builtin_ecu_loops_its_scenario_even_when_the_wrap_frame_is_skipped(tmp_path: Any) -> None:
    path = tmp_path / "loop.yaml"
    path.write_text(
        f"duration_s: 0.1\nfidelity: hil\nconfig: {load_config().source}\ninputs:\n  engine_speed_rpm: 1700\n",
        encoding="utf-8",
    )
    clock = FakeClock()
    config = load_config(None, {"bus.channel": "ecu-loop"})
    daemon = Daemon(config, clock=clock, ecu=load_scenario(path), notifier=Notifier({}))
    plant_step = daemon.plant.step

    timed_out_frames = []

    def step(inputs: dict[str, float]) -> dict[str, float]:
        if daemon.plant.tick > 5 and "engine_speed_rpm" in daemon.codec.timed_out:
            timed_out_frames.append(daemon.loop.tick)
        if daemon.plant.tick == 60:  # frame 60 overruns: frames 61..63 (the wrap at 62) are skipped
            clock.advance(3.2 * FRAME)
        return plant_step(inputs)

    daemon.plant.step = step  # type: ignore[method-assign]
    try:
        daemon.step_frames(400)  # about 6 loops of 0.1 s
        assert daemon.loop.stats.skipped == 3
        assert timed_out_frames == []  # the emulator never fell silent, not even after the skipped wrap
        assert daemon.outputs["engine_speed_rpm"] == pytest.approx(1700, abs=1)
    finally:
        daemon.close()


def _stall_one_frame(sim: SimHarness, frames: float) -> None:
    """The next frame computes ``frames`` frames long (on the fake clock)."""
    plant_step = sim.daemon.plant.step
    clock = sim.clock

    def slow_step(inputs: dict[str, float]) -> dict[str, float]:
        clock.advance(frames * FRAME)
        sim.daemon.plant.step = plant_step  # type: ignore[method-assign]
        return plant_step(inputs)

    sim.daemon.plant.step = slow_step  # type: ignore[method-assign]
    sim.step(1)


@pytest.mark.parametrize(("catchup", "lag"), [(1, 4), (2, 0), (3, 0)])
def test_simulated_time_catches_up_after_skipped_frames(catchup: int, lag: int) -> None:
    with _harness(**{"runtime.catchup_max_steps": catchup}) as sim:
        sim.run_for(0.2)
        _stall_one_frame(sim, 4.5)  # frames 4 frames' worth skipped
        assert sim.daemon.loop.stats.skipped == 4
        sim.run_for(0.1)
        # the plant's time is tick * h: it is behind the wall-clock grid only without catch-up
        assert sim.daemon.loop.tick - sim.daemon.plant.tick == lag
        assert sim.daemon.catchup_steps == (0 if catchup == 1 else 4)
        assert sim.daemon.resyncs == 0


def test_a_long_stall_makes_simulated_time_jump_and_keeps_the_states() -> None:
    with _harness(**{"runtime.resync_after_s": 0.1}) as sim:
        sim.ecu.set(engine_speed_rpm=2000)
        sim.run_for(0.5)
        soc = sim.outputs["battery_soc"]
        _stall_one_frame(sim, 200.5)  # 0.32 s stalled
        sim.step(1)
        assert sim.daemon.resyncs == 1
        assert sim.daemon.loop.tick == sim.daemon.plant.tick
        np.testing.assert_allclose(sim.outputs["battery_soc"], soc, atol=1e-4)  # no jump in the states


class _WallFake(FakeClock):
    """A fake clock that claims to be a wall clock, so the daemon arms its warm-up."""

    wall_clock = True


@pytest.mark.parametrize(("clock_cls", "expected"), [(_WallFake, 49), (FakeClock, 0)])
def test_the_daemon_rehearses_the_plant_before_each_frame_on_a_wall_clock(
    busdouble: Any, clock_cls: type[FakeClock], expected: int
) -> None:
    config = load_config(None, {"runtime.warmup_s": 0.0003})
    daemon = Daemon(config, clock=clock_cls(), opener=busdouble.Opener(), notifier=Notifier({}))
    rehearsed: list[int] = []
    original = daemon.plant.rehearse

    def rehearse() -> None:
        rehearsed.append(daemon.plant.tick)
        original()

    daemon.plant.rehearse = rehearse  # type: ignore[method-assign]
    try:
        daemon.step_frames(50)
    finally:
        daemon.close()
    assert len(rehearsed) == expected
    if expected:
        # frame 0 starts at once (its deadline is now: no time to warm), every later one is rehearsed
        assert rehearsed == list(range(1, 50))


def test_observers_see_every_frame_that_runs_after_its_housekeeping(busdouble: Any) -> None:
    clock = FakeClock()
    daemon = Daemon(load_config(), clock=clock, opener=busdouble.Opener(), notifier=Notifier({}))
    seen: list[tuple[int, float, int]] = []
    daemon.add_observer(lambda tick, now: seen.append((tick, now, daemon.status.overruns)))
    plant_step = daemon.plant.step

    def step(inputs: dict[str, float]) -> dict[str, float]:
        if daemon.plant.tick == 10:
            clock.advance(2.5 * FRAME)  # frame 10 overruns: frames 11 and 12 are skipped
        return plant_step(inputs)

    daemon.plant.step = step  # type: ignore[method-assign]
    try:
        daemon.step_frames(70)
    finally:
        daemon.close()
    ticks = [t for t, _, _ in seen]
    assert ticks == [*range(0, 11), *range(13, 72)]
    assert all(now >= tick * FRAME for tick, now, _ in seen)  # "now": the end of that frame
    # the status refresh at frame number 62 (0.1 s) ran before the observer of that frame
    assert [o for t, _, o in seen if t == 61] == [1]
