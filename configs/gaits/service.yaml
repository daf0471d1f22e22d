# The gait service (shared.config.gait.GaitConfig). "stand" is built in; every other gait is a
# file in this folder, included by name.
gaits:
  trot: gaits/trot.yaml
  cat: gaits/cat.yaml
body_height_m: null        # null: the robot's nominal stand height (configs/robot/husky_beta.yaml)
start_delay_s: 0.5         # stand this long after a (re)start before the first step
accel_limit_m_s2: 0.5      # ramp of the commanded vx, vy
yaw_accel_limit_rad_s2: 2.0
velocity_filter_tau_s: 0.1 # low-pass of the measured base velocity used by Raibert
raibert_horizon: stance    # T in v T / 2: stance duration (Raibert's neutral point) or period
max_step_m: 0.12
max_dz_m: 0.03
stand_k_pitch: 0.5
stand_k_roll: 0.5
ik:
  damping_m: 0.005
  max_iters: 20
  tol_m: 1.0e-5
  reach_tol_m: 1.0e-3
