# Stand still for 10 s.
name: stand
duration_s: 10.0
gait: stand
cmd_vel: [0.0, 0.0, 0.0]
pushes: []
