"""What authentication and access control cost: the bus round trip with them on and off.

``bus_rtt_auth_us`` (usrpwd + access control, the default), ``bus_rtt_noauth_us``
(``zenoh.auth: false``) and ``bus_rtt_auth_clients_us`` (the same rules with both ends clients
of the router, which then sees every message: the alternative to rules in every peer), each a
RobotState ping-pong between two processes through a private router (transport.bus_rtt).
The three alternate in ``ROUNDS`` rounds of ``n / ROUNDS`` round trips each, so a machine
that slows down during the run slows all three alike. ``cpu_us_per_rtt``: the CPU time of this
process (every thread, Zenoh's included: the ping's encode, put, the pong's delivery and
decode, and the session's opening and closing spread over the round trips) per round trip, the
figure a loaded machine disturbs least.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from shared.stats import percentiles_us
from thrustwalk.benchmarks.transport import bus_rtt

ROUNDS = 3
VARIANTS: dict[str, dict[str, Any]] = {
    "bus_rtt_auth_us": {"auth": True},
    "bus_rtt_noauth_us": {"auth": False},
    "bus_rtt_auth_clients_us": {"auth": True, "mode": "client"},
}


def bench_auth(args: argparse.Namespace) -> dict[str, Any]:
    """p50/p99 and sample count of each variant, and the p50 ratio of on over off."""
    per_round = max(1, args.n // ROUNDS)
    rtts: dict[str, list[float]] = {name: [] for name in VARIANTS}
    cpu_s = dict.fromkeys(VARIANTS, 0.0)
    for _ in range(ROUNDS):
        for name, fields in VARIANTS.items():
            t0 = time.process_time()
            rtts[name] += bus_rtt(per_round, fields)
            cpu_s[name] += time.process_time() - t0
    out: dict[str, Any] = {
        name: {
            **percentiles_us(values),
            "n": len(values),
            "cpu_us_per_rtt": round(cpu_s[name] / len(values) * 1e6, 1),
        }
        for name, values in rtts.items()
    }
    out["bus_rtt_auth_over_noauth_p50"] = round(
        out["bus_rtt_auth_us"]["p50"] / out["bus_rtt_noauth_us"]["p50"], 3
    )
    return out
