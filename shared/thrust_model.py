"""Nominal thrust dynamics: the angular acceleration the propellers alone would cause.

The paper's nominal model (section "Thrust Control") is

    I ω̇_nominal = Σ_i r_i × (f_i ê_i)

with r_i the vector from the whole-body centre of mass to propeller i's hub, ê_i its unit thrust
axis (the outward knee axis) and f_i = c_f v_i² ≥ 0 its thrust. Everything here is in the BASE
frame (x forward, y left, z up) of :mod:`shared.robot`, evaluated for the current joint angles
(:class:`shared.robot.Kinematics`), so r_i, ê_i and I change with the legs.

Beyond the paper, the rotor reaction (drag) torque of :class:`shared.config.robot.ThrusterParams`
can be included: d_i = κ_i f_i ê_i with κ_i = -spin_direction[i] · c_tau_m (metres). It is small
(|κ| = 0.016 m against |r × ê| ≈ 0.07 m in roll) and acts on pitch, which the lever arms do not.
Pass ``drag_m=None`` for the paper's model exactly.

The model is linear in thrust: ω̇ = I⁻¹ B_τ f, with B_τ the (3, 4) torque per newton. Gyroscopic
terms (ω × Iω) and gravity are not thrust dynamics and are left out (they are small at the body
rates of walking, and the CRD residual absorbs what the nominal model misses).

Shared by the MPC (``services/mpc``) and the CRD dataset builder, which needs ω̇_nominal to form
the training target ω̇_true - ω̇_nominal.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from shared.config.robot import ThrusterParams
from shared.layout import N_PROPS
from shared.robot import Kinematics

FloatArray = npt.NDArray[np.float64]


def drag_coefficients_m(thruster: ThrusterParams) -> FloatArray:
    """(4,) κ_i [m] such that prop i's drag torque is κ_i f_i ê_i (base frame, N·m)."""
    spin = np.asarray(thruster.spin_direction, dtype=np.float64)
    return -spin * thruster.c_tau_m


def torque_per_thrust(
    kin: Kinematics, drag_m: FloatArray | None = None, about_m: FloatArray | None = None
) -> FloatArray:
    """(3, 4) B_τ [N·m/N]: column i is the body torque per newton of thrust i.

    Column i = (r_i × ê_i) + κ_i ê_i with r_i = props_m[i] - o, o the CoM (the paper) or the
    point ``about_m`` (base frame). At the stand pose the props hang below the CoM, so about
    the CoM the left props (FL, RL; ê = +y) give positive roll torque (left side up) and the
    right props negative. About a point on the ground under the feet the props are ABOVE it
    and the signs flip (see ``ang_acc_per_thrust``).
    """
    origin = kin.com_m if about_m is None else about_m
    b = np.cross(kin.props_m - origin, kin.prop_axes).T
    if drag_m is not None:
        b = b + kin.prop_axes.T * drag_m
    return np.ascontiguousarray(b)


def inertia_about(kin: Kinematics, mass_kg: float, point_m: FloatArray) -> FloatArray:
    """(3, 3) whole-body inertia about ``point_m`` (parallel axes from the CoM) [kg·m²]."""
    d = kin.com_m - point_m
    return np.asarray(kin.inertia_kg_m2 + mass_kg * (float(d @ d) * np.eye(3) - np.outer(d, d)))


def ang_acc_per_thrust(
    kin: Kinematics,
    drag_m: FloatArray | None = None,
    pivot_m: FloatArray | None = None,
    mass_kg: float = 0.0,
) -> FloatArray:
    """(3, 4) M = I⁻¹ B_τ [rad/s² per N]: body angular acceleration per newton of each thrust.

    ``pivot_m`` None: the paper's free body, torque and inertia about the CoM. Otherwise the
    body is taken as pinned at ``pivot_m`` (e.g. the feet's ground contact, where friction holds
    the thrust's lateral force): torque about the pivot and inertia about it, ``mass_kg`` the
    whole-body mass. A real pinned body rotates about the pivot, not the CoM; for a small
    rotation the body's attitude change is the same either way, so x = (θ, ω) is unchanged.
    """
    inertia = kin.inertia_kg_m2 if pivot_m is None else inertia_about(kin, mass_kg, pivot_m)
    return np.asarray(np.linalg.solve(inertia, torque_per_thrust(kin, drag_m, pivot_m)))


def support_pivot_m(
    kin: Kinematics, contact: Sequence[bool] | None, foot_radius_m: float
) -> FloatArray | None:
    """(3,) the ground point under the feet in contact [m, BODY], None when no foot touches.

    The mean of the contact feet's sphere centres, lowered by the foot radius along base -z.
    ``contact`` None counts every foot as down (a plant without contact sensing).
    """
    down = np.ones(N_PROPS, dtype=bool) if contact is None else np.asarray(contact, dtype=bool)
    if not down.any():
        return None
    return np.asarray(kin.feet_m[down].mean(axis=0) - np.array([0.0, 0.0, foot_radius_m]))


def ang_acc_per_thrust_about(
    kin: Kinematics,
    reference: str,
    *,
    contact: Sequence[bool] | None,
    foot_radius_m: float,
    mass_kg: float,
    drag_m: FloatArray | None = None,
) -> FloatArray:
    """M about ``reference``: "com" (the paper's free body) or "support" (pinned at
    :func:`support_pivot_m`, the CoM again when no foot touches)."""
    pivot = support_pivot_m(kin, contact, foot_radius_m) if reference == "support" else None
    return ang_acc_per_thrust(kin, drag_m, pivot, mass_kg)


def nominal_ang_acc(
    kin: Kinematics, thrust_n: FloatArray, drag_m: FloatArray | None = None
) -> FloatArray:
    """(3,) ω̇_nominal [rad/s², base frame] = I⁻¹ Σ_i (r_i × f_i ê_i + κ_i f_i ê_i)."""
    f = np.asarray(thrust_n, dtype=np.float64)
    if f.shape != (N_PROPS,):
        raise ValueError(f"thrust_n must have shape ({N_PROPS},), got {f.shape}")
    return ang_acc_per_thrust(kin, drag_m) @ f


def continuous_input_matrix(kin: Kinematics, drag_m: FloatArray | None = None) -> FloatArray:
    """(6, 4) B_c for x = (roll, pitch, yaw, ω_x, ω_y, ω_z): zeros on θ, I⁻¹ B_τ on ω.

    The MPC's decision variable is thrust f (not rotor speed), so ẋ = A_c x + B_c f is exactly
    linear in the input: no linearisation of c_f v² around an operating speed is needed.
    """
    b = np.zeros((6, N_PROPS))
    b[3:] = ang_acc_per_thrust(kin, drag_m)
    return b
