"""The crd service as a real process: predictions for due ticks only, resends, bad checkpoints."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from shared.bus import Bus
from shared.config.zenoh import ZenohConfig
from shared.crd_checkpoint import random_checkpoint, save_checkpoint
from shared.launcher import ProcessGroup, wait_until
from shared.messages import CrdPrediction
from shared.topics import CRD_PREDICTION, STATE_MPC
from thrustwalk.benchmarks.sample import sample_state

pytestmark = pytest.mark.integration


def _start(endpoint: str, robot: str, checkpoint: Path) -> ProcessGroup:
    group = ProcessGroup(out=None)
    argv = ["--set", f"zenoh.router_endpoint={endpoint}", "--set", f"robot={robot}"]
    group.start_service("crd", [*argv, "--set", f"crd.checkpoint={checkpoint}"])
    return group


def test_predicts_every_mpc_tick_and_answers_resends(router_endpoint: str, tmp_path: Path) -> None:
    path = tmp_path / "m.npz"
    save_checkpoint(path, random_checkpoint(seed=1))
    robot = "crd_service_test"
    with Bus.open(ZenohConfig(router_endpoint=router_endpoint), robot) as bus:
        got: list[CrdPrediction] = []
        lock = threading.Lock()

        def on_pred(p: CrdPrediction) -> None:
            with lock:
                got.append(p)

        bus.subscribe(CRD_PREDICTION, on_pred)
        pub = bus.state_publisher(5)  # as the plant publishes: STATE_MPC on ticks 0, 5, 10
        off_schedule = bus.publisher(STATE_MPC)
        group = _start(router_endpoint, robot, path)
        try:

            def answered(n: int) -> bool:
                pub.put(sample_state(0))  # resent until the route is up, like the plant does
                with lock:
                    return len(got) >= n

            # answered, not liveliness: a liveliness query on a fresh router sometimes never
            # sees the token although the service is up (its log says so)
            up = wait_until(lambda: answered(1), 120.0, period_s=0.2)
            assert up, "\n".join(group.children["crd"].tail)
            for tick in (1, 2, 3, 4, 5, 5, 6, 10):  # 5 twice: a lockstep resend
                pub.put(sample_state(tick))
            off_schedule.put(sample_state(7))  # on the MPC key but not due: ignored
            pub.put(sample_state(10))  # a resend, after it
            assert wait_until(lambda: sum(p.tick == 10 for p in got) == 2, 10.0)
        finally:
            group.stop()
    with lock:
        later = [p for p in got if p.tick != 0]  # late answers to the tick-0 resends aside
        assert [p.tick for p in later] == [5, 5, 10, 10]
        assert later[0] == later[1] and got[0].model_id == "random-shared-s1"


def test_missing_checkpoint_is_a_clear_startup_error(router_endpoint: str, tmp_path: Path) -> None:
    group = _start(router_endpoint, "crd_missing", tmp_path / "absent.npz")
    try:
        child = group.children["crd"]
        assert child.proc.wait(timeout=60) == 1
        log = "\n".join(child.tail)
        assert "absent.npz does not exist" in log and "thrustwalk train" in log
    finally:
        group.stop()
