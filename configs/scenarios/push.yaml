# E2, the paper's Fig. 6 push: trot at normal width (as scenarios/trot.yaml), then at 2.0 s a
# 15 N push along +y (world, to the left) for 0.5 s, and 3.0 s to recover. `thrustwalk eval push`
# and `eval sweep` run this scenario with the push and duration of each trial
# (configs/experiments/push.yaml); `thrustwalk run push --controller crd` is the E2 episode itself.
name: push
duration_s: 5.5            # onset 2.0 + push 0.5 + recovery window 3.0
gait: trot
cmd_vel: [0.3, 0.0, 0.0]   # vx m/s, vy m/s, yaw rate rad/s (body yaw frame)
pushes:
  - {start_s: 2.0, duration_s: 0.5, force_n: [0.0, 15.0, 0.0]}
