# The PyBullet plant (shared.config.sim.SimConfig). Every field can be overridden, e.g.
#   --set sim.seed=3   --set sim.domain.mass_scale=[0.9,1.1]   --set sim.push.max_force_n=80
seed: 0                # draws the domain ranges below at each reset
settle_s: 1.5          # stand-pose pre-roll before tick 0 [s]
gravity_m_s2: 9.81     # [m/s^2]
solver_iterations: 50  # PyBullet constraint solver iterations per step
ground_friction: 1.0   # multiplied by the foot's coefficient (domain.friction)
realtime_max_lag_ticks: 25   # realtime: ticks behind the wall clock before the plant skips ahead
domain:                # ranges [lo, hi], one draw per reset from the seed; lo == hi: fixed
  mass_scale: [1.0, 1.0]         # mass and inertia scale
  friction: null       # null: robot contact.foot_friction (0.8)
  servo_kp_scale: [1.0, 1.0]     # servo stiffness scale
  thrust_scale: [1.0, 1.0]       # actual thrust / c_f v^2
  latency_ticks: [0, 0]          # command delay [control ticks]
  init_xy_offset_m: [[0.0, 0.0], [0.0, 0.0]]   # initial base offset, x and y ranges [m]
push:                  # outside these a push is refused with the reason (never clipped)
  max_force_n: 60.0    # [N]
  max_duration_s: 2.0  # [s]
  max_lead_s: 60.0     # how far ahead a push may be scheduled [s]
safety:
  joint_cmd_timeout_s: 0.1   # [s], then hold the last joint target (stand pose if none yet)
  thrust_cmd_timeout_s: 0.1  # [s], then thrust 0
