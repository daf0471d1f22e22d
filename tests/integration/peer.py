"""A test peer process: receives every topic typed and reports on stdout; serves RESET.

``python -m tests.integration.peer ENDPOINT ROBOT``. Prints ``RECV <topic> <json>`` per valid
message and ``DROPS <json>`` whenever its drop counters change; exits when stdin closes.
"""

from __future__ import annotations

import json
import sys
import threading

import msgspec

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.messages import Msg, ResetReply
from shared.topics import ALL_TOPICS, RESET

_print_lock = threading.Lock()


def emit(line: str) -> None:
    """Print one line atomically."""
    with _print_lock:
        print(line, flush=True)


def main(endpoint: str, robot: str) -> None:
    """Subscribe to everything, serve RESET, report, until stdin closes."""
    with Bus.open(ZenohConfig(router_endpoint=endpoint), robot) as bus:
        last: dict[str, int] = {}

        for topic in ALL_TOPICS:

            def on_msg(msg: Msg, name: str = topic.name) -> None:
                emit(f"RECV {name} {msgspec.json.encode(msg).decode()}")

            bus.subscribe(topic, on_msg, service="*")
        bus.serve(RESET, lambda req: ResetReply(ok=True, tick=42 + req.seed))
        bus.declare_alive("peer")
        stop = threading.Event()

        def report() -> None:
            nonlocal last
            while not stop.wait(0.1):
                drops = bus.drops.snapshot()
                if drops != last:
                    last = drops
                    emit(f"DROPS {json.dumps(drops)}")

        threading.Thread(target=report, daemon=True).start()
        emit("READY")
        sys.stdin.read()
        stop.set()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
