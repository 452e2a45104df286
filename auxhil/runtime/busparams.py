"""The ``bus:`` parameter section: which python-can interfaces the daemon opens.

Kept free of ``auxhil.config`` and python-can imports so that the parameter
file can be checked without touching a bus.
"""

from __future__ import annotations

from dataclasses import dataclass

from auxhil.params import Checks


@dataclass(frozen=True)
class BusParams:
    #: python-can interface of the main bus (``virtual``, ``socketcan``, ``udp_multicast``, ...)
    interface: str
    #: its channel (``vcan0``, ``can0``, a virtual channel name, a multicast group)
    channel: str
    #: nominal bit rate, bit/s (passed to interfaces that set it; SocketCAN takes the link's own)
    bitrate: int
    #: python-can interface carrying the LIN-over-CAN frames; null = they share the main bus
    lin_interface: str | None
    #: its channel (``sllin0``, ...); null when ``lin_interface`` is null
    lin_channel: str | None
    #: most frames read from one bus in one frame; the rest wait for the next frame, count
    drain_max_frames: int
    #: immediate re-tries of a failed send within the frame before the message is dropped, count
    send_retries: int
    #: consecutive failed sends or a failed receive after which the interface counts as lost, count
    lost_after_failures: int
    #: first wait before reopening a lost interface, s (doubles after every failed attempt)
    reopen_backoff_s: float
    #: longest wait between reopen attempts, s
    reopen_backoff_max_s: float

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
        c.done()
