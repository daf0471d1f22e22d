"""``state_codec_us``: what one RobotState costs to put on and take off the bus, in-process.

The bus's own codec: ``msgspec.json.Encoder().encode`` (what ``Publisher.put`` does) and the
typed, validating ``msgspec.json.Decoder(RobotState).decode`` every subscriber runs (lengths,
ranges, finiteness). The state is a real one: the plant's after 0.2 s of a stand, so every
float has its full digits (a state of round numbers encodes faster than the plant's).
``state_codec_us`` is encode + decode per sample; ``state_encode_us`` and ``state_decode_us``
are timed separately in the same run.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import msgspec
import numpy as np

from shared.config import load_stack
from shared.messages import RobotState
from shared.stats import percentiles_us

_WARMUP = 200


def real_state(ticks: int = 100) -> RobotState:
    """The sim plant's state after ``ticks`` control ticks holding the stand pose,
    the props spinning."""
    from services.sim.plant import Plant  # noqa: PLC0415 (PyBullet only when this bench runs)

    plant = Plant(load_stack(["sim.settle_s=0.1"]))
    try:
        state = plant.state
        speed = np.full(4, 150.0)  # the props spin: thrust and speeds are not zeros
        for _ in range(ticks):
            state = plant.step(plant.stand_rad, speed, ages=(0, 1))
        return state
    finally:
        plant.close()


def bench_codec(args: argparse.Namespace) -> dict[str, Any]:
    """``state_codec_us`` (and encode, decode alone) over ``args.n`` samples."""
    state = real_state()
    encode = msgspec.json.Encoder().encode
    decode = msgspec.json.Decoder(RobotState).decode
    payload = encode(state)
    if decode(payload) != state:
        raise AssertionError("RobotState does not survive a JSON round trip")
    n = max(int(args.n), 100)
    both, enc, dec = [], [], []
    for k in range(_WARMUP + n):
        t0 = time.perf_counter()
        decode(encode(state))
        t1 = time.perf_counter()
        p = encode(state)
        t2 = time.perf_counter()
        decode(p)
        t3 = time.perf_counter()
        if k >= _WARMUP:
            both.append(t1 - t0)
            enc.append(t2 - t1)
            dec.append(t3 - t2)
    return {
        "state_codec_us": {**percentiles_us(both), "n": n, "bytes": len(payload)},
        "state_encode_us": percentiles_us(enc),
        "state_decode_us": percentiles_us(dec),
    }
