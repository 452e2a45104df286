"""The control server: Starlette under uvicorn, in a background thread with its own event loop.

The daemon runs it in a process of its own over a mirror of its hub
(:mod:`auxhil.control.link`, :mod:`auxhil.control.remote`); in-process users
(``auxhil_bench``, a hub in a test) run it in a thread beside their loop.

:class:`ControlServer` serves a :class:`~auxhil.control.hub.Hub` over HTTP
and WebSocket.  It binds 127.0.0.1 by default (port 0 picks a free port,
:attr:`ControlServer.port` is the one bound), a non-loopback address only
with ``allow_remote``.  Every route is behind :class:`~auxhil.control.security.Guard`.
Requests are checked completely in the server's thread; only checked
commands reach the hub's queue, so a bad request never touches the frame.

Endpoints (JSON; docs/control.md has the bodies)::

    GET    /                                the dashboard (static/index.html; static/ under /static)
    GET    /api/v1/meta                     every input and output: unit, range, description
    GET    /api/v1/signals                  tick, time_s, inputs, outputs
    GET    /api/v1/status                   loop status, hub counters, everything active
    PUT    /api/v1/overrides/NAME {"value"} hold an input          -> {"applied_tick"}
    DELETE /api/v1/overrides/NAME           release it             -> {"applied_tick"}
    GET    /api/v1/params                   the writable dotted keys and their current values
    PUT    /api/v1/params {"key": v, ...}   parameter write        -> {"applied_tick"} once built
    GET    /api/v1/faults                   catalogue and active faults
    POST   /api/v1/faults {"fault", "args", "duration_s"}          -> {"id", "applied_tick"}
    DELETE /api/v1/faults/ID                                       -> {"applied_tick"}
    GET    /api/v1/stimuli                  active stimuli
    POST   /api/v1/stimuli {"signal", "kind", "args", "duration_s"} -> {"id", "applied_tick"}
    DELETE /api/v1/stimuli/ID                                      -> {"applied_tick"}
    GET    /api/v1/captures                 every capture's status
    POST   /api/v1/captures {"signals", "pre_s", "post_s", "trigger"} -> {"id", "applied_tick"}
    GET    /api/v1/captures/ID              state, progress, trigger row
    GET    /api/v1/captures/ID/data.csv     the rows (when done)
    GET    /api/v1/captures/ID/data.parquet the rows (when done; pyarrow)
    DELETE /api/v1/captures/ID
    GET    /api/v1/events?since=N           the latest events after sequence number N
    WS     /api/v1/stream?signals=a,b&rate_hz=50   {"tick", "time_s", "values"} at rate_hz
"""

from __future__ import annotations

import asyncio
import contextlib
import difflib
import json
import logging
import math
import os
import socket
import threading
import time
from collections.abc import Awaitable, Callable, Iterable
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import uvicorn
from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from auxhil.control.capture import build_capture
from auxhil.control.errors import (
    BusyError,
    ControlError,
    MalformedRequestError,
    OutOfRangeError,
    UnknownNameError,
    unknown,
)
from auxhil.control.events import jsonable
from auxhil.control.fastjson import frame_message, quoted, signals_answer
from auxhil.control.hub import Answer, Hub
from auxhil.control.security import Guard, is_loopback, new_token, read_token
from auxhil.control.stimuli import build_stimulus
from auxhil.signals import INPUTS, OUTPUTS

LOG = logging.getLogger(__name__)

#: largest request body taken, bytes
MAX_BODY = 1 << 20
#: highest stream rate, Hz
MAX_RATE_HZ = 1000.0

Handler = Callable[[Request], Awaitable[Any]]

#: the dashboard's files: index.html, its modules and the vendored plot library
STATIC = Path(__file__).resolve().parent / "static"
#: the dashboard loads only its own files and talks only to its own server
PAGE_POLICY = ("default-src 'self'; connect-src 'self'; img-src 'self' data: blob:; "
               "style-src 'self' 'unsafe-inline'; frame-ancestors 'none'")


class _Api:
    """The endpoints over one hub."""

    def __init__(self, hub: Hub, answer_timeout_s: float) -> None:
        self.hub = hub
        self.timeout_s = answer_timeout_s

    def request_tick(self) -> int | None:
        """The tick of the last frame published when a request arrived (None before the first frame)."""
        snap = self.hub.snapshot
        return None if snap is None else snap.tick

    async def answer(self, future: Future[Answer], request_tick: int | None) -> Answer:
        """The loop's answer to a queued command, with ``request_tick`` (the last frame published when the
        request arrived: ``applied_tick - request_tick`` is the write-to-effect latency in frames); 503 if the
        loop did not take it in time."""
        wrapped = asyncio.wrap_future(future)
        try:
            answer = await asyncio.wait_for(asyncio.shield(wrapped), self.timeout_s)
        except asyncio.TimeoutError as err:
            if future.cancel():
                raise BusyError(
                    f"expected the frame loop to take the command within {self.timeout_s} s, but it did not",
                    path="queue",
                ) from err
            answer = await wrapped
        return {**answer, "request_tick": request_tick}

    # -- reads --------------------------------------------------------------

    async def signals(self, request: Request) -> Any:
        snap = self.hub.snapshot
        if snap is None:
            return {"tick": None, "time_s": None, "inputs": {}, "outputs": {}}
        return Response(signals_answer(snap.tick, snap.time_s, snap.inputs, snap.outputs),
                        media_type="application/json")

    async def meta(self, request: Request) -> Any:
        """What the dashboard needs to draw its fields: units, physical ranges (null = unbounded), descriptions."""
        inputs = [{"name": s.name, "unit": s.unit, "min": s.minimum, "max": s.maximum, "description": s.description}
                  for s in INPUTS.values()]
        outputs = []
        for name in self.hub.output_names:
            sig = OUTPUTS.get(name)
            outputs.append({"name": name, "unit": sig.unit if sig else "",
                            "description": sig.description if sig else ""})
        return {"frame_s": self.hub.frame_s, "inputs": inputs, "outputs": outputs}

    async def params(self, request: Request) -> Any:
        writer = self.hub.params
        return {"params": {} if writer is None else dict(sorted(writer.values().items()))}

    async def status(self, request: Request) -> Any:
        return self.hub.status()

    async def faults(self, request: Request) -> Any:
        return {"catalogue": [s.as_dict() for s in self.hub.catalogue.specs()], "active": list(self.hub.view.faults)}

    async def stimuli(self, request: Request) -> Any:
        return {"active": list(self.hub.view.stimuli)}

    async def captures(self, request: Request) -> Any:
        return {"captures": [c.status() for c in self.hub.view.captures]}

    async def capture(self, request: Request) -> Any:
        return self.hub.capture(request.path_params["cid"]).status()

    async def capture_csv(self, request: Request) -> Any:
        cap = self.hub.capture(request.path_params["cid"])
        data = await run_in_threadpool(cap.csv)  # a long capture takes a while to format: not on the event loop
        return Response(data, media_type="text/csv",
                        headers={"content-disposition": f'attachment; filename="{cap.id}.csv"'})

    async def capture_parquet(self, request: Request) -> Any:
        cap = self.hub.capture(request.path_params["cid"])
        data = await run_in_threadpool(cap.parquet)
        return Response(data, media_type="application/vnd.apache.parquet",
                        headers={"content-disposition": f'attachment; filename="{cap.id}.parquet"'})

    async def events(self, request: Request) -> Any:
        raw = request.query_params.get("since", "0")
        try:
            since = int(raw)
        except ValueError as err:
            raise MalformedRequestError(f"since: expected an integer, but got {raw[:80]!r}", path="since") from err
        return {"events": self.hub.events_since(since)}

    # -- writes ---------------------------------------------------------------

    async def put_override(self, request: Request) -> Any:
        tick = self.request_tick()
        body = await _body(request)
        if not isinstance(body, dict) or set(body) != {"value"}:
            raise MalformedRequestError(f"body: expected {{\"value\": number}}, but got {_short(body)}", path="body")
        return await self.answer(self.hub.override(request.path_params["name"], body["value"]), tick)

    async def delete_override(self, request: Request) -> Any:
        tick = self.request_tick()
        return await self.answer(self.hub.release(request.path_params["name"]), tick)

    async def put_params(self, request: Request) -> Any:
        body = await _body(request)
        return await run_in_threadpool(self.hub.write_params, body)

    async def post_fault(self, request: Request) -> Any:
        tick = self.request_tick()
        body = await _body(request)
        if not isinstance(body, dict):
            raise MalformedRequestError(f"body: expected a JSON object, but got {_short(body)}", path="body")
        for key in body:
            if key not in ("fault", "args", "duration_s"):
                raise unknown("fault fields", key, ("fault", "args", "duration_s"), path=key)
        return await self.answer(self.hub.inject(body.get("fault"), body.get("args"), body.get("duration_s")), tick)

    async def delete_fault(self, request: Request) -> Any:
        tick = self.request_tick()
        return await self.answer(self.hub.clear(request.path_params["fid"]), tick)

    async def post_stimulus(self, request: Request) -> Any:
        tick = self.request_tick()
        stim = build_stimulus(await _body(request), self.hub.current_inputs())
        return await self.answer(self.hub.start_stimulus(stim), tick)

    async def delete_stimulus(self, request: Request) -> Any:
        tick = self.request_tick()
        return await self.answer(self.hub.stop_stimulus(request.path_params["sid"]), tick)

    async def post_capture(self, request: Request) -> Any:
        tick = self.request_tick()
        spec = build_capture(await _body(request), self.hub.output_names, tuple(INPUTS), self.hub.frame_s)
        return await self.answer(self.hub.start_capture(spec), tick)

    async def delete_capture(self, request: Request) -> Any:
        tick = self.request_tick()
        return await self.answer(self.hub.delete_capture(request.path_params["cid"]), tick)

    # -- stream -----------------------------------------------------------------

    async def stream(self, ws: WebSocket) -> None:
        try:
            names, rate = self._stream_args(ws)
        except ControlError as err:
            await ws.accept()
            await ws.send_json(err.body())
            await ws.close(code=4000 + err.status, reason=err.message[:120])
            return
        await ws.accept()
        loop = asyncio.get_running_loop()
        period = 1.0 / rate
        deadline = loop.time()
        last = None
        keys = [quoted(n) for n in names]  # escaped once per connection
        nan = math.nan
        try:
            while True:
                snap = self.hub.snapshot
                if snap is not None and snap.tick != last:
                    last = snap.tick
                    out, inp = snap.outputs, snap.inputs
                    values = [out[n] if n in out else inp.get(n, nan) for n in names]
                    await ws.send_text(frame_message(snap.tick, snap.time_s, keys, values))
                deadline += period
                delay = deadline - loop.time()
                if delay < -period:  # a stall: pick up the grid from now, no burst of stale frames
                    deadline = loop.time()
                await asyncio.sleep(max(0.0, delay))
        except (WebSocketDisconnect, OSError):
            return
        except Exception:  # a defect: the client gets a close code that says so, not a dropped connection
            LOG.exception("control: the stream failed")
            with contextlib.suppress(Exception):
                await ws.close(code=1011, reason="the stream failed: see the daemon's log")

    def _stream_args(self, ws: WebSocket) -> tuple[list[str], float]:
        known = list(self.hub.output_names) + [n for n in INPUTS if n not in self.hub.output_names]
        raw = ws.query_params.get("signals")
        names = [n for n in raw.split(",") if n] if raw else list(self.hub.output_names)
        for n in names:
            if n not in known:
                raise unknown("signals", n, known, path="signals")
        text = ws.query_params.get("rate_hz", "50")
        try:
            rate = float(text)
        except ValueError as err:
            raise MalformedRequestError(f"rate_hz: expected a number, but got {text[:80]!r}", path="rate_hz") from err
        if not 0 < rate <= MAX_RATE_HZ:
            raise OutOfRangeError(f"rate_hz: expected a number in (0, {MAX_RATE_HZ}], but got {rate}", path="rate_hz",
                             range=(0.0, MAX_RATE_HZ))
        return names, rate


async def _body(request: Request) -> Any:
    """The request's JSON body: 400 if too large, not UTF-8, not JSON, or with NaN/Infinity."""
    raw = b""
    async for chunk in request.stream():
        raw += chunk
        if len(raw) > MAX_BODY:
            raise MalformedRequestError(f"body: expected at most {MAX_BODY} bytes, but got more", path="body")
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError) as err:
        raise MalformedRequestError(f"body: expected JSON, but got {_short(raw)} ({err})", path="body") from err


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a finite number")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:80] + "..."


def _json(handler: Handler) -> Callable[[Request], Awaitable[Response]]:
    async def endpoint(request: Request) -> Response:
        try:
            result = await handler(request)
        except ControlError as err:
            return JSONResponse(err.body(), status_code=err.status)
        if isinstance(result, Response):
            return result
        return Response(json.dumps(jsonable(result), allow_nan=False), media_type="application/json")

    return endpoint


async def _page(request: Request) -> Response:
    """The dashboard: no data in it (the token stays in the page's URL), its own files only."""
    return FileResponse(STATIC / "index.html", media_type="text/html",
                        headers={"content-security-policy": PAGE_POLICY, "cache-control": "no-cache"})


def make_app(hub: Hub, token: str, hosts: Iterable[str], answer_timeout_s: float = 2.0) -> Guard:
    """The ASGI app: the routes over ``hub`` behind the Host/Origin/token guard."""
    api = _Api(hub, answer_timeout_s)
    v1 = "/api/v1"
    routes = [
        Route("/", _page),
        Mount("/static", app=StaticFiles(directory=STATIC), name="static"),
        Route(f"{v1}/meta", _json(api.meta)),
        Route(f"{v1}/signals", _json(api.signals)),
        Route(f"{v1}/status", _json(api.status)),
        Route(f"{v1}/overrides/{{name}}", _json(api.put_override), methods=["PUT"]),
        Route(f"{v1}/overrides/{{name}}", _json(api.delete_override), methods=["DELETE"]),
        Route(f"{v1}/params", _json(api.params), methods=["GET"]),
        Route(f"{v1}/params", _json(api.put_params), methods=["PUT"]),
        Route(f"{v1}/faults", _json(api.faults), methods=["GET"]),
        Route(f"{v1}/faults", _json(api.post_fault), methods=["POST"]),
        Route(f"{v1}/faults/{{fid}}", _json(api.delete_fault), methods=["DELETE"]),
        Route(f"{v1}/stimuli", _json(api.stimuli), methods=["GET"]),
        Route(f"{v1}/stimuli", _json(api.post_stimulus), methods=["POST"]),
        Route(f"{v1}/stimuli/{{sid}}", _json(api.delete_stimulus), methods=["DELETE"]),
        Route(f"{v1}/captures", _json(api.captures), methods=["GET"]),
        Route(f"{v1}/captures", _json(api.post_capture), methods=["POST"]),
        Route(f"{v1}/captures/{{cid}}", _json(api.capture), methods=["GET"]),
        Route(f"{v1}/captures/{{cid}}", _json(api.delete_capture), methods=["DELETE"]),
        Route(f"{v1}/captures/{{cid}}/data.csv", _json(api.capture_csv), methods=["GET"]),
        Route(f"{v1}/captures/{{cid}}/data.parquet", _json(api.capture_parquet), methods=["GET"]),
        Route(f"{v1}/events", _json(api.events), methods=["GET"]),
        WebSocketRoute(f"{v1}/stream", api.stream),
    ]
    paths = sorted({r.path for r in routes if isinstance(r, (Route, WebSocketRoute))})

    async def not_found(request: Request, exc: Exception) -> Response:
        status = exc.status_code if isinstance(exc, HTTPException) else 500
        if status == 405:
            err: ControlError = MalformedRequestError(
                f"{request.url.path}: expected another method, but got {request.method}", path=request.url.path)
            return JSONResponse(err.body(), status_code=405)
        nearest = difflib.get_close_matches(request.url.path, paths, n=3, cutoff=0.5)
        err = UnknownNameError(f"expected one of the endpoints, but got {request.url.path[:80]!r}",
                          path=request.url.path[:200], nearest=nearest)
        return JSONResponse(err.body(), status_code=404)

    app = Starlette(routes=routes, exception_handlers={404: not_found, 405: not_found})
    return Guard(app, token, hosts)


class ControlServer:
    """The control server over ``hub``, started and stopped from any thread.

    ``token`` (or ``token_file``) fixes the token; otherwise a random one is
    drawn per start.  ``allow_hosts`` are further host names clients may use
    (the bound address, ``localhost``, 127.0.0.1 and ::1 always work).
    """

    def __init__(
        self,
        hub: Hub,
        host: str = "127.0.0.1",
        port: int = 0,
        token: str | None = None,
        token_file: str | Path | None = None,
        allow_remote: bool = False,
        allow_hosts: Iterable[str] = (),
        answer_timeout_s: float = 2.0,
        cpus: Iterable[int] = (),
    ) -> None:
        if not allow_remote and not is_loopback(host):
            raise ControlError(
                f"control host: expected a loopback address (or allow_remote), but got {host!r}", path="host")
        if not 0 <= port <= 65535:
            raise ControlError(f"control port: expected 0..65535, but got {port}", path="port")
        self.hub = hub
        self.host = "127.0.0.1" if host == "localhost" else host
        self.requested_port = port
        self.token = token if token is not None else read_token(token_file) if token_file else new_token()
        self.allow_hosts = tuple(allow_hosts)
        self.answer_timeout_s = answer_timeout_s
        #: the CPUs the server's thread (and the threads it starts) may run on; () = the process's
        self.cpus = tuple(cpus)
        self.port = 0
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"

    @property
    def url_with_token(self) -> str:
        """What the daemon prints on start: the page's URL with the token."""
        return f"{self.url}/?token={self.token}"

    def start(self, timeout_s: float = 10.0) -> None:
        """Bind (refused with one line if the address is taken) and serve in a background thread."""
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        # proto IPPROTO_TCP, not 0: asyncio sets TCP_NODELAY only on connections of such a socket, and without
        # it a keep-alive client waits ~40 ms per request (Nagle against delayed ACKs)
        sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.host, self.requested_port))
        except OSError as err:
            sock.close()
            raise ControlError(f"control: expected to bind {self.host}:{self.requested_port}, but got {err}",
                               path="port") from err
        self.port = sock.getsockname()[1]
        app = make_app(self.hub, self.token, (self.host, *self.allow_hosts), self.answer_timeout_s)
        config = uvicorn.Config(
            app, log_level="warning", access_log=False, lifespan="off", ws="websockets-sansio",
            ws_max_size=MAX_BODY, timeout_graceful_shutdown=1, log_config=None,
        )
        server = uvicorn.Server(config)
        self._server = server
        self._thread = threading.Thread(target=self._serve, args=(server, sock), name="auxhil-control",
                                        daemon=True)
        self._thread.start()
        end = time.monotonic() + timeout_s
        while not server.started:
            if not self._thread.is_alive() or time.monotonic() > end:
                self.stop()
                raise ControlError(f"control: expected the server to start within {timeout_s} s, but it did not")
            time.sleep(0.005)
        LOG.info("control server on %s", self.url)

    def _serve(self, server: uvicorn.Server, sock: socket.socket) -> None:
        if self.cpus:  # this thread only (Linux): the frame thread keeps its own CPUs
            try:
                os.sched_setaffinity(0, self.cpus)
            except (OSError, AttributeError) as err:
                LOG.warning("control: could not pin the server to CPUs %s: %s", list(self.cpus), err)
        server.run(sockets=[sock])

    def stop(self) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(5.0)
        self._server = None
        self._thread = None

    def __enter__(self) -> ControlServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
