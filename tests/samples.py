"""One valid instance of every message type, for round-trip and transport tests."""

from __future__ import annotations

from shared.messages import (
    CrdPrediction,
    EStop,
    GaitCommand,
    GaitPhase,
    Health,
    JointCommand,
    ModeCommand,
    MpcDiagnostics,
    Msg,
    Push,
    PushAck,
    ResetReply,
    ResetRequest,
    ThrustCommand,
)
from thrustwalk.benchmarks.sample import sample_state


def samples() -> dict[type[Msg], Msg]:
    """Message type -> a valid instance with every field set."""
    items: list[Msg] = [
        sample_state(7),
        JointCommand(tick=7, joint_pos_rad=(0.0, 0.7, -1.05) * 4),
        ThrustCommand(
            tick=5, thrust_n=(1.0, 0.0, 2.5, 0.0), prop_speed_rad_s=(135.0, 0.0, 214.0, 0.0)
        ),
        CrdPrediction(
            tick=5,
            force_body_n=(0.0, 1.0, 16.0) * 4,
            contact_prob=(0.9, 0.1, 0.2, 0.95),
            residual_ang_acc_rad_s2=(0.5, -0.2, 0.0),
            model_id="test",
            infer_us=21.0,
        ),
        MpcDiagnostics(
            tick=5,
            mode_requested="crd",
            mode_used="nominal",
            fallback_reason="no prediction for tick 5",
            status="solved",
            iterations=12,
            solve_us=40.0,
            horizon_dt_s=0.01,
            pred_roll_rad=(0.01, 0.009),
            pred_pitch_rad=(0.0, 0.0),
            pred_yaw_rad=(0.0, 0.0),
            residual_ang_acc_rad_s2=(0.0, 0.0, 0.0),
            residual_age_ticks=-1,
            thrust_n=(1.0, 0.0, 2.5, 0.0),
        ),
        GaitPhase(
            tick=7,
            gait="trot",
            phase=(0.1, 0.6, 0.6, 0.1),
            stance=(True, False, False, True),
            foot_target_body_m=(0.2, 0.1, -0.47) * 4,
            cmd_vel=(0.3, 0.0, 0.0),
        ),
        Push(force_world_n=(0.0, 15.0, 0.0), duration_s=0.5, start_s=2.0, push_id="p1"),
        PushAck(push_id="p1", accepted=False, reason="force 50 N above the 40 N limit"),
        ModeCommand(mode="crd"),
        GaitCommand(gait="cat", vx_m_s=0.2),
        EStop(engaged=True, reason="test"),
        ResetRequest(seed=3, base_xy_offset_m=(0.01, -0.02)),
        ResetReply(ok=True, tick=0),
        Health(
            service="sim",
            pid=1,
            uptime_s=3.0,
            loop_hz=500.0,
            handler_us_p50=20.0,
            handler_us_p99=80.0,
            handled=1500,
            drops={"cmd/joints:nonfinite": 2},
            extra={"rtf": 2.5},
        ),
    ]
    return {type(m): m for m in items}
