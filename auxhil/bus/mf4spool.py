"""MF4 recordings through a crash-safe BLF spool, converted with asammdf when the recording ends.

python-can's ``MF4Writer`` keeps the whole measurement in asammdf's objects
until ``stop`` (memory grows with the recording, one ``extend`` per frame,
and a killed daemon leaves a 0-byte file).  auxhil therefore records an
``.mf4`` as a BLF file beside it, ``NAME.mf4.spool.blf``: append-only,
compressed containers, flushed (with its header) at least once a second by the
recorder, so memory stays flat and a kill -9 loses at most the last second.
The spool is a plain BLF file: python-can, ``auxhil replay`` and ``validate``
read it as it is.

:func:`convert` turns a spool into the MF4 file python-can's ``MF4Writer``
would have written (the same channel groups, read back by python-can's
``MF4Reader`` and asammdf), in chunks of :data:`CHUNK_FRAMES` frames (one
asammdf ``extend`` each), the measurement's start time being the first frame's.

A spool left by a run that was killed is converted by the next recording to the
same ``.mf4`` before it starts (:func:`recover_leftover`), into
``NAME.recovered.mf4`` (``NAME.recovered-2.mf4``, ... when that exists); by
hand, ``python -m can.logconvert NAME.mf4.spool.blf NAME.mf4`` does the same.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import logging
from collections.abc import Iterable, Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import can

from auxhil import lazymf4
from auxhil.errors import LogError, MissingExtraError
from auxhil.lazynumpy import np

LOG = logging.getLogger(__name__)

#: frames per asammdf ``extend`` when converting
CHUNK_FRAMES = 20_000
SPOOL_SUFFIX = ".spool.blf"


def spool_path(target: Path) -> Path:
    """``NAME.mf4.spool.blf`` beside ``NAME.mf4``."""
    return target.with_name(target.name + SPOOL_SUFFIX)


def require_asammdf() -> None:
    """Refuse an MF4 recording at its start when asammdf (the mf4 extra) is missing."""
    if importlib.util.find_spec("asammdf") is None:
        raise MissingExtraError("asammdf", "mf4")


def _mf4_module() -> Any:
    lazymf4.load_real()
    module = importlib.import_module("can.io.mf4")
    if getattr(module, "asammdf", None) is None:
        raise MissingExtraError("asammdf", "mf4")
    return module


class _Chunks:
    """Data and remote frames gathered into python-can's MF4 record arrays, ``CHUNK_FRAMES`` at a time."""

    def __init__(self, mf4: Any, writer: Any, start: float) -> None:
        self.mf4 = mf4
        self.writer = writer
        self.start = start
        self.frames = 0
        self._std = np.zeros(CHUNK_FRAMES, dtype=mf4.STD_DTYPE)
        self._std_t = np.zeros(CHUNK_FRAMES)
        self._rtr = np.zeros(CHUNK_FRAMES, dtype=mf4.RTR_DTYPE)
        self._rtr_t = np.zeros(CHUNK_FRAMES)
        self._n_std = 0
        self._n_rtr = 0

    def add(self, msg: can.Message) -> None:
        self.frames += 1
        channel = can.util.channel2int(msg.channel) or 0
        if not 0 <= channel <= 255:  # MF4's BusChannel is a byte; a channel named "bench-4702" has no number
            channel = 0
        if msg.is_error_frame:  # rare: python-can's own per-frame path
            self.writer.on_message_received(msg)
            return
        if msg.is_remote_frame:
            i = self._n_rtr
            row = self._rtr[i]
            row["CAN_RemoteFrame.BusChannel"] = channel
            row["CAN_RemoteFrame.ID"] = msg.arbitration_id
            row["CAN_RemoteFrame.IDE"] = int(msg.is_extended_id)
            row["CAN_RemoteFrame.Dir"] = 0 if msg.is_rx else 1
            row["CAN_RemoteFrame.DLC"] = msg.dlc
            self._rtr_t[i] = msg.timestamp - self.start
            self._n_rtr = i + 1
            if self._n_rtr == CHUNK_FRAMES:
                self.flush()
            return
        i = self._n_std
        row = self._std[i]
        data = bytes(msg.data)
        row["CAN_DataFrame.BusChannel"] = channel
        row["CAN_DataFrame.ID"] = msg.arbitration_id
        row["CAN_DataFrame.IDE"] = int(msg.is_extended_id)
        row["CAN_DataFrame.Dir"] = 0 if msg.is_rx else 1
        row["CAN_DataFrame.DataLength"] = len(data)
        row["CAN_DataFrame.DataBytes"][: len(data)] = np.frombuffer(data, dtype=np.uint8)
        row["CAN_DataFrame.DataBytes"][len(data):] = 0
        if msg.is_fd:
            row["CAN_DataFrame.DLC"] = can.util.len2dlc(msg.dlc)
            row["CAN_DataFrame.ESI"] = int(msg.error_state_indicator)
            row["CAN_DataFrame.BRS"] = int(msg.bitrate_switch)
            row["CAN_DataFrame.EDL"] = 1
        else:
            row["CAN_DataFrame.DLC"] = msg.dlc
            row["CAN_DataFrame.ESI"] = 0
            row["CAN_DataFrame.BRS"] = 0
            row["CAN_DataFrame.EDL"] = 0
        self._std_t[i] = msg.timestamp - self.start
        self._n_std = i + 1
        if self._n_std == CHUNK_FRAMES:
            self.flush()

    def flush(self) -> None:
        mdf = self.writer._mdf  # python-can's MF4Writer: group 0 data frames, 2 remote frames
        if self._n_std:
            n = self._n_std
            mdf.extend(0, [(self._std_t[:n].copy(), None), (self._std[:n].copy(), None)])
            self._n_std = 0
        if self._n_rtr:
            n = self._n_rtr
            mdf.extend(2, [(self._rtr_t[:n].copy(), None), (self._rtr[:n].copy(), None)])
            self._n_rtr = 0


def _frames(spool: Path) -> Iterator[can.Message]:
    """The spool's frames; a spool cut off by a kill ends at its last complete container."""
    reader = can.BLFReader(str(spool))
    try:
        yield from reader
    finally:
        reader.stop()


def write_mf4(frames: Iterable[can.Message], target: Path) -> int:
    """Write ``frames`` (in time order) to the MF4 file ``target``; returns how many.

    A write that fails (a full disk, a file size limit, a spool that cannot be read) leaves no
    ``target``: a half-written MF4 file is no recording, and the frames are still in the spool.
    """
    mf4 = _mf4_module()
    it = iter(frames)
    first = next(it, None)
    writer = mf4.MF4Writer(str(target))
    stopping = False
    try:
        frames_written = 0
        if first is not None:
            start = float(first.timestamp)
            writer._mdf.header.start_time = datetime.fromtimestamp(start)  # the measurement starts with its first frame
            writer._start_time = writer.last_timestamp = start
            chunks = _Chunks(mf4, writer, start)
            chunks.add(first)
            for msg in it:
                chunks.add(msg)
            chunks.flush()
            frames_written = chunks.frames
        stopping = True
        writer.stop()  # asammdf writes the file here
    except BaseException:
        if not stopping:
            with contextlib.suppress(Exception):
                writer.stop()
        target.unlink(missing_ok=True)
        raise
    return frames_written


def convert(spool: Path, target: Path) -> int:
    """Convert the BLF ``spool`` to the MF4 file ``target``; returns the frames converted."""
    try:
        return write_mf4(_frames(spool), target)
    except can.io.blf.BLFParseError as err:
        raise LogError(f"{spool}: expected a BLF spool of an MF4 recording, but got {err}") from err


def recover_leftover(target: Path) -> Path | None:
    """Convert the spool a killed run left for ``target`` to ``NAME.recovered.mf4``; None when there is none."""
    spool = spool_path(target)
    if not spool.exists():
        return None
    stem = target.name[: -len(target.suffix)]
    out = target.with_name(f"{stem}.recovered{target.suffix}")
    n = 2
    while out.exists():
        out = target.with_name(f"{stem}.recovered-{n}{target.suffix}")
        n += 1
    try:
        frames = convert(spool, out)
    except (OSError, LogError, ValueError) as err:
        kept = spool.with_name(spool.name + ".bad")
        spool.replace(kept)
        LOG.error("%s: could not convert the spool of an interrupted recording (%s); kept as %s", target, err, kept)
        return None
    spool.unlink()
    LOG.warning("%s: an interrupted recording's %d frames recovered to %s", target, frames, out)
    return out
