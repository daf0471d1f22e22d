"""Whole episodes of the plant against frozen reference states, bit for bit.

``reference_states.npz`` holds every RobotState field (and ``Plant.other_contacts``) of two
open-loop episodes driven by ``drive``: thrust on, off, spinning down and cut by the e-stop,
scenario and requested pushes, a joint-speed-limited square wave, a domain draw with command
latency, and a fall (non-foot ground contacts). The plant's cost can change; these numbers
cannot. Equality is exact (``np.array_equal`` and the raw bytes, so -0.0 differs from 0.0).

The file is written by ``python tests/unit/services/sim/test_reference_states.py`` from a
commit whose physics is the reference; it is exact for the pinned PyBullet and numpy wheels.
"""

from __future__ import annotations

import sys
from pathlib import Path

import msgspec
import numpy as np
import numpy.typing as npt

from shared.config import load_stack
from shared.messages import Push, RobotState

REFERENCE = Path(__file__).with_name("reference_states.npz")
_PUSH_A = "scenario.pushes=[{start_s: 0.1, duration_s: 0.05, force_n: [0.0, -20.0, 5.0]}]"
_PUSH_B = "scenario.pushes=[{start_s: 0.02, duration_s: 1.0, force_n: [0.0, 60.0, 0.0]}]"
EPISODES: dict[str, tuple[str, ...]] = {
    "a": ("sim.settle_s=0.2", _PUSH_A),
    "b": (
        "sim.settle_s=0.2",
        "sim.seed=5",
        "sim.domain.mass_scale=[0.9, 1.1]",
        "sim.domain.friction=[0.6, 0.9]",
        "sim.domain.servo_kp_scale=[0.9, 1.1]",
        "sim.domain.thrust_scale=[0.9, 1.1]",
        "sim.domain.latency_ticks=[2, 2]",
        "sim.domain.init_xy_offset_m=[[-0.1, 0.1], [-0.1, 0.1]]",
        _PUSH_B,
    ),
}
TICKS = {"a": 150, "b": 220}


def _commands(name: str, k: int, stand: npt.NDArray[np.float64]) -> tuple[object, ...]:
    """Tick ``k``'s (joint target, prop speed command, ages, estop) of episode ``name``."""
    if name == "a":  # a gentle stepping motion; thrust on, off and cut
        q = stand.copy()
        q[1::3] += 0.15 * np.sin(2 * np.pi * k / 50)
        q[2::3] -= 0.2 * np.sin(2 * np.pi * k / 50)
        if 20 <= k < 80:
            speed = np.array([300.0, 0.0, 250.0, 400.0]) * (k - 19) / 60
        elif 100 <= k < 140:
            speed = np.full(4, 500.0)
        else:
            speed = np.zeros(4)  # spin-down from tick 80 and 140
        return q, speed, (k % 3, k % 5), 120 <= k < 126
    # b: a joint square wave fast enough for the servos' speed limit, thrust on, a fall
    q = stand + (0.6 if (k // 15) % 2 else -0.3)
    return q, np.full(4, 350.0 + 2.0 * k), (0, 0), False


def drive(plant_cls: type) -> dict[str, npt.NDArray[np.generic]]:
    """Run both episodes with ``plant_cls`` (``services.sim.plant.Plant`` or a copy of it)."""
    out: dict[str, npt.NDArray[np.generic]] = {}
    for name, overrides in EPISODES.items():
        plant = plant_cls(load_stack(list(overrides)))
        try:
            states: list[RobotState] = [plant.state]
            other = [plant.other_contacts]
            for k in range(TICKS[name]):
                if name == "a" and k == 90:
                    ack = plant.request_push(Push(force_world_n=(5.0, 10.0, 0.0), duration_s=0.04))
                    assert ack.accepted, ack.reason
                q, speed, ages, estop = _commands(name, k, plant.stand_rad)
                states.append(plant.step(q, speed, ages=ages, estop=estop))
                other.append(plant.other_contacts)
        finally:
            plant.close()
        for field in msgspec.structs.fields(RobotState):
            out[f"{name}/{field.name}"] = np.array([getattr(s, field.name) for s in states])
        out[f"{name}/other_contacts"] = np.array(other)
    return out


def test_states_are_bit_identical_to_the_reference() -> None:
    from services.sim.plant import Plant  # noqa: PLC0415 (pybullet only for this test)

    ref = np.load(REFERENCE)
    got = drive(Plant)
    assert sorted(got) == sorted(ref.files)
    differ = []
    for key in sorted(got):
        a, b = got[key], ref[key]
        if a.shape != b.shape or a.dtype != b.dtype:
            differ.append(f"{key}: {a.dtype}{a.shape} vs {b.dtype}{b.shape}")
        elif not (np.array_equal(a, b) and a.tobytes() == b.tobytes()):
            rows = np.flatnonzero([x.tobytes() != y.tobytes() for x, y in zip(a, b, strict=True)])
            gap = np.abs(a.astype(np.float64) - b.astype(np.float64)).max()
            differ.append(f"{key}: from state {rows[0]}, {rows.size} states, max |diff| {gap:.3g}")
    assert not differ, "\n".join(differ)


def test_the_reference_covers_what_it_claims() -> None:
    ref = np.load(REFERENCE)
    thrust, b_vel = ref["a/thrust_n"], np.abs(ref["b/joint_vel_rad_s"])
    assert (thrust == 0).all(axis=1).sum() > 15 and (thrust > 0).all(axis=1).sum() >= 50
    assert ((thrust > 0).any(axis=1) & (thrust[:, 1] == 0)).sum() > 50  # one prop off
    assert ref["a/estop"].sum() == 6
    assert (np.abs(ref["a/push_force_world_n"]).sum(axis=1) > 0).sum() == 25 + 20
    assert (b_vel > 0.9 * 3.0).any()  # the servo speed envelope
    assert ref["b/other_contacts"].max() > 0  # fallen: shanks or base on the ground


if __name__ == "__main__":
    root = Path(__file__).resolve().parents[4]
    sys.path.insert(0, str(root))
    from services.sim.plant import Plant

    data = drive(Plant)
    np.savez_compressed(REFERENCE, **data)  # type: ignore[arg-type]
    print(f"{REFERENCE}: {REFERENCE.stat().st_size} bytes")
