"""Real-time options: what cannot be applied is reported (with the key path) and the daemon goes on; GC policy."""

from __future__ import annotations

import contextlib
import gc
import os
import threading
from dataclasses import replace

import pytest

from auxhil.config import load_config
from auxhil.runtime import realtime
from auxhil.runtime.clock import FakeClock
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier
from auxhil.runtime.realtime import GcPolicy, apply_realtime


def test_an_impossible_cpu_affinity_is_reported_not_fatal() -> None:
    runtime = replace(load_config().runtime, cpu_affinity=(4095,))
    before = os.sched_getaffinity(0)
    problems = apply_realtime(runtime)
    assert len(problems) == 1 and problems[0].startswith("runtime.cpu_affinity:")
    assert os.sched_getaffinity(0) == before


def test_nothing_requested_changes_nothing() -> None:
    assert apply_realtime(load_config().runtime) == []


def test_gc_is_frozen_while_running_and_restored_after() -> None:
    config = load_config(None, {"bus.channel": "rt-gc", "runtime.gc_freeze": True})
    daemon = Daemon(config, clock=FakeClock(), notifier=Notifier({}), duration_s=0.5)
    seen: list[bool] = []
    plant_step = daemon.plant.step

    def step(inputs: dict[str, float]) -> dict[str, float]:
        if not seen:
            seen.append(gc.isenabled())
        return plant_step(inputs)

    daemon.plant.step = step  # type: ignore[method-assign]
    assert gc.isenabled()
    daemon.run(install_signals=False)
    assert seen == [False]  # no automatic collection inside a frame
    assert gc.isenabled()
    assert gc.get_freeze_count() == 0


def test_gc_policy_freezes_collects_young_and_restores() -> None:
    assert gc.isenabled() and gc.get_freeze_count() == 0
    policy = GcPolicy(freeze=True)
    try:
        policy.freeze()
        assert policy.managed and not gc.isenabled()
        assert gc.get_freeze_count() > 0
        garbage = [[] for _ in range(10)]
        for a in garbage:
            a.append(a)  # reference cycles only a collection frees
        del garbage, a
        assert gc.get_count()[0] > 0
        policy.collect_young()
        assert gc.get_count()[0] == 0
    finally:
        policy.restore()
    assert gc.isenabled() and gc.get_freeze_count() == 0 and not policy.managed


def test_gc_policy_switched_off_leaves_the_collector_alone() -> None:
    policy = GcPolicy(freeze=False)
    policy.freeze()
    assert gc.isenabled() and gc.get_freeze_count() == 0 and not policy.managed
    policy.collect_young()  # not managed: no collection from here
    policy.restore()
    assert gc.isenabled()


def _normal_again() -> None:
    """Every Python thread of the test process at normal scheduling again (apply_realtime gave them FIFO)."""
    for thread in threading.enumerate():
        if thread.native_id is not None:
            with contextlib.suppress(ProcessLookupError):  # it ended meanwhile
                os.sched_setscheduler(thread.native_id, os.SCHED_OTHER, os.sched_param(0))


@pytest.mark.skipif(os.geteuid() != 0, reason="SCHED_FIFO needs root or CAP_SYS_NICE")
def test_every_python_thread_takes_the_loops_priority(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(realtime, "_LOOP_SCHEDULING", [])
    started = threading.Event()
    stop = threading.Event()
    seen: dict[str, int] = {}

    def before() -> None:  # running when the loop applies its priority (a control server, a writer)
        started.set()
        stop.wait(30)
        seen["before"] = os.sched_getscheduler(0)

    def later() -> None:  # started afterwards by another thread: takes the priority itself
        seen["later_took"] = int(realtime.take_loop_priority())
        seen["later"] = os.sched_getscheduler(0)
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))

    thread = threading.Thread(target=before)
    thread.start()
    started.wait(30)
    try:
        runtime = replace(load_config().runtime, realtime_priority=1)
        assert apply_realtime(runtime) == []
        assert realtime.loop_priority() == 1
        assert os.sched_getscheduler(0) == os.SCHED_FIFO
        assert os.sched_getscheduler(thread.native_id) == os.SCHED_FIFO  # type: ignore[arg-type]
        assert os.sched_getparam(thread.native_id).sched_priority == 1  # type: ignore[arg-type]
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))  # this thread: an ordinary starter
        other = threading.Thread(target=later)
        other.start()
        other.join(30)
        assert seen["later_took"] == 1 and seen["later"] == os.SCHED_FIFO
    finally:
        stop.set()
        thread.join(30)
        _normal_again()
    assert seen["before"] == os.SCHED_FIFO


def test_without_a_real_time_loop_there_is_no_priority_to_take(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(realtime, "_LOOP_SCHEDULING", [])
    assert apply_realtime(load_config().runtime) == []
    assert realtime.loop_priority() == 0
    assert realtime.take_loop_priority() is False
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_adopting_new_objects_freezes_them_only_while_the_collector_is_off() -> None:
    before = gc.get_freeze_count()
    realtime.adopt_new_objects()  # the collector is on in the tests: nothing happens
    assert gc.get_freeze_count() == before
    gc.disable()
    try:
        fresh = [(float(i), float(i)) for i in range(1000)]
        realtime.adopt_new_objects()
        assert gc.get_freeze_count() >= before + len(fresh)
    finally:
        gc.unfreeze()
        gc.enable()
