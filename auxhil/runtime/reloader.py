"""Parameter reload (SIGHUP): build off the frame, hand over at a frame boundary, carry the state over.

:meth:`Reloader.request` only sets a flag (async-signal safe).  At the next
frame boundary (:meth:`Reloader.poll`, in the daemon's housekeeping) a helper
thread starts; it has the parameter file read, checked and its plant built
in a child process under a memory and time limit
(:mod:`auxhil.runtime.isolated`) while the frames go on: the expensive part
of a build (the alternator's bridge map) never runs in the daemon's
interpreter.  The thread only waits for the child (the interpreter's switch
interval is lowered meanwhile, so the loop gets the GIL back within 0.1 ms
whenever the thread reads the child's answer).  The built plant comes back in
pieces (:mod:`auxhil.runtime.pieces`), and the loop's own thread loads them at
its frame boundaries, :data:`LOAD_SLICE_S` per boundary in the frame's slack
(a 200 x 50 alternator map: ~700 pieces, ~10 ms, over ~50 frames), so that no
other thread holds the interpreter while a frame runs; the loaded plant is
then checked and moved out of the collector's young generations
(:func:`~auxhil.runtime.realtime.adopt_new_objects`).  A plant the child could
not build as asked is built in the thread instead.
At a later boundary the result is taken over: a refused file is logged and
the old parameters kept; an accepted one gives a new plant with the device
states of the old one (:func:`transfer_state`), handed to the daemon as
:class:`Reloaded`.

Whatever a build raises (a refused file, but also a RecursionError or
MemoryError from a hostile one, a child killed at its memory or time
limit) ends as a refusal: the old parameters stay, the switch interval is
restored and the next SIGHUP reloads again.  A SIGHUP
that arrives while a reload builds is queued (one): it starts when the
running one is taken over, so the newest file is always read.

A reload may change only the plant's parameters.  A change of
``runtime.frame_s`` or of the plant's outputs is refused; changes of the
sections in :data:`RESTART_SECTIONS` are reported as needing a restart and
not applied.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auxhil.config import Config
from auxhil.errors import AuxhilError, ConfigError
from auxhil.plant.plant import Plant, build_plant
from auxhil.runtime.isolated import (
    CHECK_CPU_S,
    CHECK_MEMORY_BYTES,
    CHECK_TIMEOUT_S,
    CHILD_NICE,
    PendingPlant,
    check_isolated_pending,
)
from auxhil.runtime.realtime import adopt_new_objects

LOG = logging.getLogger(__name__)

#: sections whose changes a reload does not apply (they need a restart)
RESTART_SECTIONS = ("runtime", "bus", "mapping")

#: the interpreter's switch interval while a reload builds, s: the loop gets the GIL back within this
RELOAD_SWITCH_INTERVAL_S = 1e-4
#: the loop's time per frame boundary for loading the reloaded plant's pieces, s (at least one piece of
#: ~0.01-0.1 ms): 1/8 of a 1.6 ms frame, well inside its slack after a compute of ~0.1-0.3 ms and before the
#: 0.3 ms warm-up; a 200 x 50 alternator map's 700 pieces (~10 ms) load over ~50 frames
LOAD_SLICE_S = 2e-4


@dataclass(frozen=True)
class Reloaded:
    """An accepted reload: the new parameters and plant (state carried over), what waits for a restart."""

    config: Config
    plant: Plant
    #: sections that changed but are applied only after a restart
    restart_needed: tuple[str, ...]


def shorten(text: str, limit: int = 400) -> str:
    """``text`` cut to ``limit`` characters (a hostile file's message is never logged whole)."""
    return text if len(text) <= limit else f"{text[: limit - 20]}... ({len(text)} chars)"


def transfer_state(old: Plant, new: Plant) -> None:
    """Carry the simulation state of ``old`` over to ``new`` (same devices, new parameters)."""
    new.tick = old.tick
    new.belt_state = old.belt_state
    new._belt_started = old._belt_started
    new.counters = old.counters
    for i, dev in enumerate(new.devices):
        if i >= len(old.devices) or old.devices[i].name != dev.name:
            continue
        x_old = old.states[i]
        x_new = new.states[i]
        same = type(x_old) is type(x_new)
        if same:  # an array's shape too (read off the state: a hil daemon that imported no numpy needs none)
            same = getattr(x_old, "shape", None) == getattr(x_new, "shape", None)
        if same:
            new.states[i] = x_old
            new.held[i] = dict(old.held[i])
        else:
            LOG.warning("reload: %s state layout changed, the device starts from its initial state", dev.name)


@dataclass(frozen=True)
class ReloadLimits:
    """The limits of the reload's child process."""

    #: its address space, bytes
    memory_bytes: int = CHECK_MEMORY_BYTES
    #: its run time on the wall clock (start-up, check and build), s
    timeout_s: float = CHECK_TIMEOUT_S
    #: its CPU time, s
    cpu_s: int = CHECK_CPU_S
    #: its niceness above the daemon's
    nice: int = CHILD_NICE


def build_reload(
    path: Path | None,
    overrides: Mapping[str, Any],
    frame_s: float,
    outputs: tuple[str, ...],
    devices: tuple[str, ...] | None = None,
    limits: ReloadLimits = ReloadLimits(),
    started: Callable[[subprocess.Popen[bytes]], None] | None = None,
    defer: bool = False,
) -> tuple[Config, Plant] | PendingPlant:
    """Read, check and build the parameter file's plant of ``devices`` (in a child process, under ``limits``).

    Refuses what a reload cannot apply.  Builds the plant here only when the child could not.  ``defer``: a
    plant the child built comes back still in pieces (:class:`~auxhil.runtime.isolated.PendingPlant`), for
    the loop to load in its slack and then to check with :func:`accept_reload`.
    """
    checked = check_isolated_pending(
        path, overrides, devices, timeout_s=limits.timeout_s, memory_bytes=limits.memory_bytes, cpu_s=limits.cpu_s,
        nice=limits.nice, frame_s=frame_s, started=started,
    )
    if isinstance(checked, PendingPlant):
        return checked if defer else accept_reload(*checked.load(), frame_s, outputs)
    return accept_reload(checked.config, checked.plant, frame_s, outputs)


def accept_reload(
    new_config: Config, new_plant: Plant | None, frame_s: float, outputs: tuple[str, ...]
) -> tuple[Config, Plant]:
    """The checks of a reloaded file against the running daemon (and its plant built here if not yet)."""
    if new_config.runtime.frame_s != frame_s:
        raise ConfigError(
            [f"runtime.frame_s: expected {frame_s} (a change needs a restart), but got {new_config.runtime.frame_s}"],
            new_config.source,
        )
    if new_plant is None:
        new_plant = build_plant(new_config, "hil")
    if tuple(new_plant.output_names) != outputs:
        raise ConfigError(["<devices>: expected the same plant outputs, but the file changes them"])
    return new_config, new_plant


class Reloader:
    """Reloads the parameter file at ``path`` (with ``overrides``) for a plant on ``frame_s`` frames.

    ``limits``: the memory and time limits of the child process that checks and builds.
    """

    def __init__(
        self,
        path: Path | None,
        overrides: Mapping[str, Any],
        frame_s: float,
        outputs: tuple[str, ...] | list[str],
        limits: ReloadLimits | None = None,
        timer: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = path
        self.overrides: dict[str, Any] = dict(overrides)
        self.frame_s = frame_s
        self.outputs = tuple(outputs)
        self.limits = limits if limits is not None else ReloadLimits()
        #: the clock of the loop's slices of loading (the daemon's)
        self.timer = timer
        #: reloads applied, and refused (the old parameters kept)
        self.applied = 0
        self.refused = 0
        self._requested = False
        self._thread: threading.Thread | None = None
        self._result: tuple[Config, Plant] | PendingPlant | BaseException | None = None
        self._lock = threading.Lock()
        self._switch = sys.getswitchinterval()
        self._queued = False
        self._devices: tuple[str, ...] | None = None
        self._child: subprocess.Popen[bytes] | None = None

    @property
    def in_progress(self) -> bool:
        return self._thread is not None

    def request(self) -> None:
        """Reload at the next frame boundary (async-signal safe: sets a flag)."""
        self._requested = True

    def poll(self, config: Config, plant: Plant) -> Reloaded | None:
        """At a frame boundary: start a requested reload, or take over a finished one (state from ``plant``)."""
        if self._requested:
            self._start(plant)
        if self._result is None:
            return None
        return self._finish(config, plant)

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the build in progress (if any) is done; True if none is left running."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    def close(self) -> None:
        """Stop a reload in progress (the daemon stops): kill its child, join it, restore the switch interval."""
        child = self._child
        if child is not None and child.poll() is None:
            child.kill()  # the thread then ends with a refusal
        if self._thread is not None:
            self._thread.join(timeout=10)
            self._thread = None
            sys.setswitchinterval(self._switch)

    def _start(self, plant: Plant) -> None:
        if self._thread is not None:
            if not self._queued:
                self._queued = True
                LOG.warning("reload: one is in progress; this request runs after it")
            return
        self._requested = False
        self._queued = False
        self._devices = tuple(d.name for d in plant.devices)  # the child builds the same devices
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(RELOAD_SWITCH_INTERVAL_S)
        self._thread = threading.Thread(target=self._build, name="auxhil-reload", daemon=True)
        self._thread.start()

    def _build(self) -> None:
        result: tuple[Config, Plant] | PendingPlant | BaseException = RuntimeError("the reload ended without a result")
        try:
            result = build_reload(
                self.path, self.overrides, self.frame_s, self.outputs, self._devices, self.limits, self._started, True
            )
            if not isinstance(result, PendingPlant):  # built here: the loop does not walk it in a young collection
                adopt_new_objects()
        # a refused file is an AuxhilError, but a hostile file may make any part of the build fail
        # (RecursionError, MemoryError, a bug): that is a refusal too, the daemon keeps its parameters
        # and must be able to reload again
        except Exception as err:
            result = err
        finally:
            with self._lock:
                self._result = result

    def _started(self, child: subprocess.Popen[bytes]) -> None:
        self._child = child

    def _load_slice(self, pending: PendingPlant) -> tuple[Config, Plant] | BaseException | None:
        """At a frame boundary: load pieces for ``LOAD_SLICE_S``; the checked result once all are, else None."""
        timer = self.timer
        try:
            if not pending.run(timer() + LOAD_SLICE_S, timer):
                return None
            accepted = accept_reload(*pending.result(), self.frame_s, self.outputs)
        except Exception as err:  # a damaged piece, a MemoryError, a file the daemon cannot take: a refusal
            return err
        adopt_new_objects()  # the next young collection between frames does not walk the new plant
        return accepted

    def _finish(self, config: Config, plant: Plant) -> Reloaded | None:
        with self._lock:
            result = self._result
        if isinstance(result, PendingPlant):  # loaded by the loop's thread, a slice per frame boundary
            result = self._load_slice(result)
            if result is None:
                return None
        with self._lock:
            self._result = None
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self._child = None
        sys.setswitchinterval(self._switch)
        if isinstance(result, BaseException):
            self.refused += 1
            text = str(result) if isinstance(result, AuxhilError) else f"{type(result).__name__}: {result}"
            LOG.error("reload refused, old parameters kept: %s", shorten(text))
            return None
        assert result is not None
        new_config, new_plant = result
        transfer_state(plant, new_plant)
        later = tuple(s for s in RESTART_SECTIONS if new_config.raw.get(s) != config.raw.get(s))
        self.applied += 1
        LOG.warning("reloaded parameters from %s", new_config.source)
        if later:
            LOG.warning("reload: changes in %s take effect after a restart", ", ".join(later))
        return Reloaded(new_config, new_plant, later)
