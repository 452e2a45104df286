"""The daemon's side of the control server's process: the frame board, the command link, the process itself.

The HTTP and WebSocket server runs in a process of its own
(:mod:`auxhil.control.remote`), so that it never holds the daemon's
interpreter lock while the frame wants it.  Between the two:

* the **frame board** (:class:`~auxhil.control.board.FrameBoard`, shared
  memory): the loop writes every frame into it (:meth:`Hub.end_frame`, in place of the snapshot);
  ``GET /signals``, the stream and the captures' triggers read it in the
  server's process without the daemon taking part;
* the **link** (a Unix socket pair, length-prefixed pickles): the server
  sends only requests it has checked completely (a bad request is refused in
  its own process and never crosses); the daemon's receiving thread turns each
  into a hub command (:meth:`Hub.override` and the others), which the loop
  applies when :meth:`Hub.begin_frame` drains the queue, as before.  The
  answers, what is active, the events and the loop's status go back through a
  sending thread: the loop only puts them on a queue.

The server's process ends when the daemon closes the link (its stop, or its
death: the kernel closes the socket).  When the server's process dies, the
receiving thread logs one ERROR and the plant runs on without it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import queue
import socket
import subprocess
import sys
import threading
from collections.abc import Mapping, Sequence
from concurrent.futures import Future
from typing import Any

from auxhil.control.board import FrameBoard
from auxhil.control.errors import ControlError
from auxhil.control.hub import Answer, Hub
from auxhil.lazynumpy import np
from auxhil.signals import INPUTS

LOG = logging.getLogger(__name__)

#: largest message on the link, bytes (a capture's rows: 40 MB at most, with room)
MAX_MESSAGE = 64 << 20
#: the hub commands the server may send (each checks its arguments again in the daemon)
COMMANDS = frozenset({"override", "release", "start_stimulus", "stop_stimulus", "inject", "clear",
                      "start_capture", "delete_capture"})
#: while a capture runs, its progress is sent this often, frames
CAPTURE_EVERY = 25


# -- the wire -------------------------------------------------------------------


def send(sock: socket.socket, message: Any) -> None:
    """One message: a 4-byte length, then its pickle."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    sock.sendall(len(data).to_bytes(4, "little") + data)


def send_rows(sock: socket.socket, rid: int, rows: np.ndarray) -> None:
    """A capture's rows: ``("rows", rid, shape)``, then their bytes straight from the array.

    No copy under the GIL (a 40 MB capture would hold it for milliseconds): ``sendall`` releases it
    while the kernel takes the bytes.
    """
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    send(sock, ("rows", rid, rows.shape))
    sock.sendall(rows.data.cast("B"))


def recv_rows(sock: socket.socket, shape: tuple[int, ...]) -> np.ndarray:
    """The bytes that follow a ``rows`` message, as the array."""
    n = int(np.prod(shape)) * 8
    return np.frombuffer(_exactly(sock, n), dtype=np.float64).reshape(shape)


def recv(sock: socket.socket) -> Any:
    """The next message; EOFError when the other side closed the link."""
    size = int.from_bytes(_exactly(sock, 4), "little")
    if size > MAX_MESSAGE:
        raise EOFError(f"link: expected a message of at most {MAX_MESSAGE} bytes, but got {size}")
    return pickle.loads(_exactly(sock, size))


def _exactly(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(min(n - len(buf), 1 << 20))
        if not chunk:
            raise EOFError("link closed")
        buf += chunk
    return bytes(buf)


def error_message(err: ControlError) -> tuple[int, dict[str, Any]]:
    """A refusal as it crosses the link: its status and its body."""
    return err.status, err.body()


# -- the loop's hub -----------------------------------------------------------------


class LinkedHub(Hub):
    """A :class:`Hub` whose frame goes to the server's process (when one is linked) instead of a snapshot."""

    link: ServerProcess | None = None

    def _publish(self, tick: int, time_s: float, inputs: Mapping[str, float], outputs: Mapping[str, float]) -> None:
        link = self.link
        if link is None:
            super()._publish(tick, time_s, inputs, outputs)
        else:
            link.after_frame(tick, time_s, inputs, outputs, self._status)


class ServerProcess:
    """The control server in a process of its own, over ``hub``.

    The arguments are :class:`~auxhil.control.server.ControlServer`'s; ``cpus``
    pins the whole process, ``priority`` > 0 runs it at SCHED_FIFO of that
    priority (below the frame's: the frame always preempts it, the machine's
    other work does not).  :meth:`start` waits until it listens (refused
    with the server's own one-line error: address taken, unreadable token).
    """

    def __init__(
        self,
        hub: LinkedHub,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        token_file: str | os.PathLike[str] | None = None,
        allow_remote: bool = False,
        allow_hosts: Sequence[str] = (),
        answer_timeout_s: float = 2.0,
        cpus: Sequence[int] = (),
        priority: int = 0,
    ) -> None:
        self.hub = hub
        self.options: dict[str, Any] = {
            "host": host, "port": port, "token": token, "token_file": None if token_file is None else str(token_file),
            "allow_remote": allow_remote, "allow_hosts": tuple(allow_hosts), "answer_timeout_s": answer_timeout_s,
            "cpus": tuple(cpus), "priority": priority,
        }
        self.host = host
        self.port = 0
        self.token = ""
        self.url = ""
        self.process: subprocess.Popen[bytes] | None = None
        self.board: FrameBoard | None = None
        self._sock: socket.socket | None = None
        self._out: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._threads: list[threading.Thread] = []
        self._pending: dict[int, Future[Answer]] = {}
        self._stopping = False
        #: messages the daemon took from the server's process (checked requests only)
        self.received = 0
        # what was last sent of the loop's state
        self._view: Any = None
        self._events = 0
        self._open = False  # a capture not done at the last push: its progress is sent on
        self._status: Mapping[str, Any] = {}

    @property
    def url_with_token(self) -> str:
        return f"{self.url}/?token={self.token}"

    @property
    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None and self.hub.link is self

    def start(self, timeout_s: float = 30.0) -> None:
        hub = self.hub
        inputs = tuple(dict.fromkeys([*INPUTS, *hub.defaults]))
        self.board = FrameBoard.create(inputs, hub.output_names,
                                       {k: float(v) for k, v in hub.defaults.items() if v is not None})
        ours, theirs = socket.socketpair()
        cmd = [sys.executable, "-m", "auxhil.control.remote", str(theirs.fileno()), str(self.board.fd)]
        self.process = subprocess.Popen(cmd, pass_fds=(theirs.fileno(), self.board.fd), stdin=subprocess.DEVNULL)
        theirs.close()
        self._sock = ours
        writer = hub.params
        hello = {
            **self.options, "parent": os.getpid(), "frame_s": hub.frame_s, "output_names": hub.output_names,
            "defaults": hub.defaults, "input_names": inputs, "queue_size": hub.queue_size,
            "specs": hub.catalogue.specs(),
            "params": None if writer is None else (sorted(writer.keys()), writer.values()),
        }
        try:
            send(ours, hello)
            ours.settimeout(timeout_s)
            reply = recv(ours)
        except (OSError, EOFError) as err:
            self.stop()
            raise ControlError(f"control: expected the server's process to start within {timeout_s} s, "
                               f"but got {err or 'a timeout'}") from err
        if reply[0] != "ready":
            self.stop()
            raise ControlError(reply[1], path=reply[2])
        _, self.port, self.token, self.url = reply
        ours.settimeout(None)
        self._view = None
        self._events = 0
        self._threads = [threading.Thread(target=self._receive, name="auxhil-control-in", daemon=True),
                         threading.Thread(target=self._send, name="auxhil-control-out", daemon=True)]
        for t in self._threads:
            t.start()
        self._status = hub._status
        self._push_state()
        self._out.put(("status", hub._status))
        hub.link = self

    def stop(self) -> None:
        """Close the link (the server's process ends on it) and wait for the process."""
        self._stopping = True
        if self.hub.link is self:
            self.hub.link = None
        self._out.put(None)
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.shutdown(socket.SHUT_RDWR)
        proc = self.process
        if proc is not None:
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for t in self._threads:
            t.join(5.0)
        self._threads = []
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        if self.board is not None:
            self.board.close()
            self.board = None

    # -- the loop's part: put, never wait --------------------------------------------

    def after_frame(self, tick: int, time_s: float, inputs: Mapping[str, float], outputs: Mapping[str, float],
                    status: Mapping[str, Any]) -> None:
        """The loop, after the plant step: the frame to the board; what changed to the sending thread."""
        hub = self.hub
        st = hub.stats
        board = self.board
        if board is not None:
            board.publish(tick, time_s, (st.frames, st.commands, st.rejected_full, st.cancelled, st.events,
                                         len(hub._queue)), inputs, outputs)
        if status is not self._status:
            self._status = status
            self._out.put(("status", status))
        if hub.view is not self._view or st.events != self._events or (
                (hub._sampling or self._open) and not tick % CAPTURE_EVERY):
            self._push_state()

    def _push_state(self) -> None:
        """What is active (with the captures' progress) and the new events."""
        hub = self.hub
        view = hub.view
        with hub._emit_lock:
            new = hub.stats.events - self._events
            events = list(hub.recent)[-new:] if new > 0 else []
            self._events = hub.stats.events
        captures = tuple(c.status() for c in view.captures)
        self._out.put(("view", view.overrides, view.stimuli, view.faults, captures))
        self._view = view
        self._open = any(c["state"] != "done" for c in captures)
        if events:
            self._out.put(("events", events))

    # -- the threads -----------------------------------------------------------------

    def _send(self) -> None:
        sock = self._sock
        assert sock is not None
        while True:
            message = self._out.get()
            if message is None:
                return
            try:
                if message[0] == "rows":
                    send_rows(sock, message[1], message[2])
                else:
                    send(sock, message)
            except OSError:
                return  # the receiving thread notices and says so

    def _receive(self) -> None:
        sock = self._sock
        assert sock is not None
        while True:
            try:
                message = recv(sock)
            except (OSError, EOFError, pickle.UnpicklingError):
                break
            self.received += 1
            try:
                self._handle(message)
            except Exception:
                LOG.exception("control: a request from the server's process failed")
        if self.hub.link is self:
            self.hub.link = None
        if not self._stopping:
            proc = self.process
            code = proc.poll() if proc is not None else None
            LOG.error("control: the server's process ended (exit code %s); the plant runs on without it", code)
        self._out.put(None)

    def _handle(self, message: tuple[Any, ...]) -> None:
        kind, rid = message[0], message[1]
        if kind == "call":
            method, args = message[2], message[3]
            if method not in COMMANDS:
                self._out.put(("error", rid, 400, {"error": f"expected a hub command, but got {method!r}",
                                                   "path": None, "nearest": None, "range": None}))
                return
            try:
                future: Future[Answer] = getattr(self.hub, method)(*args, source="api")
            except ControlError as err:
                self._out.put(("error", rid, *error_message(err)))
                return
            self._pending[rid] = future
            future.add_done_callback(lambda f: self._answered(rid, f))
        elif kind == "cancel":
            pending = self._pending.get(rid)
            if pending is not None:
                pending.cancel()
        elif kind == "params":
            threading.Thread(target=self._write_params, args=(rid, message[2]), name="auxhil-control-params",
                             daemon=True).start()
        elif kind == "data":
            try:
                rows = self.hub.capture(message[2]).data()
            except ControlError as err:
                self._out.put(("error", rid, *error_message(err)))
                return
            self._out.put(("rows", rid, rows))

    def _answered(self, rid: int, future: Future[Answer]) -> None:
        # the loop's thread, in end_frame (or this one if the future was done already)
        self._pending.pop(rid, None)
        if future.cancelled():
            return
        err = future.exception()
        if isinstance(err, ControlError):
            self._out.put(("error", rid, *error_message(err)))
        elif err is not None:
            self._out.put(("error", rid, 500, {"error": f"expected an answer, but got {err!r}", "path": None,
                                               "nearest": None, "range": None}))
        else:
            self._out.put(("answer", rid, future.result()))

    def _write_params(self, rid: int, body: Any) -> None:
        try:
            answer = self.hub.write_params(body)
        except ControlError as err:
            self._out.put(("error", rid, *error_message(err)))
            return
        except Exception as err:  # a defect: the client gets a 500 now rather than a 503 after the timeout
            LOG.exception("control: a parameter write failed")
            self._out.put(("error", rid, 500, {"error": f"expected a parameter write, but got {err!r}",
                                               "path": "params", "nearest": None, "range": None}))
            return
        writer = self.hub.params
        self._out.put(("answer", rid, (answer, None if writer is None else writer.values())))
