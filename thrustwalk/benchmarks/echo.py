"""The far end of the transport bench: echo RobotState over the Bus, or bytes over raw TCP.

``python -m thrustwalk.benchmarks.echo bus ZENOH_JSON`` (``ZenohConfig`` fields, at least
``router_endpoint``) or ``... tcp PORT``.
"""

from __future__ import annotations

import socket
import sys
import threading

import msgspec

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.messages import RobotState
from thrustwalk.benchmarks.topics import BENCH_PING, BENCH_PONG


def echo_bus(zenoh_json: str) -> None:
    """Republish every ping as a pong until stdin closes."""
    with Bus.open(msgspec.json.decode(zenoh_json, type=ZenohConfig), "bench") as bus:
        pong = bus.publisher(BENCH_PONG)

        def on_ping(msg: RobotState) -> None:
            pong.put(msg)

        bus.subscribe(BENCH_PING, on_ping)
        bus.declare_alive("echo")
        sys.stdin.read()


def echo_tcp(port: int) -> None:
    """Echo length-prefixed frames on 127.0.0.1:PORT for one connection."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", port))
        server.listen(1)
        print("ready", flush=True)
        conn, _ = server.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        with conn:
            while True:
                head = _recv_exact(conn, 4)
                if not head:
                    return
                body = _recv_exact(conn, int.from_bytes(head, "little"))
                conn.sendall(head + body)


def _recv_exact(conn: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = conn.recv(n - len(buf))
        if not chunk:
            return b""
        buf += chunk
    return bytes(buf)


if __name__ == "__main__":
    kind, arg = sys.argv[1], sys.argv[2]
    if kind == "bus":
        threading.Thread(target=echo_bus, args=(arg,), daemon=True).start()
        sys.stdin.read()
    else:
        echo_tcp(int(arg))
