# Trot at normal width, 0.3 m/s forward for 20 s. The first 0.5 s are standing
# (gait.start_delay_s), then the command ramps in at gait.accel_limit_m_s2.
name: trot
duration_s: 20.0
gait: trot
cmd_vel: [0.3, 0.0, 0.0]   # vx m/s, vy m/s, yaw rate rad/s (body yaw frame)
pushes: []
