# The PyBullet plant (shared.config.sim.SimConfig). Every field can be overridden, e.g.
#   --set sim.seed=3   --set sim.domain.mass_scale=[0.9,1.1]   --set sim.push.max_force_n=80
seed: 0                # draws the domain ranges below at each reset
settle_s: 1.5          # stand-pose pre-roll before tick 0 [s]
gravity_m_s2: 9.81     # [m/s^2]
solver_iterations: 50  # PyBullet constraint solver iterations per step
ground_friction: 1.0   # multiplied by the foot's coefficient (domain.friction)
realtime_max_lag_ticks: 25   # realtime: ticks behind the wall clock before the plant skips ahead
deadline:              # realtime only: Health degraded while too many ticks miss their deadline
  window_s: 2.0        # over this much wall time
  max_miss_rate: 0.05  # late by more than a period, or skipped, as a fraction of ticks due
domain:                # ranges [lo, hi], one draw per reset from the seed; lo == hi: fixed
  mass_scale: [1.0, 1.0]         # mass and inertia scale
  friction: null       # null: robot contact.foot_friction (0.8)
  servo_kp_scale: [1.0, 1.0]     # servo stiffness scale
  thrust_scale: [1.0, 1.0]       # actual thrust / c_f v^2
  latency_ticks: [0, 0]          # command delay [control ticks]
  init_xy_offset_m: [[0.0, 0.0], [0.0, 0.0]]   # initial base offset, x and y ranges [m]
push:                  # outside these a push is refused with the reason (never clipped)
  max_force_n: 60.0    # [N]
  max_duration_s: 2.0  # [s]
  max_lead_s: 60.0     # how far ahead a push may be scheduled [s]
  max_pending: 8       # accepted pushes not over yet (scheduled ahead or acting)
  max_per_s: 10        # accepted pushes in any second of sim time
safety:
  joint_cmd_timeout_s: 0.1   # [s], then hold the last joint target (stand pose if none yet)
  thrust_cmd_timeout_s: 0.1  # [s], then thrust 0
  controller_lost_s: 0.2     # [s] with no joint command after some: the e-stop's controlled stop, until they come again
  # E-stop (shared/inbox.py): thrust 0 at once; the joint targets ramp (smoothstep) from where
  # they were to the e-stop pose and hold it; a release ramps back to the stand pose, then from
  # it to the controllers' first new commands. `thrustwalk eval estop` checks it mid-trot.
  estop_ramp_s: 0.3          # [s] to the e-stop pose, and back to the stand pose on release
  estop_max_joint_speed_rad_s: 2.0   # the ramp is stretched so no target moves faster [rad/s]
  estop_resume_s: 0.1        # [s] from the stand pose to the controllers' commands
  # centred: the stand pose with the feet moved fore-aft onto the footprint the gait walks on
  # (centred on the CoM); stand: each foot under its hip, ~3.5 cm ahead of that footprint, so
  # stopping a trot drags the stance feet: `eval estop` 14 of 20 with stand (falls around
  # the diagonals' switch; slower ramps fall sideways on two feet instead), 20 of 20 centred
  # (|roll| <= 3.3°, |pitch| <= 2.1°); a 5 cm crouch, also 20 of 20, tilts more (3.9°, 2.6°).
  estop_pose: centred        # centred | stand
  estop_crouch_m: 0.0        # [m] the e-stop pose's body this much below the stand's
  # Fall (shared/fall.py): tilt or height beyond these on every state for hold_s: thrust 0, the
  # joints held where they are, health fault, every command refused until a reset. The limits
  # are the evaluations' own fall criterion (thrustwalk/metrics.py), so the plant only declares
  # a fall the evaluations already count. Realtime only unless in_lockstep: lockstep episodes
  # run on after a fall, and a fallen trial's peak roll and roll RMSE include those states.
  fall:
    enabled: true
    in_lockstep: false         # also in lockstep runs (thrustwalk run, the evals)
    max_tilt_deg: 60.0         # |roll| or |pitch| above this [deg]
    min_height_fraction: 0.5   # or the base below this fraction of the stand height
    hold_s: 0.02               # [s] on every state before the fall is declared (latched)
