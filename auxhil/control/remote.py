"""The control server's process: the same server over a hub that mirrors the daemon's.

Started by :class:`~auxhil.control.link.ServerProcess` as
``python -m auxhil.control.remote SOCKET_FD BOARD_FD``.  It serves
:func:`~auxhil.control.server.make_app` (the same endpoints, checks, errors
and guard) over a :class:`RemoteHub`:

* the frame (``GET /signals``, the stream, ``current_inputs``) comes from the
  frame board in shared memory, always the latest one published;
* what is active, the events, the loop's status and the parameter values are
  the daemon's, as it last sent them (at most one frame old; a capture's
  progress at most 25 frames);
* a request is checked here completely, with the hub's own checks, against
  that mirror; only then it crosses the link, where the daemon checks it again
  (the state may have changed) and queues it for the next frame.  Its answer
  comes back after the frame that applied it was published.

The process ends when the link closes (the daemon stopped or died) or when
its parent is gone.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import os
import select
import socket
import sys
import threading
from collections.abc import Callable, Mapping
from concurrent.futures import Future, InvalidStateError
from typing import Any

from auxhil.control.board import FrameBoard
from auxhil.control.capture import Capture, CaptureSpec
from auxhil.control.errors import BusyError, ConflictError, ControlError
from auxhil.control.faults import FaultCatalogue, FaultEffect, FaultSpec
from auxhil.control.hub import ActiveView, Answer, Hub, Snapshot
from auxhil.control.link import recv, recv_rows, send
from auxhil.control.params import AppliedAt, ParamWriter, check_changes
from auxhil.control.server import ControlServer
from auxhil.control.stimuli import Stimulus

LOG = logging.getLogger(__name__)

#: how long a parameter write may take in the daemon (build and swap), s
PARAMS_TIMEOUT_S = 60.0
#: how long the rows of a done capture may take to come over, s
DATA_TIMEOUT_S = 30.0
#: how often the process looks whether its parent is still there, s
PARENT_CHECK_S = 1.0


class RemoteError(ControlError):
    """A refusal made in the daemon, with its status and body as they came over the link."""

    def __init__(self, status: int, body: dict[str, Any]) -> None:
        super().__init__(str(body.get("error")), body.get("path"), body.get("nearest"))
        self.status = status
        self._body = body

    def body(self) -> dict[str, Any]:
        return self._body


class _SpecCatalogue(FaultCatalogue):
    """The daemon's catalogue as far as checking a request goes (its effects live in the daemon)."""

    def __init__(self, specs: tuple[FaultSpec, ...]) -> None:
        self._specs = specs

    def specs(self) -> tuple[FaultSpec, ...]:
        return self._specs

    def effect(self, spec: FaultSpec, args: Mapping[str, float | str]) -> FaultEffect:
        return FaultEffect()


class _Params(ParamWriter):
    """The writable keys and their values as the daemon last sent them; writes go over the link."""

    def __init__(self, keys: list[str], values: dict[str, Any]) -> None:
        self._keys = frozenset(keys)
        self.current = values

    def keys(self) -> frozenset[str]:
        return self._keys

    def values(self) -> dict[str, Any]:
        return dict(self.current)

    def write(self, changes: Mapping[str, Any]) -> AppliedAt:
        raise NotImplementedError("a parameter write goes over the link (RemoteHub.write_params)")


class _CaptureMirror(Capture):
    """A capture of the daemon: its status as last sent; its rows fetched once it is done."""

    def __init__(self, status: dict[str, Any], fetch: Callable[[str], Any]) -> None:
        self.id = status["id"]
        self.current = status
        self._fetch = fetch
        self._rows: Any = None

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(self.current["columns"])

    def status(self) -> dict[str, Any]:
        return dict(self.current)

    def data(self) -> Any:
        if self.current["state"] != "done":
            raise ConflictError(f"capture {self.id}: expected a done capture, but it is {self.current['state']}",
                                path=self.id)
        if self._rows is None:
            self._rows = self._fetch(self.id)
        return self._rows


class RemoteHub(Hub):
    """The hub the server's process serves: a mirror of the daemon's, its commands sent over ``sock``."""

    def __init__(self, hello: Mapping[str, Any], board: FrameBoard, sock: socket.socket) -> None:
        params = hello["params"]
        super().__init__(hello["frame_s"], hello["output_names"], hello["defaults"],
                         catalogue=_SpecCatalogue(hello["specs"]),
                         params=None if params is None else _Params(*params), queue_size=hello["queue_size"])
        self.board = board
        self._sock = sock
        self._send_lock = threading.Lock()
        self._rids = itertools.count(1)
        self._waiting: dict[int, Future[Any]] = {}
        self._mirrors: dict[str, _CaptureMirror] = {}
        self._counters: dict[str, int] = {}

    # -- the mirror -----------------------------------------------------------------

    @property
    def snapshot(self) -> Snapshot | None:
        frame = self.board.read()
        if frame is None:
            return None
        self._counters = frame.counters
        return Snapshot(frame.tick, frame.time_s, frame.inputs, frame.outputs, self._status)

    @snapshot.setter
    def snapshot(self, value: Snapshot | None) -> None:
        """Nothing to set: the frame is the board's."""

    def update(self, message: tuple[Any, ...]) -> None:
        """One message from the daemon (the link's reading thread)."""
        kind = message[0]
        if kind in {"answer", "error"}:
            future = self._waiting.pop(message[1], None)
            # the caller may give up (cancel) at any moment, also between a check and the set
            with contextlib.suppress(InvalidStateError):
                if future is not None and kind == "answer":
                    future.set_result(message[2])
                elif future is not None:
                    future.set_exception(RemoteError(message[2], message[3]))
        elif kind == "view":
            _, overrides, stimuli, faults, captures = message
            mirrors = {}
            for status in captures:
                mirror = self._mirrors.get(status["id"]) or _CaptureMirror(status, self._rows)
                mirror.current = status
                mirrors[mirror.id] = mirror
            self._mirrors = mirrors
            self.view = ActiveView(overrides, stimuli, faults, tuple(mirrors.values()))
        elif kind == "events":
            for seq, event in message[1]:
                self.recent.append((seq, event))
        elif kind == "status":
            self._status = message[1]

    # -- requests: checked here, then sent ----------------------------------------------

    def submit(self, apply: Callable[[int, float, Mapping[str, float]], Answer], source: str = "api") -> Future[Answer]:
        """The hub's checks passed: what crosses the link is sent by the caller (see :meth:`_call`)."""
        return Future()

    def _request(self, message: tuple[Any, ...]) -> Future[Any]:
        rid = next(self._rids)
        future: Future[Any] = Future()
        self._waiting[rid] = future
        try:
            with self._send_lock:
                send(self._sock, (message[0], rid, *message[1:]))
        except OSError as err:
            self._waiting.pop(rid, None)
            raise BusyError(f"expected the daemon on the link, but got {err}", path="queue") from err
        future.add_done_callback(lambda f: self._cancelled(rid, f))
        return future

    def _cancelled(self, rid: int, future: Future[Any]) -> None:
        if future.cancelled():  # the caller gave up: the daemon drops it unless the loop took it already
            self._waiting.pop(rid, None)
            try:
                with self._send_lock:
                    send(self._sock, ("cancel", rid))
            except OSError:
                pass

    def _call(self, method: str, *args: Any) -> Future[Answer]:
        return self._request(("call", method, args))

    def override(self, name: Any, value: Any, source: str = "api") -> Future[Answer]:
        super().override(name, value, source)
        return self._call("override", name, value)

    def release(self, name: Any, source: str = "api") -> Future[Answer]:
        super().release(name, source)
        return self._call("release", name)

    def start_stimulus(self, stimulus: Stimulus, source: str = "api") -> Future[Answer]:
        return self._call("start_stimulus", stimulus)

    def stop_stimulus(self, sid: str, source: str = "api") -> Future[Answer]:
        super().stop_stimulus(sid, source)
        return self._call("stop_stimulus", sid)

    def inject(self, fault: Any, args: Any = None, duration_s: Any = None, source: str = "api") -> Future[Answer]:
        super().inject(fault, args, duration_s, source)
        return self._call("inject", fault, args, duration_s)

    def clear(self, fid: str, source: str = "api") -> Future[Answer]:
        super().clear(fid, source)
        return self._call("clear", fid)

    def start_capture(self, spec: CaptureSpec, source: str = "api") -> Future[Answer]:
        super().start_capture(spec, source)
        return self._call("start_capture", spec)

    def delete_capture(self, cid: str, source: str = "api") -> Future[Answer]:
        super().delete_capture(cid, source)
        return self._call("delete_capture", cid)

    def write_params(self, body: Any, source: str = "api") -> Answer:
        """Checked here; built and swapped in by the daemon (blocking: the server calls it in a worker thread)."""
        if self.params is None:
            return super().write_params(body, source)  # the hub's refusal
        check_changes(body, self.params.keys())
        answer, values = self._wait(self._request(("params", body)), PARAMS_TIMEOUT_S)
        assert isinstance(self.params, _Params)
        self.params.current = values
        return dict(answer)

    def _rows(self, cid: str) -> Any:
        return self._wait(self._request(("data", cid)), DATA_TIMEOUT_S)

    @staticmethod
    def _wait(future: Future[Any], timeout_s: float) -> Any:
        try:
            return future.result(timeout_s)
        except TimeoutError as err:
            future.cancel()
            raise BusyError(f"expected the daemon to answer within {timeout_s} s, but it did not",
                            path="queue") from err

    def status(self) -> dict[str, Any]:
        snap = self.snapshot
        view = self.view
        counters = self._counters
        return {
            "tick": None if snap is None else snap.tick,
            "time_s": None if snap is None else snap.time_s,
            "loop": dict(self._status),
            "control": {
                **{k: counters.get(k, 0) for k in ("frames", "commands", "rejected_full", "cancelled", "events",
                                                   "queued")},
                "queue_size": self.queue_size,
            },
            "overrides": dict(view.overrides),
            "stimuli": list(view.stimuli),
            "faults": list(view.faults),
            "captures": [c.status() for c in view.captures],
        }


def serve(sock: socket.socket, board_fd: int) -> int:
    """Run the server until the link closes; the exit status."""
    hello = recv(sock)
    if hello["cpus"]:
        try:
            os.sched_setaffinity(0, hello["cpus"])
        except (OSError, AttributeError) as err:
            LOG.warning("control: could not pin the server to CPUs %s: %s", list(hello["cpus"]), err)
    if hello["priority"] > 0:  # before the server's threads start (they inherit it); also the threads of imports
        try:
            for tid in os.listdir("/proc/self/task"):
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(hello["priority"]))
        except (OSError, AttributeError) as err:
            LOG.warning("control: the server stays at normal priority (SCHED_FIFO %s refused: %s)",
                        hello["priority"], err)
    board = FrameBoard(board_fd, hello["input_names"], hello["output_names"])
    hub = RemoteHub(hello, board, sock)
    try:
        server = ControlServer(hub, host=hello["host"], port=hello["port"], token=hello["token"],
                               allow_remote=hello["allow_remote"], allow_hosts=hello["allow_hosts"],
                               answer_timeout_s=hello["answer_timeout_s"], token_file=hello["token_file"])
        server.start()
    except ControlError as err:
        send(sock, ("failed", err.message, err.path))
        return 1
    send(sock, ("ready", server.port, server.token, server.url))
    parent = hello["parent"]
    try:
        while True:
            if not select.select([sock], [], [], PARENT_CHECK_S)[0]:
                if os.getppid() != parent:
                    break
                continue
            try:
                message = recv(sock)
                if message[0] == "rows":  # a capture's rows follow as raw bytes
                    message = ("answer", message[1], recv_rows(sock, message[2]))
            except (OSError, EOFError):
                break
            try:
                hub.update(message)
            except Exception:  # a defect in one message must not end the server
                LOG.exception("control: a message from the daemon failed")
    finally:
        server.stop()
    return 0


def main(argv: list[str]) -> int:
    sock = socket.socket(fileno=int(argv[1]))
    try:
        return serve(sock, int(argv[2]))
    except (OSError, EOFError):
        return 0  # the daemon went away while we started


if __name__ == "__main__":
    sys.exit(main(sys.argv))
