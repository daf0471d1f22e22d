"""Collection plans: seeded, balanced over gaits, within the configured ranges, valid --set."""

from __future__ import annotations

import itertools

from shared.config import load_stack
from shared.config.crd import CrdCollectConfig
from thrustwalk.learn.collect_plan import plan_episode

CFG = CrdCollectConfig()


def test_same_seed_same_plan_other_seed_other_plan() -> None:
    assert [plan_episode(CFG, 5, i) for i in range(6)] == [
        plan_episode(CFG, 5, i) for i in range(6)
    ]
    assert plan_episode(CFG, 5, 0) != plan_episode(CFG, 6, 0)


def test_plans_respect_the_ranges_and_alternate_gaits() -> None:
    plans = [plan_episode(CFG, 0, i) for i in range(40)]
    assert [p.gait for p in plans[:4]] == ["trot", "cat", "trot", "cat"]
    assert len({p.robot for p in plans}) == 40
    axes = set()
    for p in plans:
        assert CFG.init_x_m[0] <= p.init_xy_m[0] <= CFG.init_x_m[1]
        assert CFG.n_pushes[0] <= len(p.pushes) <= CFG.n_pushes[1]
        for push in p.pushes:
            assert push.start_s + push.duration_s <= CFG.duration_s
            magnitude = max(abs(f) for f in push.force_n)
            assert CFG.push_force_n[0] <= magnitude <= CFG.push_force_n[1]
            axes.add(next(i for i, f in enumerate(push.force_n) if f != 0.0))
    assert axes == {0, 1}  # pushes along x and along y


def test_overrides_are_a_valid_config() -> None:
    for i in range(4):
        plan = plan_episode(CFG, 1, i)
        cfg = load_stack(plan.overrides())
        assert cfg.robot == plan.robot
        assert cfg.mpc.excitation.std_n == plan.excitation_std_n
        assert cfg.mpc.excitation.seed == plan.excitation_seed
        assert len(cfg.scenario.pushes) == len(plan.pushes)
        assert cfg.sim.domain.init_xy_offset_m[1] == (plan.init_xy_m[1],) * 2


def test_pushes_never_overlap() -> None:
    """The plant refuses stacked pushes: a plan's pushes are sequential with a gap."""
    for i in range(200):
        pushes = plan_episode(CFG, 0, i).pushes
        for a, b in itertools.pairwise(pushes):
            assert b.start_s >= a.start_s + a.duration_s + 0.2 - 1e-9
