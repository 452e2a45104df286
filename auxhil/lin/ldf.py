"""Read an LDF with ldfparser into the frozen specs of :mod:`auxhil.lin.spec`.

:func:`read_ldf` parses the file with ldfparser's grammar
(``ldfparser.parse_ldf_to_dict``) and builds an :class:`~auxhil.lin.spec.LdfSpec`
from it, checking every reference and range on the way: an unknown signal in a
frame, an unknown frame in a schedule table, an unknown node, overlapping
signals, a frame id outside 0x00..0x3B, an encoding wider than its signal.
All problems come in one :class:`~auxhil.errors.ConfigError`, one line each,
with the key path inside the LDF and the nearest name (difflib).  ldfparser
itself stops at the first bad reference; building from its parse tree is what
lets every problem be reported at once.  The parse tree of a file is stored
between processes (:mod:`auxhil.diskcache`, keyed by the file's bytes and the
installed ldfparser): parsing costs about 0.1 s of every start-up.  The frame codec of the specs equals
ldfparser's ``LinUnconditionalFrame.encode``/``decode`` (tested against it).

The seam to the bus layer
-------------------------
The bus layer's resolution step maps a DBC message's signals to plant inputs
and outputs once at start.  A LIN bus resolves the same way against an
``LdfSpec`` instead of a ``cantools.database.Database``:

* a mapping entry names ``message`` (a LIN frame name) and ``signal``; the
  resolution step turns every entry into a :class:`~auxhil.lin.spec.SignalRef`
  and adds ``LdfSpec.problems(refs)`` to its own list before it raises;
* where it needs cantools objects (bit layout, ranges, cycle time for the
  receive timeout), :func:`auxhil.lin.dbcview.as_messages` gives each frame as a
  ``cantools`` message with the frame id as its CAN id;
* a received frame is ``LdfSpec.frame_by_id(can_id)``; ``frame.decode_raw(data)``
  gives raw values and ``signal.number(raw)`` the plant's number (None when a
  logical value such as ``no_request`` carries no number: the input then
  behaves as the mapping's ``fallback`` says);
* a sent frame is ``frame.encode_raw({name: signal.raw_for(value)})``, signals
  not mapped going out at their initial value; the slave sends it only in
  answer to a header for a frame in ``LdfSpec.published_by(slave)``;
* the master runs ``LdfSpec.schedule_table(name).due(t_prev, t_now)`` each frame;
* the node configuration answers come from ``LdfSpec.slave(name)``
  (:mod:`auxhil.lin.diag`).
"""

from __future__ import annotations

import hashlib
import itertools
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from auxhil import diskcache
from auxhil.errors import ConfigError
from auxhil.lazyimport import lazy, origin
from auxhil.lin.protocol import MASTER_REQUEST_ID, SIGNAL_FRAME_IDS, SLAVE_RESPONSE_ID
from auxhil.lin.spec import (
    EncodingSpec,
    LdfSpec,
    LinFrameSpec,
    LinSignalSpec,
    LogicalEncoding,
    MasterSpec,
    PhysicalEncoding,
    ProductId,
    ScheduleSlot,
    ScheduleTableSpec,
    SlaveSpec,
    SlotKind,
    did_you_mean,
)

#: the stored parse trees' kind in :mod:`auxhil.diskcache`, and the installed ldfparser (part of their key)
_TREE_KIND = "ldf-tree"
_PARSER = f"{origin('ldfparser')}@{os.stat(origin('ldfparser')).st_mtime_ns}"
#: ldfparser and its grammar's lark (with jinja2 for its writer: ~0.1 s), executed when an LDF is parsed, not
#: when its stored parse tree is read
ldfparser: Any = lazy("ldfparser")
lark: Any = lazy("lark")

_Dict = Mapping[str, Any]


class _Problems(list[str]):
    def unknown(self, key: str, what: str, name: object, known: Mapping[str, object] | list[str]) -> None:
        names = list(known)
        self.append(f"{key}: expected {what}, but got {name!r}{did_you_mean(str(name), names)}")


def read_ldf(path: str | Path, *, pad_with_ones: bool = True) -> LdfSpec:
    """The LIN cluster an LDF describes; every problem of the file in one :class:`ConfigError`.

    ``pad_with_ones``: unused bits of a frame are sent recessive (1), as LIN
    tools send them; False sends them as 0 (ldfparser's default).
    """
    source = str(path)
    try:
        # ldfparser's parse tree of these bytes, stored between processes (parsing costs ~0.1 s of a start-up)
        key = f"{hashlib.sha256(Path(source).read_bytes()).hexdigest()}|{_PARSER}"
        tree = diskcache.load(_TREE_KIND, key)
        if not isinstance(tree, dict):
            tree = ldfparser.parse_ldf_to_dict(source, encoding="utf-8")
            diskcache.save(_TREE_KIND, key, tree)
    except OSError as err:
        raise ConfigError([f"expected a readable LDF file, but got {err.strerror or err}"], source) from err
    except (lark.LarkError, UnicodeDecodeError, ValueError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError([f"expected LDF syntax, but got {first}"], source) from err
    return build_ldf(tree, source, pad_with_ones=pad_with_ones)


def build_ldf(tree: _Dict, source: str, *, pad_with_ones: bool = True) -> LdfSpec:
    """The specs of an ldfparser parse tree (``parse_ldf_to_dict``), all problems in one error."""
    problems = _Problems()
    protocol = str(tree.get("protocol_version", ""))
    if not protocol.startswith(("1.", "2.", "ISO17987", "J2602")):
        problems.append(
            f"LIN_protocol_version: expected 1.3, 2.0, 2.1, 2.2, ISO17987 or J2602, but got {protocol!r}"
        )
    master, slave_names = _nodes(tree, problems)
    nodes = [master.name, *slave_names]
    encodings = _encodings(tree, problems)
    signals = _signals(tree, nodes, encodings, problems)
    frames = _frames(tree, signals, nodes, problems, pad_with_ones=pad_with_ones, protocol=protocol)
    slaves = _slaves(tree, slave_names, signals, frames, problems)
    tables = _schedule_tables(tree, frames, nodes, problems)
    if problems:
        raise ConfigError(problems, source)
    return LdfSpec(
        source=source,
        protocol_version=protocol,
        language_version=str(tree.get("language_version", protocol)),
        baudrate=int(tree.get("speed") or 19200),
        master=master,
        slaves=slaves,
        frames=tuple(frames.values()),
        schedule_tables=tables,
    )


def _nodes(tree: _Dict, problems: _Problems) -> tuple[MasterSpec, list[str]]:
    nodes = tree.get("nodes") or {}
    master = nodes.get("master")
    if not master:
        problems.append("Nodes.Master: expected a master node, but got none")
        return MasterSpec("", 0.0, 0.0), list(nodes.get("slaves", []))
    spec = MasterSpec(str(master["name"]), float(master["timebase"]), float(master["jitter"]))
    if not spec.timebase_s > 0:
        problems.append(f"Nodes.Master.{spec.name}: expected a time base > 0 ms, but got {spec.timebase_s * 1e3:g} ms")
    return spec, [str(s) for s in nodes.get("slaves", [])]


def _converter(key: str, value: _Dict, problems: _Problems) -> PhysicalEncoding | LogicalEncoding | None:
    kind = value.get("type")
    if kind == "physical":
        conv = PhysicalEncoding(
            int(value["min"]), int(value["max"]), float(value["scale"]), float(value["offset"]), value.get("unit") or ""
        )
        if conv.raw_min > conv.raw_max:
            problems.append(f"{key}: expected min <= max, but got {conv.raw_min} > {conv.raw_max}")
        return conv
    if kind == "logical":
        return LogicalEncoding(int(value["value"]), value.get("text"))
    problems.append(f"{key}: expected a physical_value or logical_value, but got {kind}_value (not supported)")
    return None


def _encodings(tree: _Dict, problems: _Problems) -> dict[str, EncodingSpec]:
    out: dict[str, EncodingSpec] = {}
    for enc in tree.get("signal_encoding_types", []):
        name = str(enc["name"])
        convs = [_converter(f"Signal_encoding_types.{name}[{i}]", v, problems) for i, v in enumerate(enc["values"])]
        out[name] = EncodingSpec(name, tuple(c for c in convs if c is not None))
    return out


def _representations(tree: _Dict, encodings: Mapping[str, EncodingSpec], known: list[str],
                     problems: _Problems) -> dict[str, EncodingSpec]:
    by_signal: dict[str, EncodingSpec] = {}
    for rep in tree.get("signal_representations", []):
        name = str(rep["encoding"])
        if name not in encodings:
            problems.unknown(f"Signal_representation.{name}", "an encoding of Signal_encoding_types", name, encodings)
            continue
        for sig in rep["signals"]:
            if sig not in known:
                problems.unknown(f"Signal_representation.{name}", "a signal of Signals", sig, known)
            by_signal[str(sig)] = encodings[name]
    return by_signal


def _check_signal(key: str, sig: LinSignalSpec, nodes: list[str], problems: _Problems) -> None:
    if not 1 <= sig.width <= 16:
        problems.append(f"{key}: expected a width of 1..16 bits, but got {sig.width} (byte arrays are not supported)")
        return
    if not 0 <= sig.init_value <= sig.raw_max:
        problems.append(f"{key}: expected an initial value in 0..{sig.raw_max}, but got {sig.init_value}")
    for node in (sig.publisher, *sig.subscribers):
        if node not in nodes:
            problems.unknown(key, "a node of Nodes", node, nodes)
    if sig.encoding is None:
        return
    for conv in sig.encoding.converters:
        high = conv.raw_max if isinstance(conv, PhysicalEncoding) else conv.raw
        low = conv.raw_min if isinstance(conv, PhysicalEncoding) else conv.raw
        if low < 0 or high > sig.raw_max:
            problems.append(
                f"{key}: expected encoding {sig.encoding.name} within 0..{sig.raw_max} ({sig.width} bits), "
                f"but got raw values {low}..{high}"
            )


def _signals(tree: _Dict, nodes: list[str], encodings: Mapping[str, EncodingSpec],
             problems: _Problems) -> dict[str, LinSignalSpec]:
    entries = list(tree.get("signals", []))
    names = [str(e["name"]) for e in entries]
    rep = _representations(tree, encodings, names, problems)
    out: dict[str, LinSignalSpec] = {}
    for entry in entries:
        name = str(entry["name"])
        init = entry["init_value"]
        if isinstance(init, list):
            problems.append(f"Signals.{name}: expected a scalar signal, but got a byte array (not supported)")
            continue
        sig = LinSignalSpec(
            name=name, start_bit=-1, width=int(entry["width"]), init_value=int(init),
            publisher=str(entry["publisher"]), subscribers=tuple(str(s) for s in entry.get("subscribers", [])),
            encoding=rep.get(name),
        )
        _check_signal(f"Signals.{name}", sig, nodes, problems)
        out[name] = sig
    return out


def _default_length(frame_id: int) -> int:
    """LIN 1.x/2.0 frames without a length: 2, 4 or 8 bytes by their id range."""
    return 2 if frame_id < 0x20 else 4 if frame_id < 0x30 else 8


def _frame_signals(key: str, frame: _Dict, length: int, signals: Mapping[str, LinSignalSpec],
                   publisher: str, problems: _Problems) -> list[LinSignalSpec]:
    placed: list[LinSignalSpec] = []
    for ref in frame["signals"]:
        name, offset = str(ref["signal"]), int(ref["offset"])
        sig = signals.get(name)
        if sig is None:
            problems.unknown(f"{key}.{name}", "a signal of Signals", name, signals)
            continue
        if sig.publisher != publisher:
            problems.append(f"{key}.{name}: expected a signal published by {publisher}, but got one of {sig.publisher}")
        if offset < 0 or offset + sig.width > 8 * length:
            last = offset + sig.width - 1
            problems.append(f"{key}.{name}: expected bits inside the {length}-byte frame, but got {offset}..{last}")
        placed.append(
            LinSignalSpec(name, offset, sig.width, sig.init_value, sig.publisher, sig.subscribers, sig.encoding)
        )
    placed.sort(key=lambda s: s.start_bit)
    for before, after in itertools.pairwise(placed):
        if after.start_bit < before.start_bit + before.width:
            problems.append(f"{key}.{after.name}: expected a start bit >= {before.start_bit + before.width} "
                            f"(after {before.name}), but got {after.start_bit}")
    return placed


def _frames(tree: _Dict, signals: Mapping[str, LinSignalSpec], nodes: list[str], problems: _Problems, *,
            pad_with_ones: bool, protocol: str) -> dict[str, LinFrameSpec]:
    out: dict[str, LinFrameSpec] = {}
    seen_ids: dict[int, str] = {}
    for frame in tree.get("frames", []):
        name, frame_id, publisher = str(frame["name"]), int(frame["frame_id"]), str(frame["publisher"])
        key = f"Frames.{name}"
        length = int(frame["length"]) if frame.get("length") is not None else _default_length(frame_id)
        if frame_id not in SIGNAL_FRAME_IDS:
            problems.append(f"{key}: expected a frame id in 0x00..0x3B, but got 0x{frame_id:02X}")
        elif frame_id in seen_ids:
            problems.append(f"{key}: expected a frame id of its own, but got 0x{frame_id:02X} of {seen_ids[frame_id]}")
        seen_ids.setdefault(frame_id, name)
        if not 1 <= length <= 8:
            problems.append(f"{key}: expected a length of 1..8 bytes, but got {length}")
            continue
        if publisher not in nodes:
            problems.unknown(key, "a node of Nodes as publisher", publisher, nodes)
        placed = _frame_signals(key, frame, length, signals, publisher, problems)
        out[name] = LinFrameSpec(name, frame_id, length, publisher, tuple(placed), pad_with_ones, protocol)
    return out


def _product_id(key: str, value: _Dict | None, problems: _Problems) -> ProductId:
    if not value:
        problems.append(f"{key}.product_id: expected supplier id, function id[, variant], but got none")
        return ProductId(0, 0, 0)
    pid = ProductId(int(value["supplier_id"]), int(value["function_id"]), int(value.get("variant") or 0))
    for field_name, top in (("supplier_id", 0x7FFF), ("function_id", 0xFFFF), ("variant", 0xFF)):
        if not 0 <= getattr(pid, field_name) <= top:
            problems.append(f"{key}.product_id.{field_name}: expected 0..0x{top:X}, but got {getattr(pid, field_name)}")
    return pid


def _slave(entry: _Dict, signals: Mapping[str, LinSignalSpec], frames: Mapping[str, LinFrameSpec],
           problems: _Problems) -> SlaveSpec:
    name = str(entry["name"])
    key = f"Node_attributes.{name}"
    nad = int(entry.get("configured_nad") or entry.get("initial_nad") or 0)
    if not 0x01 <= nad <= 0x7D:
        problems.append(f"{key}.configured_NAD: expected 0x01..0x7D, but got 0x{nad:02X}")
    response_error = entry.get("response_error")
    if response_error is not None and response_error not in signals:
        problems.unknown(f"{key}.response_error", "a signal of Signals", response_error, signals)
    faults = tuple(str(s) for s in entry.get("fault_state_signals", []) or [])
    for sig in faults:
        if sig not in signals:
            problems.unknown(f"{key}.fault_state_signals", "a signal of Signals", sig, signals)
    configurable = entry.get("configurable_frames") or []
    configurable = list(configurable) if not isinstance(configurable, Mapping) else list(configurable.keys())
    for frame in configurable:
        if frame not in frames:
            problems.unknown(f"{key}.configurable_frames", "a frame of Frames", frame, frames)
    return SlaveSpec(
        name=name, protocol=str(entry.get("lin_protocol", "")), configured_nad=nad,
        initial_nad=int(entry.get("initial_nad") or nad),
        product_id=_product_id(key, entry.get("product_id"), problems),
        response_error=response_error, fault_state_signals=faults,
        p2_min_s=float(entry.get("P2_min", 0.05)), st_min_s=float(entry.get("ST_min", 0.0)),
        n_as_timeout_s=float(entry.get("N_As_timeout", 1.0)), n_cr_timeout_s=float(entry.get("N_Cr_timeout", 1.0)),
        configurable_frames=tuple(str(f) for f in configurable),
    )


def _slaves(tree: _Dict, slave_names: list[str], signals: Mapping[str, LinSignalSpec],
            frames: Mapping[str, LinFrameSpec], problems: _Problems) -> tuple[SlaveSpec, ...]:
    out = []
    for entry in tree.get("node_attributes", []):
        if entry["name"] not in slave_names:
            problems.unknown(f"Node_attributes.{entry['name']}", "a slave of Nodes", entry["name"], slave_names)
            continue
        out.append(_slave(entry, signals, frames, problems))
    return tuple(out)


_COMMAND_SLOTS = {"master_request": (SlotKind.MASTER_REQUEST, MASTER_REQUEST_ID),
                  "slave_response": (SlotKind.SLAVE_RESPONSE, SLAVE_RESPONSE_ID)}


def _slot(key: str, entry: _Dict, frames: Mapping[str, LinFrameSpec], others: Mapping[str, SlotKind],
          event_ids: Mapping[str, int], problems: _Problems) -> ScheduleSlot | None:
    command, delay = entry["command"], float(entry["delay"])
    if not delay > 0:
        problems.append(f"{key}: expected a slot delay > 0 ms, but got {delay * 1e3:g} ms")
    kind = command["type"]
    if kind in _COMMAND_SLOTS:
        slot_kind, frame_id = _COMMAND_SLOTS[kind]
        return ScheduleSlot(slot_kind, "MasterReq" if frame_id == MASTER_REQUEST_ID else "SlaveResp", frame_id, delay)
    if kind != "frame":
        return ScheduleSlot(SlotKind.COMMAND, str(kind), None, delay)
    name = str(command["frame"])
    if name in frames:
        return ScheduleSlot(SlotKind.FRAME, name, frames[name].frame_id, delay)
    if name in others:
        return ScheduleSlot(others[name], name, event_ids.get(name), delay)
    problems.unknown(key, "a frame of Frames", name, [*frames, *others])
    return None


def _schedule_tables(tree: _Dict, frames: Mapping[str, LinFrameSpec], nodes: list[str],
                     problems: _Problems) -> tuple[ScheduleTableSpec, ...]:
    others: dict[str, SlotKind] = {}
    event_ids: dict[str, int] = {}
    for etf in tree.get("event_triggered_frames", []):
        others[str(etf["name"])] = SlotKind.EVENT_TRIGGERED
        event_ids[str(etf["name"])] = int(etf["frame_id"])
    for spf in tree.get("sporadic_frames", []):
        others[str(spf["name"])] = SlotKind.SPORADIC
    out = []
    for table in tree.get("schedule_tables", []):
        name = str(table["name"])
        slots = [_slot(f"Schedule_tables.{name}[{i}]", e, frames, others, event_ids, problems)
                 for i, e in enumerate(table["schedule"])]
        out.append(ScheduleTableSpec(name, tuple(s for s in slots if s is not None)))
    if not out:
        problems.append("Schedule_tables: expected at least one schedule table, but got none")
    return tuple(out)
