"""One log file being written, so that it is always readable to its last complete record.

:class:`LogFile` wraps the python-can writer chosen by the file's extension
(:class:`can.Logger`, or :class:`can.SizedRotatingLogger` with ``max_bytes``)
and is driven by one thread (the recorder's writer, see
:mod:`auxhil.bus.recorder`):

* :meth:`LogFile.write` hands one frame to the python-can writer;
* :meth:`LogFile.commit` pushes what the writer buffered to the file (a BLF
  container is closed and the BLF header rewritten in place, so that a file
  cut off later still carries its start time) and remembers the file's size
  as the last *good* offset: everything up to it is whole records, and the
  frames written so far count as ``written``.

A write that fails (``EFBIG`` at a file size limit, ``ENOSPC`` on a full disk,
any ``OSError``) ends the recording: the file is truncated back to the last
good offset (so an ``.asc``, ``.csv``, ``.trc`` or ``.log`` never ends in a
half-written line, a ``.blf`` in a half-written container), the descriptor is
pointed at ``/dev/null`` (what python-can still has buffered goes nowhere,
and nothing lands in the file behind the truncation), one ERROR is logged,
and every later frame counts as ``unwritten``.  ``written`` is then exactly
what the file holds.  A frame the writer refuses for itself (not an
``OSError``) is counted in ``write_errors`` and skipped.

``.mf4`` is written as a crash-safe BLF spool beside the target
(:mod:`auxhil.bus.mf4spool`) and converted with asammdf at :meth:`close`.

A text log compressed with gzip (``.asc.gz``, ``.log.gz``, ``.csv.gz``,
``.trc.gz``) is written in whole gzip *members*, one per commit
(:class:`GzipMembers`; RFC 1952 lets a file hold many, ``zcat`` and
python-can read them as one stream): a kill -9 leaves complete members only,
readable to the last commit (~1 s), where one gzip stream cut off has no
trailer and ``zcat`` ends in "unexpected end of file".  With ``max_bytes``
python-can's rotating logger keeps its own single-stream files.
"""

from __future__ import annotations

import gzip
import io
import logging
import os
from pathlib import Path
from typing import Any

import can

from auxhil.bus import mf4spool
from auxhil.errors import LogError, MissingExtraError

LOG = logging.getLogger(__name__)


def _is_mf4(path: Path) -> bool:
    return path.suffix.lower() == ".mf4"


#: text formats written in gzip members (the inner suffix of ``NAME.asc.gz``): python-can's writer of each
GZIP_TEXT_WRITERS: dict[str, Any] = {
    ".asc": can.ASCWriter, ".log": can.CanutilsLogWriter, ".csv": can.CSVWriter, ".trc": can.TRCWriter,
}
#: gzip level of each member: 6, zlib's default trade of speed against size (a member per second of ~60 KB)
GZIP_LEVEL = 6


class GzipMembers(io.RawIOBase):
    """A ``.gz`` file written one whole gzip member per :meth:`commit` (see the module notes).

    What is written between two commits waits in memory (at most one commit interval of text).
    """

    def __init__(self, path: Path) -> None:
        super().__init__()
        self._raw = open(path, "wb")  # noqa: SIM115 - closed by close(), with the text writer on top
        self._pending = bytearray()

    def writable(self) -> bool:
        return True

    def write(self, data: Any) -> int:
        self._pending += data
        return len(data)

    def fileno(self) -> int:
        return self._raw.fileno()

    def commit(self) -> None:
        """What was written since the last commit as one complete member in the file."""
        if self._pending:
            self._raw.write(gzip.compress(bytes(self._pending), compresslevel=GZIP_LEVEL, mtime=0))
            self._pending.clear()
        self._raw.flush()

    def close(self) -> None:
        if self.closed:
            return
        try:
            self.commit()
        finally:
            self._raw.close()
            super().close()


def _gzip_writer(path: Path) -> Any | None:
    """python-can's writer of a gzip-compressed text log on :class:`GzipMembers`, None for other files."""
    suffixes = [x.lower() for x in path.suffixes[-2:]]
    if len(suffixes) != 2 or suffixes[1] != ".gz" or suffixes[0] not in GZIP_TEXT_WRITERS:
        return None
    text = io.TextIOWrapper(io.BufferedWriter(GzipMembers(path)), encoding="utf-8")
    return GZIP_TEXT_WRITERS[suffixes[0]](file=text)


class LogFile:
    """The log file at ``path`` (see the module notes); not thread-safe: one thread drives it."""

    def __init__(self, path: str | Path, max_bytes: int | None = None) -> None:
        self.path = Path(path)
        self.max_bytes = max_bytes
        #: frames that reached the file (as of the last commit)
        self.written = 0
        #: writes that failed (the first ``OSError`` ends the recording), frames the writer refused
        self.write_errors = 0
        #: frames handed over after a failed write (never in the file)
        self.unwritten = 0
        #: the first failed write (None while the recording is healthy)
        self.failure: str | None = None
        self._pending = 0
        self._good = 0
        self._good_of: int | None = None  # id() of the python-can writer the good offset belongs to
        self._closed = False
        self._mf4 = _is_mf4(self.path)
        self.file_path = mf4spool.spool_path(self.path) if self._mf4 else self.path
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self._mf4:
                if max_bytes:
                    raise LogError(
                        f"{self.path}: expected a format other than .mf4 with a size limit "
                        f"(--record-max-bytes), but got .mf4 and {max_bytes} bytes"
                    )
                mf4spool.require_asammdf()
                mf4spool.recover_leftover(self.path)
                self._writer: Any = can.BLFWriter(str(self.file_path))
            elif max_bytes:
                self._writer = can.SizedRotatingLogger(base_filename=str(self.path), max_bytes=int(max_bytes))
            else:
                self._writer = _gzip_writer(self.path) or can.Logger(str(self.path))
        except (ImportError, NotImplementedError) as err:  # python-can's MF4 support without asammdf
            raise MissingExtraError("asammdf", "mf4") from err
        except (OSError, ValueError) as err:
            raise LogError(
                f"{self.path}: expected a writable log file of a format python-can writes, but got {err}"
            ) from err

    @property
    def failed(self) -> bool:
        return self.failure is not None

    def _current(self) -> Any:
        """The python-can writer that owns the open file (a rotating logger wraps one)."""
        return getattr(self._writer, "writer", self._writer)

    def write(self, msg: can.Message) -> None:
        """Hand one frame to the writer (counted as written at the next commit)."""
        if self.failure is not None:
            self.unwritten += 1
            return
        try:
            self._writer.on_message_received(msg)
        except OSError as err:
            self._pending += 1  # its bytes may be partly in the file: cut off with the rest since the last commit
            self._fail(err)
            return
        except Exception as err:  # a frame the format cannot hold: skipped, the recording goes on
            self.write_errors += 1
            if self.write_errors == 1 or not self.write_errors % 1000:
                LOG.error("recording to %s: frame skipped (%d so far): %s", self.path, self.write_errors, err)
            return
        self._pending += 1

    def commit(self) -> None:
        """Push buffered frames into the file; the file's size becomes the last good offset."""
        if self.failure is not None or self._closed:
            return
        writer = self._current()
        file = getattr(writer, "file", None)
        if id(writer) != self._good_of:  # a new file (start, or rotated): its start is the good offset
            self._good_of = id(writer)
            self._good = 0
        try:
            if isinstance(writer, can.BLFWriter):
                self._commit_blf(writer)
            if file is not None and not file.closed:
                file.flush()
                members = getattr(getattr(file, "buffer", None), "raw", None)  # text -> buffered -> members
                if isinstance(members, GzipMembers):
                    members.commit()
                self._good = os.fstat(file.fileno()).st_size
        except Exception as err:  # OSError (a full disk), or a writer in a state it cannot flush from
            self._fail(err)
            return
        self.written += self._pending
        self._pending = 0

    @staticmethod
    def _commit_blf(writer: can.BLFWriter) -> None:
        """Close the open container (the whole buffer: no object straddles the cut) and rewrite the header."""
        file = writer.file
        if file.closed:
            return
        while writer._buffer_size > 0:
            writer._flush()
        if writer.start_timestamp is not None and file.seekable():
            end = file.tell()
            file.seek(0)
            writer._write_header(end)
            file.seek(end)

    def _fail(self, err: Exception) -> None:
        """The first failed write: cut the file back to its last good offset and stop writing to it."""
        self.write_errors += 1
        self.unwritten += self._pending
        self._pending = 0
        self.failure = f"{type(err).__name__}: {err}"
        file = getattr(self._current(), "file", None)
        try:
            fd = file.fileno() if file is not None else None
        except (OSError, ValueError):
            fd = None
        if fd is not None:
            try:
                os.ftruncate(fd, self._good)
            except OSError as trunc_err:
                LOG.warning("recording to %s: could not cut the file back to %d bytes: %s",
                            self.file_path, self._good, trunc_err)
            null = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(null, fd)  # the writer's buffers and its stop() go nowhere from now on
            finally:
                os.close(null)
        LOG.error(
            "recording to %s stopped: a write failed (%s); the file holds the first %d frames, "
            "the plant runs on",
            self.file_path, self.failure, self.written,
        )

    def close(self) -> None:
        """Commit and finish the file (idempotent); an ``.mf4`` is converted from its spool now."""
        if self._closed:
            return
        self.commit()
        self._closed = True
        try:
            self._writer.stop()
        except Exception as err:  # the recording is over: report, never raise into the daemon's stop
            if self.failure is None:
                self.write_errors += 1
                self.failure = f"{type(err).__name__}: {err}"
                LOG.error("recording to %s: finishing the file failed: %s", self.file_path, err)
        if self._mf4:
            self._convert()

    def _convert(self) -> None:
        try:
            frames = mf4spool.convert(self.file_path, self.path)
        except (OSError, LogError, MissingExtraError, ValueError) as err:
            LOG.error(
                "recording to %s: converting the spool %s failed (%s); the spool is kept "
                "(a BLF file; the next recording to %s converts it)",
                self.path, self.file_path, err, self.path.name,
            )
            return
        self.file_path.unlink(missing_ok=True)
        if frames != self.written:
            LOG.warning("recording to %s: %d frames converted, %d were written", self.path, frames, self.written)
        self.file_path = self.path
