# Thrust MPC (shared.config.mpc.MpcConfig; services/mpc). docs/decisions.md says why each value.
mode: nominal              # none | nominal | crd (thrustwalk run --controller overrides it)
horizon_steps: 20          # H, prediction steps: 20 x 10 ms = 0.2 s
dt_s: 0.01                 # prediction step [s] = the MPC period (rates.mpc_hz); a command holds one step
input_blocks: [1, 1, 2, 4, 6, 6]   # move blocking: steps per free command (6 commands over the 20 steps)
thrust_limit_n: null       # per-prop thrust cap [N]; null: the robot's f_max_n (29.4 N)
weights:                   # J = 1/2 sum(|th-th_ref|^2_Qth + |w|^2_Qw) + 1/2 sum(|f-f_b|^2_R + |df|^2_S)
  angle: [2000.0, 20.0, 0.0]   # Q_theta: roll, pitch, yaw [1/rad^2]
  rate: [20.0, 0.2, 0.2]       # Q_omega: body x, y, z [1/(rad/s)^2]
  thrust: 0.003                # R [1/N^2] (the crd mode's own: crd.thrust_weight)
  thrust_rate: 0.001           # S on successive commands [1/N^2]
  thrust_bias_n: 0.0           # f_b: R penalises |f - f_b| (idle thrust) [N]
  terminal_scale: 1.0          # multiplies Q_theta and Q_omega at the last step
  # Q_v on the body-y base velocity [1/(m/s)^2], modelled as a free body v_y' = sum e_iy f_i / m;
  # 0: the paper's angular-only MPC
  lateral_velocity: 1000.0
model:
  rotor_drag: true         # include the rotors' drag torque kappa_i f_i e_i in M
  motor_lag: true          # thrust follows the command with the robot's time_constant_s
  euler_rate_map: true     # theta_dot = T(theta_0) omega_body (false: theta_dot = omega)
  # Point the thrust moments are taken about: support (the ground point under the feet in
  # contact) or com (the centre of mass, the paper's free body)
  moment_reference: support
  # Feet the support model stands on: all_down (every foot) or ground_truth (the sim's
  # contacts, RobotState.foot_contact; None on hardware)
  contacts: all_down
solver:
  backend: active_set      # active_set (services/mpc/active_set.py) | proxsuite | osqp
  eps_abs: 1.0e-9          # absolute tolerance
  eps_rel: 0.0             # relative tolerance
  max_iter: 200            # iteration budget per solve
  check_termination: 5     # OSQP: check convergence every this many iterations
  rho: 0.1                 # OSQP: ADMM step
  adaptive_rho: true       # OSQP: adapt rho
  refine: false            # finish each answer exactly on its active set (services/mpc/refine.py)
  refine_rounds: 3         # refinement rounds at most
  hessian_refresh_rel: 0.0 # rebuild the Hessian when M or T moved by more than this, relative (0: every solve)
crd:
  max_age_ticks: 10        # realtime: a prediction older than this many control ticks -> nominal
  lockstep_wait_s: 2.0     # lockstep: wall-clock wait for crd(k) before answering nominal [s]
  residual_limit_rad_s2: 200.0   # a learned residual larger than this is ignored [rad/s^2]
  moment_reference: support # nominal model the CRD residual corrects (= crd.data.moment_reference)
  # omega_dot ~ (M + J) f + (res - J f_applied), J = d res / d thrust from the network
  linearize_thrust: true
  # Time constant [s] of the residual's thrust-independent part over the horizon, a number,
  # checkpoint (the value crd.checkpoint stores, meta["mpc"]) or null (held over the horizon)
  residual_time_constant_s: checkpoint
  # Low-pass time constant of J across solves [s]; null: no low-pass
  jacobian_time_constant_s: 0.05
  # Trust region on CrdPrediction.feature_z_max [z_full, z_zero]: residual and J whole up to
  # z_full, faded linearly to none at z_zero; checkpoint (meta["mpc"]) or null (off)
  trust_z: checkpoint
  # Fraction of its nominal roll entry (same sign) each prop keeps in M + J; null: off
  roll_authority_floor: null
  # Time constant [s] of the consistency check that fades the learned term while its one-step
  # predictions are worse than nominal's (services/mpc/consistency.py); null: off
  consistency_time_constant_s: null
  # R of the crd mode [1/N^2]; null: weights.thrust
  thrust_weight: 0.006
excitation:                # random thrust on top of the command, for `thrustwalk collect` only
  std_n: 0.0               # per-prop standard deviation [N]; 0: off (collect sets crd.collect.excitation_std_n)
  hold_s: 0.05             # each draw is held this long [s, sim time]
  seed: 0
