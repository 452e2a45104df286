"""Captures (XIL capture): chosen signals at frame rate into a ring buffer, with a start trigger.

A capture records ``tick``, ``time_s`` and its signals once per frame.
Without a trigger it triggers at its first frame.  With one it is *armed*:
it keeps the latest ``pre_s`` of samples in a ring and watches the trigger
signal; the first frame at which the signal has crossed the level (rising:
previous below the level, this one at or above it; falling: the mirror) is
the *trigger row*.  It then records ``post_s`` more (*triggered*) and is
*done*.  The rows are the pre-trigger samples (at most ``pre_s`` of them,
fewer if the trigger came sooner), the trigger row, the post-trigger rows.

Only :meth:`Capture.sample` runs in the frame loop; the data are read once
the capture is done (they no longer change then).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from auxhil.control.errors import ConflictError, MalformedRequestError, NotInstalledError, number, out_of_range, unknown
from auxhil.lazynumpy import np


def load_numpy() -> None:
    """numpy loaded now: a capture makes its buffers inside the frame, where numpy's first import would stall it."""
    np.empty(0)


Edge = Literal["rising", "falling"]
EDGES: tuple[Edge, ...] = ("rising", "falling")
CaptureState = Literal["armed", "triggered", "done"]

#: most values (rows x columns) one capture may hold: 40 MB of float64
MAX_VALUES = 5_000_000


@dataclass(frozen=True)
class Trigger:
    #: signal watched (an output, else an input)
    signal: str
    #: rising or falling through the level
    edge: Edge
    #: level, in the signal's unit
    level: float


@dataclass(frozen=True)
class CaptureSpec:
    """A checked capture request."""

    #: signals recorded (outputs by name; a name that is only an input records the input)
    signals: tuple[str, ...]
    #: samples kept before the trigger row
    pre_samples: int
    #: samples recorded after the trigger row
    post_samples: int
    #: None = trigger at the first frame
    trigger: Trigger | None

    def as_dict(self) -> dict[str, Any]:
        trig = None if self.trigger is None else {
            "signal": self.trigger.signal, "edge": self.trigger.edge, "level": self.trigger.level,
        }
        return {
            "signals": list(self.signals), "pre_samples": self.pre_samples,
            "post_samples": self.post_samples, "trigger": trig,
        }


def build_capture(body: Any, outputs: Sequence[str], inputs: Sequence[str], frame_s: float) -> CaptureSpec:
    """Check ``{"signals", "pre_s", "post_s", "trigger": {"signal", "edge", "level"} | null}``."""
    if not isinstance(body, Mapping):
        raise MalformedRequestError(f"body: expected a JSON object, but got {body!r}", path="body")
    fields = ("signals", "pre_s", "post_s", "trigger")
    for key in body:
        if key not in fields:
            raise unknown("capture fields", str(key), fields, path=str(key))
    known = list(outputs) + [n for n in inputs if n not in outputs]
    names = body.get("signals")
    if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
        raise MalformedRequestError(f"signals: expected a non-empty list of signal names, but got {names!r}", "signals")
    for i, n in enumerate(names):
        if n not in known:
            raise unknown("signals", n, known, path=f"signals[{i}]")
    pre_s = number("pre_s", body.get("pre_s", 0.0))
    post_s = number("post_s", body.get("post_s", 1.0))
    max_s = MAX_VALUES / (len(names) + 2) * frame_s
    for key, value in (("pre_s", pre_s), ("post_s", post_s)):
        if not 0.0 <= value <= max_s:
            raise out_of_range(key, value, 0.0, max_s, "s")
    pre, post = round(pre_s / frame_s), round(post_s / frame_s)
    if (pre + 1 + post) * (len(names) + 2) > MAX_VALUES:
        raise out_of_range("post_s", post_s, 0.0, max_s - pre_s, "s")
    return CaptureSpec(tuple(dict.fromkeys(names)), pre, post, _trigger(body.get("trigger"), known))


def _trigger(raw: Any, known: Sequence[str]) -> Trigger | None:
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise MalformedRequestError(f"trigger: expected a JSON object or null, but got {raw!r}", path="trigger")
    for key in raw:
        if key not in ("signal", "edge", "level"):
            raise unknown("trigger fields", str(key), ("signal", "edge", "level"), path=f"trigger.{key}")
    name = raw.get("signal")
    if not isinstance(name, str):
        raise MalformedRequestError(f"trigger.signal: expected a signal name, but got {name!r}", "trigger.signal")
    if name not in known:
        raise unknown("signals", name, known, path="trigger.signal")
    edge = raw.get("edge", "rising")
    if edge not in EDGES:
        raise MalformedRequestError(f"trigger.edge: expected rising or falling, but got {edge!r}", "trigger.edge")
    return Trigger(name, edge, number("trigger.level", raw.get("level")))


class Capture:
    """A running capture; :meth:`sample` is the frame loop's part."""

    def __init__(self, cid: str, spec: CaptureSpec, output_names: Sequence[str]) -> None:
        self.id = cid
        self.spec = spec
        outs = set(output_names)
        #: (True = from the outputs, name) per recorded signal
        self._getters = tuple((n in outs, n) for n in spec.signals)
        trig = spec.trigger
        self._trig = None if trig is None else (trig.signal in outs, trig.signal, trig.edge == "rising", trig.level)
        cols = 2 + len(spec.signals)
        self._pre = np.empty((spec.pre_samples, cols))
        self._pre_n = 0  # pre-trigger samples written so far (the ring index is this mod pre_samples)
        self._post = np.empty((spec.post_samples + 1, cols))
        self._post_n = 0
        self._prev = math.nan
        self.state: CaptureState = "armed"
        #: tick of the trigger row (None until triggered)
        self.trigger_tick: int | None = None
        self._data: np.ndarray | None = None

    def sample(self, tick: int, time_s: float, inputs: Mapping[str, float], outputs: Mapping[str, float]) -> None:
        """Book one frame (frame loop, after the plant step)."""
        row = [tick, time_s] + [outputs[n] if o else inputs.get(n, math.nan) for o, n in self._getters]
        if self.state == "armed":
            if not self._fired(inputs, outputs):
                if self.spec.pre_samples:
                    self._pre[self._pre_n % self.spec.pre_samples] = row
                    self._pre_n += 1
                return
            self.state = "triggered"
            self.trigger_tick = tick
        self._post[self._post_n] = row
        self._post_n += 1
        if self._post_n == len(self._post):
            self._finish()

    def _fired(self, inputs: Mapping[str, float], outputs: Mapping[str, float]) -> bool:
        trig = self._trig
        if trig is None:
            return True
        from_out, name, rising, level = trig
        v = outputs[name] if from_out else inputs.get(name, math.nan)
        prev, self._prev = self._prev, v
        if rising:
            return prev < level <= v
        return prev > level >= v

    def _finish(self) -> None:
        n = self.spec.pre_samples
        k = min(self._pre_n, n)
        if k:
            start = self._pre_n % n if self._pre_n >= n else 0
            pre = np.concatenate([self._pre[start:], self._pre[:start]]) if self._pre_n >= n else self._pre[:k]
        else:
            pre = self._pre[:0]
        self._data = np.concatenate([pre, self._post[: self._post_n]])
        self._pre = self._post = np.empty((0, 0))
        self.state = "done"

    # -- off the frame --------------------------------------------------------

    @property
    def columns(self) -> tuple[str, ...]:
        return ("tick", "time_s", *self.spec.signals)

    def status(self) -> dict[str, Any]:
        """State and progress (read from the server: values may be one frame old)."""
        spec = self.spec
        data = self._data
        pre_kept = min(self._pre_n, spec.pre_samples)
        if data is not None:
            progress = 1.0
            trigger_row: int | None = pre_kept
        elif self.state == "triggered":
            progress = self._post_n / (spec.post_samples + 1)
            trigger_row = pre_kept
        else:
            progress = 0.0
            trigger_row = None
        return {
            "id": self.id, "state": self.state, "progress": progress, **spec.as_dict(),
            "samples": None if data is None else len(data), "pre_kept": pre_kept,
            "trigger_tick": self.trigger_tick, "trigger_row": trigger_row, "columns": list(self.columns),
        }

    def data(self) -> np.ndarray:
        """The rows, once done (409 before)."""
        if self._data is None:
            raise ConflictError(f"capture {self.id}: expected a done capture, but it is {self.state}", path=self.id)
        return self._data

    def csv(self) -> bytes:
        """The rows as CSV: a header of the columns, ``tick`` as an integer."""
        data = self.data()
        buf = io.StringIO()
        buf.write(",".join(self.columns) + "\n")
        for row in data:
            buf.write(f"{int(row[0])}," + ",".join(f"{v:.10g}" for v in row[1:]) + "\n")
        return buf.getvalue().encode()

    def parquet(self) -> bytes:
        """The rows as a Parquet table (needs pyarrow, the ``parquet`` extra)."""
        data = self.data()
        try:
            import pyarrow as pa  # noqa: PLC0415  (the optional parquet extra)
            import pyarrow.parquet as pq  # noqa: PLC0415
        except ImportError as err:
            raise NotInstalledError(
                "expected the optional package 'pyarrow', but it is not installed: pip install 'auxhil[parquet]'"
            ) from err
        cols = {"tick": pa.array(data[:, 0].astype(np.int64))}
        for i, name in enumerate(self.columns[1:], start=1):
            cols[name] = pa.array(data[:, i])
        buf = io.BytesIO()
        pq.write_table(pa.table(cols), buf)
        return buf.getvalue()
