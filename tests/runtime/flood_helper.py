"""A daemon with recording on under a flood of unrelated frames, in one process (virtual bus).

Run as ``python flood_helper.py RECORD_PATH``: a thread floods the daemon's
virtual channel with unrelated ids (and the built-in ECU sends its commands);
the main thread runs the daemon until SIGTERM/SIGINT.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import can

from auxhil.cli.run import DRIVE_CYCLE
from auxhil.config import load_config
from auxhil.runtime.daemon import Daemon
from auxhil.scenario import load_scenario

CHANNEL = "flood-helper"


def flood(stop: threading.Event) -> None:
    with can.Bus(interface="virtual", channel=CHANNEL) as bus:
        i = 0
        while not stop.is_set():
            for _ in range(40):  # ~40 frames per ms: > 20 000 frames/s
                bus.send(can.Message(arbitration_id=0x500 + (i % 64), data=i.to_bytes(4, "little") * 2))
                i += 1
            time.sleep(0.001)


def main() -> int:
    record = Path(sys.argv[1])
    config = load_config(None, {"bus.interface": "virtual", "bus.channel": CHANNEL})
    daemon = Daemon(config, ecu=load_scenario(DRIVE_CYCLE), record=record, status_stream=sys.stderr)
    stop = threading.Event()
    thread = threading.Thread(target=flood, args=(stop,), daemon=True)
    daemon.start()
    thread.start()
    try:
        result = daemon.run()
    finally:
        stop.set()
        thread.join()
    sys.stderr.write(f"flood-helper: recorded {result.recorded} frames\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
