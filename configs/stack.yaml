# The stack: which robot, which plant, which services `thrustwalk up` starts, and each
# service's section. A string ending in .yaml is an include (relative to configs/).
robot: husky
plant: sim          # the one place that picks sim or hardware
services: [gait, crd, mpc, recorder, dashboard]
rates:
  physics_hz: 1000   # PyBullet step (DESIGN.md: 1 kHz physics)
  control_hz: 500    # RobotState / JointCommand
  mpc_hz: 100        # ThrustCommand
lockstep:
  enabled: true
  reply_timeout_s: 10.0
zenoh:
  router_endpoint: tcp/127.0.0.1:7447
  lowlatency: true               # docs/architecture.md "Transport": measured, and why it is safe
  peer_autoconnect: greater-zid  # only with this may lowlatency peers run (one dialer per pair)
gait: gaits/service.yaml
mpc: mpc/default.yaml
crd: crd/default.yaml
sim: sim/default.yaml
scenario: scenarios/stand.yaml
hardware: hardware/default.yaml
