"""MCAP recordings -> CRD training samples: features, geometry, targets, contact labels.

Time alignment (the part that is easy to get wrong). The plant publishes state(k) at t_k; its
``base_ang_acc_rad_s2`` is the mean angular acceleration over the PREVIOUS control period,
(ω_k - ω_{k-1}) / Δt. Online, the crd service sees state(k) and the MPC uses ω̇_res as the
affine term of its first prediction step, which starts at t_k. So one sample pairs what is
observable at t_k with what happens over [t_k, t_{k+1}]:

* inputs from state(k): features (joint angles/rates, FK, base state, the thrust APPLIED at
  t_k: the MPC's new command for tick k is not known to the CRD, which runs before the MPC),
  lever arms d_i, inertia I;
* ground truth from state(k+1): ω̇_true = state(k+1).base_ang_acc (the mean over [t_k, t_k+1];
  when a plant does not provide it, e.g. hardware, the same mean from (ω_k+1 - ω_k) / Δt),
  contact labels and contact forces (the sim reports those of its last physics step, which
  lies inside [t_k, t_k+1]);
* ω̇_nominal = I_k⁻¹ Σ r_i × f̄_i ê_i (``shared.thrust_model``) with f̄ = (f_k + f_k+1) / 2, the
  mean APPLIED thrust over the interval (the motor lag makes thrust continuous, so the
  trapezoid is exact up to O(Δt² / τ_motor)); torques and inertia about the CoM, or with
  ``crd.data.moment_reference: support`` about the ground point under the feet
  ``crd.data.nominal_contacts`` names: all of them (the default, what the MPC knows on the
  robot), or state(k)'s ground-truth contacts (the nominal MPC's model,
  ``shared.thrust_model.support_pivot_m``);
* target = ω̇_true - ω̇_nominal.

Target window. The MPC holds ω̇_res constant over its prediction step Δt_mpc (= W control
ticks, 10 ms = 5 ticks by default) in x_k+1 = A x_k + B u_k + Δt (0, ω̇_res). So the quantity
the CRD should predict from state(k) is the MEAN over [t_k, t_k+W] of the per-tick ground
truth above: ``crd.data.target_window_ticks`` (null = the MPC's step). With W = 1 it is the
per-control-period value. Contact labels become the fraction of the window in contact
(a soft BCE target) and the ground-truth forces their window mean.

Samples need consecutive ticks (k+1 = k + 1): lockstep resends (same tick again) are dropped,
a plant reset (tick going back) starts a new segment. After a fall (|roll| or |pitch| above
``crd.data.fall_tilt_rad``) or an e-stop the rest of the episode is dropped; with
``crd.data.fallen: drop`` a fall drops the whole episode.

Skipped ticks. A realtime plant that falls behind skips ticks (the hardware service does, and
counts them), so its recording has states k and k+g with nothing between. With
``crd.data.max_tick_gap`` G > 1, such a pair with g <= G is one interval of g ticks: ω̇_true
is (ω_k+g - ω_k) / (g Δt), the exact mean over it; ω̇_nominal takes the trapezoid of the
thrust over it. A window of W ticks from t_k then ends at the first recorded state at or past
t_k+W, and its ground truth is the duration-weighted mean over [t_k, that state] (at most
G - 1 ticks longer than W). G = 1 (the default; lockstep never skips) is the rule above,
bit for bit.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt

from shared.config.crd import CrdDataConfig
from shared.config.robot import RobotParams
from shared.config.stack import StackConfig
from shared.features import (
    FEATURE_LAYOUT_VERSION,
    N_FEATURES,
    contact_lever_arms,
    leg_features,
    world_to_body,
)
from shared.layout import N_LEGS
from shared.mcap_read import iter_messages
from shared.messages import RobotState
from shared.robot import RobotModel
from shared.thrust_model import ang_acc_per_thrust_about, drag_coefficients_m

FloatArray = npt.NDArray[np.float64]
_DECODE = msgspec.json.Decoder(RobotState).decode


@dataclass
class Samples:
    """N aligned samples (see the module docstring); BODY frame throughout.

    Attributes:
        tick: (N,) tick k of the input state.
        t_s: (N,) sim time of the input state.
        features: (N, 4, 21) shared.features layout.
        lever_m: (N, 4, 3) CoM -> contact point d_i [m].
        inertia_inv: (N, 3, 3) I⁻¹ about the CoM [1/(kg m²)].
        ang_acc_true: (N, 3) mean ω̇ over the target window from t_k [rad/s²].
        ang_acc_nominal: (N, 3) thrust-only model at the mean applied thrust [rad/s²].
        contact: (N, 4) ground-truth contact in {0, 1}, or None (no labels, e.g. hardware).
        force_body_n: (N, 4, 3) ground-truth contact forces in B, or None.
    """

    tick: npt.NDArray[np.int64]
    t_s: FloatArray
    features: FloatArray
    lever_m: FloatArray
    inertia_inv: FloatArray
    ang_acc_true: FloatArray
    ang_acc_nominal: FloatArray
    contact: FloatArray | None
    force_body_n: FloatArray | None

    def __len__(self) -> int:
        return int(self.tick.shape[0])

    @property
    def target(self) -> FloatArray:
        """(N, 3) the residual the network learns: ω̇_true - ω̇_nominal."""
        return self.ang_acc_true - self.ang_acc_nominal

    def take(self, index: npt.NDArray[np.intp] | slice) -> Samples:
        """A subset (rows ``index``)."""
        values: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self)}
        subset: dict[str, Any] = {k: None if v is None else v[index] for k, v in values.items()}
        return Samples(**subset)

    @staticmethod
    def concat(parts: Sequence[Samples]) -> Samples:
        """All ``parts`` stacked; labels are kept only if every part has them."""
        if not parts:
            raise ValueError("no samples to concatenate")
        out: dict[str, npt.NDArray[np.generic] | None] = {}
        for f in fields(Samples):
            vals = [getattr(p, f.name) for p in parts]
            out[f.name] = None if any(v is None for v in vals) else np.concatenate(vals)
        return Samples(**out)  # type: ignore[arg-type]


def consecutive_pairs(
    states: Iterable[RobotState], max_gap: int = 1
) -> list[tuple[RobotState, RobotState]]:
    """(state(k), state(k+g)) pairs in order, 1 <= g <= ``max_gap``; resends dropped, resets
    (and gaps past ``max_gap``) start a new segment."""
    pairs: list[tuple[RobotState, RobotState]] = []
    prev: RobotState | None = None
    for s in states:
        if prev is not None and s.tick == prev.tick:
            continue  # lockstep resend
        if prev is not None and 1 <= s.tick - prev.tick <= max_gap:
            pairs.append((prev, s))
        prev = s
    return pairs


def target_window_ticks(cfg: StackConfig) -> int:
    """The target window W [control ticks]: ``crd.data.target_window_ticks``, or by default
    the MPC's prediction step ``mpc.dt_s`` (the interval over which it uses ω̇_res)."""
    if cfg.crd.data.target_window_ticks is not None:
        return cfg.crd.data.target_window_ticks
    dt_mpc = float(getattr(cfg.mpc, "dt_s", 1.0 / cfg.rates.mpc_hz))
    return max(round(dt_mpc / cfg.rates.control_dt_s), 1)


def window_average(s: Samples, window: int, span: npt.NDArray[np.int64]) -> Samples:
    """Ground truth averaged over [t_k, t_k+W]; inputs stay at k.

    Row r covers ticks [tick_r, tick_r + span_r] (span 1 unless ticks were skipped, module
    docstring). Row k is kept if rows k, k+1, ... follow each other without a hole up to the
    first row ending at or past tick_k + W; its ground truth is the span-weighted mean of
    those rows. With every span 1 that is rows k..k+W-1 with consecutive ticks.
    """
    n = len(s)
    if (window == 1 and bool((span == 1).all())) or n == 0:
        return s
    end = s.tick + span
    breaks = np.flatnonzero(s.tick[1:] != end[:-1]) + 1
    keep_parts, last_parts = [], []
    for a, b in zip(np.r_[0, breaks], np.r_[breaks, n], strict=True):
        last = a + np.searchsorted(end[a:b], s.tick[a:b] + window, side="left")
        ok = last < b
        keep_parts.append(np.arange(a, b)[ok])
        last_parts.append(last[ok])
    keep, last = np.concatenate(keep_parts), np.concatenate(last_parts)
    duration = end[last] - s.tick[keep]
    weight = span.astype(np.float64)

    def mean(a: FloatArray) -> FloatArray:
        w = weight.reshape(-1, *(1,) * (a.ndim - 1))
        c = np.concatenate([np.zeros((1, *a.shape[1:])), np.cumsum(w * a, axis=0)])
        d = duration.reshape(-1, *(1,) * (a.ndim - 1))
        return np.asarray((c[last + 1] - c[keep]) / d)

    out = s.take(keep)
    out.ang_acc_true = mean(s.ang_acc_true)
    out.ang_acc_nominal = mean(s.ang_acc_nominal)
    if s.contact is not None and s.force_body_n is not None:
        out.contact = mean(s.contact)
        out.force_body_n = mean(s.force_body_n)
    return out


def build_samples(
    states: Iterable[RobotState],
    model: RobotModel,
    params: RobotParams,
    cfg: CrdDataConfig,
    control_dt_s: float,
    *,
    window_ticks: int = 1,
) -> Samples:
    """Align a state stream into samples (module docstring); may return zero samples.

    ``window_ticks`` W > 1 averages the ground truth (ω̇_true, ω̇_nominal, contacts, forces)
    over [t_k, t_k+W] (:func:`window_average`); contact labels become the fraction of the
    window in contact.
    """
    drag = drag_coefficients_m(params.thruster) if cfg.nominal_rotor_drag else None
    radius = params.contact.foot_radius_m
    rows: dict[str, list[FloatArray]] = {f.name: [] for f in fields(Samples)}
    kept = list(states)
    # Decided by the recording, not by its pairs: a hardware recording in which a loaded machine
    # left no consecutive ticks still has no labels (and its empty Samples must say so). A
    # recording without a single state has none either.
    labelled = bool(kept) and all(
        s.foot_contact is not None and s.foot_force_world_n is not None for s in kept
    )
    spans: list[int] = []
    for s0, s1 in consecutive_pairs(kept, cfg.max_tick_gap):
        if s0.estop:
            break
        if max(abs(s0.base_rpy_rad[0]), abs(s0.base_rpy_rad[1])) > cfg.fall_tilt_rad:
            if cfg.fallen == "drop":
                rows, spans = {k: [] for k in rows}, []
            break
        kin = model.kinematics(np.asarray(s0.joint_pos_rad))
        span = s1.tick - s0.tick
        if span == 1 and s1.base_ang_acc_rad_s2 is not None:
            true = np.asarray(s1.base_ang_acc_rad_s2)
        else:  # the plant's ω̇ covers only the last period of a skipped stretch
            dt = span * control_dt_s
            true = (np.asarray(s1.base_ang_vel_rad_s) - s0.base_ang_vel_rad_s) / dt
        spans.append(span)
        mean_thrust = 0.5 * (np.asarray(s0.thrust_n) + np.asarray(s1.thrust_n))
        rows["tick"].append(np.asarray(s0.tick))
        rows["t_s"].append(np.asarray(s0.t_s))
        rows["features"].append(leg_features(s0, kin))
        rows["lever_m"].append(contact_lever_arms(s0, kin, radius))
        rows["inertia_inv"].append(np.asarray(np.linalg.inv(kin.inertia_kg_m2), dtype=np.float64))
        rows["ang_acc_true"].append(true)
        m = ang_acc_per_thrust_about(
            kin,
            cfg.moment_reference,
            contact=s0.foot_contact if cfg.nominal_contacts == "ground_truth" else None,
            foot_radius_m=radius,
            mass_kg=model.total_mass_kg,
            drag_m=drag,
        )
        rows["ang_acc_nominal"].append(m @ mean_thrust)
        if labelled and s1.foot_contact is not None and s1.foot_force_world_n is not None:
            rows["contact"].append(np.asarray(s1.foot_contact, dtype=np.float64))
            forces = np.reshape(s1.foot_force_world_n, (N_LEGS, 3))
            rows["force_body_n"].append(world_to_body(s1, forces))
    per_tick = _stack(rows, labelled)
    windowed = window_average(per_tick, window_ticks, np.array(spans, dtype=np.int64))
    return windowed.take(np.arange(0, len(windowed), cfg.stride_ticks))


def _stack(rows: dict[str, list[FloatArray]], labelled: bool) -> Samples:
    shapes = {
        "tick": (),
        "t_s": (),
        "features": (N_LEGS, N_FEATURES),
        "lever_m": (N_LEGS, 3),
        "inertia_inv": (3, 3),
        "ang_acc_true": (3,),
        "ang_acc_nominal": (3,),
        "contact": (N_LEGS,),
        "force_body_n": (N_LEGS, 3),
    }
    out: dict[str, npt.NDArray[np.generic] | None] = {}
    for name, shape in shapes.items():
        vals = rows[name]
        if name in ("contact", "force_body_n") and not labelled:
            out[name] = None
            continue
        dtype = np.int64 if name == "tick" else np.float64
        out[name] = np.array(vals, dtype=dtype).reshape(-1, *shape)
    return Samples(**out)  # type: ignore[arg-type]


# -- recordings -------------------------------------------------------------------------------


def read_state_payloads(path: Path) -> list[bytes]:
    """Every RobotState payload of the recording's (single) robot, in file order."""
    robot: str | None = None
    out: list[bytes] = []
    for key, _t, payload in iter_messages(path, allow_truncated=True):
        parts = key.split("/")
        if len(parts) != 3 or parts[0] != "thrustwalk" or parts[2] != "state":
            continue
        if robot is None:
            robot = parts[1]
        elif parts[1] != robot:
            raise ValueError(f"{path}: states of two robots ({robot}, {parts[1]}); one expected")
        out.append(payload)
    return out


def load_states(path: Path) -> tuple[list[RobotState], str]:
    """The recording's states with lockstep resends removed, and their content hash.

    The hash is sha256 over the kept payloads in order (wall-clock log times and resends,
    which depend on timing, do not enter): two recordings of one lockstep episode hash alike.
    """
    h = hashlib.sha256(f"crd-states-v{FEATURE_LAYOUT_VERSION}\n".encode())
    states: list[RobotState] = []
    for payload in read_state_payloads(path):
        s = _DECODE(payload)
        if states and s.tick == states[-1].tick:
            continue
        states.append(s)
        h.update(len(payload).to_bytes(8, "little"))
        h.update(payload)
    return states, h.hexdigest()
