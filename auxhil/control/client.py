"""A small typed client of the control server (httpx for requests, websockets for the stream).

Example::

    from auxhil.control import Client

    with Client("http://127.0.0.1:8765", token) as bench:
        tick = bench.set_override("engine_speed_rpm", 3000)
        print(bench.get("alt_current_a"))
        fault = bench.inject("input.lin_silence", duration_s=2.0)
        with bench.stream(["alt_current_a", "battery_voltage_v"], rate_hz=50) as samples:
            for sample in samples:
                ...

A refusal raises :class:`ControlRequestError` with the server's error body.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlencode, urlsplit, urlunsplit

import httpx
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from auxhil.control.capture import Trigger
from auxhil.errors import AuxhilError


class ControlRequestError(AuxhilError):
    """The server refused a request; the fields are its error body."""

    def __init__(self, status: int, body: Mapping[str, Any]) -> None:
        self.status = status
        self.error = str(body.get("error", ""))
        self.path: str | None = body.get("path")
        self.nearest: list[str] | None = body.get("nearest")
        rng = body.get("range")
        self.range: tuple[float | None, float | None] | None = None if rng is None else (rng[0], rng[1])
        super().__init__(f"{status}: {self.error}")


@dataclass(frozen=True)
class Signals:
    tick: int
    time_s: float
    inputs: dict[str, float]
    outputs: dict[str, float]


@dataclass(frozen=True)
class Applied:
    """The answer to a command that created something: its id and the tick it took effect."""

    id: str
    applied_tick: int


@dataclass(frozen=True)
class StreamSample:
    tick: int
    time_s: float
    values: dict[str, float | None]


class CaptureHandle:
    """A capture on the server: poll it, wait for it, download it."""

    def __init__(self, client: Client, cid: str, applied_tick: int) -> None:
        self.client = client
        self.id = cid
        self.applied_tick = applied_tick

    def status(self) -> dict[str, Any]:
        result: dict[str, Any] = self.client.request("GET", f"captures/{self.id}")
        return result

    def wait(self, timeout_s: float = 10.0, poll_s: float = 0.02) -> dict[str, Any]:
        """Poll until done; a ControlRequestError-free TimeoutError after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while True:
            st = self.status()
            if st["state"] == "done":
                return st
            if time.monotonic() > end:
                raise TimeoutError(f"capture {self.id}: expected done within {timeout_s} s, but it is {st['state']}")
            time.sleep(poll_s)

    def csv(self) -> bytes:
        return self.client.raw("GET", f"captures/{self.id}/data.csv")

    def parquet(self) -> bytes:
        return self.client.raw("GET", f"captures/{self.id}/data.parquet")

    def delete(self) -> int:
        return int(self.client.request("DELETE", f"captures/{self.id}")["applied_tick"])


class Stream:
    """The WebSocket stream: iterate for samples; close (or leave the ``with``) to stop."""

    def __init__(self, conn: ClientConnection) -> None:
        self._conn = conn.__enter__()  # the Stream owns the connection's life: close() ends it

    def recv(self, timeout_s: float | None = None) -> StreamSample:
        try:
            data = json.loads(self._conn.recv(timeout_s))
        except ConnectionClosed as closed:  # the server ended the stream: a defect there (1011) says so
            if closed.rcvd is None or closed.rcvd.code != 1011:
                raise
            raise ControlRequestError(500, {"error": closed.rcvd.reason, "path": "stream"}) from closed
        if "error" in data:  # a refused stream: the body, then a close with code 4000 + HTTP status
            status = 400
            try:
                self._conn.recv(2.0)
            except ConnectionClosed as closed:
                code = closed.rcvd.code if closed.rcvd is not None else 0
                status = code - 4000 if 4000 <= code < 5000 else 400
            except TimeoutError:
                pass
            raise ControlRequestError(status, data)
        return StreamSample(data["tick"], data["time_s"], data["values"])

    def __iter__(self) -> Iterator[StreamSample]:
        while True:
            yield self.recv()

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> Stream:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Client:
    """``Client(url, token)``: one method per endpoint of the control server."""

    def __init__(self, url: str, token: str, timeout_s: float = 10.0) -> None:
        self.url = url.rstrip("/")
        self.token = token
        self._http = httpx.Client(
            base_url=f"{self.url}/api/v1/", headers={"Authorization": f"Bearer {token}"}, timeout=timeout_s
        )

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- plumbing -------------------------------------------------------------

    def raw(self, method: str, path: str, body: Any = None, params: Mapping[str, Any] | None = None) -> bytes:
        content = None if body is None else json.dumps(body, allow_nan=False)
        headers = {"content-type": "application/json"} if content is not None else None
        r = self._http.request(method, path, content=content, headers=headers, params=params)
        if r.status_code >= 400:
            try:
                err = r.json()
            except ValueError:
                err = {"error": r.text[:200]}
            raise ControlRequestError(r.status_code, err if isinstance(err, dict) else {"error": str(err)})
        return r.content

    def request(self, method: str, path: str, body: Any = None, params: Mapping[str, Any] | None = None) -> Any:
        return json.loads(self.raw(method, path, body, params))

    # -- reads ------------------------------------------------------------------

    def signals(self) -> Signals:
        d = self.request("GET", "signals")
        return Signals(d["tick"], d["time_s"], d["inputs"], d["outputs"])

    def get(self, name: str) -> float:
        """One signal's latest value: an output, else an input (KeyError if neither)."""
        s = self.signals()
        if name in s.outputs:
            return float(s.outputs[name])
        value = s.inputs[name]
        return float("inf") if value is None else float(value)

    def status(self) -> dict[str, Any]:
        result: dict[str, Any] = self.request("GET", "status")
        return result

    def faults(self) -> dict[str, Any]:
        result: dict[str, Any] = self.request("GET", "faults")
        return result

    def events(self, since: int = 0) -> list[dict[str, Any]]:
        return list(self.request("GET", "events", params={"since": since})["events"])

    # -- writes -----------------------------------------------------------------

    def set_override(self, name: str, value: float) -> int:
        """Hold input ``name`` at ``value``; the tick it took effect."""
        return int(self.request("PUT", f"overrides/{name}", {"value": value})["applied_tick"])

    def release(self, name: str) -> int:
        return int(self.request("DELETE", f"overrides/{name}")["applied_tick"])

    def set_params(self, changes: Mapping[str, Any]) -> int:
        """Write parameters (all or nothing); answers once built, with the tick it took effect."""
        return int(self.request("PUT", "params", dict(changes))["applied_tick"])

    def inject(self, fault: str, args: Mapping[str, Any] | None = None, duration_s: float | None = None) -> Applied:
        body = {"fault": fault, "args": dict(args or {}), "duration_s": duration_s}
        d = self.request("POST", "faults", body)
        return Applied(d["id"], d["applied_tick"])

    def clear(self, fault_id: str) -> int:
        return int(self.request("DELETE", f"faults/{fault_id}")["applied_tick"])

    def stimulus(self, signal: str, kind: str, duration_s: float | None = None, **args: Any) -> Applied:
        """Start a step, ramp, sine or pwl on input ``signal`` (args as in docs/control.md)."""
        d = self.request("POST", "stimuli", {"signal": signal, "kind": kind, "args": args, "duration_s": duration_s})
        return Applied(d["id"], d["applied_tick"])

    def stop_stimulus(self, stimulus_id: str) -> int:
        return int(self.request("DELETE", f"stimuli/{stimulus_id}")["applied_tick"])

    def capture(
        self, signals: Sequence[str], post_s: float, pre_s: float = 0.0, trigger: Trigger | None = None
    ) -> CaptureHandle:
        """Start a capture; ``trigger`` None starts it at the next frame."""
        trig = None if trigger is None else {"signal": trigger.signal, "edge": trigger.edge, "level": trigger.level}
        d = self.request("POST", "captures", {"signals": list(signals), "pre_s": pre_s, "post_s": post_s,
                                              "trigger": trig})
        return CaptureHandle(self, d["id"], d["applied_tick"])

    def stream(self, signals: Sequence[str] | None = None, rate_hz: float = 50.0) -> Stream:
        """Open the WebSocket stream of ``signals`` (all outputs when None) at ``rate_hz``."""
        parts = urlsplit(self.url)
        query: dict[str, Any] = {"rate_hz": rate_hz}
        if signals:
            query["signals"] = ",".join(signals)
        scheme = "wss" if parts.scheme == "https" else "ws"
        url = urlunsplit((scheme, parts.netloc, "/api/v1/stream", urlencode(query), ""))
        conn = connect(url, additional_headers={"Authorization": f"Bearer {self.token}"})
        return Stream(conn)
