# Per-robot measurements for the hardware plant (shared.config.hardware.Calibration), written by
# `thrustwalk calibrate` (docs/hardware.md). A joint angle is
#   q = direction * (ticks - zero_offset_ticks) * 2*pi / 4096 / ratio
# with ticks the servo's Present Position; zero_offset_ticks is the reading at q = 0 (URDF zero).
# The ESC table maps the RC/PWM command to rotor speed (thrust f = c_f v^2, c_f from husky_beta.yaml).
# `calibrated: false` marks placeholders: the hardware service then refuses to enable torque on
# real devices (dry runs and the emulators still work).
calibrated: false
note: 'placeholder: run `thrustwalk calibrate joints` and `thrustwalk calibrate esc` on the robot'
joints:
  FL_hip_frontal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  FL_hip_sagittal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  FL_knee: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  FR_hip_frontal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  FR_hip_sagittal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  FR_knee: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  RL_hip_frontal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  RL_hip_sagittal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  RL_knee: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  RR_hip_frontal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  RR_hip_sagittal: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
  RR_knee: {zero_offset_ticks: 2048, direction: 1, ratio: 1.0}
esc:
  pwm_stop_us: 1000          # motor stopped; also what a disarmed output sends
  # PWM command [us] -> rotor speed [rad/s]; a two-point placeholder until
  # `thrustwalk calibrate esc` measures it on a thrust stand
  table_pwm_us: [1100, 1940]
  table_speed_rad_s: [0.0, 733.04]
