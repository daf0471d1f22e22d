# Stand still for 10 s: the sim's baseline (height, m*g in the contact forces).
name: stand
duration_s: 10.0
gait: stand
cmd_vel: [0.0, 0.0, 0.0]
pushes: []
