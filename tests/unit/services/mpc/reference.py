"""Frozen answers of the MPC core on real states, and the script that records them.

``mpc_reference.npz`` (next to this file) holds, per scenario (trot and cat, with a push), the
inputs the MPC got in the in-process chain (thrustwalk.experiments.inproc, CRD MPC): every
due RobotState and its CrdPrediction, as msgpack bytes (exact floats), the resolved stack
config (so the reference follows the code, not later edits of configs/ or the checkpoint), and
a digest of the exact bytes of every reply. test_reference.py replays the inputs through a
fresh :class:`MpcLoop` in crd mode and again in nominal mode and requires the same bytes.
``solve_us`` (a wall-clock time) is zeroed before hashing. Every ``SAMPLE_EVERY``-th reply's
floats are also stored, to tell by how much a changed answer differs.

Regenerate (only when a change of the outputs is intended)::

    python -m tests.unit.services.mpc.reference
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt

from services.mpc.loop import MpcLoop, Reply
from services.mpc.service import build_loop, resolve_from_checkpoint
from shared.config.stack import CONFIGS_DIR, StackConfig
from shared.messages import ControllerMode, CrdPrediction, RobotState

FloatArray = npt.NDArray[np.float64]
PATH = Path(__file__).with_name("mpc_reference.npz")
SECONDS = 3.0  # of each recorded episode
SAMPLE_EVERY = 10
SCENARIOS = ("trot", "cat")
MODES: tuple[ControllerMode, ...] = ("crd", "nominal")
PUSH = "scenario.pushes=[{start_s: 1.5, duration_s: 0.4, force_n: [0.0, 20.0, 0.0]}]"


@dataclass(frozen=True)
class Answer:
    """One reply: the bytes it hashes to, its floats, whether they are all Python floats."""

    digest: int
    floats: FloatArray
    all_python_floats: bool


def reply_answer(reply: Reply) -> Answer:
    """The reply's ThrustCommand and MpcDiagnostics (``solve_us`` zeroed), as bytes and floats."""
    t, d = reply.thrust, msgspec.structs.replace(reply.diagnostics, solve_us=0.0)
    h = hashlib.blake2b(digest_size=8)
    h.update(msgspec.msgpack.encode(t))
    h.update(msgspec.msgpack.encode(d))
    values = (
        *t.thrust_n, *t.prop_speed_rad_s, *d.pred_roll_rad, *d.pred_pitch_rad, *d.pred_yaw_rad,
        *d.residual_ang_acc_rad_s2, *d.thrust_n,
    )  # fmt: skip
    floats = np.zeros(4 + 4 + 3 * 20 + 3 + 4)
    floats[: len(values)] = values
    return Answer(
        int.from_bytes(h.digest(), "little"), floats, all(type(v) is float for v in values)
    )


def _pack(items: list[bytes]) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.int64]]:
    offsets = np.cumsum([0, *(len(b) for b in items)]).astype(np.int64)
    return np.frombuffer(b"".join(items), dtype=np.uint8), offsets


def _unpack(data: npt.NDArray[np.uint8], offsets: npt.NDArray[np.int64]) -> list[bytes]:
    raw = data.tobytes()
    return [raw[int(a) : int(b)] for a, b in itertools.pairwise(offsets.tolist())]


def inputs(
    data: dict[str, Any], scenario: str
) -> tuple[StackConfig, list[tuple[RobotState, CrdPrediction]]]:
    """The stored config and (state, prediction) pairs of ``scenario``."""
    cfg = msgspec.json.decode(bytes(data[f"{scenario}_config"]), type=StackConfig)
    # Where the checkout lies is not part of the answer: read the robot from this one.
    cfg = msgspec.structs.replace(cfg, configs_dir=str(CONFIGS_DIR))
    states = _unpack(data[f"{scenario}_states"], data[f"{scenario}_state_offsets"])
    preds = _unpack(data[f"{scenario}_preds"], data[f"{scenario}_pred_offsets"])
    pairs = [
        (msgspec.msgpack.decode(s, type=RobotState), msgspec.msgpack.decode(p, type=CrdPrediction))
        for s, p in zip(states, preds, strict=True)
    ]
    return cfg, pairs


def replay(
    cfg: StackConfig, pairs: list[tuple[RobotState, CrdPrediction]], mode: ControllerMode
) -> list[Answer]:
    """The answers of a fresh loop in ``mode`` to the pairs (prediction first, as the chain)."""
    loop: MpcLoop = build_loop(
        msgspec.structs.replace(cfg, mpc=msgspec.structs.replace(cfg.mpc, mode=mode))
    )
    out: list[Answer] = []
    for state, pred in pairs:
        for reply in loop.on_crd(pred) + loop.on_state(state, 0.0):
            out.append(reply_answer(reply))
    return out


def load() -> dict[str, Any]:
    """The stored arrays."""
    with np.load(PATH) as f:
        return {k: f[k] for k in f.files}


def record() -> dict[str, Any]:
    """Run the chain on each scenario and return what ``PATH`` stores."""
    from thrustwalk.episode import EpisodeSpec  # noqa: PLC0415
    from thrustwalk.experiments.inproc import Chain  # noqa: PLC0415

    out: dict[str, Any] = {}
    for scenario in SCENARIOS:
        spec = EpisodeSpec(
            scenario=scenario, controller="crd", duration_s=SECONDS, overrides=(PUSH,)
        )
        cfg = spec.load()
        chain = Chain(cfg, "crd")
        pairs: list[tuple[bytes, bytes]] = []
        predict = chain.crd.predict

        def recording(
            state: RobotState, predict: Any = predict, pairs: list[tuple[bytes, bytes]] = pairs
        ) -> CrdPrediction:
            pred: CrdPrediction = predict(state)
            pairs.append((msgspec.msgpack.encode(state), msgspec.msgpack.encode(pred)))
            return pred

        chain.crd.predict = recording
        try:
            state = chain.state
            end = round(SECONDS * cfg.rates.control_hz)
            while state.tick < end:
                state = chain.step(state)
        finally:
            chain.close()
        out[f"{scenario}_config"] = np.frombuffer(
            msgspec.json.encode(resolve_from_checkpoint(cfg)), dtype=np.uint8
        )
        out[f"{scenario}_states"], out[f"{scenario}_state_offsets"] = _pack([s for s, _ in pairs])
        out[f"{scenario}_preds"], out[f"{scenario}_pred_offsets"] = _pack([p for _, p in pairs])
        rcfg, decoded = inputs(out, scenario)
        for mode in MODES:
            answers = replay(rcfg, decoded, mode)
            out[f"{scenario}_{mode}_digests"] = np.array(
                [a.digest for a in answers], dtype=np.uint64
            )
            out[f"{scenario}_{mode}_sample_floats"] = np.array(
                [a.floats for a in answers[::SAMPLE_EVERY]]
            )
    return out


if __name__ == "__main__":
    arrays = record()
    np.savez_compressed(PATH, **arrays)
    print(f"wrote {PATH} ({PATH.stat().st_size} bytes)")
