"""The thrust MPC (services/mpc): horizon, weights, model options, solver, CRD freshness.

Defaults are the values of ``configs/mpc/default.yaml`` (which documents how they were chosen).
Weights define the cost J = ½ Σ_k (‖θ_k - θ_r‖²_Qθ + ‖ω_k‖²_Qω) + ½ Σ_k (‖f_k - f_b‖²_R + ‖f_k - f_{k-1}‖²_S)
over k = 1..H (states) and k = 0..H-1 (thrusts), θ = (roll, pitch, yaw) [rad], ω body rates
[rad/s], f thrust commands [N], f_b the thrust bias.
"""

from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from shared.config.base import Config, ContactSource

NonNeg = Annotated[float, msgspec.Meta(ge=0.0)]
#: A model-specific MPC setting taken from the CRD checkpoint (its ``mpc``, shared.crd_meta).
FromCheckpoint = Literal["checkpoint"]
FROM_CHECKPOINT: FromCheckpoint = "checkpoint"
Axis3 = tuple[NonNeg, NonNeg, NonNeg]


class MpcWeights(Config, frozen=True, kw_only=True):
    """Diagonal cost weights (see the module docstring for the cost they enter)."""

    angle: Axis3 = (2000.0, 20.0, 0.0)  # Qθ per (roll, pitch, yaw) [1/rad²]
    rate: Axis3 = (20.0, 0.2, 0.2)  # Qω per body axis (x, y, z) [1/(rad/s)²]
    thrust: NonNeg = 3e-3  # R [1/N²]
    thrust_rate: NonNeg = 1e-3  # S on successive commands (f_{-1} = last command) [1/N²]
    thrust_bias_n: NonNeg = 0.0  # R penalises ‖f - bias‖ (idle thrust keeping rotors spinning)
    terminal_scale: NonNeg = 1.0  # multiplies Qθ, Qω at the last step k = H
    # Q_v on the base's BODY-y velocity [1/(m/s)²], predicted as a free body, v̇_y = Σ ê_i,y f_i / m
    # (the props push sideways: one side at f_max is ~0.9 g). 0 = off, the paper's angular-only
    # MPC; the whole problem is then exactly the one without this state.
    lateral_velocity: NonNeg = 1000.0


class MpcModelOptions(Config, frozen=True, kw_only=True):
    """Which effects the prediction model includes beyond the paper's r_i × f_i ê_i."""

    rotor_drag: bool = True  # κ_i f_i ê_i reaction torque (shared.thrust_model)
    motor_lag: bool = True  # first-order thrust lag with the robot's time_constant_s
    euler_rate_map: bool = True  # θ̇ = T(θ_0) ω (exact at k = 0); False: θ̇ = ω
    # Where torques are taken: "com" (the paper: a free body) or "support" (pinned at the ground
    # under the feet in contact, where friction holds the thrust's lateral force; the CoM when
    # no foot touches). See configs/mpc/default.yaml for why it matters.
    moment_reference: Literal["com", "support"] = "support"
    # The feet the support model stands on, for both modes (shared.config.base.ContactSource).
    # Controllers read no ground-truth field (the robot has no contact sensors). The crd mode
    # must match the checkpoint's crd.data.nominal_contacts (the CRD service warns).
    contacts: ContactSource = "all_down"
    # Scale on the roll entries of M for props whose leg is out of contact (1: M as it is; the
    # CRD's target is taken against M at 1). docs/decisions.md has the measured authority.
    swing_roll_scale: Annotated[float, msgspec.Meta(ge=-1.0, le=1.0)] = 1.0


class MpcSolverConfig(Config, frozen=True, kw_only=True):
    """QP backend and its settings (chosen by measurement, see configs/mpc/default.yaml)."""

    backend: Literal["osqp", "proxsuite", "active_set"] = "active_set"
    eps_abs: Annotated[float, msgspec.Meta(gt=0.0)] = 1e-9
    eps_rel: Annotated[float, msgspec.Meta(ge=0.0)] = 0.0
    max_iter: Annotated[int, msgspec.Meta(gt=0)] = 200
    check_termination: Annotated[int, msgspec.Meta(gt=0)] = 5  # OSQP only
    rho: Annotated[float, msgspec.Meta(gt=0.0)] = 0.1  # OSQP only
    adaptive_rho: bool = True  # OSQP only
    refine: bool = False  # finish each answer exactly on its active set (services.mpc.refine)
    refine_rounds: Annotated[int, msgspec.Meta(ge=1)] = 3
    # Rebuild the Hessian only when the kinematics moved it by more than this relative amount
    # (max-abs change of I⁻¹ B_τ and T over its max-abs value); 0 rebuilds it on every solve.
    hessian_refresh_rel: NonNeg = 0.0


class MpcExcitationConfig(Config, frozen=True, kw_only=True):
    """Random thrust added to the solved command (data collection; services/mpc/excitation.py).

    Off unless ``std_n`` > 0. Applied in modes nominal and crd, never in none or under e-stop.
    """

    std_n: NonNeg = 0.0  # per-propeller standard deviation [N]
    hold_s: Annotated[float, msgspec.Meta(gt=0.0)] = 0.05  # held this long (sim time) [s]
    seed: Annotated[int, msgspec.Meta(ge=0)] = 0


class MpcCrdConfig(Config, frozen=True, kw_only=True):
    """How the crd mode uses CrdPrediction."""

    max_age_ticks: Annotated[int, msgspec.Meta(ge=0)] = 10  # realtime: older ⇒ nominal fallback
    lockstep_wait_s: Annotated[float, msgspec.Meta(gt=0.0)] = 2.0  # wall-clock give-up, lockstep
    residual_limit_rad_s2: Annotated[float, msgspec.Meta(gt=0.0)] = 200.0  # larger ⇒ ignored
    # The nominal model the residual was trained against (ω̇_true - ω̇_nominal): must equal
    # crd.data.moment_reference of the checkpoint (the shipped one: support), or the nominal
    # part is counted twice or not at all.
    moment_reference: Literal["com", "support"] = "support"
    # The feet the crd mode's M stands on: "model" as mpc.model.contacts; "predicted" the
    # network's own contact head (CrdPrediction.contact_prob >= 0.5), which the robot has. A
    # residual trained on ground-truth contacts (crd.data.nominal_contacts: ground_truth) then
    # corrects the M it was trained against, with the network's contacts in place of the sim's.
    contacts: Literal["model", "predicted"] = "model"
    # Linearise the learned residual in thrust: ω̇ ≈ (M + J) f + (ω̇_res - J f_applied) with
    # J = CrdPrediction.residual_thrust_jacobian. False: ω̇_res is a disturbance independent of
    # the thrust (the paper's formulation; measured to fall, models/README.md "Limits").
    linearize_thrust: bool = True
    # The residual's part not explained by thrust (ω̇_res - J f_applied) enters prediction step j
    # as exp(-j dt / tau) times itself; null holds it over the horizon (the paper). The network
    # is trained on the mean over ONE step (10 ms) and touchdown transients last a few steps.
    # "checkpoint": the value ``thrustwalk train`` measured on the model's training split and
    # stored in the checkpoint (thrustwalk/learn/calibrate.py); resolved when the mpc core is built
    # (the stack's YAML says so). The number here serves MpcConfig built by hand, which has no
    # checkpoint: the previous model's fit.
    residual_time_constant_s: Annotated[float, msgspec.Meta(gt=0.0)] | FromCheckpoint | None = (
        0.0046
    )
    # The rows (axes) of J the MPC uses; the others are zero, so on those axes the residual is a
    # disturbance independent of the thrust.
    jacobian_axes: tuple[Literal["roll", "pitch", "yaw"], ...] = ("roll", "pitch", "yaw")
    # Low-pass on J across solves (exponential, this time constant); null: each solve's own J.
    jacobian_time_constant_s: Annotated[float, msgspec.Meta(gt=0.0)] | None = 0.05
    # Trust region (z_full, z_zero) on CrdPrediction.feature_z_max: the residual and J are used
    # whole up to z_full, scaled down linearly to nothing at z_zero (then the nominal model is
    # used). A network answers outside its training data at its own risk. null: always trusted;
    # "checkpoint": the model's own (p99, 2 p99), as residual_time_constant_s.
    trust_z: tuple[float, float] | FromCheckpoint | None = None
    # Floor on the learned roll authority: each prop keeps at least this fraction of its
    # nominal roll entry, same sign, in M + J (roll row). The network's derivative is not
    # trained and can cancel a prop's roll moment that the contacts cannot cancel (a swinging
    # leg's prop); the MPC then uses that prop "for free" against the roll it makes worse.
    # null: J is used as it comes.
    roll_authority_floor: Annotated[float, msgspec.Meta(ge=0.0, le=1.0)] | None = None
    # Online consistency check (services/mpc/consistency.py): the learned term is faded while
    # its recent one-step predictions of ω̇ are worse than the nominal model's, averaged with
    # this time constant. null: off.
    consistency_time_constant_s: Annotated[float, msgspec.Meta(gt=0.0)] | None = None
    # R of the crd mode [1/N²] (its thrust weight, tuned for it as nominal's was for nominal);
    # null: the same as weights.thrust.
    thrust_weight: NonNeg | None = None

    def __post_init__(self) -> None:
        if len(set(self.jacobian_axes)) != len(self.jacobian_axes):
            raise ValueError(f"mpc.crd.jacobian_axes repeats an axis: {self.jacobian_axes}")
        z = self.trust_z
        if isinstance(z, tuple) and not 0.0 < z[0] < z[1]:
            raise ValueError(f"mpc.crd.trust_z must be 0 < z_full < z_zero, got {z}")

    @property
    def from_checkpoint(self) -> bool:
        """Whether a setting still names the checkpoint (:func:`resolve_from_checkpoint`)."""
        return FROM_CHECKPOINT in (self.trust_z, self.residual_time_constant_s)

    @property
    def residual_tau_s(self) -> float | None:
        """``residual_time_constant_s`` once resolved (None: the residual is held)."""
        tau = self.residual_time_constant_s
        if isinstance(tau, str):
            raise RuntimeError(
                "mpc.crd.residual_time_constant_s: checkpoint was not resolved (build_loop does)"
            )
        return tau

    def trust(self, feature_z: float) -> float:
        """The weight in [0, 1] the residual gets at ``feature_z`` (1 without a trust region)."""
        if self.trust_z is None:
            return 1.0
        if isinstance(self.trust_z, str):
            raise RuntimeError("mpc.crd.trust_z: checkpoint was not resolved (build_loop does)")
        full, zero = self.trust_z
        return min(1.0, max(0.0, (zero - feature_z) / (zero - full)))


class MpcConfig(Config, frozen=True, kw_only=True):
    """Settings of the mpc service."""

    mode: Literal["none", "nominal", "crd"] = "nominal"
    horizon_steps: Annotated[int, msgspec.Meta(ge=1, le=100)] = 20
    dt_s: Annotated[float, msgspec.Meta(gt=0.0)] = 0.01  # prediction step (= MPC period)
    # Move blocking: the command is held over blocks of these many steps (sum = horizon_steps);
    # None = a free command every step (4·H variables).
    input_blocks: tuple[int, ...] | None = (1, 1, 2, 4, 6, 6)
    thrust_limit_n: Annotated[float, msgspec.Meta(gt=0.0)] | None = None  # None: robot f_max
    weights: MpcWeights = MpcWeights()
    model: MpcModelOptions = MpcModelOptions()
    solver: MpcSolverConfig = MpcSolverConfig()
    crd: MpcCrdConfig = MpcCrdConfig()
    excitation: MpcExcitationConfig = MpcExcitationConfig()

    def for_mode(self, mode: Literal["none", "nominal", "crd"]) -> MpcConfig:
        """These settings as the MPC of ``mode`` solves with them: R is ``crd.thrust_weight``
        in crd when that is set, ``weights.thrust`` otherwise."""
        r = self.crd.thrust_weight
        if mode != "crd" or r is None or r == self.weights.thrust:
            return self
        return msgspec.structs.replace(
            self, weights=msgspec.structs.replace(self.weights, thrust=r)
        )

    def __post_init__(self) -> None:
        if self.input_blocks is not None and (
            sum(self.input_blocks) != self.horizon_steps or min(self.input_blocks) < 1
        ):
            raise ValueError(
                f"input_blocks {self.input_blocks} must be positive and sum to horizon_steps "
                f"= {self.horizon_steps}"
            )
