"""Faults in an offline replay: a scenario's ``faults:`` schedule played on the replayed plant and its frames.

``auxhil replay LOG --faults FILE`` takes a schedule in the scenario's
format (a YAML list, or a mapping with a ``faults:`` key such as a scenario
file); ``--fault NAME@AT_S[,until_s=S][,ARG=VALUE]...`` adds one entry inline
(repeatable, arguments as ``auxhil ctl fault --arg NAME=VALUE``)::

    auxhil replay drive.blf --csv out/ --fault belt.break@2.0
    auxhil replay drive.blf --out o.blf --fault bus.stop@1.0,until_s=1.5,message=SIM_Electrical

Both are checked before any log is read, with the same one-line refusals
(key path, range, did-you-mean) as a scenario.  In the replay:

* a plant fault changes the plant at its tick exactly as in ``simulate``:
  the same :class:`~auxhil.faults.FaultSession` and
  :class:`~auxhil.faults.SchedulePlayer` (tick ``k`` is time ``k h`` from the
  log's first frame, as ``signals.csv``'s ``time_s``);
* a ``bus.*`` fault acts on the simulator's frames that ``--out`` writes, through
  the :class:`~auxhil.bus.txfaults.TxFaults` of the replay's send scheduler, as
  in the daemon; without ``--out`` there are no frames and it is refused by
  name;
* every applied and cleared fault is an event (tick, time, source, arguments)
  in ``events.jsonl`` in the CSV folder, in ``simulate``'s format.

:class:`FaultRun` is all :func:`auxhil.replay.replay_log` sees: without a
schedule it builds nothing and :meth:`FaultRun.wrap` hands back the plant's own
``step`` (a replay without faults runs exactly the code it ran before); with
one, the wrapped step applies and expires faults before the steps of their ticks.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from auxhil.bus.codec import Codec
from auxhil.bus.txfaults import TxFaults
from auxhil.config import Config
from auxhil.errors import ConfigError
from auxhil.faults.catalogue import FaultError, lookup
from auxhil.faults.schedule import ScheduledFault, SchedulePlayer, parse_faults
from auxhil.faults.session import FaultEvent, FaultSession
from auxhil.plant.base import Fidelity
from auxhil.plant.plant import Plant, build_plant
from auxhil.safeyaml import load_file, load_text, quote

INLINE_FORM = "NAME@AT_S[,until_s=S][,ARG=VALUE]..."
#: ``Plant.step``
StepFn = Callable[[Mapping[str, float]], dict[str, float]]
#: no fault to play: the replay loop's comparison of its tick with this is never true
NO_FAULTS = math.inf


def load_schedule(path: Path) -> tuple[ScheduledFault, ...]:
    """The checked schedule of a YAML file: a list of entries, or a mapping with ``faults:`` (a scenario)."""
    raw = load_file(path)
    if isinstance(raw, Mapping):
        if "faults" not in raw:
            raise ConfigError(["faults: expected a list of {fault, at_s, until_s?, args?} (or a scenario with "
                               "faults:), but got a mapping without faults"], str(path))
        raw = raw["faults"]
    if raw is None:
        raw = []
    problems: list[str] = []
    schedule = parse_faults(raw, problems)
    if problems:
        raise ConfigError(problems, str(path))
    return schedule


def parse_inline(text: str) -> ScheduledFault:
    """One ``--fault NAME@AT_S[,until_s=S][,ARG=VALUE]...`` as a checked schedule entry."""
    flag = f"--fault {quote(text)}"
    head, *pairs = text.split(",")
    name, sep, at = head.partition("@")
    if not sep or not name.strip() or not at.strip():
        raise ConfigError([f"{flag}: expected {INLINE_FORM}, but got no @AT_S"])
    entry: dict[str, Any] = {"fault": name.strip(), "at_s": load_text(at, f"{flag} at_s")}
    args: dict[str, Any] = {}
    for pair in pairs:
        key, eq, text_value = (part.strip() for part in pair.partition("="))
        if not eq or not key:
            raise ConfigError([f"{flag}: expected {INLINE_FORM}, but got {quote(pair)} without KEY="])
        value = load_text(text_value, f"{flag} {key}")
        if key == "until_s":
            entry["until_s"] = value
        elif key in ("fault", "at_s"):
            raise ConfigError([f"{flag}: expected {key} once, before the arguments, but got {quote(pair)}"])
        else:
            args[key] = value
    if args:
        entry["args"] = args
    problems: list[str] = []
    schedule = parse_faults([entry], problems)
    if problems:
        raise ConfigError([f"{flag}: {problems[0].removeprefix('faults[0].')}"])
    return schedule[0]


def fault_schedule(path: Path | None, inline: Sequence[str]) -> tuple[ScheduledFault, ...]:
    """The file's schedule and the inline entries, sorted by ``at_s`` (empty when neither is given)."""
    entries = list(load_schedule(path)) if path is not None else []
    entries.extend(parse_inline(text) for text in inline)
    return tuple(sorted(entries, key=lambda e: e.at_s))


def check_schedule(schedule: Sequence[ScheduledFault], config: Config, fidelity: Fidelity,
                   frames: bool) -> None:
    """Refuse, before any log is read, what a replay of ``config`` cannot apply (a plant built to check it)."""
    if not schedule:
        return
    plant = build_plant(config, fidelity)
    FaultRun(plant, Codec.from_config(config, plant.output_names), schedule, frames)


class FaultRun:
    """The schedule's playback in one replay: call :meth:`at_boundary` before the step of :attr:`next_tick`.

    ``frames``: the replay writes the simulator's frames (``--out``), so bus faults
    have something to act on.  An empty schedule builds nothing and never has work.
    """

    def __init__(self, plant: Plant, codec: Codec, schedule: Sequence[ScheduledFault], frames: bool) -> None:
        #: the next tick at which a fault applies or expires (inf: none)
        self.next_tick: float = NO_FAULTS
        self.session: FaultSession | None = None
        self.player: SchedulePlayer | None = None
        if not schedule:
            return
        for i, entry in enumerate(schedule):
            if lookup(entry.fault).is_bus and not frames:
                raise FaultError(f"faults[{i}].fault: expected a plant fault (replay writes the simulator's "
                                 f"frames only with --out), but got {entry.fault!r}", f"faults[{i}].fault")
        self.session = FaultSession(plant, bus=TxFaults(codec.scheduler) if frames else None)
        self.player = SchedulePlayer(self.session, tuple(schedule))
        self.player.check()
        self.next_tick = self.player.next_tick

    def at_boundary(self) -> float:
        """Apply and expire what is due at the plant's coming tick; the next tick with work."""
        if self.player is None or self.session is None:
            return NO_FAULTS
        self.player.at_boundary()
        ends = [f.until_tick for f in self.session.active() if f.until_tick is not None]
        self.next_tick = min([self.player.next_tick, *ends]) if ends else self.player.next_tick
        return self.next_tick

    def wrap(self, step: StepFn) -> StepFn:
        """The plant's ``step`` with the faults applied at their ticks before it; ``step`` itself without faults."""
        if self.session is None:
            return step
        plant = self.session.plant

        def faulted_step(u: Mapping[str, float]) -> dict[str, float]:
            if plant.tick >= self.next_tick:
                self.at_boundary()
            return step(u)

        return faulted_step

    @property
    def events(self) -> tuple[FaultEvent, ...]:
        return tuple(self.session.events) if self.session is not None else ()

    def finish(self, csv_dir: str | Path | None) -> tuple[FaultEvent, ...]:
        """The events, also written to ``events.jsonl`` in ``csv_dir`` (empty without faults) when given."""
        if csv_dir is not None:
            write_events(self.events, Path(csv_dir) / "events.jsonl")
        return self.events


def write_events(events: Sequence[FaultEvent], path: Path) -> Path:
    """``events.jsonl``: one JSON object per applied or cleared fault, as ``simulate`` writes it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        for event in events:
            fh.write(json.dumps(event.as_json(), sort_keys=True) + "\n")
    return path
