"""A realistic RobotState for benches and tests (every field filled, all finite)."""

from __future__ import annotations

from shared.messages import RobotState


def sample_state(tick: int = 0) -> RobotState:
    """A standing-like state at ``tick`` with plausible values in every field."""
    q = (0.0, 0.7, -1.4) * 4
    return RobotState(
        tick=tick,
        t_s=tick * 0.002,
        base_pos_m=(0.0, 0.0, 0.3),
        base_quat_xyzw=(0.0, 0.0, 0.0, 1.0),
        base_rpy_rad=(0.0, 0.0, 0.0),
        base_lin_vel_m_s=(0.0, 0.0, 0.0),
        base_ang_vel_rad_s=(0.0, 0.0, 0.0),
        joint_pos_rad=q,
        joint_vel_rad_s=(0.0,) * 12,
        joint_torque_nm=(0.5,) * 12,
        foot_pos_body_m=(0.2, 0.1, -0.3, 0.2, -0.1, -0.3, -0.2, 0.1, -0.3, -0.2, -0.1, -0.3),
        thrust_n=(0.0,) * 4,
        prop_speed_rad_s=(0.0,) * 4,
        push_force_world_n=(0.0, 0.0, 0.0),
        foot_contact=(True,) * 4,
        foot_force_world_n=(0.0, 0.0, 16.5) * 4,
        base_ang_acc_rad_s2=(0.0, 0.0, 0.0),
    )
