"""Frozen outputs of the gait core on real states, and the script that records them.

``gait_reference.npz`` (next to this file) holds, per segment, the inputs of the gait core and a
digest of the exact bytes of every answer it gave; test_reference.py replays the inputs and
requires the same bytes. Segments:

* ``trot``, ``cat``: the first seconds of the trot and cat scenarios, states of the in-process
  chain (thrustwalk.experiments.inproc, CRD MPC), answered by :class:`GaitLoop`;
* ``script``: the trot states again, with gait and velocity requests, an unknown gait, both
  e-stops, repeated ticks and a plant reset (:func:`script_events`);
* ``wild``: the bare controller on random attitudes and velocities (joint limits, unreachable
  targets), with :meth:`GaitController.hold_output` now and then; these inputs come from a
  seeded generator (only their digest is stored).

Of a state only what the gait reads is kept (sim time, roll/pitch/yaw, the velocities); the
rest comes from :func:`sample_state`. The gait and robot parameters are stored with the
outputs, so the reference follows the code, not later edits of configs/ (the URDF is read from
configs/). Every ``SAMPLE_EVERY``-th answer is also stored in full, to tell by how much a
changed answer differs.

Regenerate (only when a change of the outputs is intended)::

    python -m tests.unit.services.gait.reference
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt

from services.gait.command import Command
from services.gait.controller import GaitController, GaitOutput, Observation
from services.gait.loop import GaitLoop, Reply
from shared.config import load_stack
from shared.config.gait import GaitConfig
from shared.config.robot import RobotParams, load_robot_params
from shared.messages import GaitCommand, RobotState
from shared.robot import RobotModel
from thrustwalk.benchmarks.sample import sample_state

FloatArray = npt.NDArray[np.float64]
PATH = Path(__file__).with_name("gait_reference.npz")
SECONDS = 3.0  # of each recorded episode
SAMPLE_EVERY = 25
WILD_STEPS = 600
SEGMENTS = ("trot", "cat", "script", "wild")
# t_s, roll, pitch, yaw, vx, vy (W), yaw rate (B): what the gait reads of a RobotState
INPUT_COLUMNS = 7


@dataclass(frozen=True)
class Answer:
    """One answer of the gait as arrays: its floats (in message order), flags, gait, ticks."""

    floats: FloatArray
    flags: npt.NDArray[np.bool_]
    gait: str
    ticks: tuple[int, ...]
    all_python_floats: bool  # every float is a Python float (what the messages are to hold)

    def digest(self) -> int:
        h = hashlib.blake2b(digest_size=8)
        h.update(self.floats.tobytes())
        h.update(self.flags.tobytes())
        h.update(self.gait.encode())
        h.update(np.array(self.ticks, dtype=np.int64).tobytes())
        return int.from_bytes(h.digest(), "little")


def reply_answer(reply: Reply) -> Answer:
    """A loop reply: joint targets, foot targets, phases, velocity; stance and IK flags."""
    j, p = reply.joints, reply.phase
    values = (*j.joint_pos_rad, *p.foot_target_body_m, *p.phase, *p.cmd_vel)
    return Answer(
        np.array(values, dtype=np.float64),
        np.array((*p.stance, *p.ik_ok), dtype=np.bool_),
        p.gait,
        (j.tick, p.tick),
        all(type(v) is float for v in values),
    )


def output_answer(out: GaitOutput, hold: GaitOutput) -> Answer:
    """A controller output and its held form (the e-stop's)."""
    arrays = (out.q_rad, out.q_ik_rad, out.foot_targets_m, out.phase, out.cmd_vel, hold.q_rad)
    return Answer(
        np.concatenate([np.ravel(a) for a in arrays]).astype(np.float64),
        np.concatenate([out.stance, out.reachable]),
        out.gait,
        (),
        True,
    )


def state_of(tick: int, row: FloatArray, estop: bool = False) -> RobotState:
    """A RobotState with the gait's inputs ``row`` (see INPUT_COLUMNS), the rest a sample."""
    t, roll, pitch, yaw, vx, vy, wz = row.tolist()
    return msgspec.structs.replace(
        sample_state(tick),
        t_s=t,
        base_rpy_rad=(roll, pitch, yaw),
        base_lin_vel_m_s=(vx, vy, 0.0),
        base_ang_vel_rad_s=(0.0, 0.0, wz),
        estop=estop,
    )


def input_row(state: RobotState) -> list[float]:
    """The gait's inputs of ``state`` (see INPUT_COLUMNS)."""
    vx, vy, _ = state.base_lin_vel_m_s
    return [state.t_s, *state.base_rpy_rad, vx, vy, state.base_ang_vel_rad_s[2]]


def script_events() -> dict[int, list[Callable[[GaitLoop], None]]]:
    """Row -> what happens to the loop before that row's state (the ``script`` segment)."""

    def req(**kw: Any) -> Callable[[GaitLoop], None]:
        def apply(loop: GaitLoop) -> None:
            with contextlib.suppress(ValueError):  # an unknown gait is refused, changes nothing
                loop.request(GaitCommand(**kw))

        return apply

    def estop(on: bool) -> Callable[[GaitLoop], None]:
        return lambda loop: loop.set_estop(on)

    return {
        500: [req(gait="cat", vx_m_s=0.2)],
        800: [estop(True)],
        840: [estop(False)],
        1000: [req(gait="trot", vx_m_s=0.1, vy_m_s=0.05, yaw_rate_rad_s=0.3)],
        1100: [req(gait="pronk")],
        1200: [req(gait="stand")],
    }


STATE_ESTOP_ROWS = range(900, 930)  # the plant reports its own e-stop
REPEAT_EVERY = 97  # the plant re-sends a state (lockstep): answered again, not stepped
RESET_ROWS = 300  # after the script: the plant resets and sends its first states again


def loop_for(meta: dict[str, Any], segment: str) -> GaitLoop:
    """The loop of ``segment`` with the stored parameters and the scenario's command."""
    return GaitLoop(controller_for(meta), Command(*meta["commands"][segment]))


def controller_for(meta: dict[str, Any]) -> GaitController:
    gait = msgspec.json.decode(meta["gait_config"], type=GaitConfig)
    params = msgspec.json.decode(meta["robot_params"], type=RobotParams)
    cfg = load_stack()
    robot = RobotModel.load(params.urdf_path(Path(cfg.configs_dir)))
    return GaitController(robot, params, gait)


def run_loop(loop: GaitLoop, inputs: FloatArray, scripted: bool) -> Iterator[Answer]:
    """Answers of ``loop`` to the states of ``inputs`` (row k is tick k), scripted or not."""
    events = script_events() if scripted else {}
    for k, row in enumerate(inputs):
        for apply in events.get(k, []):
            apply(loop)
        state = state_of(k, row, estop=scripted and k in STATE_ESTOP_ROWS)
        yield reply_answer(loop.on_state(state))
        if scripted and k % REPEAT_EVERY == 0:
            yield reply_answer(loop.on_state(state))
    if scripted:
        for k, row in enumerate(inputs[:RESET_ROWS]):
            yield reply_answer(loop.on_state(state_of(k, row)))


def wild_inputs() -> FloatArray:
    """(WILD_STEPS, 10) t_s, rpy, velocity in W, angular velocity in B: random, large."""
    rng = np.random.default_rng(1)
    rows = [
        np.concatenate(
            ([k * 0.002], rng.uniform(-1.5, 1.5, 3), rng.uniform(-5, 5, 3), rng.uniform(-10, 10, 3))
        )
        for k in range(WILD_STEPS)
    ]
    return np.array(rows)


def inputs_digest(inputs: FloatArray) -> int:
    """A digest of the exact bytes of ``inputs`` (the wild ones are generated, not stored)."""
    return int.from_bytes(hashlib.blake2b(inputs.tobytes(), digest_size=8).digest(), "little")


def run_wild(ctl: GaitController, inputs: FloatArray) -> Iterator[Answer]:
    """The controller's outputs (and held outputs every 50 steps) for the wild inputs."""
    ctl.request(Command("trot", 5.0, -5.0, 9.0))
    for k, row in enumerate(inputs):
        if k == WILD_STEPS // 2:
            ctl.request(Command("cat", -2.0, 3.0, -9.0))
        out = ctl.step(Observation(float(row[0]), row[1:4], row[4:7], row[7:10]))
        yield output_answer(out, ctl.hold_output() if k % 50 == 0 else out)


def answers(meta: dict[str, Any], data: dict[str, FloatArray], segment: str) -> list[Answer]:
    """Every answer of ``segment`` by the gait code imported now."""
    if segment == "wild":
        return list(run_wild(controller_for(meta), wild_inputs()))
    source = "trot" if segment == "script" else segment
    loop = loop_for(meta, segment)
    return list(run_loop(loop, data[f"{source}_inputs"], scripted=segment == "script"))


def load() -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """The stored metadata and arrays."""
    with np.load(PATH) as npz:
        data = {k: npz[k] for k in npz.files}
    meta = json.loads(bytes(data.pop("meta")).decode())
    return meta, data


def _record_states(scenario: str) -> list[RobotState]:
    """The states the gait answers in the first SECONDS of ``scenario`` (in-process chain)."""
    from thrustwalk.episode import EpisodeSpec  # noqa: PLC0415
    from thrustwalk.experiments.inproc import Chain  # noqa: PLC0415

    cfg = EpisodeSpec(scenario, "crd", duration_s=SECONDS).load()
    chain = Chain(cfg, "crd")
    assert chain.gait is not None
    states = []
    answer = chain.gait.on_state

    def record(state: RobotState) -> Reply:
        states.append(state)
        return answer(state)

    chain.gait.on_state = record  # type: ignore[method-assign]
    try:
        state = chain.state
        while state.tick < round(SECONDS * cfg.rates.control_hz):
            state = chain.step(state)
    finally:
        chain.close()
    return states


def main() -> None:
    """Record the episodes and write PATH with the outputs of the gait code imported now."""
    cfg = load_stack([], scenario="trot")
    params = load_robot_params(cfg.path(cfg.robot_model))
    meta: dict[str, Any] = {
        "gait_config": msgspec.json.encode(cfg.gait).decode(),
        "robot_params": msgspec.json.encode(params).decode(),
        "commands": {},
    }
    data: dict[str, FloatArray] = {}
    for scenario in ("trot", "cat"):
        scen_cfg = load_stack([], scenario=scenario)
        command = [scen_cfg.scenario.gait, *scen_cfg.scenario.cmd_vel]
        meta["commands"][scenario] = command
        if scenario == "trot":
            meta["commands"]["script"] = command
        states = _record_states(scenario)
        assert [s.tick for s in states] == list(range(len(states)))
        inputs = np.array([input_row(s) for s in states])
        # the fields left out do not matter: the real states get the same answers
        real = [reply_answer(a) for a in map(loop_for(meta, scenario).on_state, states)]
        kept = list(run_loop(loop_for(meta, scenario), inputs, scripted=False))
        assert [a.digest() for a in real] == [a.digest() for a in kept]
        data[f"{scenario}_inputs"] = inputs
    data["wild_inputs_digest"] = np.array([inputs_digest(wild_inputs())], dtype=np.uint64)
    for segment in SEGMENTS:
        got = answers(meta, data, segment)
        assert all(a.all_python_floats for a in got)
        data[f"{segment}_digests"] = np.array([a.digest() for a in got], dtype=np.uint64)
        sampled = got[::SAMPLE_EVERY]
        data[f"{segment}_sample_floats"] = np.array([a.floats for a in sampled])
        data[f"{segment}_sample_flags"] = np.array([a.flags for a in sampled])
        print(f"{segment}: {len(got)} answers")
    data["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez_compressed(PATH, allow_pickle=False, **data)
    print(f"wrote {PATH} ({PATH.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
