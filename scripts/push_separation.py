"""Can the MPC tell a push from the gait by the nominal model's error? A training-data check.

The counterfactuals of docs/results/findings.md say that switching the learned term off while a
strong push acts would save some 40 N trials. Online the MPC does not know a push is on; what
it can measure is the nominal model's one-step error e_nom = ω̇_meas − ω̇_nom, which is exactly
the CRD training target. This script low-passes that target at MPC-step spacing, the way an
online detector would, and compares its distribution inside recorded pushes (from the episodes'
sidecar plans, lateral pushes of at least FORCE newtons, from 50 ms after their onset) with its
distribution away from every push (none active, none ended within the last 0.5 s). Two estimators: ``power`` (running mean of |e|², as
services/mpc/consistency.py) and ``signed`` (running mean of the vector e, then its norm: the
gait's zero-mean contact transients cancel, a push's steady moment does not).

    .venv/bin/python scripts/push_separation.py data/crd/train_p40b 30 signed 0.1
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from shared.config import load_stack
from shared.robot import load_robot
from thrustwalk.learn.episodes import load_episodes

#: A push's first 50 ms are left out: no causal low-pass has seen it yet.
ONSET_SKIP_S = 0.05
#: "Outside" starts this long after any push ended: the recovery is not the unpushed gait.
AFTER_PUSH_S = 0.5


def detector_values(
    target: np.ndarray, tick: np.ndarray, every: int, decay: float, mode: str
) -> np.ndarray:
    """The detector's value at each MPC step of one episode; restarts at every gap in ``tick``."""
    out = np.full(len(tick), np.nan)
    for phase in range(every):
        power, mean = 0.0, np.zeros(3)  # running mean of |e|², of e
        prev = -1
        for i in np.flatnonzero((tick - tick[0]) % every == phase):
            if prev >= 0 and tick[i] - tick[prev] != every:
                power, mean = 0.0, np.zeros(3)
            e = target[i]
            power = decay * power + (1.0 - decay) * float(e @ e)
            mean = decay * mean + (1.0 - decay) * e
            out[i] = math.sqrt(power) if mode == "power" else float(np.linalg.norm(mean))
            prev = int(i)
    return out


def main(data_dir: Path, min_force_n: float, mode: str, time_constant_s: float) -> None:
    """Print the detector's percentiles inside and outside the pushes of ``data_dir``."""
    if mode not in ("power", "signed"):
        raise SystemExit(f"mode must be power or signed, got {mode!r}")
    cfg = load_stack()
    model, params = load_robot(cfg)
    dt_s = cfg.rates.control_dt_s
    every = round(cfg.mpc.dt_s / dt_s)
    decay = math.exp(-cfg.mpc.dt_s / time_constant_s)
    inside: list[np.ndarray] = []
    outside: list[np.ndarray] = []
    for ep in load_episodes(data_dir, model, params, cfg.crd.data, dt_s):
        plan = json.loads((data_dir / f"{ep.name}.json").read_text())["plan"]
        s = ep.samples
        value = detector_values(s.target, s.tick, every, decay, mode)
        t_s = s.tick * dt_s
        strong = np.zeros(len(t_s), dtype=bool)
        near = np.zeros(len(t_s), dtype=bool)
        for p in plan["pushes"]:
            start, end = p["start_s"], p["start_s"] + p["duration_s"]
            near |= (t_s >= start) & (t_s <= end + AFTER_PUSH_S)
            if abs(p["force_n"][1]) >= min_force_n:
                strong |= (t_s >= start + ONSET_SKIP_S) & (t_s <= end)
        valid = ~np.isnan(value)
        inside.append(value[valid & strong])
        outside.append(value[valid & ~near])
    print(f"{data_dir}: {mode}, tau {time_constant_s} s, lateral pushes >= {min_force_n} N")
    v_in, v_out = np.concatenate(inside), np.concatenate(outside)
    for name, v in (("in pushes", v_in), ("outside", v_out)):
        qs = " ".join(f"p{q:g} {np.percentile(v, q):.1f}" for q in (50.0, 90.0, 99.0))
        print(f"  {name}: {len(v)} MPC steps, {qs} rad/s²")
    # What a detector with its threshold at the unpushed p99 would see of the pushes.
    print(
        f"  in-push steps above the outside p99: {np.mean(v_in > np.percentile(v_out, 99.0)):.1%}"
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]), float(sys.argv[2]), sys.argv[3], float(sys.argv[4]))
