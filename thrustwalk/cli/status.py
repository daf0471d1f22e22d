"""``thrustwalk status``: each service alive or not, with its rates, from liveliness and Health;
under the table, why a service is not ok and the plant's deadline misses (late and skipped
ticks, the miss rate over its window) and the oldest commands it applied."""

from __future__ import annotations

import argparse
import json
import threading
import time

from shared.args import add_config_args, load_from_args
from shared.bus import Bus
from shared.messages import Health
from shared.topics import HEALTH


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``status`` takes the shared config arguments, ``--json`` and a listen window."""
    add_config_args(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--window", type=float, default=1.5, help="seconds to listen for Health")
    parser.add_argument(
        "--only", default=None, metavar="SERVICE", help="check one service (exit 0 iff alive)"
    )


def collect(bus: Bus, expected: tuple[str, ...], window_s: float) -> dict[str, dict[str, object]]:
    """Per service: alive (liveliness), and the latest Health fields seen within the window."""
    health: dict[str, Health] = {}
    lock = threading.Lock()

    def on_health(msg: Health) -> None:
        with lock:
            health[msg.service] = msg

    bus.subscribe(HEALTH, on_health, service="*")
    time.sleep(window_s)
    alive = bus.alive_services()
    out: dict[str, dict[str, object]] = {}
    for name in sorted(set(expected) | alive | set(health)):
        h = health.get(name)
        out[name] = {
            "alive": name in alive,
            "status": h.status if h else None,
            "loop_hz": round(h.loop_hz, 1) if h else None,
            "handler_us_p50": h.handler_us_p50 if h else None,
            "handler_us_p99": h.handler_us_p99 if h else None,
            "drops": h.drops if h else {},
            "detail": h.detail if h else "",
            **({"extra": h.extra} if h and h.extra else {}),
        }
    return out


def run(args: argparse.Namespace) -> int:
    """Print the table (or JSON); exit 1 when an expected service is not alive."""
    cfg = load_from_args(args)
    expected = (args.only,) if args.only else ("router", *cfg.processes)
    with Bus.open(cfg.zenoh.as_client(), cfg.robot) as bus:
        table = collect(bus, expected, args.window)
    if args.only:
        table = {args.only: table[args.only]}
    if args.json:
        print(json.dumps({"robot": cfg.robot, "services": table}, indent=2))
    else:
        print(
            f"{'service':<12} {'alive':<6} {'status':<9} {'loop_hz':>8} {'p50_us':>8} {'p99_us':>8}  drops"
        )
        for name, row in table.items():
            drops = sum(row["drops"].values()) if isinstance(row["drops"], dict) else 0
            print(
                f"{name:<12} {'yes' if row['alive'] else 'NO':<6} {row['status'] or '-':<9} "
                f"{_num(row['loop_hz'])} {_num(row['handler_us_p50'])} {_num(row['handler_us_p99'])}  {drops}"
            )
        for line in notes(table):
            print(line)
    return 0 if all(table[n]["alive"] for n in expected if n in table) else 1


def notes(table: dict[str, dict[str, object]]) -> list[str]:
    """Lines under the table: why a service is not ok, and the plant's deadline accounting."""
    out = []
    for name, row in table.items():
        if row["status"] not in (None, "ok") and row["detail"]:
            out.append(f"{name}: {row['status']}: {row['detail']}")
        extra = row.get("extra")
        if isinstance(extra, dict) and "overruns" in extra:
            rate = extra.get("deadline_miss_rate")
            window = f", {100 * rate:.1f} % missed in the window" if rate is not None else ""
            out.append(
                f"{name}: deadlines: {extra['overruns']:.0f} late, "
                f"{extra.get('skipped_ticks', 0.0):.0f} skipped{window}; oldest commands "
                f"applied: joints {extra.get('joint_cmd_age_max_ticks', -1.0):.0f}, "
                f"thrust {extra.get('thrust_cmd_age_max_ticks', -1.0):.0f} ticks"
            )
    return out


def _num(value: object) -> str:
    return f"{value:>8}" if value is not None else f"{'-':>8}"
