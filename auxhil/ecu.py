"""The emulated engine ECU (thesis 5.1, the MiL "modelled ECU").

:class:`EcuEmulator` turns a scenario's inputs into the command frames the
mapping's databases define, at their ``GenMsgCycleTime`` on the same integer
cycle grid the simulator uses, with the alive counters incrementing by one per
send.  It is pure: the caller gives the tick and gets frames back;
``auxhil ecu`` and the daemon's built-in ECU put them on a bus in real time,
and tests or ``auxhil replay`` use them offline.

Inputs the scenario does not name are sent at the parameter file's
``inputs`` values (what ``auxhil simulate`` uses for them).  A value outside
what its signal can carry is sent clamped to it; ``ac_torque_limit_nm`` of
null (no limit, infinity) is sent as the signal's maximum, which the DBC
documents as "no limit".
"""

from __future__ import annotations

import logging
import math

import can

from auxhil.bus.codec import Codec, TxMessage, frame_loads, frame_ns_of, make_frame
from auxhil.bus.codec import stagger as stagger_phases
from auxhil.scenario import Scenario

LOG = logging.getLogger(__name__)


class EcuEmulator:
    """Sends ``scenario.inputs_at(t)`` as the mapping's command frames.

    Each message goes out on its own ``GenMsgCycleTime`` grid; with
    ``stagger`` (the default) the grids start on the frames the simulator's
    own messages leave free (:func:`auxhil.bus.codec.stagger`), so that the
    cyclic frames do not fall on one frame; ``stagger=False`` starts every
    message at tick 0 (all of the scenario's inputs from t = 0).
    """

    def __init__(self, scenario: Scenario, codec: Codec, stagger: bool = True) -> None:
        self.scenario = scenario
        #: how long the scenario lasts, s
        self.duration_s: float = scenario.duration_s
        self._defaults = scenario.config.inputs.as_dict()
        self._series = list(scenario.inputs.items())
        self._tx: list[TxMessage] = []
        for rx in codec.command_messages:
            message = rx.message
            if not message.cycle_time:
                LOG.warning("%s has no GenMsgCycleTime: the emulated ECU sends it every frame", message.name)
            tx = TxMessage(message, rx.role, rx.alive, "command")
            for slot in rx.slots:
                tx.add(slot.signal, slot.name, slot.factor)
            self._tx.append(tx)
        if stagger:
            # spread over the frames the simulator's own messages leave free: a real ECU's COM stack
            # does not send its cyclic frames in one burst either (and a burst would set the worst frame)
            frame_s = scenario.config.runtime.frame_s
            busy = frame_loads([t.grid for t in codec.sent_messages], frame_s)
            for tx, phase in zip(self._tx, stagger_phases([t.grid.cycle_ns / 1e9 for t in self._tx], frame_s, busy)):
                tx.grid.phase_ticks = phase
        #: the command messages sent, in mapping order
        self.messages: tuple[str, ...] = tuple(t.message.name for t in self._tx)
        self._frame_s = -1.0
        self._frame_ns = 1

    def ticks(self, frame_s: float) -> int:
        """Number of frames the scenario lasts at ``frame_s``."""
        return max(1, round(self.duration_s / frame_s))

    def values_at(self, t: float) -> dict[str, float]:
        """Every input the ECU sends at time ``t``, in plant units (before quantisation)."""
        values = dict(self._defaults)
        for name, series in self._series:
            values[name] = series.at(t)
        return values

    def frames_due(self, tick: int, frame_s: float, timestamp: float | None = None) -> list[tuple[str, can.Message]]:
        """``(role, frame)`` for the command messages due at ``tick`` (time ``tick * frame_s``)."""
        if frame_s != self._frame_s:
            self._frame_s = frame_s
            self._frame_ns = frame_ns_of(frame_s)
        t = tick * frame_s
        ts = t if timestamp is None else timestamp
        due = [tx for tx in self._tx if tx.grid.due(tick, self._frame_ns)]
        if not due:
            return []
        values_in = self.values_at(t)
        out: list[tuple[str, can.Message]] = []
        for tx in due:
            values = tx.base.copy()
            for slot in tx.slots:
                v = values_in[slot.output] / slot.factor
                if math.isnan(v):
                    v = slot.last
                v = min(max(v, slot.lo), slot.hi)
                slot.last = v
                values[slot.pos] = v
            out.append((tx.role, make_frame(tx.message, tx.encode(values), ts)))
        return out

    def reset(self) -> None:
        """Start the send schedules again at tick 0."""
        for tx in self._tx:
            tx.grid.reset()
