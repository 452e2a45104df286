"""Reading recorded bus logs robustly: every format python-can reads, errors that say where.

:class:`LogSource` iterates the frames of one log (``.asc``, ``.blf``,
``.log`` candump, ``.trc``, ``.csv``, ``.mf4`` with the mf4 extra, and the
``.gz`` of the text formats).  A record python-can cannot parse raises a
:class:`~auxhil.errors.LogError` naming the file and the line (text formats)
or the byte offset and record number (binary formats).  With
``skip_bad=True`` the bad record is skipped, counted in :attr:`LogSource.skipped`
and described in :attr:`LogSource.issues`, and reading goes on:

* text formats: the reader is restarted on the same file with the header
  lines kept and the bad line left out (already read frames are not read
  again);
* BLF: reading resumes at the next object signature (``LOBJ``) after the
  bad one, so one corrupted container costs only the frames inside it;
* other binary formats: the rest of the file cannot be found again; the
  issue says so and the frames read so far are kept.

Frames whose timestamp is not finite are skipped and counted the same way.
"""

from __future__ import annotations

import gzip
import logging
import math
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import can
from can.io.blf import FILE_HEADER_SIZE
from can.io.player import MESSAGE_READERS

from auxhil.errors import LogError

LOG = logging.getLogger(__name__)

TEXT_SUFFIXES = (".asc", ".log", ".csv", ".trc")
#: a timestamp from this on (1973) is taken as absolute Unix time, an earlier one as relative to the start, s
ABSOLUTE_AFTER_S = 1e8
#: at most this many bad records are skipped in one file before it is refused whole
MAX_BAD_RECORDS = 10_000


def log_suffix(path: Path) -> str:
    """The format suffix of a log (``.asc`` for ``x.asc.gz``), lower case."""
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz" and len(suffixes) >= 2:
        return suffixes[-2]
    return suffixes[-1] if suffixes else ""


def _reader_class(suffix: str, path: Path) -> type:
    cls = MESSAGE_READERS.get(suffix)
    if cls is None:
        known = ", ".join(sorted(MESSAGE_READERS))
        raise LogError(f"{path}: expected a log format python-can reads ({known}), but got {suffix or 'no suffix'!r}")
    return cls


class _Lines:
    """A text file seen as lines: counts them, yields the header then jumps over bad lines."""

    def __init__(self, fh: IO[str], header: int, resume_after: int) -> None:
        self._fh = fh
        self._header = header
        self._resume_after = resume_after
        #: number of the line read last (1-based, in the file)
        self.line = 0

    def __iter__(self) -> _Lines:
        return self

    def __next__(self) -> str:
        while True:
            text = next(self._fh)
            self.line += 1
            if self.line <= self._header or self.line > self._resume_after:
                return text

    def readline(self) -> str:
        try:
            return next(self)
        except StopIteration:
            return ""

    @property
    def closed(self) -> bool:
        return self._fh.closed

    def close(self) -> None:
        self._fh.close()


class _Spliced:
    """A BLF file's header followed by the file from ``offset`` on (to resume after a bad object)."""

    def __init__(self, fh: IO[bytes], header: bytes, offset: int) -> None:
        self._fh = fh
        self._head = header
        self._pos = 0
        fh.seek(offset)
        self.offset = offset

    @property
    def closed(self) -> bool:
        return self._fh.closed

    def read(self, n: int = -1) -> bytes:
        out = b""
        if self._pos < len(self._head):
            take = self._head[self._pos :] if n < 0 else self._head[self._pos : self._pos + n]
            self._pos += len(take)
            out = take
            if n >= 0:
                n -= len(take)
        if n != 0:
            out += self._fh.read(n) if n > 0 else self._fh.read()
        return out

    def tell(self) -> int:
        """Position in the real file."""
        return self._fh.tell() if self._pos >= len(self._head) else self._pos

    def close(self) -> None:
        self._fh.close()


class LogSource:
    """The frames of one log file; see the module doc."""

    def __init__(self, path: str | Path, skip_bad: bool = False) -> None:
        self.path = Path(path)
        self.skip_bad = skip_bad
        #: bad records skipped
        self.skipped = 0
        #: where and why, one line per skipped record
        self.issues: list[str] = []
        #: frames yielded
        self.frames = 0
        #: when the measurement started, Unix time (an ASC header's date, else the first frame's absolute
        #: timestamp); None before the first frame or for a log with relative timestamps and no date
        self.start_s: float | None = None
        if not self.path.is_file():
            raise LogError(f"{self.path}: expected a log file, but it does not exist")
        self.suffix = log_suffix(self.path)
        self._cls = _reader_class(self.suffix, self.path)

    def __iter__(self) -> Iterator[can.Message]:
        if self.suffix in TEXT_SUFFIXES:
            return self._text()
        if self.suffix == ".blf" and not self.path.name.lower().endswith(".gz"):
            return self._blf()
        return self._other()

    # -- text ------------------------------------------------------------------

    def _open_text(self) -> IO[str]:
        if self.path.suffix.lower() == ".gz":
            return gzip.open(self.path, "rt", encoding="utf-8", errors="replace")
        return self.path.open("r", encoding="utf-8", errors="replace")

    def _text(self) -> Iterator[can.Message]:
        header = 0
        resume_after = 0
        first_seen = False
        while True:
            lines = _Lines(self._open_text(), header, resume_after)
            reader: Any = None
            try:
                reader = self._cls(lines)
                for msg in reader:
                    if not first_seen:
                        first_seen = True
                        header = max(header, lines.line - 1) if resume_after == 0 else header
                        self._start(reader, msg)
                    if self._good(msg, f"line {lines.line}"):
                        yield msg
                return
            except LogError:  # a record refused by _good, already one line
                raise
            except Exception as err:  # python-can raises ValueError, IndexError, KeyError, ... on a bad line
                where = f"{self.path}:{lines.line}"
                if not first_seen and resume_after == 0:
                    header = max(0, lines.line - 1)
                self._bad(where, err)
                if lines.line <= resume_after:  # no progress: give up on the file
                    raise LogError(f"{where}: expected a readable {self.suffix} record, but got {err}") from err
                resume_after = lines.line
            finally:
                if reader is not None:
                    reader.stop()
                else:
                    lines.close()

    # -- BLF -------------------------------------------------------------------

    def _blf(self) -> Iterator[can.Message]:
        with self.path.open("rb") as probe:
            head = probe.read(FILE_HEADER_SIZE)
        if head[:4] != b"LOGG":
            raise LogError(f"{self.path}: byte 0: expected a BLF file header ('LOGG'), but got {head[:4]!r}")
        if len(head) < FILE_HEADER_SIZE:  # python-can's reader would fail on its own struct
            raise LogError(
                f"{self.path}: byte {len(head)}: expected a BLF file header of {FILE_HEADER_SIZE} bytes, "
                f"but got a file of {len(head)} bytes"
            )
        header_size = struct.unpack_from("<I", head, 4)[0]
        with self.path.open("rb") as fh:
            header = fh.read(header_size)
        declared = struct.unpack_from("<Q", header, 16)[0] if len(header) >= 24 else 0  # file size field
        actual = self.path.stat().st_size
        if declared > max(actual, header_size):  # the writer's final header promises more than there is
            self._bad(f"{self.path}: byte {actual}", ValueError(f"truncated: the header says {declared} bytes"))
        offset = header_size
        count = 0
        failed_at = -1
        while True:
            stream = _Spliced(self.path.open("rb", buffering=1 << 16), header, offset)
            try:
                reader = self._cls(stream)
            except Exception as err:
                stream.close()
                raise LogError(f"{self.path}: byte 0: expected a BLF file header, but got {err}") from err
            try:
                for msg in reader:
                    count += 1
                    if self._good(msg, f"record {count}"):
                        self._start(reader, msg)
                        yield msg
                return
            except LogError:  # a record refused by _good, already one line
                raise
            except Exception as err:  # BLFParseError, zlib.error, struct.error
                pos = stream.tell()
                where = f"{self.path}: byte {pos} (after record {count})"
                if count != failed_at:  # a new bad region (objects straddle containers: one loss, several errors)
                    self._bad(where, err)
                failed_at = count
                nxt = self._next_object(pos)
                if nxt is None:
                    return
                offset = nxt
            finally:
                reader.stop()

    def _next_object(self, pos: int) -> int | None:
        """Offset of the next ``LOBJ`` signature after ``pos`` (the object that failed started before it)."""
        with self.path.open("rb") as fh:
            fh.seek(max(0, pos - 1))
            data = fh.read()
        i = data.find(b"LOBJ", 1)
        return None if i < 0 else max(0, pos - 1) + i

    # -- other binary formats --------------------------------------------------------

    def _other(self) -> Iterator[can.Message]:
        count = 0
        try:
            reader = can.LogReader(str(self.path))
        except ImportError as err:
            raise LogError(
                f"{self.path}: expected the mf4 extra to read {self.suffix} (pip install 'auxhil[mf4]')"
            ) from err
        except Exception as err:
            raise LogError(f"{self.path}: record 0: expected a readable {self.suffix} file, but got {err}") from err
        try:
            for msg in reader:
                count += 1
                if self._good(msg, f"record {count}"):
                    self._start(reader, msg)
                    yield msg
        except LogError:  # a record refused by _good, already one line
            raise
        except Exception as err:
            self._bad(f"{self.path}: record {count + 1} (the rest of the file cannot be read)", err)
        finally:
            reader.stop()

    # -- bookkeeping -----------------------------------------------------------

    def _start(self, reader: Any, first: can.Message) -> None:
        """:attr:`start_s` from the reader's header date (ASC) or the first frame."""
        if self.start_s is not None:
            return
        date = getattr(reader, "date", None)
        if isinstance(date, str) and date:
            try:  # the reader keeps the date without its weekday ("Sep 30 15:06:13.191 2017")
                self.start_s = float(can.ASCReader._datetime_to_timestamp(date))
                return
            except ValueError:
                pass
        if math.isfinite(first.timestamp) and first.timestamp >= ABSOLUTE_AFTER_S:
            self.start_s = first.timestamp

    def _good(self, msg: can.Message, where: str) -> bool:
        if not math.isfinite(msg.timestamp):
            self._bad(f"{self.path}: {where}", ValueError(f"non-finite timestamp {msg.timestamp!r}"))
            return False
        self.frames += 1
        return True

    def _bad(self, where: str, err: BaseException) -> None:
        if not self.skip_bad:
            raise LogError(f"{where}: expected a readable {self.suffix} record, but got {err}") from err
        self.skipped += 1
        self.issues.append(f"{where}: {err}")
        if self.skipped == 1 or self.skipped % 1000 == 0:
            LOG.warning("%s: skipped a bad record (%d so far): %s", where, self.skipped, err)
        if self.skipped > MAX_BAD_RECORDS:
            raise LogError(f"{self.path}: expected at most {MAX_BAD_RECORDS} bad records, but got more")
