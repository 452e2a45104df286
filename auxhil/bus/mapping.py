"""The ``mapping:`` parameter section: which frame signal feeds which plant input.

The bus layer knows names only through this section.  It says

* which databases to load (``databases``: DBC, KCD, SYM, ARXML, anything
  ``cantools.database.load_file`` reads; paths relative to the parameter file
  that names them),
* for every plant input that comes from the bus: the message and signal, the
  bus role (``main`` or ``lin``, the optional second interface), a factor
  (plant value = factor x signal value, for a database in other units), the
  receive timeout, the message's alive-counter signal and the fallback value,
* for every message the simulator sends: its bus role, alive-counter signal
  and which plant output feeds which of its signals,
* the status heartbeat and diagnostics messages,
* ``measured``: signals of a recorded log that hold measured device outputs
  (``auxhil validate`` compares them with the simulation),
* optionally ``lin``: an LDF whose frames join the databases' messages, the
  slave node the simulator plays and the master's schedule table
  (:mod:`auxhil.bus.ldfmap`, :mod:`auxhil.bus.lin`), and ``e2e``: the AUTOSAR
  E2E protection per message (:mod:`auxhil.bus.e2ewire`).

These dataclasses only check what can be checked without the databases
(known plant input names, positive timeouts, ...).  Names inside the
databases and the plant's outputs are resolved by
:meth:`auxhil.bus.codec.Codec.from_config`, which lists every problem in one
:class:`~auxhil.errors.ConfigError`.

This module must not import :mod:`auxhil.config` at module level:
``auxhil.config`` imports it for ``CORE_SECTIONS``.
"""

from __future__ import annotations

import math
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from auxhil.params import ParameterError
from auxhil.signals import INPUTS

#: bus roles: the main CAN interface and the optional second (LIN) interface
Role = Literal["main", "lin"]
ROLES: tuple[str, ...] = ("main", "lin")


#: largest magnitude of a unit factor (plant value = factor x signal value), -: a unit conversion between a
#: database's unit and the plant's is 1e-3 (mA -> A), 1e3 (kW -> W), 0.1047 (rpm -> rad/s) or a sign; 1e6 covers
#: any SI prefix step a database uses (uA -> A), beyond it the "factor" is a mistake, not a unit
FACTOR_MAX = 1e6
#: longest receive timeout and E2E timeout, s: a sender silent for an hour is gone for any test run
TIMEOUT_MAX_S = 3600.0
#: most cycle times a receive timeout may span (``timeout_cycles``), -: 100 missed frames of a 10 ms message is
#: 1 s without a command, of a 1 s message 100 s; beyond it a lost sender is no longer noticed in a test
TIMEOUT_CYCLES_MAX = 100.0
#: send periods (``cycle_s``), s: 0.1 ms is about two classic frames at 1 Mbit/s (a faster period floods the
#: bus), 60 s is slower than any cyclic ECU message
CYCLE_MIN_S = 1e-4
CYCLE_MAX_S = 60.0


def _factor_problem(factor: object) -> str | None:
    """The problem with a unit factor, or None: a number in [-FACTOR_MAX, FACTOR_MAX] other than 0."""
    ok = isinstance(factor, int | float) and math.isfinite(factor) and factor != 0.0 and abs(factor) <= FACTOR_MAX
    return None if ok else f"expected a number in [{-FACTOR_MAX:g}, {FACTOR_MAX:g}] other than 0, but got {factor!r}"


def _check_factor(problems: list[tuple[str, str]], factor: float) -> None:
    problem = _factor_problem(factor)
    if problem is not None:
        problems.append(("factor", problem))


@dataclass(frozen=True)
class InputMap:
    """Where one plant input comes from."""

    #: message name in one of the databases
    message: str
    #: signal name in that message
    signal: str
    #: bus role the message arrives on: ``main`` or ``lin``
    bus: Role
    #: plant value = factor x decoded signal value (1.0 when the units agree), -; range [-1e6, 1e6], not 0
    factor: float
    #: receive timeout, s; null = ``mapping.timeout_cycles`` x the message's cycle time; range (0, 3600]
    timeout_s: float | None
    #: the message's alive-counter signal; null = the message has none
    alive: str | None
    #: value after a timeout, in the plant input's unit; null = the ``inputs`` section's value;
    #: ``hold`` = keep the last value received (still flagged as timed out); range: the input's physical range
    #: (:data:`auxhil.signals.INPUTS`, checked by :class:`MappingParams`)
    fallback: float | Literal["hold"] | None
    #: true = accept the signal's unit even where it contradicts the plant input's (``auxhil check``)
    unit_ok: bool = False

    def __post_init__(self) -> None:
        problems: list[tuple[str, str]] = []
        _check_factor(problems, self.factor)
        if self.timeout_s is not None and not (math.isfinite(self.timeout_s) and 0 < self.timeout_s <= TIMEOUT_MAX_S):
            problems.append(("timeout_s", f"expected a number in (0, {TIMEOUT_MAX_S:g}] s or null, but got "
                                          f"{self.timeout_s!r}"))
        if isinstance(self.fallback, float) and math.isnan(self.fallback):
            problems.append(("fallback", f"expected a number or null, but got {self.fallback!r}"))
        if problems:
            raise ParameterError(problems)


@dataclass(frozen=True)
class OutputMessageMap:
    """One message the simulator sends, keyed by its name in ``mapping.outputs``."""

    #: bus role to send it on: ``main`` or ``lin``
    bus: Role
    #: alive-counter signal, incremented by one per send; null = none
    alive: str | None
    #: database signal name -> plant output name
    signals: Mapping[str, str]
    #: database signal name -> factor (plant value = factor x signal value), -; absent = 1; range [-1e6, 1e6], not 0
    factors: Mapping[str, float]
    #: true = accept the signals' units even where they contradict the plant outputs' (``auxhil check``)
    unit_ok: bool = False

    def __post_init__(self) -> None:
        problems: list[tuple[str, str]] = []
        for name, factor in self.factors.items():
            problem = _factor_problem(factor)
            if problem is not None:
                problems.append((f"factors.{name}", problem))
            elif name not in self.signals:
                problems.append((f"factors.{name}", "expected a signal named in signals, but got an unmapped one"))
        if problems:
            raise ParameterError(problems)


@dataclass(frozen=True)
class StatusMap:
    """The ``SIM_Status`` heartbeat: signal names (null = not in the message)."""

    #: message name
    message: str
    #: bus role
    bus: Role
    #: alive counter signal
    alive: str | None
    #: overrun count signal (saturating)
    overruns: str | None
    #: worst frame compute time signal, us
    worst_compute_us: str | None
    #: device fault bits signal
    fault_flags: str | None
    #: input timeout bits signal (bit i = i-th mapped input in signals.INPUTS order)
    timeout_flags: str | None
    #: 1 = a received frame failed its E2E check since the previous heartbeat, or a protected message
    #: is in E2E timeout; null (or absent) = not in the message
    e2e_failed: str | None = None


@dataclass(frozen=True)
class DiagnosticsMap:
    """The receive-path diagnostics message: counters modulo the signal's range + 1."""

    #: message name
    message: str
    #: bus role
    bus: Role
    #: alive counter signal
    alive: str | None
    #: flag bits since the previous send: 1 input clamped, 2 output replaced, 4 malformed, 8 unknown id
    flags: str | None
    #: wrong length or undecodable frames
    malformed: str | None
    #: remote frames
    remote: str | None
    #: error frames
    error_frames: str | None
    #: CAN FD frames for a classic message
    fd_frames: str | None
    #: frames with an id no mapping subscribes
    unknown_ids: str | None
    #: decoded inputs clamped plus non-finite outputs replaced
    value_faults: str | None
    #: failed sends and bus errors the runtime reports
    bus_errors: str | None


@dataclass(frozen=True)
class MeasuredMap:
    """A measured device output in a recorded log (``auxhil validate``)."""

    #: message name
    message: str
    #: signal name
    signal: str
    #: bus role (for a log: which channel role it was recorded on; logs are read as ``main``)
    bus: Role
    #: plant value = factor x decoded signal value, -; range [-1e6, 1e6], not 0
    factor: float

    def __post_init__(self) -> None:
        problems: list[tuple[str, str]] = []
        _check_factor(problems, self.factor)
        if problems:
            raise ParameterError(problems)


@dataclass(frozen=True)
class LinMap:
    """The LIN cluster described by an LDF: which node the simulator plays, which schedule the master runs."""

    #: LDF file, relative to the parameter file that names it
    ldf: str
    #: the slave node the simulator is (it answers the headers of the frames this node publishes)
    node: str
    #: the schedule table the emulated master runs; null = the LDF's first
    schedule: str | None = None


@dataclass(frozen=True)
class MappingParams:
    """The whole ``mapping:`` section."""

    #: database files, relative to the parameter file that names them
    databases: tuple[str, ...]
    #: default receive timeout in cycle times of the input's message, -; range [1, 100]
    timeout_cycles: float
    #: plant input name -> where it comes from (inputs not named keep their defaults)
    inputs: Mapping[str, InputMap]
    #: message name -> what the simulator sends in it
    outputs: Mapping[str, OutputMessageMap]
    #: heartbeat; null = none
    status: StatusMap | None
    #: receive-path diagnostics; null = none
    diagnostics: DiagnosticsMap | None
    #: plant output name -> measured signal in a log
    measured: Mapping[str, MeasuredMap]
    #: message name -> send period, s, for any message a side sends (outputs, status, the emulated ECU's
    #: commands); a message not named here is sent at its database cycle time, or every 0.1 s (with a warning);
    #: range [0.0001, 60] s each
    cycle_s: Mapping[str, float] = field(default_factory=dict)
    #: true = load the databases strictly (cantools' default: overlapping signals anywhere refuse the file);
    #: false = like ``cantools --no-strict``, with only the messages the mapping uses checked strictly
    strict: bool = False
    #: the LIN cluster's LDF; its frames join the databases' messages by name; null (or absent) = none
    lin: LinMap | None = None
    #: message name -> its AUTOSAR E2E protection (``{profile: P05, data_id: 0x0201}``); absent = none
    e2e: Mapping[str, Mapping[str, Any]] = field(default_factory=lambda: types.MappingProxyType({}))

    def __post_init__(self) -> None:
        problems: list[tuple[str, str]] = []
        if not self.databases:
            problems.append(("databases", "expected at least one database file, but got an empty list"))
        if not (math.isfinite(self.timeout_cycles) and 1.0 <= self.timeout_cycles <= TIMEOUT_CYCLES_MAX):
            problems.append(("timeout_cycles", f"expected a number in [1, {TIMEOUT_CYCLES_MAX:g}], but got "
                                               f"{self.timeout_cycles!r}"))
        for name, period in self.cycle_s.items():
            if not (math.isfinite(period) and CYCLE_MIN_S <= period <= CYCLE_MAX_S):
                problems.append((f"cycle_s.{name}", f"expected a period in [{CYCLE_MIN_S:g}, {CYCLE_MAX_S:g}] s, "
                                                    f"but got {period!r}"))
        for name, imap in self.inputs.items():
            if name not in INPUTS or name == "alternator_lin_age_s":
                known = ", ".join(n for n in INPUTS if n != "alternator_lin_age_s")
                problems.append((f"inputs.{name}", f"expected a plant input name ({known}), but got an unknown name"))
                continue
            phys = INPUTS[name]
            fallback = imap.fallback
            if isinstance(fallback, int | float) and not phys.minimum <= fallback <= phys.maximum:
                problems.append((f"inputs.{name}.fallback", f"expected a number in [{phys.minimum:g}, "
                                 f"{phys.maximum:g}] {phys.unit} (the input's physical range), 'hold' or null, "
                                 f"but got {fallback!r}"))
        if problems:
            raise ParameterError(problems)
