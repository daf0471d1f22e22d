"""Dataset alignment (inputs at k, ground truth over [k, k+1]), recordings, hashes, split."""

from __future__ import annotations

from pathlib import Path

import msgspec
import numpy as np
import pytest

from shared.config.base import ContactSource
from shared.config.crd import CrdDataConfig
from shared.mcap_io import McapFileWriter
from shared.messages import RobotState
from shared.thrust_model import drag_coefficients_m, nominal_ang_acc
from tests.unit.crd_helpers import random_state, robot, stack
from thrustwalk.learn.dataset import (
    Samples,
    build_samples,
    consecutive_pairs,
    load_states,
    target_window_ticks,
)
from thrustwalk.learn.episodes import CACHE_DIR, Episode, load_episode, split_episodes, write_cache

DT = 0.002
CFG = CrdDataConfig(moment_reference="com")  # the paper's free-body nominal; support below


def _stream(n: int, seed: int = 0) -> list[RobotState]:
    """States whose tick is readable from their ω̇ and thrust (k and 0.1 k)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        s = random_state(rng, tick=k)
        out.append(
            msgspec.structs.replace(
                s,
                base_ang_acc_rad_s2=(float(k), 0.0, 0.0),
                thrust_n=(0.1 * k,) * 4,
                foot_contact=(k % 2 == 0, True, False, k % 3 == 0),
            )
        )
    return out


def _build(states: list[RobotState], cfg: CrdDataConfig = CFG) -> Samples:
    model, params = robot()
    return build_samples(states, model, params, cfg, DT)


def test_inputs_from_k_ground_truth_from_k_plus_1() -> None:
    states = _stream(6)
    s = _build(states)
    model, params = robot()
    drag = drag_coefficients_m(params.thruster)
    assert list(s.tick) == [0, 1, 2, 3, 4]
    for i, k in enumerate(s.tick):
        assert s.features[i, 0, 20] == pytest.approx(states[k].thrust_n[0])  # applied at t_k
        assert s.ang_acc_true[i, 0] == k + 1  # mean over [t_k, t_k+1] = state(k+1)'s field
        np.testing.assert_array_equal(
            s.contact[i] if s.contact is not None else [], states[k + 1].foot_contact or ()
        )
        kin = model.kinematics(np.asarray(states[k].joint_pos_rad))
        mean_thrust = 0.5 * (np.asarray(states[k].thrust_n) + states[k + 1].thrust_n)
        np.testing.assert_allclose(s.ang_acc_nominal[i], nominal_ang_acc(kin, mean_thrust, drag))
    np.testing.assert_allclose(s.target, s.ang_acc_true - s.ang_acc_nominal)


def test_resends_are_dropped_and_resets_start_a_segment() -> None:
    a = _stream(4)
    stream = [a[0], a[1], a[1], a[2], a[3], *_stream(3, seed=1)]  # resend of 1, reset to 0
    pairs = consecutive_pairs(stream)
    assert [(p.tick, q.tick) for p, q in pairs] == [(0, 1), (1, 2), (2, 3), (0, 1), (1, 2)]


def test_samples_stop_at_a_fall() -> None:
    states = _stream(8)
    states[5] = msgspec.structs.replace(states[5], base_rpy_rad=(1.0, 0.0, 0.0))
    assert list(_build(states).tick) == [0, 1, 2, 3, 4]
    dropped = _build(states, msgspec.structs.replace(CFG, fallen="drop"))
    assert len(dropped) == 0 and dropped.contact is not None  # labelled, but nothing kept
    assert len(_build(_stream(8), msgspec.structs.replace(CFG, fallen="drop"))) == 7


def test_hardware_without_ground_truth() -> None:
    """No contact labels: None (for --freeze-contact); no ω̇: the same mean from ω."""
    states = [
        msgspec.structs.replace(
            s, foot_contact=None, foot_force_world_n=None, base_ang_acc_rad_s2=None
        )
        for s in _stream(4)
    ]
    s = _build(states)
    assert s.contact is None and s.force_body_n is None
    expected = (np.asarray(states[2].base_ang_vel_rad_s) - states[1].base_ang_vel_rad_s) / DT
    np.testing.assert_allclose(s.ang_acc_true[1], expected)
    # A loaded machine can skip every other tick: no pairs, and still no labels (not empty ones).
    gappy = _build(states[::2])
    assert len(gappy) == 0 and gappy.contact is None and gappy.force_body_n is None
    # A recording that stopped before its first state (a loaded fresh clone made one).
    empty = _build([])
    assert len(empty) == 0 and empty.contact is None and empty.force_body_n is None


def _record(path: Path, states: list[RobotState], t0_ns: int) -> None:
    w = McapFileWriter(path)
    enc = msgspec.json.Encoder()
    for k, s in enumerate(states):
        w.write("thrustwalk/rec/state", t0_ns + k, enc.encode(s))
        if k == 2:
            w.write("thrustwalk/rec/state", t0_ns + k, enc.encode(s))  # lockstep resend
        w.write("thrustwalk/rec/cmd/thrust", t0_ns + k, b"{}")
    w.close()


def test_recording_round_trip_hash_and_cache(tmp_path: Path) -> None:
    states = _stream(6)
    _record(tmp_path / "a.mcap", states, 0)
    _record(tmp_path / "b.mcap", states, 10**15)  # same episode, other wall clock
    loaded, sha_a = load_states(tmp_path / "a.mcap")
    assert [s.tick for s in loaded] == list(range(6))
    assert load_states(tmp_path / "b.mcap")[1] == sha_a
    model, params = robot()
    dt = stack().rates.control_dt_s
    fresh = load_episode(tmp_path / "a.mcap", model, params, CFG, dt)
    cached = load_episode(tmp_path / "a.mcap", model, params, CFG, dt)
    assert fresh.sha256 == cached.sha256 == sha_a
    np.testing.assert_array_equal(fresh.samples.features, cached.samples.features)
    np.testing.assert_array_equal(fresh.samples.target, _build(states).target)


def test_cache_write_is_whole_and_spares_other_writers(tmp_path: Path) -> None:
    """Two trainings build one directory's caches at once (models/README.md runs two)."""
    cache_dir = tmp_path / CACHE_DIR
    cache_dir.mkdir()
    stale = cache_dir / "ep.w1.0000000000000000.npz"
    stale.write_bytes(b"an older key")
    in_flight = cache_dir / "ep.w1.abcdef0123456789.npz.99999.tmp"  # another writer's
    in_flight.write_bytes(b"half")
    current = cache_dir / "ep.w1.abcdef0123456789.npz"
    for value in (1.0, 2.0):  # the second write is another process finishing the same key
        write_cache(current, "ep", 1, "sha", {"x": np.array([value])})
    with np.load(current) as z:
        assert float(z["x"][0]) == 2.0 and str(z["__sha256__"]) == "sha"
    assert not stale.exists() and in_flight.exists()
    assert sorted(p.name for p in cache_dir.iterdir()) == sorted([current.name, in_flight.name])


class _Unwritable:
    """An array whose conversion fails halfway through a cache write (as a full disk would)."""

    def __array__(self, dtype: object = None, copy: object = None) -> np.ndarray:
        raise OSError("no space left on device")


def test_failed_cache_write_leaves_no_file_behind(tmp_path: Path) -> None:
    current = tmp_path / CACHE_DIR / "ep.w1.abcdef0123456789.npz"
    with pytest.raises(OSError, match="no space"):
        write_cache(current, "ep", 1, "sha", {"x": np.array([1.0]), "y": _Unwritable()})
    assert list(current.parent.iterdir()) == []


def _episodes(gaits: list[str]) -> list[Episode]:
    s = _build(_stream(3))
    return [Episode(f"ep{i:02d}", f"sha{i}", {"gait": g}, s) for i, g in enumerate(gaits)]


def test_split_by_episode_disjoint_stratified_seeded() -> None:
    eps = _episodes(["trot", "cat"] * 10)
    split = split_episodes(eps, (0.7, 0.15, 0.15), seed=3)
    roles = [set(split.train), set(split.val), set(split.test)]
    assert sum(map(len, roles)) == 20 and not (
        roles[0] & roles[1] or roles[0] & roles[2] or roles[1] & roles[2]
    )
    gait = {e.name: e.gait for e in eps}
    for role in (split.val, split.test):
        assert {gait[n] for n in role} == {"trot", "cat"}
    assert split == split_episodes(list(reversed(eps)), (0.7, 0.15, 0.15), seed=3)
    assert split != split_episodes(eps, (0.7, 0.15, 0.15), seed=4)
    small = split_episodes(_episodes(["trot"] * 3), (0.7, 0.15, 0.15), seed=0)
    assert len(small.train) == len(small.val) == len(small.test) == 1


def test_window_targets_are_the_mean_over_the_mpc_step() -> None:
    """W = 5: ω̇_true of sample k = mean of state(k+1..k+5)'s; inputs still from state(k)."""
    states = _stream(12)
    per_tick = _build(states)
    s = build_samples(states, *robot(), CFG, DT, window_ticks=5)
    assert list(s.tick) == list(range(7))  # k + 5 <= 11
    for i, k in enumerate(s.tick):
        assert s.ang_acc_true[i, 0] == pytest.approx(np.mean(np.arange(k + 1, k + 6)))
        np.testing.assert_allclose(
            s.ang_acc_nominal[i], per_tick.ang_acc_nominal[k : k + 5].mean(0)
        )
        assert per_tick.contact is not None and s.contact is not None
        np.testing.assert_allclose(s.contact[i], per_tick.contact[k : k + 5].mean(0))
        np.testing.assert_array_equal(s.features[i], per_tick.features[k])
    assert target_window_ticks(stack()) == 5  # mpc.dt_s = 10 ms at 500 Hz


@pytest.mark.parametrize("contacts", ["all_down", "ground_truth"])
def test_support_nominal_is_the_nominal_mpcs_model_at_the_input_contacts(
    contacts: ContactSource,
) -> None:
    """With moment_reference support the target is taken against the MPC's support model,
    pivot under every foot (all_down) or state(k)'s ground-truth contact feet (none down: the
    CoM)."""
    from services.mpc.controller import RobotThrustModel  # noqa: PLC0415 (test-only cross-check)

    states = _stream(7)
    cfg = msgspec.structs.replace(CFG, moment_reference="support", nominal_contacts=contacts)
    s = _build(states, cfg)
    model, params = robot()
    mpc_model = RobotThrustModel(
        model, params.thruster, True, "support", params.contact.foot_radius_m
    )
    com = _build(states)
    differs = 0
    for i, k in enumerate(s.tick):
        feet = states[k].foot_contact if contacts == "ground_truth" else None
        m = mpc_model.acc_per_thrust(np.asarray(states[k].joint_pos_rad), feet)
        mean_thrust = 0.5 * (np.asarray(states[k].thrust_n) + states[k + 1].thrust_n)
        np.testing.assert_allclose(s.ang_acc_nominal[i], m @ mean_thrust, rtol=1e-12, atol=1e-12)
        differs += not np.allclose(s.ang_acc_nominal[i], com.ang_acc_nominal[i])
    assert differs >= len(s) - 1  # tick 0 has no thrust, every other sample moves


def test_skipped_ticks_are_intervals_up_to_max_tick_gap() -> None:
    """A realtime plant skips ticks: a pair g <= G apart is one interval of g ticks, and a
    window ends at the first state at or past t_k + W (span-weighted mean up to it)."""
    states = _stream(14)
    kept = [states[k] for k in (0, 1, 3, 4, 7, 8, 9, 13)]  # gaps of 2, 3 and 4 ticks
    assert list(_build(kept).tick) == [0, 3, 7, 8]  # G = 1: consecutive pairs only
    gap3 = CrdDataConfig(moment_reference="com", max_tick_gap=3)
    per_pair = _build(kept, gap3)
    assert list(per_pair.tick) == [0, 1, 3, 4, 7, 8]  # (9, 13) is 4 apart: a new segment
    i = list(per_pair.tick).index(4)  # 4 -> 7: ω̇ from ω, not state 7's last-period ω̇
    expected = (np.asarray(states[7].base_ang_vel_rad_s) - states[4].base_ang_vel_rad_s) / (3 * DT)
    np.testing.assert_allclose(per_pair.ang_acc_true[i], expected)
    model, params = robot()
    windowed = build_samples(kept, model, params, gap3, DT, window_ticks=2)
    assert list(windowed.tick) == [0, 1, 3, 4, 7]  # 8 -> 9 ends short of 10: dropped
    # Sample 0: rows 0->1 (span 1) and 1->3 (span 2) reach tick 3 >= 2: weights 1 and 2.
    row = {int(k): j for j, k in enumerate(per_pair.tick)}
    for k, rows in {0: (0, 1), 1: (1,), 3: (3, 4), 4: (4,), 7: (7, 8)}.items():
        w = np.array([{0: 1, 1: 2, 3: 1, 4: 3, 7: 1, 8: 1}[r] for r in rows], dtype=float)
        want = (w[:, None] * per_pair.ang_acc_nominal[[row[r] for r in rows]]).sum(0) / w.sum()
        j = list(windowed.tick).index(k)
        np.testing.assert_allclose(windowed.ang_acc_nominal[j], want)
    # Without gaps the gap option changes nothing: G = 3 gives the same samples as G = 1.
    full = build_samples(states, model, params, CFG, DT, window_ticks=5)
    same = build_samples(states, model, params, gap3, DT, window_ticks=5)
    np.testing.assert_array_equal(full.ang_acc_true, same.ang_acc_true)
    np.testing.assert_array_equal(full.tick, same.tick)
