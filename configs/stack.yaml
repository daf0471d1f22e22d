# The stack: which robot, which plant, which services `thrustwalk up` starts, and each
# service's section. A string ending in .yaml is an include (relative to configs/).
robot: husky
plant: sim          # the one place that picks sim or hardware
services: [gait, crd, mpc, recorder, dashboard]
rates:
  physics_hz: 1000   # PyBullet steps [Hz]
  control_hz: 500    # RobotState / JointCommand [Hz]
  mpc_hz: 100        # ThrustCommand [Hz]
lockstep:
  enabled: true
  reply_timeout_s: 10.0   # wall-clock wait for a service's reply to one tick [s]
zenoh:
  router_endpoint: tcp/127.0.0.1:7447
  lowlatency: false              # docs/architecture.md "Transport": joins deadlock with it on
  peer_autoconnect: greater-zid  # one dialer per pair of peers (auth and lowlatency peers need it)
  auth: true                     # docs/security.md: every process logs in, each role has its rights
  user: ""  # "": each process its role's user (sim: plant, gait: gait, ...), a tool "service"
  zid: ""   # "": each of the stack's peers its own of the smallest Zenoh ids (docs/security.md); one process alone only
gait: gaits/service.yaml
mpc: mpc/default.yaml
crd: crd/default.yaml
sim: sim/default.yaml
scenario: scenarios/stand.yaml
hardware: hardware/default.yaml
supervisor:              # what `thrustwalk up` does when a process exits or hangs
  restart: true
  max_restarts: 5        # per process within window_s; then it stays down (health/up: fault)
  window_s: 60.0         # [s]
  backoff_initial_s: 0.5 # [s] doubling per restart within the window
  backoff_max_s: 8.0     # [s]
  start_timeout_s: 30.0  # [s] no Health this long after its start: hung, killed and restarted
  silent_timeout_s: 10.0 # [s] no Health this long after its last one: the same
scheduling:              # realtime only: how the OS schedules each process (shared/scheduling.py)
  enabled: true
  rt_watchdog_s: 1.0     # [s] a real-time thread running this long without blocking: SIGXCPU
  processes:             # the control chain before everything else; others keep the default
    sim: {policy: fifo, priority: 50, nice: -5}       # nice: the fallback without CAP_SYS_NICE
    hardware: {policy: fifo, priority: 50, nice: -5}
    gait: {policy: fifo, priority: 48, nice: -5}
    mpc: {policy: fifo, priority: 46, nice: -5}
    crd: {policy: fifo, priority: 44, nice: -5}
