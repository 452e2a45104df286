"""The control plane: watch, steer, capture and break the plant while it runs.

* :class:`Hub`: the only part the frame loop touches (``begin_frame`` /
  ``end_frame``); command queue, published snapshot, overrides, stimuli,
  faults, captures, events.
* :class:`ControlServer`: the HTTP and WebSocket server over a hub
  (Starlette under uvicorn, in a background thread); the daemon runs it in a
  process of its own (:class:`~auxhil.control.link.ServerProcess` over a
  :class:`~auxhil.control.link.LinkedHub`).
* :class:`Client`: the typed Python client.
* The seams: :class:`FaultCatalogue` (faults), :class:`ParamWriter`
  (parameter writes), :class:`EventSink` (where events go).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from auxhil.control.capture import Trigger
from auxhil.control.errors import ControlError
from auxhil.control.events import Event, EventSink, JsonLinesSink, MemorySink
from auxhil.control.faults import (
    EmptyCatalogue,
    FaultArg,
    FaultCatalogue,
    FaultEffect,
    FaultSpec,
    InputFaultCatalogue,
)
from auxhil.control.hub import Hub, HubStats, Snapshot
from auxhil.control.params import AppliedAt, ConfigPlantWriter, ParamWriter

if TYPE_CHECKING:
    from auxhil.control.server import ControlServer

__all__ = [
    "Applied",
    "AppliedAt",
    "CaptureHandle",
    "Client",
    "ConfigPlantWriter",
    "ControlError",
    "ControlRequestError",
    "ControlServer",
    "EmptyCatalogue",
    "Event",
    "EventSink",
    "FaultArg",
    "FaultCatalogue",
    "FaultEffect",
    "FaultSpec",
    "Hub",
    "HubStats",
    "InputFaultCatalogue",
    "JsonLinesSink",
    "MemorySink",
    "ParamWriter",
    "Signals",
    "Snapshot",
    "StreamSample",
    "Trigger",
]

#: names imported on first use -> their module: the daemon's server side does not pay for the client's httpx
#: and websockets, and a daemon without ``--control`` (the hub alone) not for the server's Starlette, uvicorn
#: and asyncio (~0.1 s of its start-up)
_ON_FIRST_USE = {
    **dict.fromkeys(("Applied", "CaptureHandle", "Client", "ControlRequestError", "Signals", "StreamSample"), "client"),
    "ControlServer": "server",
}


def __getattr__(name: str) -> Any:
    module = _ON_FIRST_USE.get(name)
    if module is None:
        raise AttributeError(f"module 'auxhil.control' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"auxhil.control.{module}"), name)
    globals()[name] = value
    return value
