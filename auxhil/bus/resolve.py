"""Resolution at start: the ``mapping:`` section against its databases, as frozen specs.

:func:`resolve` loads the databases the mapping names and looks every name
in it up, in them and in the plant's inputs and outputs.  Every missing or
mistyped name is listed in ONE :class:`~auxhil.errors.ConfigError`, with the
close matches as "did you mean".  What comes out (:class:`ResolvedMapping`)
is frozen: the received messages with their input slots (scaling, limits,
timeouts, fallbacks), the sent messages with what each signal carries, the
measured signals.  Nothing here touches a bus; the decoder and the encoder
are built from these specs and then only run.
"""

from __future__ import annotations

import difflib
import logging
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auxhil.bus import dbcstore
from auxhil.bus.e2e import E2ESpec
from auxhil.bus.e2ewire import resolve_e2e
from auxhil.bus.layout import frame_key, signal_limits
from auxhil.bus.ldfmap import LinCluster, lin_cluster
from auxhil.bus.mapping import ROLES, DiagnosticsMap, InputMap, MappingParams, OutputMessageMap, StatusMap
from auxhil.bus.units import check_units
from auxhil.errors import ConfigError
from auxhil.signals import INPUTS, OUTPUTS

LOG = logging.getLogger(__name__)

#: send period of a message that has no ``GenMsgCycleTime`` and no ``mapping.cycle_s``, s
DEFAULT_CYCLE_S = 0.1


@dataclass(frozen=True)
class InputSpec:
    """One plant input carried by a received message."""

    #: plant input name
    name: str
    #: message name
    message: str
    #: signal name in that message
    signal: str
    #: plant value = factor x decoded signal value
    factor: float
    #: the plant values the signal can carry within the input's physical range
    lo: float
    hi: float
    #: receive timeout, s
    timeout_s: float
    #: value after a timeout (and, with ``hold``, before the first frame), plant unit
    fallback: float
    #: keep the last value received after a timeout (LIN inputs and ``fallback: hold``)
    hold: bool
    #: position in :attr:`ResolvedMapping.inputs`; its timeout bit is ``1 << index``
    index: int

    @property
    def bit(self) -> int:
        """This input's bit in the timeout flags."""
        return 1 << self.index


@dataclass(frozen=True)
class RxSpec:
    """A message the simulator receives (one the ECU sends)."""

    #: cantools message
    message: Any
    #: bus role
    role: str
    #: alive-counter signal; None = none
    alive: str | None
    #: the inputs it carries, in :data:`auxhil.signals.INPUTS` order
    slots: tuple[InputSpec, ...]
    #: how often a sender (the emulated ECU, the test harness) sends it, s (:func:`send_period`);
    #: None = the database's cycle time
    period_s: float | None = None

    @property
    def key(self) -> int:
        """Its frame id with the extended bit (:func:`~auxhil.bus.layout.frame_key`)."""
        return frame_key(self.message.frame_id, self.message.is_extended_frame)


@dataclass(frozen=True)
class TxSignalSpec:
    """A signal of a sent message and what it carries."""

    #: signal name
    signal: str
    #: what the value source looks up: a plant output (or input) name, or a status field
    source: str
    #: plant value = factor x signal value
    factor: float
    #: what the signal can carry (physical)
    lo: float
    hi: float


@dataclass(frozen=True)
class TxSpec:
    """A cyclic message one side sends."""

    #: cantools message
    message: Any
    #: bus role
    role: str
    #: alive-counter signal; None = none
    alive: str | None
    #: the mapped signals (the others carry their static values)
    signals: tuple[TxSignalSpec, ...]
    #: send period, s (:func:`send_period`); None = the database's cycle time, else :data:`DEFAULT_CYCLE_S`
    period_s: float | None = None

    @property
    def cycle_s(self) -> float:
        """How often it is sent, s."""
        if self.period_s is not None:
            return self.period_s
        return (self.message.cycle_time or 0) / 1000.0 or DEFAULT_CYCLE_S


@dataclass(frozen=True)
class MeasuredSignal:
    """A resolved measured signal (``mapping.measured``)."""

    #: plant output it measures
    output: str
    #: bus role
    role: str
    #: cantools message
    message: Any
    #: signal name
    signal: str
    #: plant value = factor x decoded value
    factor: float


@dataclass(frozen=True)
class ResolvedMapping:
    """The mapping, resolved: every spec the bus parts are built from."""

    params: MappingParams
    database_paths: tuple[Path, ...]
    #: every message of the databases by name (the first database that has a name wins)
    databases: Mapping[str, Any]
    #: the messages the simulator receives, in the order of their first input
    commands: tuple[RxSpec, ...]
    #: every mapped input, in :data:`auxhil.signals.INPUTS` order
    inputs: tuple[InputSpec, ...]
    #: messages that carry plant outputs, in mapping order
    outputs: tuple[TxSpec, ...]
    #: the heartbeat; signal sources are :class:`~auxhil.bus.mapping.StatusMap` field names
    status: TxSpec | None
    #: the receive-path diagnostics; signal sources are :class:`~auxhil.bus.mapping.DiagnosticsMap` field names
    diagnostics: TxSpec | None
    measured: tuple[MeasuredSignal, ...]
    #: canonical outputs the mapping names but the plant lacks (their signals send static values)
    absent_outputs: tuple[str, ...]
    #: the LIN cluster of ``mapping.lin`` (None: none, LIN frames, if any, come from the databases)
    lin: LinCluster | None = None
    #: message name -> its E2E protection (``mapping.e2e``)
    e2e: Mapping[str, E2ESpec] = field(default_factory=dict)

    @property
    def roles(self) -> tuple[str, ...]:
        """The bus roles something is received or sent on, in :data:`~auxhil.bus.mapping.ROLES` order."""
        sent = self.outputs + tuple(t for t in (self.status, self.diagnostics) if t is not None)
        used = {rx.role for rx in self.commands} | {tx.role for tx in sent}
        return tuple(r for r in ROLES if r in used)


# -- databases -----------------------------------------------------------------


_DB_CACHE: dict[tuple[str, int, int, bool], Any] = {}
#: id of a database loaded not strictly -> names of its messages the strict check refuses
_INVALID: dict[int, frozenset[str]] = {}


def load_database(path: Path, strict: bool = False) -> Any:
    """``cantools.database.load_file``, cached while the file's size and mtime stay the same.

    ``strict=False`` loads the way ``cantools --no-strict`` does: overlapping
    signals or signals outside their message do not refuse the whole file
    (real OEM databases often have some in messages auxhil never touches);
    :func:`strict_problem` checks one message afterwards.
    """
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size, strict)
    db = _DB_CACHE.get(key)
    if db is None:
        db = dbcstore.load_file(path, strict=strict)  # parsed once, then kept between processes
        if len(_DB_CACHE) > 16:
            _DB_CACHE.clear()
            _INVALID.clear()
        _DB_CACHE[key] = db
        messages = getattr(db, "messages", None)
        if not strict and messages is not None:
            _INVALID[id(db)] = frozenset(m.name for m in messages if strict_problem(m) is not None)
    return db


def strict_problem(message: Any) -> str | None:
    """What cantools' strict check refuses in ``message`` (overlapping signals, signals outside it), or None."""
    try:
        message.refresh(strict=True)
    except Exception as err:  # cantools.database.errors.Error and the odd ValueError
        return str(err)
    return None


def near(name: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'A', 'B'?)`` for the close matches of ``name``, or an empty string."""
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


class _Databases:
    """Every message of the mapping's databases by name (first one wins), and by frame id."""

    def __init__(self, params: MappingParams, base_dir: Path, problems: list[str]) -> None:
        self.by_name: dict[str, Any] = {}
        #: frame key -> (database key path, message) of the first database that defines it
        self.by_key: dict[int, tuple[str, Any]] = {}
        self.paths: list[Path] = []
        self.strict = params.strict
        #: messages checked strictly (the ones the mapping uses), by name
        self.checked: set[str] = set()
        #: messages cantools' strict check refuses (loaded anyway, unless :attr:`strict`)
        self.invalid: frozenset[str] = frozenset()
        for i, rel in enumerate(params.databases):
            path = Path(rel)
            if not path.is_absolute():
                path = base_dir / path
            self.paths.append(path)
            self._load(path, f"mapping.databases[{i}]", problems)
        self.lin = lin_cluster(params.lin, base_dir, problems)
        if self.lin is not None:  # the LDF's frames join the messages by name
            self.paths.append(self.lin.path)
            for msg in self.lin.messages:
                self.by_name.setdefault(msg.name, msg)

    def _load(self, path: Path, key: str, problems: list[str]) -> None:
        if not path.is_file():
            problems.append(f"{key}: expected a database file, but got {str(path)!r}, which does not exist")
            return
        try:
            db = load_database(path, self.strict)
        except Exception as err:  # cantools raises many kinds on a bad file
            hint = " (mapping.strict is true; false loads it like cantools --no-strict)" if self.strict else ""
            problems.append(f"{key}: expected a database file cantools reads, but got {str(path)!r}: {err}{hint}")
            return
        messages = getattr(db, "messages", None)
        if messages is None:
            problems.append(f"{key}: expected a CAN database, but got {str(path)!r}, a diagnostics database")
            return
        self.invalid |= _INVALID.get(id(db), frozenset())
        twice: list[str] = []
        for msg in messages:
            self.by_name.setdefault(msg.name, msg)
            fkey = frame_key(msg.frame_id, msg.is_extended_frame)
            prev = self.by_key.setdefault(fkey, (key, msg))
            if prev[1] is not msg:
                twice.append(f"0x{msg.frame_id:X} ({msg.name}; {prev[1].name} in {prev[0]})")
        if twice:
            shown = ", ".join(twice[:5]) + (f" and {len(twice) - 5} more" if len(twice) > 5 else "")
            problems.append(
                f"{key}: expected frame ids no other database of the mapping defines, but {len(twice)} are "
                f"defined twice: {shown}"
            )

    def unchecked_invalid(self) -> int:
        """Messages outside the mapping that cantools' strict check would refuse (loaded anyway)."""
        return len(self.invalid - self.checked)

    def message(self, name: str, key: str, problems: list[str]) -> Any | None:
        """The message ``name``, checked strictly the first time the mapping uses it."""
        msg = self.by_name.get(name)
        if msg is None:
            problems.append(f"{key}: expected a message in the databases{near(name, self.by_name)}, but got {name!r}")
            return None
        if name not in self.checked:
            self.checked.add(name)
            bad = strict_problem(msg) if name in self.invalid else None
            if bad is not None:
                problems.append(f"{key}: expected a message whose signals fit without overlapping, but {name}: {bad}")
                return None
        return msg

    @staticmethod
    def signal(message: Any, name: str | None, key: str, problems: list[str]) -> bool:
        if name is None:
            return False
        names = [s.name for s in message.signals]
        if name not in names:
            problems.append(f"{key}: expected a signal of {message.name}{near(name, names)}, but got {name!r}")
            return False
        return True


# -- resolution ------------------------------------------------------------------


def _tx_signal(message: Any, signal: str, source: str, factor: float = 1.0) -> TxSignalSpec:
    lo, hi = signal_limits(message.get_signal_by_name(signal))
    return TxSignalSpec(signal, source, factor, lo, hi)


class _Resolver:
    """Collects the specs and the problems; each method resolves one part of the mapping."""

    def __init__(self, params: MappingParams, base_dir: Path, output_names: Sequence[str]) -> None:
        self.problems: list[str] = []
        self.params = params
        self.dbs = _Databases(params, base_dir, self.problems)
        self.outputs = set(output_names)
        #: message name -> (role, direction, key) of its first use
        self.used: dict[str, tuple[str, str, str]] = {}

    def claim(self, name: str, role: str, direction: str, key: str) -> bool:
        """Refuse one message on two roles or in both directions."""
        prev = self.used.setdefault(name, (role, direction, key))
        if prev[0] != role or prev[1] != direction:
            self.problems.append(
                f"{key}: expected {name} on one bus role in one direction, but {prev[2]} uses it "
                f"as {prev[1]} on {prev[0]!r} and this as {direction} on {role!r}"
            )
            return False
        return True

    def period(self, msg: Any) -> float:
        """The sending rule: ``mapping.cycle_s``, else ``GenMsgCycleTime``, else :data:`DEFAULT_CYCLE_S` (warned)."""
        given = self.params.cycle_s.get(msg.name)
        if given is not None:
            return float(given)
        if msg.cycle_time:
            return msg.cycle_time / 1000.0
        LOG.warning(
            "%s has no GenMsgCycleTime and mapping.cycle_s does not name it: sent every %g s",
            msg.name, DEFAULT_CYCLE_S,
        )
        return DEFAULT_CYCLE_S

    def cycle_names(self) -> None:
        for name in self.params.cycle_s:
            if name not in self.dbs.by_name:
                self.problems.append(
                    f"mapping.cycle_s.{name}: expected a message in the databases{near(name, self.dbs.by_name)}, "
                    f"but got {name!r}"
                )

    def units(self, key: str, message: Any, signal: str, plant_unit: str, factor: float) -> bool:
        """A unit that contradicts the plant signal's (see :mod:`auxhil.bus.units`) is a problem."""
        unit = message.get_signal_by_name(signal).unit
        verdict = check_units(unit, plant_unit, factor)
        if not verdict.ok:
            self.problems.append(
                f"{key}: expected {verdict.expected}, but {message.name}.{signal} is in {unit!r} with factor "
                f"{factor:g} (unit_ok: true on the row accepts it)"
            )
        return verdict.ok

    def output_name(self, name: str, key: str) -> bool:
        if name in self.outputs or name in OUTPUTS:
            return True
        self.problems.append(f"{key}: expected a plant output name{near(name, self.outputs)}, but got {name!r}")
        return False

    # -- inputs --

    def inputs(self, defaults: Mapping[str, float]) -> tuple[tuple[RxSpec, ...], tuple[InputSpec, ...]]:
        alive_of: dict[str, str | None] = {}
        role_of: dict[str, str] = {}
        by_message: dict[str, list[InputSpec]] = {}
        accepted: list[InputSpec] = []
        for name in INPUTS:
            imap = self.params.inputs.get(name)
            if imap is None:
                continue
            spec = self.input(name, imap, defaults[name], len(accepted))
            if spec is None:
                continue
            prev_alive = alive_of.setdefault(spec.message, imap.alive)
            if prev_alive != imap.alive:
                self.problems.append(
                    f"mapping.inputs.{name}.alive: expected the same alive signal as the other inputs of "
                    f"{spec.message} ({prev_alive!r}), but got {imap.alive!r}"
                )
                continue
            role_of.setdefault(spec.message, imap.bus)
            by_message.setdefault(spec.message, []).append(spec)
            accepted.append(spec)
        commands = tuple(
            RxSpec(self.dbs.by_name[m], role_of[m], alive_of[m], tuple(slots), self.period(self.dbs.by_name[m]))
            for m, slots in by_message.items()
        )
        return commands, tuple(accepted)

    def input(self, name: str, imap: InputMap, default: float, index: int) -> InputSpec | None:
        key = f"mapping.inputs.{name}"
        problems = self.problems
        msg = self.dbs.message(imap.message, f"{key}.message", problems)
        if msg is None:
            return None
        ok = self.dbs.signal(msg, imap.signal, f"{key}.signal", problems)
        if imap.alive is not None:
            ok = self.dbs.signal(msg, imap.alive, f"{key}.alive", problems) and ok
        ok = self.claim(msg.name, imap.bus, "an input", key) and ok
        timeout = imap.timeout_s
        if timeout is None and not msg.cycle_time:
            problems.append(f"{key}.timeout_s: expected a number since {msg.name} has no GenMsgCycleTime, but got null")
            ok = False
        if ok and not imap.unit_ok:
            ok = self.units(f"{key}.signal", msg, imap.signal, INPUTS[name].unit, imap.factor)
        if not ok:
            return None
        if timeout is None:
            timeout = self.params.timeout_cycles * msg.cycle_time / 1000.0
        lo, hi = signal_limits(msg.get_signal_by_name(imap.signal))
        lo, hi = sorted((lo * imap.factor, hi * imap.factor))
        phys = INPUTS[name]
        if max(lo, phys.minimum) > min(hi, phys.maximum):
            problems.append(
                f"{key}.signal: expected a signal whose range overlaps the physical range "
                f"[{phys.minimum}, {phys.maximum}] {phys.unit}, but {msg.name}.{imap.signal} x {imap.factor} "
                f"carries [{lo}, {hi}]"
            )
            return None
        hold = imap.fallback == "hold"
        fallback = default if imap.fallback is None or hold else imap.fallback
        # floats throughout: a decoded value is factor x signal value, clamped to [lo, hi], and the
        # decoder's inputs reach the plant as InRangeInputs (floats in range, not checked again)
        return InputSpec(name, msg.name, imap.signal, float(imap.factor), float(max(lo, phys.minimum)),
                         float(min(hi, phys.maximum)),
                         float(timeout), float(fallback), imap.bus == "lin" or hold, index)

    # -- sent messages --

    def output_message(self, mname: str, omap: OutputMessageMap) -> tuple[TxSpec | None, list[str]]:
        key = f"mapping.outputs.{mname}"
        msg = self.dbs.message(mname, key, self.problems)
        if msg is None:
            return None, []
        ok = self.claim(msg.name, omap.bus, "an output", key)
        if omap.alive is not None and not self.dbs.signal(msg, omap.alive, f"{key}.alive", self.problems):
            ok = False
        for sname, oname in omap.signals.items():
            ok = self.dbs.signal(msg, sname, f"{key}.signals.{sname}", self.problems) and ok
            ok = self.output_name(oname, f"{key}.signals.{sname}") and ok
            if ok and oname in OUTPUTS and not omap.unit_ok:
                ok = self.units(f"{key}.signals.{sname}", msg, sname, OUTPUTS[oname].unit,
                                omap.factors.get(sname, 1.0))
        if not ok:
            return None, []
        signals = tuple(
            _tx_signal(msg, s, o, omap.factors.get(s, 1.0)) for s, o in omap.signals.items() if o in self.outputs
        )
        absent = [o for o in omap.signals.values() if o not in self.outputs]
        return TxSpec(msg, omap.bus, omap.alive, signals, self.period(msg)), absent

    def runtime_message(self, kind: str, smap: StatusMap | DiagnosticsMap | None) -> TxSpec | None:
        """The status or diagnostics message: each mapped field of ``smap`` is a signal source."""
        if smap is None:
            return None
        key = f"mapping.{kind}"
        msg = self.dbs.message(smap.message, f"{key}.message", self.problems)
        if msg is None:
            return None
        ok = self.claim(msg.name, smap.bus, "an output", key)
        fields: dict[str, str] = {}
        for fname, sname in vars(smap).items():
            if fname in ("message", "bus") or sname is None:
                continue
            if not self.dbs.signal(msg, sname, f"{key}.{fname}", self.problems):
                ok = False
            elif fname != "alive":
                fields[fname] = sname
        if not ok:
            return None
        return TxSpec(msg, smap.bus, smap.alive, tuple(_tx_signal(msg, s, f) for f, s in fields.items()),
                      self.period(msg))

    def measured(self) -> tuple[MeasuredSignal, ...]:
        out: list[MeasuredSignal] = []
        for oname, mmap in self.params.measured.items():
            key = f"mapping.measured.{oname}"
            self.output_name(oname, key)
            msg = self.dbs.message(mmap.message, f"{key}.message", self.problems)
            if msg is None:
                continue
            if self.dbs.signal(msg, mmap.signal, f"{key}.signal", self.problems) and oname in self.outputs:
                out.append(MeasuredSignal(oname, mmap.bus, msg, mmap.signal, mmap.factor))
        return tuple(out)


def resolve(
    params: MappingParams,
    base_dir: Path,
    input_defaults: Mapping[str, float],
    output_names: Sequence[str],
    source: str | None = None,
) -> ResolvedMapping:
    """The mapping ``params`` resolved against its databases and the plant's ``output_names``.

    Relative database paths are taken from ``base_dir``; ``input_defaults``
    are the ``inputs`` section's values (the fallbacks).  Raises one
    :class:`~auxhil.errors.ConfigError` listing every problem.
    """
    r = _Resolver(params, base_dir, output_names)
    commands, inputs = r.inputs(input_defaults)
    outputs: list[TxSpec] = []
    absent: list[str] = []
    for mname, omap in params.outputs.items():
        tx, missing = r.output_message(mname, omap)
        if tx is not None:
            outputs.append(tx)
            absent.extend(missing)
    status = r.runtime_message("status", params.status)
    diagnostics = r.runtime_message("diagnostics", params.diagnostics)
    measured = r.measured()
    r.cycle_names()
    alive_of = {rx.message.name: rx.alive for rx in commands}
    alive_of.update((tx.message.name, tx.alive) for tx in (*outputs, status, diagnostics) if tx is not None)
    e2e = resolve_e2e(params.e2e, r.dbs.by_name, alive_of, r.problems)
    if r.problems:
        raise ConfigError(r.problems, source)
    invalid = r.dbs.unchecked_invalid()
    if invalid:
        LOG.warning(
            "%d messages of the databases that the mapping does not use have overlapping signals or signals "
            "outside the message (loaded like cantools --no-strict; mapping.strict: true refuses them)", invalid,
        )
    return ResolvedMapping(params, tuple(r.dbs.paths), dict(r.dbs.by_name), commands, inputs, tuple(outputs),
                           status, diagnostics, measured, tuple(absent), r.dbs.lin, e2e)


def base_dir_of(source: str) -> Path:
    """The folder relative paths of a parameter file are resolved in."""
    p = Path(source)
    if source.startswith("<") or not p.exists():
        return Path.cwd()
    return p.resolve().parent




def command_spec(rx: RxSpec) -> TxSpec:
    """The sender's view of a message the simulator receives: each input slot carries its plant input."""
    signals = tuple(_tx_signal(rx.message, s.signal, s.name, s.factor) for s in rx.slots)
    return TxSpec(rx.message, rx.role, rx.alive, signals, rx.period_s)
