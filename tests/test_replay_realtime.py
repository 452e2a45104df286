"""The real-time player on a virtual bus with a fake clock: original pace on absolute deadlines,
start offset, loops, channel remapping, long gaps shortened so they do not stall the player."""

from __future__ import annotations

from pathlib import Path

import can
import pytest

from auxhil.errors import LogError
from auxhil.replay import RealtimePlayer
from auxhil.runtime.clock import FakeClock


def _log(path: Path, stamps: list[float], channels: list[int] | None = None) -> Path:
    with can.Logger(str(path)) as w:
        for i, ts in enumerate(stamps):
            w.on_message_received(can.Message(timestamp=ts, arbitration_id=0x100 + i, is_extended_id=False,
                                              data=bytes([i]), channel=(channels or [0] * len(stamps))[i]))
    return path


def _play(tmp_path: Path, stamps: list[float], **kwargs) -> tuple[list[tuple[float, int, str]], RealtimePlayer]:
    clock = FakeClock(start=100.0)
    sent: list[tuple[float, int, str]] = []
    with can.Bus(interface="virtual", channel="rt-a") as a, can.Bus(interface="virtual", channel="rt-b") as b, \
         can.Bus(interface="virtual", channel="rt-a") as watch_a, \
         can.Bus(interface="virtual", channel="rt-b") as watch_b:
        orig_send = {}
        for name, bus in (("default", a), ("rt-b", b)):
            orig_send[name] = bus.send

            def send(msg, timeout=None, _name=name):  # note the (fake) time of each send
                sent.append((clock.now(), msg.arbitration_id, _name))
                orig_send[_name](msg, timeout)

            bus.send = send  # type: ignore[method-assign]
        channels = kwargs.pop("channels", None)
        log = _log(tmp_path / "p.log", stamps, channels)
        player = RealtimePlayer([log], {"default": a, "rt-b": b}, clock, **kwargs)
        player.run()
        got_a = sum(1 for _ in iter(lambda: watch_a.recv(0), None))
        got_b = sum(1 for _ in iter(lambda: watch_b.recv(0), None))
    assert got_a + got_b == len(sent)
    return sent, player


def test_frames_go_out_at_their_original_offsets(tmp_path: Path) -> None:
    sent, player = _play(tmp_path, [5.0, 5.010, 5.025, 6.0])
    assert [t - 100.0 for t, _, _ in sent] == pytest.approx([0.0, 0.010, 0.025, 1.0])
    assert player.stats.sent == 4 and player.stats.late == 0


def test_start_at_original_offset_waits_for_the_first_frame(tmp_path: Path) -> None:
    sent, _ = _play(tmp_path, [2.5, 2.6], start="offset")
    assert [t - 100.0 for t, _, _ in sent] == pytest.approx([2.5, 2.6])


def test_long_gap_is_shortened(tmp_path: Path) -> None:
    sent, player = _play(tmp_path, [0.0, 0.1, 3600.1, 3600.2], max_gap_s=0.5)
    assert [t - 100.0 for t, _, _ in sent] == pytest.approx([0.0, 0.1, 0.6, 0.7])
    assert player.stats.gaps_shortened == 1


def test_loops_repeat_the_log(tmp_path: Path) -> None:
    sent, player = _play(tmp_path, [0.0, 0.2], loops=3)
    assert len(sent) == 6
    assert player.stats.passes == 3
    times = [t - 100.0 for t, _, _ in sent]
    assert times == sorted(times)


def test_channels_are_remapped(tmp_path: Path) -> None:
    sent, _ = _play(tmp_path, [0.0, 0.1, 0.2], channels=[0, 1, 0], channel_map={"1": "rt-b"})
    assert [name for _, _, name in sent] == ["default", "rt-b", "default"]


def test_a_late_frame_does_not_shift_the_following_deadlines(tmp_path: Path) -> None:
    clock = FakeClock(start=0.0)
    log = _log(tmp_path / "l.log", [0.0, 0.1, 0.2, 0.3])
    with can.Bus(interface="virtual", channel="rt-late") as bus:
        orig = bus.send
        times = []

        def slow_send(msg, timeout=None):
            times.append(clock.now())
            orig(msg, timeout)
            if len(times) == 2:
                clock.advance(0.15)  # this send took 150 ms

        bus.send = slow_send  # type: ignore[method-assign]
        player = RealtimePlayer([log], {"default": bus}, clock)
        player.run()
    assert times == pytest.approx([0.0, 0.1, 0.25, 0.3])  # third late (counted), fourth on its own deadline
    assert player.stats.late == 1


def test_unknown_bus_in_channel_map_is_refused(tmp_path: Path) -> None:
    with can.Bus(interface="virtual", channel="rt-x") as bus, pytest.raises(LogError, match="--map-channel 1=nope"):
        RealtimePlayer([], {"default": bus}, FakeClock(), channel_map={"1": "nope"})
