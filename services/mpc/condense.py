"""The condensed QP built the textbook way: A_d, B_d, A_qp, B_qp, Q̄, R̄ as dense matrices.

This is the paper's formulation written out literally (with DESIGN.md's two corrections: thrust
as the input and the residual as an affine term). It is slow (dense products of 6H×4H matrices)
and exists as the reference that ``services.mpc.model.CondensedModel`` must equal, for the tests
and for the benchmark's accuracy check. Same conventions as ``services.mpc.model``.

    x_{k+1} = A_d x_k + B_d f̄_k + ρ_k c,  A_d = I₆ + A_c Δt,  B_d = B_c Δt,  c = (0, Δt ω̇_res)
    A_c = [[0, T₀], [0, 0]],  B_c = [[0], [M]]   (ρ_k: the residual's profile, 1 when held)
    X = A_qp x₀ + B_qp F̄ + C_free,   F̄ = Λ U + λ f₀   (thrust lag; Λ = I, λ = 0 without it)
    U = E V                              (move blocking; E = I without it)

With a lateral velocity weight the state is x = (θ, ω, v_y) ∈ R⁷: v_y has no drift, B_c's last
row is L, the residual does not act on it, and Q̄ weights it with Q_v.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from services.mpc.model import CondensedModel, PredictionInputs
from shared.layout import N_PROPS

FloatArray = npt.NDArray[np.float64]


def discrete_matrices(
    x: PredictionInputs, dt_s: float, *, lateral: bool = False
) -> tuple[FloatArray, FloatArray]:
    """(A_d, B_d) = (I + A_c Δt, B_c Δt) for inputs ``x``; 7 states with ``lateral``."""
    nx = 7 if lateral else 6
    a_c = np.zeros((nx, nx))
    a_c[:3, 3:6] = x.euler_rate
    b_c = np.zeros((nx, N_PROPS))
    b_c[3:6] = x.acc_per_thrust
    if lateral:
        assert x.lateral_acc_per_thrust is not None
        b_c[6] = x.lateral_acc_per_thrust
    return np.eye(nx) + a_c * dt_s, b_c * dt_s


@dataclass(frozen=True)
class DenseQp:
    """J(V) = ½ VᵀPV + qᵀV + const, and the affine prediction X = X_free + B_U V."""

    p: FloatArray  # (4 n_b, 4 n_b)
    q: FloatArray  # (4 n_b,)
    x_free: FloatArray  # (n_x H,) stacked x_1..x_H for V = 0 (n_x = 6, or 7 with v_y)
    b_u: FloatArray  # (n_x H, 4 n_b): X = x_free + b_u V


def condense(model: CondensedModel, x: PredictionInputs) -> DenseQp:
    """Build the condensed problem of ``model`` for ``x`` with explicit A_qp, B_qp, Q̄, R̄."""
    h, dt, m = model.steps, model.dt_s, N_PROPS
    a_d, b_d = discrete_matrices(x, dt, lateral=model.lateral)
    nx = a_d.shape[0]
    extra = np.zeros(nx - 6)  # v_y: no residual, reference 0
    c = np.concatenate([np.zeros(3), dt * x.residual_rad_s2, extra])
    a_qp = np.zeros((nx * h, nx))
    b_qp = np.zeros((nx * h, m * h))
    c_free = np.zeros(nx * h)  # the residual's part of X: Σ_j A^{k-j} ρ_j c
    rho = model.residual_profile
    a_pow = np.eye(nx)
    powers = [np.eye(nx)]
    for k in range(h):
        a_pow = a_d @ a_pow
        powers.append(a_pow)
        a_qp[nx * k : nx * (k + 1)] = a_pow
    for k in range(h):  # row block k is x_{k+1}
        for j in range(k + 1):
            b_qp[nx * k : nx * (k + 1), m * j : m * (j + 1)] = powers[k - j] @ b_d
            c_free[nx * k : nx * (k + 1)] += powers[k - j] @ (rho[j] * c)
    lam = np.kron(model.lam, np.eye(m))
    lam0 = np.kron(model.lam0[:, None], np.eye(m))
    expand = np.kron(model.expand, np.eye(m))  # U = E V (move blocking)
    x0 = np.concatenate([x.theta0_rad, x.omega0_rad_s, extra + x.lateral_vel0_m_s])
    x_free = a_qp @ x0 + b_qp @ (lam0 @ x.thrust0_n) + c_free
    b_u = b_qp @ lam
    x_ref = np.tile(np.concatenate([x.theta_ref_rad, np.zeros(3), extra]), h)
    q_step = np.zeros((nx, nx))
    q_step[:3, :3], q_step[3:, 3:] = model.q_theta, model.q_omega  # q_omega has Q_v last
    q_bar = np.kron(np.diag(model.step_weight), q_step)
    r_bar = model.r * np.eye(m * h)
    diff = np.kron(np.eye(h) - np.eye(h, k=-1), np.eye(m))
    s_bar = model.s * diff.T @ diff
    p = b_u.T @ q_bar @ b_u + r_bar + s_bar
    q = b_u.T @ q_bar @ (x_free - x_ref) - model.r * model.bias_n
    q[:m] -= model.s * x.thrust_prev_n
    return DenseQp(p=expand.T @ p @ expand, q=expand.T @ q, x_free=x_free, b_u=b_u @ expand)


def unconstrained_solution(qp: DenseQp) -> FloatArray:
    """V* = -P⁻¹ q: the minimiser when no bound is active."""
    return np.asarray(np.linalg.solve(qp.p, -qp.q))
