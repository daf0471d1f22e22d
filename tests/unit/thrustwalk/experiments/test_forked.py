"""A trial forked from a shared prefix equals the same trial run from the start.

Runs the real cores in this process (no Zenoh): three short nominal-MPC trials whose pushes start
at different ticks (one between two control ticks), forked from one prefix, against fresh
``run_inproc`` episodes. With the
OSQP backend, which is bit-reproducible: proxsuite's answers differ in the last bits between two
identical episodes (~1e-23 N, measured), which the gait's contacts amplify, so with it no two
runs of any backend are bit-equal (reported to the MPC owner).
"""

from __future__ import annotations

import msgspec
import pytest

from shared.config.scenario import PushSpec
from shared.config.sim import DomainConfig
from thrustwalk.episode import EpisodeSpec
from thrustwalk.experiments.forked import ForkTrial, domain_is_fixed, prefix_config, run_forked
from thrustwalk.experiments.grid import PushTrial
from thrustwalk.experiments.inproc import run_inproc
from thrustwalk.experiments.results import config_hash
from thrustwalk.experiments.runner import JobResult

VOLATILE = {"wall_s", "total_wall_s", "rtf", "forked"}
EXACT = ("mpc.solver.backend=osqp",)


def fork_trial(t: PushTrial) -> ForkTrial:
    return ForkTrial(
        key=t.key,
        spec=t.spec("push", EXACT),
        base=EpisodeSpec(scenario="push", controller=t.controller, seed=t.seed, overrides=EXACT),
        push=PushSpec(start_s=t.onset_s, duration_s=t.duration_s, force_n=t.force_vector_n),
        episode_s=t.episode_s,
    )


def test_forked_trials_equal_fresh_runs() -> None:
    trials = [
        PushTrial("nominal", 20.0, "+y", 0, onset_s=0.6, duration_s=0.2, window_s=0.3),
        PushTrial("nominal", 30.0, "-x", 1, onset_s=0.7, duration_s=0.2, window_s=0.2),
        # between two control ticks (500 Hz): the push starts at a physics step inside one
        PushTrial("nominal", 25.0, "-y", 2, onset_s=0.655, duration_s=0.2, window_s=0.2),
    ]
    done: list[JobResult] = []
    forked = run_forked([fork_trial(t) for t in trials], n_jobs=2, on_done=done.append)
    assert len(done) == 3 and all(r.error is None for r in forked), [r.error for r in forked]
    for t, r in zip(trials, forked, strict=True):
        fresh = run_inproc(t.spec("push", EXACT), stop_on_fall=True)
        a = {k: v for k, v in r.metrics.items() if k not in VOLATILE}
        b = {k: v for k, v in fresh.metrics.items() if k not in VOLATILE}
        assert a == b, t.key
        assert r.config_hash == config_hash(t.spec("push", EXACT).load())
        assert r.outcome is not None and r.outcome.max_roll_deg > 0.0


def test_the_prefix_ignores_the_seed_only_when_the_plant_is_fixed() -> None:
    cfg = EpisodeSpec(scenario="push", seed=4).load()
    assert domain_is_fixed(cfg.sim.domain)
    assert prefix_config(cfg).sim.seed == 0 and prefix_config(cfg).scenario.pushes == ()
    varied = DomainConfig(mass_scale=(0.9, 1.1))
    assert not domain_is_fixed(varied)
    cfg2 = msgspec.structs.replace(cfg, sim=msgspec.structs.replace(cfg.sim, domain=varied))
    assert prefix_config(cfg2).sim.seed == 4


def test_a_trial_whose_config_is_not_its_base_plus_push_is_refused() -> None:
    t = PushTrial("nominal", 20.0, "+y", 0, onset_s=0.6, duration_s=0.2, window_s=0.3)
    wrong = ForkTrial(
        key=t.key,
        spec=t.spec("push", ("sim.gravity_m_s2=9.0",)),
        base=EpisodeSpec(scenario="push", controller="nominal"),
        push=PushSpec(start_s=0.6, duration_s=0.2, force_n=(0.0, 20.0, 0.0)),
        episode_s=t.episode_s,
    )
    with pytest.raises(ValueError, match="not its base"):
        run_forked([wrong], n_jobs=1, on_done=lambda _r: None)
