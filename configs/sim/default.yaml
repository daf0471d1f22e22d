# The PyBullet plant (shared.config.sim.SimConfig). Every field can be overridden, e.g.
#   --set sim.seed=3   --set sim.domain.mass_scale=[0.9,1.1]   --set sim.push.max_force_n=80
seed: 0
settle_s: 1.5          # stand-pose pre-roll before tick 0; the stand transient lasts ~1.5 s
gravity_m_s2: 9.81
solver_iterations: 50  # PyBullet default
ground_friction: 1.0   # multiplied by the foot's coefficient (domain.friction)
realtime_max_lag_ticks: 25
deadline:              # realtime only: Health degraded while too many ticks miss their deadline
  window_s: 2.0        # over this much wall time
  max_miss_rate: 0.05  # late by more than a period, or skipped, as a fraction of ticks due
domain:                # ranges [lo, hi], one draw per reset from the seed; lo == hi: fixed
  mass_scale: [1.0, 1.0]
  friction: null       # null: robot contact.foot_friction (0.8)
  servo_kp_scale: [1.0, 1.0]
  thrust_scale: [1.0, 1.0]
  latency_ticks: [0, 0]          # command delay, control ticks (REFERENCE.md: 0-4 at 500 Hz)
  init_xy_offset_m: [[0.0, 0.0], [0.0, 0.0]]
push:                  # outside these a push is refused with the reason (never clipped)
  max_force_n: 60.0    # 4x the paper's 15 N push
  max_duration_s: 2.0
  max_lead_s: 60.0
safety:
  joint_cmd_timeout_s: 0.1   # then hold the last joint target (stand pose if none yet)
  thrust_cmd_timeout_s: 0.1  # then thrust 0
