"""Robot parameters (configs/robot/husky_beta.yaml): servos, thrusters, contact, nominal stand.

Geometry and inertia live in the URDF (loaded by :class:`shared.robot.RobotModel`); this struct
holds what a URDF cannot say. Per-joint values are expanded to flat 12-tuples in the joint order
of :mod:`shared.layout` (leg-major, FL, FR, RL, RR x hip_frontal, hip_sagittal, knee).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import msgspec

from shared.config.base import Config
from shared.config.loader import yaml_load
from shared.layout import JOINTS_PER_LEG, N_JOINTS, N_LEGS, N_PROPS

Positive = Annotated[float, msgspec.Meta(gt=0.0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0.0)]
JointVector = Annotated[tuple[float, ...], msgspec.Meta(min_length=N_JOINTS, max_length=N_JOINTS)]
SpinVector = Annotated[tuple[int, ...], msgspec.Meta(min_length=N_PROPS, max_length=N_PROPS)]

_KNEE = JOINTS_PER_LEG.index("knee")


def _per_joint(hip: float, knee: float) -> tuple[float, ...]:
    """Expand a (hip, knee) pair to a flat 12-vector: both hip joints get ``hip``."""
    leg = tuple(knee if j == _KNEE else hip for j in range(len(JOINTS_PER_LEG)))
    return leg * N_LEGS


class StandParams(Config, frozen=True, kw_only=True):
    """The nominal standing pose: joint angles and the base height it produces on flat ground."""

    joint_angles_rad: JointVector
    base_height_m: Positive  # base link origin above the ground, feet touching


class ServoParams(Config, frozen=True, kw_only=True):
    """Position-controlled joint servos (Dynamixel XH540-W270-T): PD gains and limits."""

    hip_torque_limit_nm: Positive
    knee_torque_limit_nm: Positive
    speed_limit_rad_s: Positive
    hip_kp_nm_per_rad: Positive
    hip_kd_nm_s_per_rad: NonNegative
    knee_kp_nm_per_rad: Positive
    knee_kd_nm_s_per_rad: NonNegative
    armature_kg_m2: NonNegative
    friction_nm: NonNegative
    delay_max_s: NonNegative

    def torque_limits_nm(self) -> tuple[float, ...]:
        """Torque limit per joint, flat 12-vector in layout order."""
        return _per_joint(self.hip_torque_limit_nm, self.knee_torque_limit_nm)

    def kp_nm_per_rad(self) -> tuple[float, ...]:
        """Proportional gain per joint, flat 12-vector in layout order."""
        return _per_joint(self.hip_kp_nm_per_rad, self.knee_kp_nm_per_rad)

    def kd_nm_s_per_rad(self) -> tuple[float, ...]:
        """Derivative gain per joint, flat 12-vector in layout order."""
        return _per_joint(self.hip_kd_nm_s_per_rad, self.knee_kd_nm_s_per_rad)


class ThrusterParams(Config, frozen=True, kw_only=True):
    """One propulsion unit per knee: thrust f = c_f v^2 along the prop axis e_i, v in [0, v_max].

    Rotor reaction (drag) torque on the body: ``d_i = -spin_direction[i] * c_tau_m * f_i * e_i``,
    where ``spin_direction[i] = +1`` means the rotor spins counter-clockwise about e_i
    (right-hand rule). The motor speed follows its command with a first-order lag.
    """

    f_max_n: Positive
    v_max_rad_s: Positive
    c_f_n_s2_per_rad2: Positive  # N/(rad/s)^2; must equal f_max_n / v_max_rad_s^2
    time_constant_s: Positive
    c_tau_m: NonNegative  # drag torque / thrust
    spin_direction: SpinVector

    def __post_init__(self) -> None:
        f_at_v_max = self.c_f_n_s2_per_rad2 * self.v_max_rad_s**2
        if not math.isclose(f_at_v_max, self.f_max_n, rel_tol=1e-3):
            raise ValueError(
                f"c_f_n_s2_per_rad2 * v_max_rad_s^2 = {f_at_v_max:.4g} N must equal "
                f"f_max_n = {self.f_max_n:.4g} N"
            )
        if any(s not in (-1, 1) for s in self.spin_direction):
            raise ValueError("spin_direction entries must be +1 or -1")

    def speed_rad_s(self, thrust_n: float) -> float:
        """Rotor speed that produces ``thrust_n`` (clipped to [0, f_max_n])."""
        return math.sqrt(min(max(thrust_n, 0.0), self.f_max_n) / self.c_f_n_s2_per_rad2)


class ContactParams(Config, frozen=True, kw_only=True):
    """Foot contact: the simulated friction coefficient and the published one it departs from."""

    foot_friction: Positive  # used by the simulator
    foot_friction_source: Positive  # const.xacro's value, kept for reference and for E5 studies
    foot_radius_m: Positive  # must match the URDF foot spheres


class RobotParams(Config, frozen=True, kw_only=True):
    """Everything about the robot that the URDF does not hold (configs/robot/husky_beta.yaml)."""

    urdf: str  # relative to the configs directory, like config includes
    total_mass_kg: Positive  # check value: the sum of the URDF link masses
    stand: StandParams
    servo: ServoParams
    thruster: ThrusterParams
    contact: ContactParams

    def urdf_path(self, configs_dir: Path) -> Path:
        """Absolute path of the URDF, given the configs directory."""
        return configs_dir / self.urdf


def load_robot_params(path: Path) -> RobotParams:
    """Read and validate a robot parameter YAML file (raises ``msgspec.ValidationError``)."""
    with path.open() as f:
        raw = yaml_load(f)
    return msgspec.convert(raw, RobotParams)
