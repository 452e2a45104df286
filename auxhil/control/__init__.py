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
from typing import Any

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

#: the client's names, imported on first use: the daemon's server side does not pay for httpx and websockets
_CLIENT_NAMES = frozenset({"Applied", "CaptureHandle", "Client", "ControlRequestError", "Signals", "StreamSample"})


def __getattr__(name: str) -> Any:
    if name not in _CLIENT_NAMES:
        raise AttributeError(f"module 'auxhil.control' has no attribute {name!r}")
    value = getattr(importlib.import_module("auxhil.control.client"), name)
    globals()[name] = value
    return value
