"""A process with the service role that counts everything other nodes send it.

``python -m tests.integration.acl_spy ROUTER_ENDPOINT LISTEN_ENDPOINT ROBOT [PROCESS]``: a peer
(as the services are) listening on LISTEN_ENDPOINT, with the Zenoh id of the stack's PROCESS
(``shared.config.zenoh_acl.stack_zid``; none: a random one), subscribed to every key under ``thrustwalk/ROBOT``,
serving every queryable of shared.topics (answering each with a valid reply) and watching
liveliness. Prints ``READY`` once declared; on each ``report`` line on stdin prints
``COUNTS {"put": {key: n}, "query": {key: n}, "alive": {name: tokens declared}}``, on each
``publish`` line publishes 5 samples on ``state`` and prints ``PUBLISHED``; exits when stdin
closes.
"""

from __future__ import annotations

import json
import sys
import threading
from collections import Counter
from typing import Any

import msgspec
import zenoh

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.config.zenoh_acl import stack_zid
from shared.messages import ArmReply, Msg, PushAck, ResetReply
from shared.topics import ARM, PUSH_REQUEST, RESET, STATE, liveliness_key

_REPLIES: dict[str, Msg] = {
    PUSH_REQUEST.template: PushAck(push_id="spy", accepted=True, start_s=1.0),
    RESET.template: ResetReply(ok=True),
    ARM.template: ArmReply(accepted=True, armed=True),
}


def main(router: str, listen: str, robot: str, process: str = "") -> None:
    """Declare everything, then answer ``report`` lines until stdin closes."""
    zid = stack_zid(process) if process else ""
    cfg = ZenohConfig(router_endpoint=router, listen=(listen,), zid=zid)
    lock = threading.Lock()
    puts: Counter[str] = Counter()
    queries: Counter[str] = Counter()
    alive: Counter[str] = Counter()
    with Bus.open(cfg, robot) as bus:

        def on_put(key: str, _payload: bytes) -> None:
            with lock:
                puts[key] += 1

        bus.subscribe_raw(f"thrustwalk/{robot}/**", on_put)
        keep: list[Any] = []
        for template, reply in _REPLIES.items():
            key = template.format(robot=robot)

            def on_query(query: Any, key: str = key, reply: Msg = reply) -> None:
                with lock:
                    queries[key] += 1
                query.reply(key, msgspec.json.encode(reply))

            keep.append(bus.session.declare_queryable(key, on_query))

        prefix = liveliness_key(robot, "")

        def on_alive(sample: Any) -> None:
            if sample.kind == zenoh.SampleKind.PUT:  # a token declared (DELETE: undeclared)
                with lock:
                    alive[str(sample.key_expr).removeprefix(prefix)] += 1

        keep.append(bus.session.liveliness().declare_subscriber(prefix + "**", on_alive))
        print("READY", flush=True)
        for line in sys.stdin:
            if line.strip() == "report":
                with lock:
                    out = {"put": dict(puts), "query": dict(queries), "alive": dict(alive)}
                print(f"COUNTS {json.dumps(out)}", flush=True)
            elif line.strip() == "publish":
                with lock:  # its own samples reach its own subscriber: not counted
                    puts[STATE.key(robot)] -= 5
                for _ in range(5):
                    bus.put_raw(STATE.key(robot), b"{}")
                print("PUBLISHED", flush=True)
        for entity in keep:
            entity.undeclare()


if __name__ == "__main__":
    main(*sys.argv[1:5])
