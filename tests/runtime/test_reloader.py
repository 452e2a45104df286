"""Reloader: built off the frame, taken over at a boundary with the state, refusals keep the old parameters."""

from __future__ import annotations

import logging
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from auxhil.config import Config, load_config
from auxhil.devices.alternator import hilmap, mapstore
from auxhil.errors import ConfigError
from auxhil.plant.plant import Plant, build_plant
from auxhil.runtime.clock import FakeClock
from auxhil.runtime.daemon import Daemon
from auxhil.runtime.notify import Notifier
from auxhil.runtime.reloader import Reloaded, Reloader, ReloadLimits, build_reload, transfer_state

from .conftest import write_config

FRAME = 0.0016
INPUTS = {"engine_speed_rpm": 2200.0, "ac_clutch": 1.0, "ac_duty": 0.5, "electrical_load_w": 900.0}


def _stepped(config: Config, frames: int = 200) -> Plant:
    plant = build_plant(config, "hil")
    for _ in range(frames):
        plant.step(INPUTS)
    return plant


def _taken(reloader: Reloader, config: Config, plant: Plant) -> Reloaded | None:
    """Poll a finished build until it is taken over (its pieces load a slice per frame boundary)."""
    while True:
        got = reloader.poll(config, plant)
        if got is not None or not reloader.in_progress:
            return got


def _reload(reloader: Reloader, config: Config, plant: Plant) -> Reloaded | None:
    reloader.request()
    first = reloader.poll(config, plant)  # starts the build
    assert reloader.wait(timeout=30)
    return first if first is not None else _taken(reloader, config, plant)


def test_a_valid_file_gives_a_new_plant_with_the_old_state(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config)
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    write_config(path, {"pump.efficiency": 0.7})
    switch = sys.getswitchinterval()
    reloaded = _reload(reloader, config, plant)
    assert reloaded is not None
    assert reloaded.config.raw["pump"]["efficiency"] == 0.7
    assert reloaded.restart_needed == ()
    new = reloaded.plant
    assert new is not plant and new.tick == plant.tick == 200
    for x_old, x_new in zip(plant.states, new.states):
        if isinstance(x_old, np.ndarray):
            np.testing.assert_array_equal(x_new, x_old)
        else:
            assert x_new == x_old
    assert new.belt_state == plant.belt_state
    assert (reloader.applied, reloader.refused) == (1, 0)
    assert sys.getswitchinterval() == switch  # lowered only while the build ran
    assert not reloader.in_progress


def test_changes_outside_the_plant_are_reported_as_needing_a_restart(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = write_config(tmp_path / "p.yaml", {"bus.channel": "a"})
    config = load_config(path)
    plant = build_plant(config, "hil")
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    write_config(path, {"bus.channel": "b", "runtime.status_interval_s": 2.0})
    with caplog.at_level(logging.WARNING, logger="auxhil.runtime.reloader"):
        reloaded = _reload(reloader, config, plant)
    assert reloaded is not None
    assert reloaded.restart_needed == ("runtime", "bus")
    assert any("changes in runtime, bus take effect after a restart" in r.message for r in caplog.records)


def test_an_invalid_file_is_refused_with_the_key_path(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = build_plant(config, "hil")
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    write_config(path, {"pump.efficiency": 7.0})
    switch = sys.getswitchinterval()
    with caplog.at_level(logging.ERROR, logger="auxhil.runtime.reloader"):
        assert _reload(reloader, config, plant) is None
    assert (reloader.applied, reloader.refused) == (0, 1)
    assert any(r.message.startswith("reload refused, old parameters kept") and "pump.efficiency" in r.message
               for r in caplog.records)
    assert sys.getswitchinterval() == switch
    write_config(path, {"pump.efficiency": 0.7})
    assert _reload(reloader, config, plant) is not None  # and the next one works


def test_a_frame_change_is_refused_before_the_plant_is_built(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml", {"runtime.frame_s": 0.001})
    expected = r"runtime.frame_s: expected 0.0016 \(a change needs a restart\), but got 0.001"
    with pytest.raises(ConfigError, match=expected):
        build_reload(path, {}, FRAME, ())


def test_a_change_of_the_plant_outputs_is_refused(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml")
    with pytest.raises(ConfigError, match="expected the same plant outputs"):
        build_reload(path, {}, FRAME, ("engine_speed_rpm",))


def test_nothing_happens_without_a_request(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = build_plant(config, "hil")
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    assert reloader.poll(config, plant) is None
    assert not reloader.in_progress and reloader.wait(0)


def test_transfer_state_keeps_time_belt_and_counters() -> None:
    config = load_config()
    old = _stepped(config, 50)
    new = build_plant(config, "hil")
    transfer_state(old, new)
    assert new.tick == 50 and new.time_s == pytest.approx(old.time_s)
    assert new.counters is old.counters
    assert new.belt_state == old.belt_state
    assert new.step(INPUTS) == old.step(INPUTS)  # the same state and parameters: the same next step


@pytest.mark.parametrize("error", [RecursionError("deep"), MemoryError(), RuntimeError("a bug")])
def test_any_failure_of_a_build_is_a_refusal_and_the_next_reload_works(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture, error: Exception
) -> None:
    import auxhil.runtime.reloader as reloader_module  # noqa: PLC0415 - the seam monkeypatched below

    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config, 5)
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    switch = sys.getswitchinterval()
    real = reloader_module.build_reload

    def hostile(*args: object) -> object:
        raise error

    monkeypatch.setattr(reloader_module, "build_reload", hostile)
    with caplog.at_level(logging.ERROR, logger="auxhil.runtime.reloader"):
        assert _reload(reloader, config, plant) is None
    assert (reloader.applied, reloader.refused) == (0, 1)
    assert not reloader.in_progress
    assert sys.getswitchinterval() == switch
    assert any(type(error).__name__ in r.message for r in caplog.records)
    monkeypatch.setattr(reloader_module, "build_reload", real)
    write_config(path, {"pump.efficiency": 0.7})
    reloaded = _reload(reloader, config, plant)
    assert reloaded is not None and reloaded.config.raw["pump"]["efficiency"] == 0.7


def test_a_5000_deep_list_is_refused_and_reloading_still_works(tmp_path: Path) -> None:
    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config, 5)
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("  vanes: 10", "  vanes: " + "[" * 5000 + "]" * 5000, 1), encoding="utf-8")
    assert _reload(reloader, config, plant) is None
    assert (reloader.applied, reloader.refused) == (0, 1)
    write_config(path, {"pump.efficiency": 0.7})
    assert _reload(reloader, config, plant) is not None


def test_a_request_during_a_reload_is_queued_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    import auxhil.runtime.reloader as reloader_module  # noqa: PLC0415 - the seam monkeypatched below

    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config, 5)
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    gate = threading.Event()
    real = reloader_module.build_reload
    builds = []

    def slow(*args: object) -> object:
        builds.append(1)
        gate.wait(30)
        return real(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(reloader_module, "build_reload", slow)
    reloader.request()
    assert reloader.poll(config, plant) is None and reloader.in_progress  # the first build starts
    with caplog.at_level(logging.WARNING, logger="auxhil.runtime.reloader"):
        for _ in range(3):  # three SIGHUPs while it builds: one queued
            reloader.request()
            assert reloader.poll(config, plant) is None
    gate.set()
    assert reloader.wait(timeout=30)
    assert _taken(reloader, config, plant) is not None  # the first taken over
    second = reloader.poll(config, plant)  # the queued one starts (and may be done already)
    if second is None:
        assert reloader.wait(timeout=30)
        second = _taken(reloader, config, plant)
    assert second is not None
    assert reloader.applied == 2 and len(builds) == 2
    assert not reloader.in_progress and reloader.poll(config, plant) is None
    assert sum("runs after it" in r.message for r in caplog.records) == 1


#: an alternator map of 60 x 15 points: ~3 times the shipped 40 x 7, generated in the reload's child
HEAVY = {"alternator.hil_map_points_a": 60, "alternator.hil_map_points_b": 15}


def test_a_heavy_reload_is_built_in_the_child_while_the_daemon_runs_its_frames(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))  # no stored map: the child generates it
    path = write_config(tmp_path / "p.yaml", {"bus.channel": "reload-heavy"})
    daemon = Daemon(load_config(path), config_path=path, clock=FakeClock(), notifier=Notifier({}))
    generated: list[object] = []

    def spy(key: tuple[float | int, ...]) -> hilmap.BridgeMap:
        generated.append(key)  # a map generated in the daemon's interpreter: what must not happen
        raise AssertionError("the bridge map was generated in the daemon's process")

    monkeypatch.setattr(hilmap, "generate", spy)
    monkeypatch.setattr(mapstore, "generate", spy)
    try:
        daemon.step_frames(10)
        old_plant = daemon.plant
        write_config(path, {"bus.channel": "reload-heavy", **HEAVY})
        daemon.request_reload()
        during = 0
        while daemon.reloads + daemon.reloads_refused == 0:  # the child's time limit ends a hung reload
            daemon.step_frames(1)
            during += 1
        assert (daemon.reloads, daemon.reloads_refused) == (1, 0)
        assert generated == []
        bridge = daemon.plant.devices[1].bridge
        assert (bridge.n_a, bridge.n_b) == (60, 15)  # the new map, built in the child
        assert daemon.plant is not old_plant and daemon.plant.tick == old_plant.tick
        # the frames went on while the child built: many more than the reload's own two boundaries
        assert during > 100
        assert daemon.loop.stats.frames == 10 + during
    finally:
        daemon.close()


@pytest.mark.parametrize(
    ("limits", "heavy", "reason"),
    [
        # less address space than the child's interpreter needs to start: its allocations fail
        (ReloadLimits(memory_bytes=16 * 1024**2), False, "expected"),
        # a 200 x 50 map takes seconds of CPU to generate: more than the 1 s the child is given
        (ReloadLimits(cpu_s=1), True, "expected the check to end within 1 s of CPU time, but it used more"),
        # and more than 1 s on the wall clock
        (ReloadLimits(timeout_s=1.0), True, "expected the check to end within 1 s, but it did not"),
    ],
)
def test_a_reload_beyond_its_memory_or_time_limit_is_refused_in_one_line_and_the_next_one_works(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
    limits: ReloadLimits,
    heavy: bool,
    reason: str,
) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config, 5)
    reloader = Reloader(path, {}, FRAME, plant.output_names, limits)
    changes = {"alternator.hil_map_points_a": 200, "alternator.hil_map_points_b": 50} if heavy else {}
    write_config(path, {"pump.efficiency": 0.6, **changes})
    with caplog.at_level(logging.ERROR, logger="auxhil.runtime.reloader"):
        assert _reload(reloader, config, plant) is None
    assert (reloader.applied, reloader.refused) == (0, 1)
    refusals = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(refusals) == 1 and "\n" not in refusals[0]
    assert "reload refused, old parameters kept" in refusals[0] and reason in refusals[0]
    reloader.limits = ReloadLimits()
    write_config(path, {"pump.efficiency": 0.7})
    reloaded = _reload(reloader, config, plant)
    assert reloaded is not None and reloaded.config.raw["pump"]["efficiency"] == 0.7
    assert reloader.applied == 1


def test_closing_in_the_middle_of_a_reload_kills_its_child(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    path = write_config(tmp_path / "p.yaml", {"alternator.hil_map_points_a": 200, "alternator.hil_map_points_b": 50})
    config = load_config(path)
    plant = _stepped(config, 5)
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    children: list[subprocess.Popen[bytes]] = []
    real = reloader._started
    monkeypatch.setattr(reloader, "_started", lambda child: (children.append(child), real(child)))
    reloader.request()
    assert reloader.poll(config, plant) is None and reloader.in_progress
    while not children:  # the thread starts the child
        threading.Event().wait(0.01)
    reloader.close()  # the daemon stops: the child (seconds of map to go) is killed, not left behind
    assert children[0].poll() is not None
    assert not reloader.in_progress


def test_a_pump_inertia_of_1e308_is_refused_at_reload_in_one_line(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config, 5)
    reloader = Reloader(path, {}, FRAME, plant.output_names)
    write_config(path, {"pump.inertia_kg_m2": 1e308})
    with caplog.at_level(logging.ERROR, logger="auxhil.runtime.reloader"):
        assert _reload(reloader, config, plant) is None
    lines = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(lines) == 1 and "\n" not in lines[0]
    assert "pump.inertia_kg_m2: expected a number in [0.0, 0.1], but got 1e+308" in lines[0]
    assert (reloader.applied, reloader.refused) == (0, 1)


def test_the_built_plant_is_loaded_by_the_polling_thread_a_slice_per_frame_boundary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import auxhil.runtime.pieces as pieces_module  # noqa: PLC0415 - the seam watched below
    import auxhil.runtime.reloader as reloader_module  # noqa: PLC0415

    path = write_config(tmp_path / "p.yaml")
    config = load_config(path)
    plant = _stepped(config, 5)
    clock = FakeClock()
    reloader = Reloader(path, {}, FRAME, plant.output_names, timer=clock.now)
    loaders: list[str] = []
    real_load = pieces_module._Unpickler.load

    def load(self: object) -> object:
        loaders.append(threading.current_thread().name)
        clock.advance(reloader_module.LOAD_SLICE_S * 0.3)  # each piece takes 0.3 of a slice: 4 fill one
        return real_load(self)  # type: ignore[arg-type]

    monkeypatch.setattr(pieces_module._Unpickler, "load", load)
    write_config(path, {"pump.efficiency": 0.7})
    reloader.request()
    assert reloader.poll(config, plant) is None
    assert reloader.wait(timeout=60)
    polls = []
    while True:
        before = len(loaders)
        got = reloader.poll(config, plant)
        polls.append(len(loaders) - before)
        if got is not None or not reloader.in_progress:
            break
    assert got is not None and got.config.raw["pump"]["efficiency"] == 0.7
    assert set(loaders) == {threading.current_thread().name}  # never the reload's thread
    assert max(polls) == 4 and len(polls) >= len(loaders) // 4  # a slice of 4 pieces per boundary
