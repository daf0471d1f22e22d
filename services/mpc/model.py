"""The condensed MPC problem for x = (θ, ω) ∈ R⁶, built from structure instead of dense products.

Conventions
-----------
* θ = (roll, pitch, yaw) [rad], Z-Y-X Euler angles of the base relative to the world
  (``shared.messages``); ω = (ω_x, ω_y, ω_z) [rad/s] the BODY-frame angular velocity (what
  ``RobotState.base_ang_vel_rad_s`` carries and what I ω̇ = τ is written in).
* θ̇ = T(θ) ω with T the Z-Y-X Euler-rate map. The model freezes it at the current attitude,
  T₀ = T(θ₀) (``euler_rate_map: true``) or uses T = I (the small-angle form θ̇ ≈ ω).
* Inputs: f̄_k ∈ R⁴ is the mean thrust [N] over step k, u_k ∈ R⁴ the thrust COMMAND held over
  step k (the decision variable). Without motor lag f̄_k = u_k; with a first-order lag of time
  constant τ, f_{k+1} = α f_k + (1-α) u_k and f̄_k = β f_k + (1-β) u_k (α = e^{-Δt/τ},
  β = (τ/Δt)(1-α), exact for a piecewise-constant command), f_0 = the applied thrust measured now.

Prediction (the paper's Euler discretisation A_d = I + A_c Δt, B_d = B_c Δt, plus the residual as
an affine term, DESIGN.md):

    θ_{k+1} = θ_k + Δt T₀ ω_k
    ω_{k+1} = ω_k + Δt (M f̄_k + ρ_k a)      M = I⁻¹ B_τ (shared.thrust_model), a = ω̇_res

(ρ_k = 1, the residual held over the horizon, unless it is given a decay time constant), so
with g_j = M f̄_j + ρ_j a:  ω_k = ω₀ + Δt Σ_{j<k} g_j  and  θ_k = θ₀ + kΔt T₀ω₀ + Δt² T₀ Σ_{j≤k-2}(k-1-j) g_j.
Stacking rows k = 1..H gives Ω = Ω_free + K_ω U Mᵀ and Θ = Θ_free + K_θ U (T₀M)ᵀ with constant
H×H matrices K_ω, K_θ (U is H×4, row k = u_k). Because Q = diag(Qθ, Qω) is block diagonal,

    P = G_θ ⊗ (T₀M)ᵀQθ(T₀M) + G_ω ⊗ MᵀQωM + I_H ⊗ R + DᵀD ⊗ S,   G = Kᵀ W K   (W: step weights)

where only the two 4×4 blocks depend on the kinematics. With move blocking (U = E V, E a 0/1
H×n_b matrix holding each command over a block of steps) every K gains a factor E on the right
and I_H, DᵀD become EᵀE, (DE)ᵀ(DE): the structure is the same with n_b ≤ H blocks. ``services.mpc.condense`` builds the same
problem the textbook way (A_qp, B_qp) and the tests check both agree. The cost is
J(V) = ½ vec(V)ᵀ P vec(V) + qᵀ vec(V) + const, vec row-major (index 4b + i). The thrust
penalty may be taken about a bias, ½‖u_k - f_b‖²_R (``weights.thrust_bias_n``).

Lateral velocity (``weights.lateral_velocity`` Q_v > 0): the base's body-y velocity v joins ω,
v_{k+1} = v_k + Δt L f̄_k with L = ê_{i,y} / m (a free body: the props push sideways), costed
½ Q_v v_k² (reference 0). It has ω's structure exactly, so it rides in the ω channel: M_ω =
[M; L] (4×4), Qω = diag(Qω, Q_v), ω₀ → (ω₀, v₀), a → (a, 0); Θ uses M alone. With Q_v = 0 none
of this is built and the problem is the angular one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from shared.config.mpc import MpcWeights
from shared.layout import N_PROPS

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
_PITCH_LIMIT_RAD = 1.4  # T(θ) is singular at ±90° pitch; clamp its argument


def euler_rate_matrix(rpy_rad: FloatArray) -> FloatArray:
    """(3, 3) T with (roll, pitch, yaw)˙ = T ω_body, for Z-Y-X Euler angles."""
    phi = float(rpy_rad[0])
    theta = min(max(float(rpy_rad[1]), -_PITCH_LIMIT_RAD), _PITCH_LIMIT_RAD)
    sp, cp = math.sin(phi), math.cos(phi)
    tt, ct = math.tan(theta), math.cos(theta)
    return np.array([[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]])


def lag_coefficients(dt_s: float, time_constant_s: float | None) -> tuple[float, float]:
    """(α, β) of the thrust lag over one step; (0, 0) means no lag (f̄_k = u_k)."""
    if time_constant_s is None or time_constant_s <= 0.0:
        return 0.0, 0.0
    alpha = math.exp(-dt_s / time_constant_s)
    return alpha, (time_constant_s / dt_s) * (1.0 - alpha)


@dataclass(frozen=True, slots=True)
class PredictionInputs:
    """Everything one solve depends on besides the constant horizon; base frame, SI units.

    Attributes:
        acc_per_thrust: (3, 4) M = I⁻¹ B_τ [rad/s² per N].
        euler_rate: (3, 3) T₀ (identity for the small-angle model).
        theta0_rad: (3,) current roll, pitch, yaw.
        omega0_rad_s: (3,) current body rates.
        thrust0_n: (4,) thrust applied now (start of the lag); ignored without lag.
        residual_rad_s2: (3,) ω̇_res held over the horizon (zeros: nominal).
        thrust_prev_n: (4,) the last command, for the thrust-rate term.
        theta_ref_rad: (3,) reference attitude (roll 0, pitch 0, yaw held).
        lateral_acc_per_thrust: (4,) L [m/s² per N], body-y acceleration per newton of each
            thrust; read only when the model has a lateral velocity weight.
        lateral_vel0_m_s: the base's body-y velocity now [m/s]; same condition.
    """

    acc_per_thrust: FloatArray
    euler_rate: FloatArray
    theta0_rad: FloatArray
    omega0_rad_s: FloatArray
    thrust0_n: FloatArray
    residual_rad_s2: FloatArray
    thrust_prev_n: FloatArray
    theta_ref_rad: FloatArray
    lateral_acc_per_thrust: FloatArray | None = None
    lateral_vel0_m_s: float = 0.0


@dataclass(frozen=True, slots=True)
class KinematicTerms:
    """Products of M (3×4) and T₀ (3×3) the QP needs: T₀M, QθT₀M, QωM and the Hessian blocks.

    ``m_omega`` is the ω channel's input matrix: M, or [M; L] with the lateral velocity.
    """

    m: FloatArray
    t: FloatArray
    tm: FloatArray
    q_tm: FloatArray
    q_m: FloatArray
    w_theta: FloatArray  # (T₀M)ᵀQθ(T₀M)
    w_omega: FloatArray  # M_ωᵀQωM_ω
    m_omega: FloatArray

    @property
    def lateral(self) -> FloatArray | None:
        """L (4,), the last row of [M; L], or None without the lateral velocity."""
        return self.m_omega[3] if self.m_omega.shape[0] > 3 else None


class CondensedModel:
    """Constant horizon matrices, and P, q and predictions for given inputs (no allocation games)."""

    def __init__(
        self,
        steps: int,
        dt_s: float,
        weights: MpcWeights,
        lag_time_constant_s: float | None = None,
        input_blocks: tuple[int, ...] | None = None,
        *,
        residual_time_constant_s: float | None = None,
    ) -> None:
        """H = ``steps`` of ``dt_s``; ``lag_time_constant_s`` None: thrust follows commands at once.

        ``input_blocks`` (move blocking): lengths in steps of the intervals over which the command
        is held, summing to H; None = a free command every step. ``residual_time_constant_s``:
        the residual enters step j as ρ_j a with ρ_j = exp(-j Δt / τ); None holds it (ρ_j = 1).
        """
        h, dt = steps, dt_s
        blocks = input_blocks if input_blocks is not None else (1,) * h
        if sum(blocks) != h or min(blocks) < 1:
            raise ValueError(f"input_blocks {blocks} must be positive and sum to {h}")
        self.steps, self.dt_s = h, dt
        self.n_blocks, self.n_vars = len(blocks), N_PROPS * len(blocks)
        #: (H, n_blocks) 0/1: u_k = Σ_b E[k, b] v_b (the decision variable is V, n_blocks × 4).
        self.expand = np.repeat(np.eye(len(blocks)), blocks, axis=0)
        self.bias_n = float(weights.thrust_bias_n)
        self.q_theta = np.diag(np.asarray(weights.angle, dtype=np.float64))
        self.lateral = weights.lateral_velocity > 0.0
        rates = (*weights.rate, weights.lateral_velocity) if self.lateral else weights.rate
        self.q_omega = np.diag(np.asarray(rates, dtype=np.float64))
        self.r, self.s = float(weights.thrust), float(weights.thrust_rate)
        k = np.arange(1, h + 1)[:, None]  # state index k = 1..H (rows)
        j = np.arange(h)[None, :]  # input index j = 0..H-1 (columns)
        l_omega = np.where(j <= k - 1, dt, 0.0)
        l_theta = np.where(j <= k - 2, dt * dt * (k - 1 - j), 0.0)
        alpha, beta = lag_coefficients(dt, lag_time_constant_s)
        self.alpha, self.beta = alpha, beta
        jj = np.arange(h)
        diff = jj[:, None] - jj[None, :]  # k - j for the filter rows k = 0..H-1
        lam = np.where(diff > 0, beta * (1.0 - alpha) * alpha ** np.maximum(diff - 1, 0), 0.0)
        lam += np.eye(h) * (1.0 - beta)
        lam0 = beta * alpha**jj  # weight of f_0 in f̄_k
        self.lam, self.lam0 = lam, lam0
        e = self.expand
        self.k_theta, self.k_omega = l_theta @ lam @ e, l_omega @ lam @ e
        w = np.ones(h)
        w[-1] = weights.terminal_scale
        self.step_weight = w
        self.g_theta = self.k_theta.T @ (w[:, None] * self.k_theta)
        self.g_omega = self.k_omega.T @ (w[:, None] * self.k_omega)
        d = (np.eye(h) - np.eye(h, k=-1)) @ e
        self.g_rate = d.T @ d
        self.g_thrust = e.T @ e
        self.block_len = e.sum(axis=0)
        # Free response as constant H×4 / H×3 maps of the stacked initial terms (see ``_z``):
        # Θ_free = C_θ [θ₀; T₀ω₀; T₀Mf₀; T₀a],  Ω_free = C_ω [ω₀; Mf₀; a].
        ones = np.ones(h)
        tau = residual_time_constant_s
        #: (H,) ρ_j, the residual's weight at step j = 0..H-1
        self.residual_profile = np.exp(-jj * dt / tau) if tau else ones
        rho = self.residual_profile
        self.c_theta = np.column_stack([ones, k[:, 0] * dt, l_theta @ lam0, l_theta @ rho])
        self.c_omega = np.column_stack([ones, l_omega @ lam0, l_omega @ rho])
        self._a_theta = self.k_theta.T @ (w[:, None] * self.c_theta)  # q = A_θ Z_θ QθT₀M + ...
        self._a_omega = self.k_omega.T @ (w[:, None] * self.c_omega)
        self._q_bias = np.outer(-self.r * self.bias_n * self.block_len, np.ones(N_PROPS))
        self._build_pattern()

    # ---------------------------------------------------------------- Hessian

    def _build_pattern(self) -> None:
        """Upper-triangular CSC pattern of the dense n×n Hessian, and block index maps."""
        n, m = self.n_vars, N_PROPS
        cols = np.repeat(np.arange(n), np.arange(1, n + 1))
        rows = np.concatenate([np.arange(c + 1) for c in range(n)])
        self.csc_indices: IntArray = rows.astype(np.intp)
        self.csc_indptr: IntArray = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))]).astype(
            np.intp
        )
        gidx = (rows // m) * self.n_blocks + cols // m
        self._widx = ((rows % m) * m + cols % m).astype(np.intp)
        self._g_theta_x = self.g_theta.ravel()[gidx]
        self._g_omega_x = self.g_omega.ravel()[gidx]
        const = self.r * self.g_thrust + self.s * self.g_rate
        self._const_x = const.ravel()[gidx] * (rows % m == cols % m)
        self._const_dense = np.kron(const, np.eye(m))

    def terms(
        self,
        acc_per_thrust: FloatArray,
        euler_rate: FloatArray,
        lateral_acc_per_thrust: FloatArray | None = None,
    ) -> KinematicTerms:
        """Everything that depends on (M, T₀, L) only: recomputed when the kinematics change.

        ``lateral_acc_per_thrust`` L is required when the model has a lateral velocity weight.
        """
        m, t = acc_per_thrust, euler_rate
        m_omega = m
        if self.lateral:
            if lateral_acc_per_thrust is None:
                raise ValueError("a lateral velocity weight needs lateral_acc_per_thrust")
            m_omega = np.empty((4, N_PROPS))  # [M; L]
            m_omega[:3] = m
            m_omega[3] = lateral_acc_per_thrust
        tm = t @ m
        q_tm, q_m = self.q_theta @ tm, self.q_omega @ m_omega
        return KinematicTerms(
            m=m,
            t=t,
            tm=tm,
            q_tm=q_tm,
            q_m=q_m,
            w_theta=tm.T @ q_tm,
            w_omega=m_omega.T @ q_m,
            m_omega=m_omega,
        )

    def input_terms(self, x: PredictionInputs) -> KinematicTerms:
        """:meth:`terms` of the matrices in ``x``."""
        return self.terms(x.acc_per_thrust, x.euler_rate, x.lateral_acc_per_thrust)

    def blocks(
        self, acc_per_thrust: FloatArray, euler_rate: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The kinematics-dependent 4×4 blocks (W_θ, W_ω) = ((T₀M)ᵀQθ(T₀M), MᵀQωM)."""
        k = self.terms(acc_per_thrust, euler_rate)
        return k.w_theta, k.w_omega

    def hessian_upper_values(self, w_theta: FloatArray, w_omega: FloatArray) -> FloatArray:
        """P's upper triangle in the order of (``csc_indices``, ``csc_indptr``) (OSQP's ``Px``)."""
        wi = self._widx
        return np.asarray(
            self._g_theta_x * w_theta.ravel()[wi]
            + self._g_omega_x * w_omega.ravel()[wi]
            + self._const_x
        )

    def hessian_dense(
        self, w_theta: FloatArray, w_omega: FloatArray, out: FloatArray | None = None
    ) -> FloatArray:
        """P as a dense symmetric n×n array, written into ``out`` (n×n, C order) if given."""
        n, b = self.n_vars, self.n_blocks
        p = np.empty((n, n)) if out is None else out
        p4 = p.reshape(b, N_PROPS, b, N_PROPS)  # a view: P[4a + i, 4c + j] = p4[a, i, c, j]
        np.multiply(self.g_theta[:, None, :, None], w_theta[None, :, None, :], out=p4)
        p4 += self.g_omega[:, None, :, None] * w_omega[None, :, None, :]
        p += self._const_dense
        return p

    # ---------------------------------------------------------------- gradient, prediction

    def _z(self, k: KinematicTerms, x: PredictionInputs) -> tuple[FloatArray, FloatArray]:
        """Z_θ (4×3, first row θ₀ - θ_ref) and Z_ω (3×3, or 3×4 with the lateral velocity):
        the stacked initial terms."""
        omega0, residual = x.omega0_rad_s, x.residual_rad_s2
        if self.lateral:
            omega0 = np.append(omega0, x.lateral_vel0_m_s)
            residual = np.append(residual, 0.0)
        z_omega = np.array([omega0, k.m_omega @ x.thrust0_n, residual])
        z_theta = np.empty((4, 3))
        z_theta[0] = x.theta0_rad - x.theta_ref_rad
        z_theta[1:] = z_omega[:, :3] @ k.t.T
        return z_theta, z_omega

    def gradient(self, x: PredictionInputs, k: KinematicTerms | None = None) -> FloatArray:
        """q (n,) of J = ½VᵀPV + qᵀV for inputs ``x`` (references: θ_ref, ω = 0).

        ``k`` must be ``terms(x.acc_per_thrust, x.euler_rate)`` if given (computed otherwise).
        """
        return self.gradient_and_z(x, k)[0]

    def gradient_and_z(
        self, x: PredictionInputs, k: KinematicTerms | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """(q, Z_θ): :meth:`gradient` and the stacked initial terms of Θ it was built from,
        which :meth:`predict_attitude` takes (the prediction of a solve without redoing them)."""
        k = k if k is not None else self.input_terms(x)
        z_theta, z_omega = self._z(k, x)
        q: FloatArray = (
            self._a_theta @ (z_theta @ k.q_tm) + self._a_omega @ (z_omega @ k.q_m) + self._q_bias
        )
        q[0] -= self.s * x.thrust_prev_n
        return q.ravel(), z_theta

    def predict_attitude(
        self, z_theta: FloatArray, theta_ref_rad: FloatArray, tm: FloatArray, v: FloatArray
    ) -> FloatArray:
        """Θ (H×3) of :meth:`predict` from Z_θ (:meth:`gradient_and_z`), θ_ref and T₀M of the
        same inputs, for the decision variable ``v``: the same operations, Ω left out."""
        vm = np.reshape(v, (self.n_blocks, N_PROPS))
        theta = self.c_theta @ z_theta + theta_ref_rad
        return np.asarray(theta + self.k_theta @ vm @ tm.T)

    def free_response(self, x: PredictionInputs) -> tuple[FloatArray, FloatArray]:
        """(Θ_free, Ω_free): H×3 and H×3 (H×4 with the lateral velocity as the last column),
        the prediction for V = 0 (rows k = 1..H)."""
        z_theta, z_omega = self._z(self.input_terms(x), x)
        return self.c_theta @ z_theta + x.theta_ref_rad, self.c_omega @ z_omega

    def predict(self, x: PredictionInputs, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(Θ, Ω) as :meth:`free_response`, for the decision variable ``v`` (n,) or
        (n_blocks, 4)."""
        vm = np.reshape(v, (self.n_blocks, N_PROPS))
        theta, omega = self.free_response(x)
        k = self.input_terms(x)
        return theta + self.k_theta @ vm @ k.tm.T, omega + self.k_omega @ vm @ k.m_omega.T
