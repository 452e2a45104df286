"""Read, check and build a parameter file in a child process, under a memory and a time limit.

A reload must not let a hostile file touch the daemon, nor a heavy one take
the frame's time: parsing, checking and building the plant run in a fresh
interpreter (:func:`main` in a new ``python``: nothing of the daemon's state
is shared, the frame's interpreter and its GIL are not used) whose address
space is capped with ``RLIMIT_AS`` (:data:`CHECK_MEMORY_BYTES`), whose CPU
time with ``RLIMIT_CPU`` (:data:`CHECK_CPU_S`), and which is killed after
:data:`CHECK_TIMEOUT_S` on the wall clock.  The child drops a real-time
scheduling it inherited from the reload thread before it imports anything
(a real-time loop keeps its core); it may be niced (``nice``, default
:data:`CHILD_NICE`).

It hands back the checked :class:`~auxhil.config.Config` and, when asked for
the plant of a list of devices, the built :class:`~auxhil.plant.plant.Plant`
(:class:`Checked`), pickled in pieces (:mod:`auxhil.runtime.pieces`, so that
loading it never holds the daemon's interpreter for more than ~0.1 ms at a
time); the expensive parts of a build (the alternator's bridge map: 10 s for
a 200 x 50 map) happen there.  A plant the child cannot build as asked (a
device registered only in the daemon) or cannot pickle comes back as the
checked parameters alone, and the caller builds it.  Whatever goes wrong in
the child (a refusal, a MemoryError, a crash, a time-out) is one
:class:`~auxhil.errors.ConfigError` line in the parent.
"""

from __future__ import annotations

import copyreg
import math
import pickle
import resource
import signal
import subprocess
import sys
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auxhil.config import DEFAULT_CONFIG, Config, load_config
from auxhil.errors import AuxhilError, ConfigError
from auxhil.plant.plant import Plant, build_plant
from auxhil.runtime import pieces

#: address-space limit of the checking process, bytes (the interpreter with numpy needs ~0.5 GiB of it)
CHECK_MEMORY_BYTES = 2 * 1024**3
#: most CPU time a check and build may use, s (``RLIMIT_CPU``; the shipped file ~0.5 s, the child's start-up
#: ~1 s, a 200 x 50 alternator map ~10 s): a hostile file's endless work is stopped by this
CHECK_CPU_S = 60
#: longest a check and build may take on the wall clock, s: a child that waits (a FIFO that is never
#: written) or gets no CPU on a machine loaded many times over is stopped by this
CHECK_TIMEOUT_S = 600.0

#: niceness the child adds to the daemon's.  0: at normal priority on a machine at load 11-17 a nice-5 child
#: took twice as long for a 200 x 50 map (200 s) for 63 % of the frames skipped against 72 % at nice 0
#: (benchmarks/reload_bench.py --nices 0,5, medians of 3), and a plain reload took more than 30 s
CHILD_NICE = 0


def _child_command(nice: int) -> str:
    """The child's program: leave a real-time scheduling (of the reload thread) and be nice before the imports."""
    return (
        "import os\n"
        "try:\n"
        "    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))\n"
        "except (AttributeError, OSError):\n"
        "    pass\n"
        f"os.nice({int(nice)})\n"
        "from auxhil.runtime.isolated import main\n"
        "main()\n"
    )


@dataclass(frozen=True)
class Checked:
    """What the child hands back: the checked parameters and the plant built from them (or None)."""

    config: Config
    #: the hil plant of the devices asked for, built in the child; None: build it in the caller
    plant: Plant | None


def _mapping_proxy(data: dict[Any, Any]) -> types.MappingProxyType[Any, Any]:
    return types.MappingProxyType(data)


# the checked parameters hold read-only mappings; let them cross the process boundary
copyreg.pickle(types.MappingProxyType, lambda m: (_mapping_proxy, (dict(m),)))


def _built(config: Config, devices: tuple[str, ...] | None, frame_s: float | None) -> list[bytes] | None:
    """``(config, plant)`` in pieces, or None when ``devices`` were not asked for or are not what is built here
    (or the file changes the frame: the caller refuses it, no need to build)."""
    if devices is None or (frame_s is not None and config.runtime.frame_s != frame_s):
        return None
    plant = build_plant(config, "hil")
    if tuple(d.name for d in plant.devices) != devices:
        return None  # the daemon registered other devices than a fresh interpreter knows
    try:
        return pieces.dumps((config, plant))
    except (pickle.PicklingError, TypeError, AttributeError, RecursionError):
        return None  # a device holding something that does not pickle: the caller builds it


#: first byte of the child's answer: the pieces of ``(config, plant)`` follow (:func:`pieces.join`), or one pickle
#: of ``("config", config)`` or ``("error", line)``
_PIECES_TAG = b"P"
_PICKLE_TAG = b"K"


def _check_child(request: bytes) -> bytes:
    """The child's work: limit the address space, load, check and build.

    The built ``(config, plant)`` in pieces, or ``("config", config)`` or ``("error", line)`` (see _PIECES_TAG).
    """
    path, overrides, memory_bytes, cpu_s, devices, frame_s = pickle.loads(request)
    try:
        resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))  # SIGXCPU at the soft limit ends it
        config = load_config(path, overrides)
        built = _built(config, devices, frame_s)
        if built is not None:
            return _PIECES_TAG + pieces.join(built)
        reply: tuple[str, Any] = ("config", config)
    except AuxhilError as err:
        reply = ("error", str(err))
    except MemoryError:
        reply = ("error", f"expected a file that checks and builds within {memory_bytes >> 20} MiB, but it needs more")
    except Exception as err:  # a hostile file must not end in a traceback: one line, whatever it raised
        reply = ("error", f"expected a file that checks, but got {type(err).__name__}: {str(err)[:200]}")
    return _PICKLE_TAG + pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)


def check_isolated(
    path: Path | None,
    overrides: Mapping[str, Any],
    devices: tuple[str, ...] | None = None,
    *,
    timeout_s: float = CHECK_TIMEOUT_S,
    memory_bytes: int = CHECK_MEMORY_BYTES,
    cpu_s: int = CHECK_CPU_S,
    nice: int = CHILD_NICE,
    frame_s: float | None = None,
    started: Callable[[subprocess.Popen[bytes]], None] | None = None,
) -> Checked:
    """Load and check in a child process under the limits, and build the plant of ``devices`` there too.

    ``devices``: the names of the caller's plant's devices, in order (None: check only); ``frame_s``: build
    only a file that keeps this frame (None: any).  ``started`` is
    called with the child process once it runs (a caller that stops may kill it).  Any failure is a
    ConfigError.  The child is a fresh interpreter running :func:`main` (not a multiprocessing child, which
    would run the daemon's ``__main__`` again); the request goes in on stdin, the verdict comes back on stdout.
    """
    got = check_isolated_pending(path, overrides, devices, timeout_s=timeout_s, memory_bytes=memory_bytes,
                                 cpu_s=cpu_s, nice=nice, frame_s=frame_s, started=started)
    return Checked(*got.load()) if isinstance(got, PendingPlant) else got


def check_isolated_pending(
    path: Path | None,
    overrides: Mapping[str, Any],
    devices: tuple[str, ...] | None = None,
    *,
    timeout_s: float = CHECK_TIMEOUT_S,
    memory_bytes: int = CHECK_MEMORY_BYTES,
    cpu_s: int = CHECK_CPU_S,
    nice: int = CHILD_NICE,
    frame_s: float | None = None,
    started: Callable[[subprocess.Popen[bytes]], None] | None = None,
) -> Checked | PendingPlant:
    """:func:`check_isolated`, but a plant the child built comes back still in pieces, to load later."""
    source = str(path if path is not None else DEFAULT_CONFIG)
    request = pickle.dumps((path, dict(overrides), memory_bytes, cpu_s, devices, frame_s))
    try:
        proc = subprocess.Popen(
            [sys.executable, "-c", _child_command(nice)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )
    except OSError as err:
        raise ConfigError([f"expected to start the checking process, but got {err}"], source) from err
    with proc:
        if started is not None:
            started(proc)
        try:
            stdout, _ = proc.communicate(request, timeout=timeout_s)
        except subprocess.TimeoutExpired as err:
            proc.kill()
            proc.communicate()
            raise ConfigError(
                [f"expected the check to end within {timeout_s:g} s, but it did not (stopped)"], source
            ) from err
    if proc.returncode == -signal.SIGXCPU:
        raise ConfigError([f"expected the check to end within {cpu_s} s of CPU time, but it used more (stopped)"],
                          source)
    if proc.returncode == 0 and stdout[:1] == _PIECES_TAG:
        return PendingPlant(stdout, source)
    try:
        if stdout[:1] != _PICKLE_TAG:
            raise ValueError("no verdict")
        kind, value = pickle.loads(memoryview(stdout)[1:])
    except Exception as err:  # the child died before its verdict (killed, out of memory): its output is no pickle
        raise ConfigError(
            [f"expected the check to end with a verdict, but its process died (exit code {proc.returncode})"], source
        ) from err
    if kind == "error":
        raise ConfigError([value])
    return Checked(value, None)


class PendingPlant:
    """The ``(config, plant)`` the child built, still in pieces: :meth:`run` loads some, :meth:`result` gives it.

    Any failure of the load (a damaged piece, a MemoryError) is a ConfigError.
    """

    def __init__(self, answer: bytes, source: str) -> None:
        self.source = source
        try:
            self._loader = pieces.Loader(pieces.split(answer, 1))
        except Exception as err:  # a damaged answer: a refusal like any other
            raise self._error(err) from err

    def _error(self, err: BaseException) -> ConfigError:
        return ConfigError(
            [f"expected the built plant back from the checking process, but got {type(err).__name__}: {err}"],
            self.source,
        )

    @property
    def left(self) -> int:
        """Pieces not loaded yet."""
        return self._loader.left

    def run(self, until: float, now: Callable[[], float]) -> bool:
        """Load pieces (at least one) until ``now()`` reaches ``until``; True when all are loaded."""
        try:
            return self._loader.run(until, now)
        except Exception as err:  # whatever stops the load (MemoryError here, a damaged piece) is a refusal
            raise self._error(err) from err

    def result(self) -> tuple[Config, Plant]:
        try:
            config, plant = self._loader.result()
        except Exception as err:
            raise self._error(err) from err
        return config, plant

    def load(self) -> tuple[Config, Plant]:
        """Every piece now, and the result."""
        self.run(math.inf, _zero)
        return self.result()


def _zero() -> float:
    return 0.0


def load_config_isolated(
    path: Path | None,
    overrides: Mapping[str, Any],
    *,
    timeout_s: float = CHECK_TIMEOUT_S,
    memory_bytes: int = CHECK_MEMORY_BYTES,
    cpu_s: int = CHECK_CPU_S,
) -> Config:
    """:func:`auxhil.config.load_config` in a child process under the limits; any failure is a ConfigError."""
    return check_isolated(path, overrides, None, timeout_s=timeout_s, memory_bytes=memory_bytes, cpu_s=cpu_s).config


def main() -> None:
    """The child process: a request on stdin, the verdict on stdout (see :func:`load_config_isolated`)."""
    sys.stdout.buffer.write(_check_child(sys.stdin.buffer.read()))
