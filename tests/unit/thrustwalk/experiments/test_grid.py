"""Push trials and grids (thrustwalk.experiments.grid) and the protocols they come from."""

from __future__ import annotations

import itertools

import pytest

from shared.config import load_stack
from thrustwalk.experiments.grid import DIRECTIONS, e2_trials, onset_s, sweep_trials, trial
from thrustwalk.experiments.protocol import (
    GaitsProtocol,
    PushProtocol,
    TransferProtocol,
    domain_overrides,
    load_protocol,
)

PERIOD = 0.5  # the trot's 2 Hz


def protocol() -> PushProtocol:
    return load_protocol(PushProtocol, "push")


def test_the_sweep_is_every_force_direction_seed_and_controller() -> None:
    p = protocol()
    trials = sweep_trials(p, ("none", "nominal", "crd"), PERIOD)
    assert len(trials) == 8 * 4 * 5 * 3 == 480
    assert len({t.key for t in trials}) == len(trials)
    assert sorted({t.force_n for t in trials}) == [5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
    assert {t.direction for t in trials} == {"+y", "-y", "+x", "-x"}
    assert {t.duration_s for t in trials} == {0.5}
    controllers = [t.controller for t in trials]  # controller-major: one switch per controller
    assert sum(a != b for a, b in itertools.pairwise(controllers)) == 2


def test_seeds_spread_the_onset_over_one_gait_cycle() -> None:
    p = protocol()
    assert [onset_s(p, s, PERIOD) for s in range(6)] == [2.0, 2.1, 2.2, 2.3, 2.4, 2.0]


def test_e2_is_the_papers_push() -> None:
    (t,) = e2_trials(protocol(), ("crd",), PERIOD)
    assert (t.force_n, t.direction, t.onset_s, t.duration_s) == (15.0, "+y", 2.0, 0.5)
    assert t.force_vector_n == (0.0, 15.0, 0.0)
    assert t.episode_s == 5.5
    assert t.key == "crd/15N/+y/s0"


@pytest.mark.parametrize("direction", sorted(DIRECTIONS))
def test_a_trial_schedules_exactly_its_push_in_the_scenario(direction: str) -> None:
    t = trial(
        protocol(),
        controller="nominal",
        force_n=25.0,
        direction=direction,  # type: ignore[arg-type]
        seed=3,
        gait_period_s=PERIOD,
    )
    cfg = t.spec("push").load()
    (push,) = cfg.scenario.pushes
    assert push.start_s == pytest.approx(2.3)
    assert push.duration_s == 0.5
    assert push.force_n == tuple(25.0 * u for u in DIRECTIONS[direction])  # type: ignore[index]
    assert cfg.scenario.duration_s == pytest.approx(2.3 + 0.5 + 3.0)
    assert cfg.sim.seed == 3 and cfg.scenario.gait == "trot"


def test_the_protocol_files_load() -> None:
    gaits = load_protocol(GaitsProtocol, "gaits")
    assert gaits.cat.scenario == "cat" and gaits.trot.scenario == "trot"
    transfer = load_protocol(TransferProtocol, "transfer")
    assert transfer.domain.latency_ticks[0] > 0 and transfer.heldout_seed != transfer.train_seed
    assert load_protocol(PushProtocol, "push", ("sweep.seeds=[0]",)).sweep.seeds == (0,)


def test_the_stand_in_overrides_change_only_what_differs_from_the_nominal_robot() -> None:
    dom = load_protocol(TransferProtocol, "transfer").domain
    sets = domain_overrides(dom)
    assert not any("init_xy_offset_m" in s for s in sets)  # left to collect's randomisation
    got = load_stack(list(sets)).sim.domain
    assert got == dom
    assert {s.split("=")[0] for s in sets} == {
        "sim.domain.mass_scale",
        "sim.domain.friction",
        "sim.domain.servo_kp_scale",
        "sim.domain.thrust_scale",
        "sim.domain.latency_ticks",
    }
