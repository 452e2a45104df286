"""The ``bus:`` parameter section: which python-can interfaces the daemon opens.

Kept free of ``auxhil.config`` and python-can imports so that the parameter
file can be checked without touching a bus.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from auxhil.errors import ConfigError
from auxhil.params import Checks

#: python-can keyword arguments auxhil sets itself (``bus.kwargs`` may not name them)
RESERVED_KWARGS = frozenset({"interface", "channel", "bitrate", "fd", "data_bitrate", "can_filters"})


@dataclass(frozen=True)
class BusParams:
    #: python-can interface of the main bus (``virtual``, ``socketcan``, ``udp_multicast``, ...)
    interface: str
    #: its channel (``vcan0``, ``can0``, a virtual channel name, a multicast group)
    channel: str
    #: nominal bit rate, bit/s (passed to interfaces that set it; SocketCAN takes the link's own); range [1000, 8000000]
    bitrate: int
    #: python-can interface carrying the LIN-over-CAN frames; null = they share the main bus
    lin_interface: str | None
    #: its channel (``sllin0``, ...); null when ``lin_interface`` is null
    lin_channel: str | None
    #: most frames read from one bus in one frame; the rest wait for the next frame, count; range [1, 100000]
    drain_max_frames: int
    #: immediate re-tries of a failed send within the frame before the message is dropped, count; range [0, 100]
    send_retries: int
    #: consecutive failed sends or a failed receive after which the interface counts as lost, count; range [1, 1000000]
    lost_after_failures: int
    #: first wait before reopening a lost interface, s (doubles after every failed attempt); range [0.001, 3600]
    reopen_backoff_s: float
    #: longest wait between reopen attempts, s; range [0.001, 3600]
    reopen_backoff_max_s: float
    #: open the main bus for CAN FD (python-can ``fd=True``); needed when a mapped message is CAN FD
    fd: bool = False
    #: CAN FD data-phase bit rate, bit/s; null = the interface's default (passed only with ``fd``)
    #: range [1000, 16000000] (config/default.yaml gives its source)
    data_bitrate: int | None = None
    #: further python-can keyword arguments of the interface (``receive_own_messages``, ``sjw_abr``, ...)
    kwargs: Mapping[str, str | int | float | bool | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        c = Checks(self)
        c.check("interface", bool(self.interface), "a python-can interface name")
        c.check("channel", bool(self.channel), "a channel name")
        c.in_range("bitrate", 1_000, 8_000_000)
        c.check(
            "lin_channel",
            (self.lin_interface is None) == (self.lin_channel is None),
            "a channel exactly when lin_interface is set",
        )
        c.in_range("drain_max_frames", 1, 100_000)
        c.in_range("send_retries", 0, 100)
        c.in_range("lost_after_failures", 1, 1_000_000)
        c.in_range("reopen_backoff_s", 1e-3, 3600.0)
        c.in_range("reopen_backoff_max_s", 1e-3, 3600.0)
        c.check("reopen_backoff_max_s", self.reopen_backoff_max_s >= self.reopen_backoff_s, ">= reopen_backoff_s")
        if self.data_bitrate is not None:
            c.in_range("data_bitrate", 1_000, 16_000_000)
        taken = sorted(RESERVED_KWARGS & set(self.kwargs))
        c.check("kwargs", not taken, f"python-can arguments other than {', '.join(sorted(RESERVED_KWARGS))} "
                f"(they have their own keys; got {', '.join(taken)})")
        c.done()

    def open_kwargs(self, interface: str, channel: str, fd: bool | None = None) -> dict[str, Any]:
        """The python-can ``can.Bus`` keyword arguments for ``interface``/``channel`` with these settings."""
        kwargs: dict[str, Any] = dict(self.kwargs)
        kwargs.update(interface=interface, channel=channel, bitrate=self.bitrate)
        if self.fd if fd is None else fd:
            kwargs["fd"] = True
            if self.data_bitrate is not None:
                kwargs["data_bitrate"] = self.data_bitrate
        return kwargs


def require_fd(params: BusParams, messages: Iterable[Any], source: str | None = None) -> None:
    """Refuse a classic main bus for CAN FD messages (cantools messages with ``is_fd`` or more than 8 bytes)."""
    if params.fd:
        return
    fd = [m.name for m in messages if getattr(m, "is_fd", False) or int(getattr(m, "length", 0)) > 8]
    if fd:
        shown = ", ".join(fd[:3]) + (f" and {len(fd) - 3} more" if len(fd) > 3 else "")
        raise ConfigError([f"bus.fd: expected true since the mapping's messages {shown} are CAN FD, but got false"],
                          source)

