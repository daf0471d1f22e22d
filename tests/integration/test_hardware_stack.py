"""The unchanged gait, CRD and MPC services drive the emulated robot; its recording trains the CRD.

Router + hardware (``hardware.emulate``: the emulators as its child, as ``thrustwalk up
--set plant=hardware --set hardware.emulate=true`` runs them) + gait + crd + mpc + recorder,
realtime, for 10 s of trot. The recorder rotates every 3 s, so the run gives several episodes:
the CRD dataset builder takes them with contact labels absent, and ``thrustwalk train
--freeze-contact`` fine-tunes a model on them.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import msgspec
import numpy as np
import pytest

from shared.bus import Bus
from shared.config import load_stack
from shared.config.zenoh import ZenohConfig
from shared.crd_checkpoint import random_checkpoint, save_checkpoint
from shared.crd_meta import MpcCalibration
from shared.launcher import ProcessGroup, wait_until
from shared.messages import ArmRequest, Health, RobotState
from shared.robot import load_robot
from shared.topics import ARM, HEALTH, STATE
from thrustwalk.learn.dataset import build_samples, load_states

pytestmark = pytest.mark.integration
ROBOT = "hwstack"
RUN_S = 10.0
THRUSTWALK = str(Path(sys.executable).parent / "thrustwalk")


def _udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_gait_crd_mpc_drive_the_emulated_robot_and_the_recording_trains(
    router_endpoint: str, tmp_path: Path
) -> None:
    checkpoint = tmp_path / "init.npz"
    untrained = random_checkpoint(seed=2)
    # what `thrustwalk train` stores and the mpc reads (mpc.crd.trust_z: checkpoint)
    untrained.meta = msgspec.structs.replace(
        untrained.meta, mpc=MpcCalibration(trust_z=(7.5, 15.0), residual_time_constant_s=0.005)
    )
    save_checkpoint(checkpoint, untrained)
    record = tmp_path / "data" / "hw.mcap"
    record.parent.mkdir()
    sets = [
        f"zenoh.router_endpoint={router_endpoint}",
        f"robot={ROBOT}",
        "plant=hardware",
        "lockstep.enabled=false",
        "hardware.emulate=true",
        "hardware.servo.read_timeout_s=0.3",  # a loaded test machine stalls processes
        "hardware.fc.attitude_timeout_s=0.3",
        f"hardware.fc.url=udpin:127.0.0.1:{_udp_port()}",
        f"hardware.emulator.link_dir={tmp_path}",
        "services=[gait, crd, mpc, recorder]",
        "mpc.mode=crd",
        f"crd.checkpoint={checkpoint}",
        f"recorder.path={record}",
        "recorder.rotate_s=3.0",
        # A realtime run on a loaded machine skips ticks (counted by the hardware service; this
        # machine has run it at 120-170 Hz of 500): states up to 8 ticks apart still make samples.
        "crd.data.max_tick_gap=8",
    ]
    argv = ["--scenario", "trot", *(a for s in sets for a in ("--set", s))]
    cfg = load_stack(sets, scenario="trot")
    group = ProcessGroup(out=None)
    states: list[RobotState] = []
    health: dict[str, Health] = {}
    lock = threading.Lock()

    def on_state(s: RobotState) -> None:
        with lock:
            states.append(s)

    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), ROBOT) as bus:
        bus.subscribe(STATE, on_state)
        bus.subscribe(HEALTH, lambda h: health.__setitem__(h.service, h), service="*")
        for name in cfg.processes:
            group.start_service(name, argv)
        try:
            up = wait_until(
                lambda: set(cfg.processes) <= bus.alive_services(0.3) or bool(group.exited()),
                90.0,
            )
            assert up and not group.exited(), {n: list(c.tail) for n, c in group.children.items()}
            t0 = time.monotonic()
            time.sleep(RUN_S / 2)
            reply = bus.request(ARM, ArmRequest(arm=True, reason="stack test"), 3.0)
            assert reply.armed, reply
            time.sleep(max(0.0, RUN_S - (time.monotonic() - t0)))
            assert not group.exited(), group.exited()
            hw_health = health["hardware"]
            with lock:
                run = [s for s in states if s.t_s > 1.0]  # before the stop (and its settle)
            print(
                {
                    n: (round(h.loop_hz), h.handler_us_p50, h.handler_us_p99)
                    for n, h in health.items()
                }
            )
        finally:
            group.stop()
    q = np.array([s.joint_pos_rad for s in run])
    knees = q[:, 2::3]
    print(
        f"{len(run)} states, knee angle std {knees.std(axis=0).round(3)}, "
        f"joint cmd age median {np.median([s.joint_cmd_age_ticks for s in run])}, "
        f"max thrust {max(max(s.thrust_n) for s in run):.2f} N"
    )
    assert (knees.std(axis=0) > 0.02).all()  # the legs trot: the gait's commands arrive
    # Commands arrive throughout (how fresh they are depends on the machine's load: printed).
    assert np.mean([s.joint_cmd_age_ticks >= 0 for s in run]) > 0.9
    assert np.mean([s.thrust_cmd_age_ticks >= 0 for s in run]) > 0.8  # the MPC answers
    assert hw_health.status in ("ok", "degraded"), hw_health.detail

    files = sorted(record.parent.glob("*.mcap"))
    assert len(files) >= 3, files
    model, params = load_robot(cfg)
    total = 0
    for path in files:
        episode, _hash = load_states(path)
        samples = build_samples(episode, model, params, cfg.crd.data, cfg.rates.control_dt_s)
        assert samples.contact is None and samples.force_body_n is None
        total += len(samples)
        path.with_suffix(".json").write_text(json.dumps({"gait": "trot", "plant": "hardware"}))
    print(f"{len(files)} episodes, {total} samples without contact labels")
    assert total > 0.5 * len(run)  # only gaps past 8 ticks (and the first state) lose samples
    out = tmp_path / "tuned.npz"
    train = subprocess.run(
        [
            *(THRUSTWALK, "train", "--data", str(record.parent), "--out", str(out)),
            *("--init", str(checkpoint), "--freeze-contact", "--json"),
            *("--set", "crd.train.max_epochs=2", "--set", "crd.data.max_tick_gap=8"),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert train.returncode == 0, train.stderr[-3000:]
    summary = json.loads(train.stdout.strip().splitlines()[-1])
    print(f"train --freeze-contact: {summary}")
    assert out.is_file() and sum(summary["n_samples"].values()) > 0
