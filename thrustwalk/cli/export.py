"""``thrustwalk export FILE.mcap --rerun OUT.rrd``: a recording as a rerun file, robot and charts.

The recording's state, CRD predictions and MPC diagnostics of one robot go through
:mod:`web.rerun_log`, the module the live rerun bridge logs with, so ``rerun OUT.rrd`` shows
what the bridge shows: the URDF animated by the base pose and joint angles, thrust and push
arrows, feet coloured by predicted contact, and the dashboard's scalars, on the ``sim``
timeline (``RobotState.t_s``). Messages are converted in blocks of ``--block`` states
(columnar logging); CRD and MPC messages are placed at the sim time of the tick they answer.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import msgspec
import numpy as np
import rerun as rr

from shared.args import add_config_args, load_from_args
from shared.config import StackConfig
from shared.mcap_read import TruncatedRecordingError, iter_messages
from shared.messages import CrdPrediction, MpcDiagnostics, Msg, RobotState
from shared.robot import load_robot
from shared.topics import CRD_PREDICTION, MPC_DIAGNOSTICS, ROOT, STATE
from web.rerun_log import RerunLog


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``export FILE --rerun OUT.rrd [--robot NAME] [--block N] [--truncated]``."""
    add_config_args(parser)
    parser.add_argument("file", type=Path, help="an MCAP recording")
    parser.add_argument("--rerun", type=Path, required=True, metavar="OUT.rrd", help="rerun file")
    parser.add_argument(
        "--robot", default=None, help="the robot to export (default: the only one recorded)"
    )
    parser.add_argument("--block", type=int, default=2000, help="states converted at a time")
    parser.add_argument(
        "--truncated", action="store_true", help="export the complete part of a damaged file"
    )


def recorded_robots(path: Path, *, allow_truncated: bool) -> Counter[str]:
    """States per robot in the recording (``thrustwalk/<robot>/state`` keys)."""
    robots: Counter[str] = Counter()
    for key, _, _ in iter_messages(path, allow_truncated=allow_truncated):
        parts = key.split("/")
        if len(parts) == 3 and parts[0] == ROOT and parts[2] == "state":
            robots[parts[1]] += 1
    return robots


@dataclass
class Blocks:
    """Messages waiting to be logged; CRD and MPC times come from the ticks of the states."""

    log: RerunLog
    control_dt_s: float
    states: list[RobotState] = field(default_factory=list)
    crd: list[CrdPrediction] = field(default_factory=list)
    mpc: list[MpcDiagnostics] = field(default_factory=list)
    tick_time: dict[int, float] = field(default_factory=dict)
    counts: Counter[str] = field(default_factory=Counter)

    def time_of(self, tick: int) -> float:
        """Sim time of ``tick``: the state's ``t_s`` if recorded, else ``tick * control_dt_s``."""
        return self.tick_time.get(tick, tick * self.control_dt_s)

    def add(self, msg: Msg) -> None:
        """Queue one message (a state also records the time of its tick)."""
        if isinstance(msg, RobotState):
            self.tick_time[msg.tick] = msg.t_s
            self.states.append(msg)
        elif isinstance(msg, CrdPrediction):
            self.crd.append(msg)
        elif isinstance(msg, MpcDiagnostics):
            self.mpc.append(msg)

    def flush(self) -> None:
        """Log what is waiting."""
        self.log.log_states(self.states)
        self.log.log_crd(self.crd, np.array([self.time_of(c.tick) for c in self.crd]))
        self.log.log_mpc(self.mpc, np.array([self.time_of(m.tick) for m in self.mpc]))
        self.counts.update(state=len(self.states), crd=len(self.crd), mpc=len(self.mpc))
        self.states, self.crd, self.mpc = [], [], []


def export_rerun(
    path: Path,
    out: Path,
    cfg: StackConfig,
    robot: str,
    *,
    block: int = 2000,
    allow_truncated: bool = False,
) -> Counter[str]:
    """Write ``robot``'s messages of ``path`` to the rerun file ``out``; counts per kind."""
    model, params = load_robot(cfg)
    rec = rr.RecordingStream(f"thrustwalk_{robot}", recording_id=f"{path.stem}_{robot}")
    d = cfg.dashboard
    log = RerunLog(
        rec,
        model,
        params.urdf_path(Path(cfg.configs_dir)),
        thrust_m_per_n=d.thrust_arrow_m_per_n,
        push_m_per_n=d.push_arrow_m_per_n,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    rec.save(out, default_blueprint=log.blueprint())
    rec.send_recording_name(path.name)
    log.log_robot()
    blocks = Blocks(log, cfg.rates.control_dt_s)
    decoders: dict[str, Callable[[bytes], Msg]] = {
        STATE.key(robot): msgspec.json.Decoder(RobotState).decode,
        CRD_PREDICTION.key(robot): msgspec.json.Decoder(CrdPrediction).decode,
        MPC_DIAGNOSTICS.key(robot): msgspec.json.Decoder(MpcDiagnostics).decode,
    }
    try:
        for key, _, payload in iter_messages(path, allow_truncated=allow_truncated):
            decode = decoders.get(key)
            if decode is not None:
                blocks.add(decode(payload))
                if len(blocks.states) >= block:
                    blocks.flush()
        blocks.flush()
    finally:
        rec.flush()
        rec.disconnect()
    return blocks.counts


def run(args: argparse.Namespace) -> int:
    """Export; print how many messages of each kind went into the rerun file."""
    if not args.file.is_file():
        print(f"export: {args.file}: no such file", file=sys.stderr)
        return 1
    if args.block < 1:
        print("export: --block must be >= 1", file=sys.stderr)
        return 2
    try:
        robots = recorded_robots(args.file, allow_truncated=args.truncated)
    except TruncatedRecordingError as err:
        print(f"export: {err} (or pass --truncated)", file=sys.stderr)
        return 1
    robot = args.robot
    if robot is None:
        if len(robots) != 1:
            names = ", ".join(sorted(robots)) or "none"
            print(
                f"export: pass --robot (robots with a state in the file: {names})", file=sys.stderr
            )
            return 1
        robot = next(iter(robots))
    elif robot not in robots:
        print(f"export: no state of robot {robot!r} in {args.file}", file=sys.stderr)
        return 1
    cfg = load_from_args(args)
    counts = export_rerun(
        args.file, args.rerun, cfg, robot, block=args.block, allow_truncated=args.truncated
    )
    print(
        f"exported {counts['state']} states, {counts['crd']} CRD predictions and "
        f"{counts['mpc']} MPC diagnostics of {robot} to {args.rerun}"
    )
    return 0
