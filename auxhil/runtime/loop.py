"""The fixed-frame scheduler: absolute deadlines, overrun accounting, frame statistics.

Frame ``k`` starts at the absolute deadline ``start + k * frame_s`` (integer
``k``, never a sum of floats), so a late frame never shifts the grid and
there is no drift over hours.  Per frame the loop

1. sleeps until the deadline of frame ``k`` (:meth:`Clock.sleep_until`);
   with a *warm-up* (``warm``, ``warmup_s``) it sleeps until ``warmup_s``
   before the deadline, runs ``warm(k)`` (the frame's code on scratch
   results, e.g. :meth:`auxhil.plant.plant.Plant.rehearse`, so that the frame
   starts on warm caches) and busy-waits the rest (:meth:`Clock.spin_until`),
2. calls ``step(k)``: the daemon's work (drain, decode, plant, encode, send,
   record); the time it takes is the frame's *compute time*,
3. books the frame into :class:`FrameStats` (no allocation per frame: a
   fixed ring buffer of the latest compute times and a fixed histogram of all
   of them),
4. calls ``housekeeping(k, now)`` (status line, flushing, reloads, logging;
   outside the measured compute time, in the frame's slack).

An *overrun* is a frame that ends after the next frame's deadline.  It is
booked as **compute over budget** when ``step`` itself took longer than the
frame, otherwise as a **late start** (the frame began so late, e.g. because
the process was not scheduled in time, that it could not end before the next
deadline).  The policy
decides what follows:

* ``skip``: continue with the first deadline that has not yet passed; the
  frames in between are *skipped* (counted) and never run, while the cyclic
  messages stay on the wall-clock grid (the daemon then lets the plant's
  simulated time catch up, ``runtime.catchup_max_steps``);
* ``stop``: the loop ends after the overrunning frame with
  :attr:`FrameLoop.stop_reason` set (the daemon then stops cleanly).

Frame statistics (compute-time median/p99/max, lateness, overruns, skipped)
are logged every ``stats_interval_s`` and on exit.
"""

from __future__ import annotations

import bisect
import itertools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from auxhil.runtime.clock import Clock

LOG = logging.getLogger(__name__)

OverrunPolicy = Literal["skip", "stop"]
OVERRUN_POLICIES: tuple[OverrunPolicy, ...] = ("skip", "stop")

#: histogram bin width of the whole-run compute-time statistics, s
HIST_BIN_S = 1e-6
#: number of fine histogram bins, 1 us each (longer times go to the coarse bins)
HIST_BINS = 10_000
#: coarse bins for the compute times beyond the fine histogram: 1 ms each up to 10 s (the last one: longer)
COARSE_BIN_S = 1e-3
COARSE_BINS = 10_000
#: ring buffer of the latest compute times (power of two)
RING_SIZE = 4096


@dataclass(frozen=True)
class StatsSnapshot:
    """Frame statistics at one moment (all times in microseconds)."""

    #: frames run
    frames: int
    #: frame budget, us
    budget_us: float
    #: compute time of all frames run so far: median, 99th percentile, max, us
    compute_median_us: float
    compute_p99_us: float
    compute_max_us: float
    #: compute time over the latest frames (at most RING_SIZE): median, p99, max, us
    recent_median_us: float
    recent_p99_us: float
    recent_max_us: float
    #: start lateness (start minus deadline): mean and max over all frames, us
    lateness_mean_us: float
    lateness_max_us: float
    #: overruns (late start + compute over budget), and frames skipped by the skip policy
    overruns: int
    late_starts: int
    compute_overruns: int
    skipped: int
    #: warm-ups that ran into their frame's deadline
    warm_late: int = 0

    def as_dict(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def line(self) -> str:
        """One human line for logs and the status line."""
        return (
            f"frames {self.frames} compute median/p99/max {self.compute_median_us:.0f}/"
            f"{self.compute_p99_us:.0f}/{self.compute_max_us:.0f} us (budget {self.budget_us:.0f}) "
            f"late max {self.lateness_max_us:.0f} us overruns {self.overruns} skipped {self.skipped}"
        )


class FrameStats:
    """Running frame statistics without allocation per frame."""

    def __init__(self, budget_s: float) -> None:
        self.budget_s = budget_s
        self.frames = 0
        self._ring = [0.0] * RING_SIZE
        self._ring_i = 0
        self._hist = [0] * HIST_BINS
        self._coarse = [0] * COARSE_BINS
        self.compute_max_s = 0.0
        self.interval_max_s = 0.0
        self.interval_late_max_s = 0.0
        self.lateness_sum_s = 0.0
        self.lateness_max_s = 0.0
        self.late_starts = 0
        self.compute_overruns = 0
        self.skipped = 0
        #: warm-ups that ended after their frame's deadline (``warmup_s`` too short for them)
        self.warm_late = 0

    @property
    def overruns(self) -> int:
        return self.late_starts + self.compute_overruns

    def book(self, compute_s: float, lateness_s: float) -> None:
        """Book one frame's compute time and start lateness (s)."""
        self.frames += 1
        i = self._ring_i
        self._ring[i] = compute_s
        self._ring_i = (i + 1) & (RING_SIZE - 1)
        b = int(compute_s * 1e6)  # HIST_BIN_S = 1 us
        if b < HIST_BINS:
            self._hist[b] += 1
        else:  # beyond 10 ms: the coarse bins, so that a p99 above 10 ms is still measured
            c = int(compute_s * 1e3)  # COARSE_BIN_S = 1 ms
            self._coarse[c if c < COARSE_BINS else COARSE_BINS - 1] += 1
        if compute_s > self.interval_max_s:
            self.interval_max_s = compute_s
            if compute_s > self.compute_max_s:  # noqa: PLR1730 - a compare is cheaper than max() per frame
                self.compute_max_s = compute_s
        self.lateness_sum_s += lateness_s
        if lateness_s > self.interval_late_max_s:
            self.interval_late_max_s = lateness_s
            if lateness_s > self.lateness_max_s:  # noqa: PLR1730
                self.lateness_max_s = lateness_s

    @property
    def last_compute_s(self) -> float:
        """Compute time of the latest frame booked, s (0 before the first)."""
        return self._ring[(self._ring_i - 1) & (RING_SIZE - 1)]

    def take_interval_max(self) -> float:
        """Worst compute time since the previous call, s (then starts a new interval)."""
        value, self.interval_max_s = self.interval_max_s, 0.0
        return value

    def take_interval_lateness_max(self) -> float:
        """Worst start lateness since the previous call, s (then starts a new interval)."""
        value, self.interval_late_max_s = self.interval_late_max_s, 0.0
        return value

    def percentile_us(self, q: float) -> float:
        """The ``q`` quantile (0..1) of all compute times, us (upper bin edge, 1 us resolution)."""
        n = self.frames
        if n == 0:
            return 0.0
        rank = max(1, math.ceil(q * n))
        fine = list(itertools.accumulate(self._hist))
        if rank <= fine[-1]:
            b = bisect.bisect_left(fine, rank)
            return min((b + 1) * (HIST_BIN_S * 1e6), self.compute_max_s * 1e6)
        c = bisect.bisect_left(list(itertools.accumulate(self._coarse)), rank - fine[-1])
        return min((c + 1) * (COARSE_BIN_S * 1e6), self.compute_max_s * 1e6)

    def recent_us(self) -> tuple[float, float, float]:
        """Median, p99 and max of the latest (at most RING_SIZE) compute times, us."""
        n = min(self.frames, RING_SIZE)
        if n == 0:
            return 0.0, 0.0, 0.0
        values = sorted(self._ring[:n]) if n < RING_SIZE else sorted(self._ring)
        return (
            values[(n - 1) // 2] * 1e6,
            values[min(n - 1, math.ceil(0.99 * n) - 1)] * 1e6,
            values[-1] * 1e6,
        )

    def snapshot(self) -> StatsSnapshot:
        med, p99, mx = self.recent_us()
        return StatsSnapshot(
            frames=self.frames,
            budget_us=self.budget_s * 1e6,
            compute_median_us=self.percentile_us(0.5),
            compute_p99_us=self.percentile_us(0.99),
            compute_max_us=self.compute_max_s * 1e6,
            recent_median_us=med,
            recent_p99_us=p99,
            recent_max_us=mx,
            lateness_mean_us=(self.lateness_sum_s / self.frames * 1e6) if self.frames else 0.0,
            lateness_max_us=self.lateness_max_s * 1e6,
            overruns=self.overruns,
            late_starts=self.late_starts,
            compute_overruns=self.compute_overruns,
            skipped=self.skipped,
            warm_late=self.warm_late,
        )


class FrameLoop:
    """Run ``step(tick)`` on the absolute grid ``start + tick * frame_s``.

    ``step`` does the frame's work; ``housekeeping(tick, now)`` (optional)
    runs after each frame outside the measured compute time; ``prepare(tick)``
    (optional) runs right after the wake-up, before the measured compute
    (its time counts as start lateness), e.g. an in-process ECU's sends; ``warm(tick)``
    (optional, with ``warmup_s`` > 0) runs ``warmup_s`` before each deadline,
    outside the measured compute, the rest until the deadline is spun.  Stop with
    :meth:`request_stop` (safe from a signal handler), a ``max_frames``
    limit, or the ``stop`` overrun policy.
    """

    def __init__(
        self,
        clock: Clock,
        frame_s: float,
        step: Callable[[int], None],
        *,
        policy: OverrunPolicy = "skip",
        housekeeping: Callable[[int, float], None] | None = None,
        prepare: Callable[[int], None] | None = None,
        warm: Callable[[int], None] | None = None,
        warmup_s: float = 0.0,
        stats_interval_s: float = 10.0,
        name: str = "loop",
    ) -> None:
        if not (frame_s > 0 and math.isfinite(frame_s)):
            raise ValueError(f"frame_s: expected a number > 0, but got {frame_s!r}")
        if policy not in OVERRUN_POLICIES:
            raise ValueError(f"policy: expected one of {OVERRUN_POLICIES}, but got {policy!r}")
        if not (0.0 <= warmup_s < frame_s):
            raise ValueError(f"warmup_s: expected a number in [0, frame_s), but got {warmup_s!r}")
        self.clock = clock
        self.frame_s = float(frame_s)
        #: warm-up before each deadline: ``warm`` runs ``warmup_s`` ahead, the rest is spun
        self.warm = warm if warmup_s > 0.0 else None
        self.warmup_s = float(warmup_s)
        self.step = step
        self.policy: OverrunPolicy = policy
        self.housekeeping = housekeeping
        self.prepare = prepare
        self.stats = FrameStats(frame_s)
        self.stats_every = max(1, round(stats_interval_s / frame_s)) if stats_interval_s > 0 else 0
        self.name = name
        #: absolute time of tick 0 (set by :meth:`run`)
        self.start = math.nan
        #: the tick that runs next
        self.tick = 0
        #: why the loop stopped: "requested", "frames", "overrun" (or None while running)
        self.stop_reason: str | None = None
        #: the tick that was next (or running) when the stop was requested
        self.stop_requested_tick: int | None = None
        self._stop = False

    def request_stop(self) -> None:
        """Ask the loop to end after the current frame (async-signal safe: sets a flag)."""
        if not self._stop:
            self.stop_requested_tick = self.tick
        self._stop = True

    @property
    def frames_after_stop_request(self) -> int | None:
        """Ticks begun after the stop request (the frame running at the request counts): at most 1."""
        if self.stop_requested_tick is None:
            return None
        return self.tick - self.stop_requested_tick

    @property
    def stop_requested(self) -> bool:
        return self._stop

    def deadline(self, tick: int) -> float:
        """Absolute start time of ``tick``."""
        return self.start + tick * self.frame_s

    def run(self, max_frames: int | None = None, start: float | None = None) -> StatsSnapshot:
        """Run until stopped; return the final statistics (also logged).

        A second call continues on the same grid (tick numbers go on).
        """
        self.run_frames(max_frames, start)
        final = self.stats.snapshot()
        LOG.info("%s stopped (%s): %s", self.name, self.stop_reason, final.line())
        return final

    def run_frames(self, max_frames: int | None = None, start: float | None = None) -> None:
        """:meth:`run` without the final statistics (cheap enough to call per frame in tests)."""
        clock = self.clock
        frame_s = self.frame_s
        stats = self.stats
        step = self.step
        housekeeping = self.housekeeping
        prepare = self.prepare
        warm = self.warm
        warmup_s = self.warmup_s
        stop_on_overrun = self.policy == "stop"
        stats_every = self.stats_every
        now = clock.now
        if math.isnan(self.start):
            self.start = now() if start is None else start
        t_start = self.start
        tick = self.tick
        frames_run = 0
        self.stop_reason = None
        while True:
            if self._stop:
                self.stop_reason = "requested"
                break
            if max_frames is not None and frames_run >= max_frames:
                self.stop_reason = "frames"
                break
            deadline = t_start + tick * frame_s
            if warm is None:
                clock.sleep_until(deadline)
            else:
                clock.sleep_until(deadline - warmup_s)
                if now() < deadline:  # a late frame goes straight to work
                    warm(tick)
                    if now() > deadline:
                        stats.warm_late += 1
                clock.spin_until(deadline)
            if prepare is not None:
                prepare(tick)
            t0 = now()
            step(tick)
            t1 = now()
            lateness = t0 - deadline
            stats.book(t1 - t0, lateness)
            frames_run += 1
            next_tick = tick + 1
            if t1 > t_start + next_tick * frame_s:
                # overrun: the frame ended after the next deadline
                if t1 - t0 > frame_s:
                    stats.compute_overruns += 1
                else:
                    stats.late_starts += 1
                if stop_on_overrun:
                    self.tick = next_tick
                    self.stop_reason = "overrun"
                    LOG.error(
                        "%s: frame %d overran (started %.0f us late, computed %.0f us; budget %.0f us): stopping",
                        self.name, tick, lateness * 1e6, (t1 - t0) * 1e6, frame_s * 1e6,
                    )
                    break
                first_open = math.floor((t1 - t_start) / frame_s) + 1
                if first_open > next_tick:
                    stats.skipped += first_open - next_tick
                    next_tick = first_open
            self.tick = next_tick
            if housekeeping is not None:
                housekeeping(tick, t1)
            if stats_every and stats.frames % stats_every == 0 and LOG.isEnabledFor(logging.INFO):
                LOG.info("%s: %s", self.name, stats.snapshot().line())
            tick = self.tick
