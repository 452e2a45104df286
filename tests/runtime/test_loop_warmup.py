"""The loop's warm-up: ``warm(tick)`` runs ``warmup_s`` before each deadline, outside the compute time."""

from __future__ import annotations

import pytest

from auxhil.runtime.clock import FakeClock
from auxhil.runtime.loop import FrameLoop

FRAME = 0.0016


@pytest.mark.parametrize("warmup_s", [0.0001, 0.0003, 0.0007])
def test_warm_runs_ahead_of_each_deadline_and_the_frame_still_starts_on_it(warmup_s: float) -> None:
    clock = FakeClock(10.0)
    warmed: list[tuple[int, float]] = []
    started: list[tuple[int, float]] = []

    def warm(tick: int) -> None:
        warmed.append((tick, clock.now()))
        clock.advance(0.00005)  # the rehearsal takes 50 us

    def step(tick: int) -> None:
        started.append((tick, clock.now()))
        clock.advance(0.0002)

    loop = FrameLoop(clock, FRAME, step, warm=warm, warmup_s=warmup_s, stats_interval_s=0)
    stats = loop.run(max_frames=50, start=10.001)
    assert [t for t, _ in warmed] == list(range(50))
    for (tick, t_warm), (_, t_start) in zip(warmed, started):
        deadline = 10.001 + tick * FRAME
        assert t_warm == pytest.approx(deadline - warmup_s, abs=1e-12)
        assert t_start == pytest.approx(deadline, abs=1e-12)  # the spin ends exactly on the deadline
    assert stats.compute_max_us == pytest.approx(200.0)  # the warm-up is not compute time
    assert stats.lateness_max_us == pytest.approx(0.0, abs=1e-6)
    assert stats.warm_late == 0


def test_a_warm_up_longer_than_its_lead_is_counted_and_a_frame_due_now_skips_it() -> None:
    clock = FakeClock()
    warmed: list[int] = []
    loop: FrameLoop

    def warm(tick: int) -> None:
        warmed.append(tick)
        clock.advance(0.0004)  # longer than the 0.3 ms lead: the frame starts 0.1 ms late

    def step(tick: int) -> None:
        if tick == 2:  # frame 2 ends right on frame 3's deadline: no time left to warm frame 3
            clock.advance(loop.deadline(3) - clock.now())
        else:
            clock.advance(0.0001)

    loop = FrameLoop(clock, FRAME, step, warm=warm, warmup_s=0.0003, stats_interval_s=0)
    stats = loop.run(max_frames=4, start=1.0)
    assert warmed == [0, 1, 2]
    assert stats.warm_late == 3
    assert stats.lateness_max_us == pytest.approx(100.0)
    assert stats.overruns == 0


@pytest.mark.parametrize("warmup_s", [-0.0001, FRAME, 0.002])
def test_a_warm_up_outside_the_frame_is_refused(warmup_s: float) -> None:
    with pytest.raises(ValueError, match="warmup_s: expected"):
        FrameLoop(FakeClock(), FRAME, lambda _t: None, warm=lambda _t: None, warmup_s=warmup_s)


def test_no_warm_up_when_warmup_s_is_zero() -> None:
    clock = FakeClock()
    calls: list[int] = []
    loop = FrameLoop(clock, FRAME, lambda _t: None, warm=calls.append, warmup_s=0.0, stats_interval_s=0)
    loop.run(max_frames=5)
    assert calls == []
    assert clock.sleeps == 5
