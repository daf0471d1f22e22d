# Trot at normal width: diagonal pairs FL+RR and FR+RL in antiphase (shared.config.gait.GaitParams).
# docs/decisions.md says why 3.0 Hz.
frequency_hz: 3.0                      # gait cycles per second [Hz]
duty_factor: 0.5
phase_offsets: [0.0, 0.5, 0.5, 0.0]   # FL, FR, RL, RR
foot_y_m: 0.112                        # feet under the hips (the stand's width)
foot_x_offset_m: 0.0
swing_clearance_m: 0.05
raibert_gain_s: 0.03
k_pitch: 1.0
k_roll: 1.0
max_speed_m_s: 0.5
max_yaw_rate_rad_s: 1.0
