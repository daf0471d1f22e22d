"""Round trip of a RobotState between two processes over the Bus, against raw TCP."""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import threading
import time
from typing import Any

import msgspec

from shared.bus import Bus, Publisher
from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp, wait_until
from shared.messages import RobotState
from shared.stats import percentiles_us
from thrustwalk.benchmarks.sample import sample_state
from thrustwalk.benchmarks.topics import BENCH_PING, BENCH_PONG


def bus_rtt(n: int, zenoh: dict[str, Any] | None = None) -> list[float]:
    """RTTs (s) through a private router, peers connected like the services are; ``zenoh``:
    ``ZenohConfig`` fields for every process (e.g. ``{"lowlatency": False, ...}``)."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    fields = {**(zenoh or {}), "router_endpoint": endpoint}
    cfg = msgspec.convert(fields, ZenohConfig)
    sets = [x for k, v in fields.items() for x in ("--set", f"zenoh.{k}={json.dumps(v)}")]
    group = ProcessGroup(out=None)
    try:
        group.start_service("router", sets)
        wait_for_tcp(endpoint, 30.0)
        echo = subprocess.Popen(
            [sys.executable, "-m", "thrustwalk.benchmarks.echo", "bus", json.dumps(fields)],
            stdin=subprocess.PIPE,
        )
        try:
            with Bus.open(cfg, "bench") as bus:
                wait_until(lambda: "echo" in bus.alive_services(0.2), 30.0)
                ping = bus.publisher(BENCH_PING)
                return _callback_chain(bus, ping, sample_state(), n)
        finally:
            assert echo.stdin is not None
            echo.stdin.close()
            echo.wait(10)
    finally:
        group.stop()


def _callback_chain(
    bus: Bus, ping: Publisher[RobotState], state: RobotState, n: int
) -> list[float]:
    """Send the next ping from inside the pong callback, so no thread hand-off is timed.

    Pings repeat every 0.2 s until the first pong (routes are declared asynchronously); the
    first 100 round trips are warm-up.
    """
    warmup = 100
    rtts: list[float] = []
    first, done = threading.Event(), threading.Event()
    sent_at = [0.0]

    def on_pong(_msg: RobotState) -> None:
        now = time.perf_counter()
        if not first.is_set():
            first.set()
        else:
            rtts.append(now - sent_at[0])
        if len(rtts) >= n + warmup:
            done.set()
            return
        sent_at[0] = time.perf_counter()
        ping.put(state)

    bus.subscribe(BENCH_PONG, on_pong)
    for _ in range(150):
        ping.put(state)
        if first.wait(0.2):
            break
    if not done.wait(120.0):
        raise TimeoutError(f"bus echo stalled after {len(rtts)} round trips")
    return rtts[warmup:]


def tcp_rtt(n: int) -> list[float]:
    """RTTs (s) of the same encoded RobotState over a raw TCP socket between two processes."""
    port = free_port()
    echo = subprocess.Popen(
        [sys.executable, "-m", "thrustwalk.benchmarks.echo", "tcp", str(port)],
        stdout=subprocess.PIPE,
    )
    try:
        assert echo.stdout is not None
        echo.stdout.readline()
        payload = msgspec.json.encode(sample_state())
        frame = len(payload).to_bytes(4, "little") + payload
        decode = msgspec.json.Decoder(RobotState).decode
        with socket.create_connection(("127.0.0.1", port)) as sock:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            rtts: list[float] = []
            for i in range(n + 100):
                t0 = time.perf_counter()
                sock.sendall(frame)
                got = b""
                while len(got) < len(frame):
                    got += sock.recv(len(frame) - len(got))
                decode(got[4:])
                if i >= 100:
                    rtts.append(time.perf_counter() - t0)
            return rtts
    finally:
        echo.kill()
        echo.wait(10)


def bench_transport(args: argparse.Namespace) -> dict[str, Any]:
    """``bus_rtt_us`` and ``tcp_rtt_us`` (p50/p99) and their p50 ratio."""
    bus = percentiles_us(bus_rtt(args.n))
    tcp = percentiles_us(tcp_rtt(args.n))
    return {
        "bus_rtt_us": bus,
        "tcp_rtt_us": tcp,
        "bus_over_tcp_p50": round(bus["p50"] / tcp["p50"], 2),
    }
