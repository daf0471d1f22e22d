# The gait service (shared.config.gait.GaitConfig). "stand" is built in; every other gait is a
# file in this folder, included by name.
gaits:
  trot: gaits/trot.yaml
  cat: gaits/cat.yaml
body_height_m: null          # null: the robot's nominal stand height (configs/robot/husky_beta.yaml)
height_rate_m_s: 0.05        # stance feet slew to the nominal height at most this fast [m/s]
start_delay_s: 0.5           # stand this long after a (re)start before the first step [s]
accel_limit_m_s2: 0.5        # ramp of the commanded vx, vy [m/s^2]
yaw_accel_limit_rad_s2: 2.0  # ramp of the commanded yaw rate [rad/s^2]
heading_gain_1_s: 1.0        # heading hold: yaw-rate correction per rad of heading error [1/s]
max_heading_rate_rad_s: 0.3  # cap of that correction [rad/s]
stance_speed_gain: 1.0       # stance feet move at v_d + gain (v_d - v)
velocity_filter_tau_s: 0.1   # low-pass of the measured base velocity (Raibert, stance speed) [s]
raibert_horizon: stance      # T in v T / 2: stance duration (Raibert's neutral point) or period
max_step_m: 0.12             # |p_d - p_ref| cap per axis [m]
max_dz_m: 0.03               # |posture correction| cap per foot [m]
stand_k_pitch: 1.0           # posture gains while standing [1/rad]
stand_k_roll: 1.0
servo_feedforward: true      # offset targets by the expected load torque / kp (servo_ff.py)
load_ramp_s: 0.03            # feedforward load in after touch-down, out before lift-off [s]
max_ff_offset_rad: 0.3       # cap of that offset [rad]
ik:
  damping_m: 0.005           # damping [m], plus |e| (error-dependent damping)
  max_iters: 20
  tol_m: 1.0e-5              # convergence tolerance [m]
  reach_tol_m: 1.0e-3        # "reachable" flag threshold [m]
  max_step_rad: 0.5          # largest joint step per iteration [rad]
