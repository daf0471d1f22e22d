# Cat (narrow-path) gait at 1.5 Hz: the trot's diagonal pattern with the feet near the centreline.
frequency_hz: 1.5
duty_factor: 0.5
phase_offsets: [0.0, 0.5, 0.5, 0.0]   # FL, FR, RL, RR
foot_y_m: 0.03
foot_x_offset_m: 0.0
swing_clearance_m: 0.05
raibert_gain_s: 0.03
k_pitch: 1.0
k_roll: 1.0
max_speed_m_s: 0.5
max_yaw_rate_rad_s: 1.0
