# The hardware plant (shared.config.hardware.HardwareConfig): how the robot is WIRED. These are
# the Python defaults written out; include it with `--set hardware=hardware/default.yaml` or
# override single fields, e.g.
#   --set plant=hardware --set hardware.emulate=true            (the emulators, no robot needed)
#   --set plant=hardware --set hardware.dry_run=true            (real devices, nothing written)
#   --set hardware.fc.url=/dev/ttyACM0,921600                   (FC on USB instead of UDP)
# What was MEASURED on the robot (zero offsets, directions, ESC table) is in the calibration file.
calibration: robot/calibration.yaml    # an include: the measured values (thrustwalk calibrate)
dry_run: false
emulate: false
realtime_max_lag_ticks: 25
servo:
  model_number: 1100            # XH540-W270-T (ping must answer this, or startup fails)
  ids: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]   # FL, FR, RL, RR x hip_frontal, hip_sagittal, knee
  buses:                        # one entry per adapter (U2D2); split the legs over two for speed
    - port: /dev/ttyUSB0
      baudrate: 4000000
      joints: [FL_hip_frontal, FL_hip_sagittal, FL_knee, FR_hip_frontal, FR_hip_sagittal, FR_knee,
               RL_hip_frontal, RL_hip_sagittal, RL_knee, RR_hip_frontal, RR_hip_sagittal, RR_knee]
  usb_latency_ms: 1.0           # set the FTDI latency timer to 1 ms (docs/hardware.md)
  reply_margin_ms: 1.0          # reply timeout = wire time + 2 x latency + margin
  return_delay_time_us: 0       # written to every servo [us]
  hip_p_gain: 800               # Position P Gain register (ROBOTIS units), factory default 800
  hip_i_gain: 0
  hip_d_gain: 0
  knee_p_gain: 800
  knee_i_gain: 0
  knee_d_gain: 0
  torque_constant_nm_per_a: 2.409   # joint torque per servo current [N m/A]
  read_timeout_s: 0.05          # a joint without a good reading for this long is a fault
fc:
  url: udpin:127.0.0.1:14550    # pymavlink URL; a serial FC: /dev/ttyACM0,921600
  source_system: 255            # ArduPilot accepts RC overrides only from SYSID_MYGCS (255)
  source_component: 190
  target_system: 1
  target_component: 1
  esc_channels: [1, 2, 3, 4]    # RC channel per prop FL, FR, RL, RR (SERVOn_FUNCTION = RCINn)
  attitude_hz: 250.0
  imu_hz: 250.0
  outputs_hz: 100.0
  heartbeat_timeout_s: 3.0      # link lost after this long without an FC heartbeat (it beats at 1 Hz) [s]
  attitude_timeout_s: 0.1
  arm_timeout_s: 1.0
  imu_mount_rpy_rad: [0.0, 0.0, 0.0]
estimator:
  velocity_tau_s: 0.05
  stance_height_sigma_m: 0.01
  imu_timeout_s: 0.05
safety:
  commands:
    joint_cmd_timeout_s: 0.1    # then hold the last joint target
    thrust_cmd_timeout_s: 0.1   # then thrust 0
    controller_lost_s: 0.2      # no joint command this long: the controlled stop until they come again
  max_joint_speed_rad_s: 2.0    # goal positions are rate limited (also the start-up ramp)
  soft_limit_margin_rad: 0.02
  shutdown_settle_s: 1.0        # after disarming, hold the pose this long, then torque off
  max_thrust_n: null            # per prop cap below f_max (e.g. 3.0 for a first armed run)
emulator:
  link_dir: /tmp
  servo_time_constant_s: 0.02
  servo_speed_limit_rad_s: 6.0
  attitude_rpy_rad: [0.0, 0.0, 0.0]
  wobble_rad: 0.02
  wobble_hz: 0.5
  override_timeout_s: 0.5
  corrupt_every: 0
