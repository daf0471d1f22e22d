# The paper's narrow-path cat gait at 1.5 Hz (configs/gaits/cat.yaml), 0.2 m/s forward for 20 s.
name: cat
duration_s: 20.0
gait: cat
cmd_vel: [0.2, 0.0, 0.0]   # vx m/s, vy m/s, yaw rate rad/s (body yaw frame)
pushes: []
