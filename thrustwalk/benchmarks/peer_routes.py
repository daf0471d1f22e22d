"""Do Zenoh peers keep their routes? A router and N peers on loopback, per transport variant.

``python -m thrustwalk.benchmarks.peer_routes [--peers 5] [--trials 20] [--variants ...] [--rtt N]``

Each trial starts the stack's router (``services.router``) and N peer processes at once, as
``thrustwalk up`` does: each peer is configured like a service (``ZenohConfig``: peer mode,
connects to the router, listens on an ephemeral loopback port, gossip on, multicast off) plus the
variant's transport options, so the peers learn of each other through the router's gossip and
dial each other at about the same moment. Every peer then publishes its index to every other
peer's key every 50 ms; a route i -> j is lost when j received nothing from i in the last
``--window`` seconds of the ``--secs`` run (since zenoh 1.9 a router does not relay between
peers without a direct link, so a lost peer link is a lost route). One JSON line per variant:
trials, trials that lost a route, routes lost.

Variants (transport options on every process, router included):

* ``default``: Zenoh's defaults.
* ``lowlatency``: ``transport/unicast/lowlatency`` (QoS off, which it needs), gossip autoconnect
  left at ``always`` (both peers may dial).
* ``lowlatency_greater_zid``: the same with ``scouting/gossip/autoconnect_strategy`` ``{peer:
  {to_router: always, to_peer: greater-zid}}`` (only the peer with the greater id dials).

``--rtt N`` also measures the bus round trip (``thrustwalk.benchmarks.transport.bus_rtt``, N
pings) under ``default`` and ``lowlatency_greater_zid``, alternating, in the same run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading
import time
from typing import Any

import zenoh

from shared.config.zenoh import ZenohConfig
from shared.launcher import ProcessGroup, free_port, wait_for_tcp
from shared.stats import percentiles_us
from thrustwalk.benchmarks.transport import bus_rtt

_LOWLATENCY = {"transport/unicast/lowlatency": "true", "transport/unicast/qos/enabled": "false"}
_GREATER_ZID = json.dumps({"peer": {"to_router": "always", "to_peer": "greater-zid"}})
#: variant -> (ZenohConfig fields for the router, raw options added to the peers' config).
#: The peers take raw options because ZenohConfig refuses the unsafe ``lowlatency`` variant.
_DEFAULT = {"lowlatency": False, "peer_autoconnect": "always"}  # Zenoh's own defaults
VARIANTS: dict[str, tuple[dict[str, Any], dict[str, str]]] = {
    "default": (_DEFAULT, {}),
    "lowlatency": ({"lowlatency": True, "mode": "client"}, _LOWLATENCY),  # router: no peer check
    "lowlatency_greater_zid": (
        {"lowlatency": True, "peer_autoconnect": "greater-zid"},
        {**_LOWLATENCY, "scouting/gossip/autoconnect_strategy": _GREATER_ZID},
    ),
}
_PERIOD_S = 0.05


def peer(endpoint: str, index: int, n: int, timing: tuple[float, float], variant: str) -> None:
    """One peer: publish to every other peer for ``timing[0]`` s, then report whom it heard in
    the last ``timing[1]`` s."""
    secs, window = timing
    conf = ZenohConfig(
        router_endpoint=endpoint, lowlatency=False, peer_autoconnect="always", auth=False
    ).to_zenoh()  # the transport's topology only: no credentials
    for key, value in VARIANTS[variant][1].items():
        conf.insert_json5(key, value)
    heard: dict[int, float] = {}
    lock = threading.Lock()

    def on_sample(sample: Any) -> None:
        now = time.monotonic()
        with lock:
            heard[int(sample.payload.to_bytes())] = now

    session = zenoh.open(conf)
    try:
        session.declare_subscriber(f"peer_routes/{index}", on_sample)
        pubs = {j: session.declare_publisher(f"peer_routes/{j}") for j in range(n) if j != index}
        me = str(index).encode()
        end = time.monotonic() + secs
        while time.monotonic() < end:
            for pub in pubs.values():
                pub.put(me)
            time.sleep(_PERIOD_S)
        now = time.monotonic()
        with lock:
            recent = sorted(i for i, t in heard.items() if now - t <= window)
        print(json.dumps({"peer": index, "heard": recent}), flush=True)
    finally:
        session.close()  # type: ignore[no-untyped-call]


def trial(n: int, secs: float, window: float, variant: str) -> list[tuple[int, int]]:
    """One router and ``n`` peers started at once; the routes (i, j) that were lost."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    group = ProcessGroup(out=None)
    fields = {**VARIANTS[variant][0], "router_endpoint": endpoint, "auth": False}
    sets = [x for k, v in fields.items() for x in ("--set", f"zenoh.{k}={json.dumps(v)}")]
    try:
        group.start_service("router", sets)
        wait_for_tcp(endpoint, 30.0)
        argv = [sys.executable, "-m", "thrustwalk.benchmarks.peer_routes", "--peer", endpoint]
        procs = [
            subprocess.Popen(
                [*argv, str(i), str(n), str(secs), str(window), variant],
                stdout=subprocess.PIPE,
                text=True,
            )
            for i in range(n)
        ]
        lost: list[tuple[int, int]] = []
        for j, proc in enumerate(procs):
            out, _ = proc.communicate(timeout=secs + 60.0)
            lines = [ln for ln in out.splitlines() if ln.startswith("{")]
            heard = set(json.loads(lines[-1])["heard"]) if lines else set()
            lost += [(i, j) for i in range(n) if i != j and i not in heard]
        return lost
    finally:
        group.stop()


def rtt_p50_p99(variant: str, pings: int) -> dict[str, float]:
    """Bus round trip (µs) under ``variant`` (``default`` or ``lowlatency_greater_zid``),
    without authentication in both: peers that may each dial the other cannot have it."""
    return percentiles_us(bus_rtt(pings, {**VARIANTS[variant][0], "auth": False}))


def main(argv: list[str] | None = None) -> int:
    """Run the trials (and the round trips) and print one JSON line per variant."""
    p = argparse.ArgumentParser(prog="peer_routes", description=__doc__.split("\n\n")[0])
    p.add_argument("--peers", type=int, default=5)
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--secs", type=float, default=6.0, help="each peer publishes this long")
    p.add_argument("--window", type=float, default=2.0, help="a route must deliver in the last S")
    p.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--rtt", type=int, default=0, metavar="N", help="also N-ping round trips")
    p.add_argument("--peer", nargs=6, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.peer:
        endpoint, index, n, secs, window, variant = args.peer
        peer(endpoint, int(index), int(n), (float(secs), float(window)), variant)
        return 0
    results: dict[str, dict[str, Any]] = {
        v: {"variant": v, "peers": args.peers, "trials": 0, "lost_trials": 0, "lost_routes": 0}
        for v in args.variants
    }
    for _ in range(args.trials):  # variants interleaved, so load drifts hit them alike
        for v in args.variants:
            lost = trial(args.peers, args.secs, args.window, v)
            r = results[v]
            r["trials"] += 1
            r["lost_trials"] += bool(lost)
            r["lost_routes"] += len(lost)
    if args.rtt:
        rtt: dict[str, list[dict[str, float]]] = {"default": [], "lowlatency_greater_zid": []}
        for _ in range(2):
            for v, runs in rtt.items():
                runs.append(rtt_p50_p99(v, args.rtt))
        for v, runs in rtt.items():
            results.setdefault(v, {"variant": v})["rtt_us"] = runs
    for r in results.values():
        print(json.dumps(r), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
