# Husky-beta-class robot parameters (shared.config.robot.RobotParams). Geometry, masses and
# inertias are in the URDF; this file holds what a URDF cannot. Sources are abbreviated as:
#   paper  = seed/000_153387c4f1c9afcd.txt (Thruster-Enhanced Locomotion, Husky Carbon v.2 = beta)
#   const  = SS-Lab-at-NU/mpc_legged_control .../urdf/huskybeta/const.xacro (Husky Beta config)
#   husky  = SS-Lab-at-NU/mpc_legged_control husky_description/urdf/husky.xacro (Husky Carbon)
#   pace   = SS-Lab-at-NU/pace-sim2real assets/husky_beta.py (Husky Beta actuators)
#   isaac  = public Isaac Lab extension for Husky Beta (see shared REFERENCE.md)

urdf: robot/husky_beta.urdf  # relative to configs/, like includes

# Check value, asserted equal to the URDF's link-mass sum by tests/unit/test_robot_model.py:
#   trunk 2.2985 (const, includes the 4 hip_frontal servos)
#   + 4 x (hip 0.295 [const; holds the hip_sagittal servo] + thigh 0.450 [const; holds the knee
#          servo] + shank 0.151 [const calf] + foot 0.050 [const] + prop unit 0.150 [motor+rotor])
#   = 6.6825 kg. paper: ~6.7 kg from thrust/weight 1.8 with 12 kgf; const totals 6.89 kg with a
#   knee linkage (link2 + tarsus, 0.20 kg/leg) this 3-link model does not have.
#   Servo check: 12 x 0.165 kg (paper) = 1.98 kg, each inside the link that carries it.
total_mass_kg: 6.6825

stand:
  # Leg-major FL, FR, RL, RR x (hip_frontal, hip_sagittal, knee). hip_sagittal = 0.6981 rad = 40 deg
  # is pace's init_state (0.698132, all legs); the knee angle puts the foot under the hip
  # (x error < 3e-5 m) with thigh 0.18 / shank 0.333 m: -1.0530 rad = 60.3 deg of bend, knee
  # behind the foot. hip_frontal 0: feet 0.112 m off the centreline, under the sagittal joints.
  joint_angles_rad: [0.0, 0.6981, -1.0530,
                     0.0, 0.6981, -1.0530,
                     0.0, 0.6981, -1.0530,
                     0.0, 0.6981, -1.0530]
  # Foot-sphere centre 0.4501 m below the base origin + 0.02 m sphere radius. Matches isaac's
  # standing height 0.47 m. Deliberately NOT const's 0.3 m: with these link lengths a 0.3 m stance
  # folds the thigh horizontal, the knee (and prop) sits above the CoM and a left prop's thrust
  # gives -0.55 N m of roll instead of +2.17 N m here (prop 0.074 m below the CoM).
  base_height_m: 0.4701

servo:
  hip_torque_limit_nm: 9.9     # pace effort_limit, frontal and sagittal hips
  knee_torque_limit_nm: 10.6   # pace effort_limit (knees) = XH540-W270-T stall torque (paper)
  speed_limit_rad_s: 3.0       # pace velocity_limit, all joints
  hip_kp_nm_per_rad: 35.0      # pace stiffness, hips
  hip_kd_nm_s_per_rad: 1.0     # pace damping, hips
  knee_kp_nm_per_rad: 45.0     # pace stiffness, knees
  knee_kd_nm_s_per_rad: 1.5    # pace damping, knees
  armature_kg_m2: 0.01         # pace armature, all joints
  friction_nm: 0.04            # pace friction, all joints
  delay_max_s: 0.008           # pace DelayedPDActuator: 0-4 physics steps of 2 ms = 0-8 ms

thruster:
  f_max_n: 29.4                # paper: 4 units together up to 12 kgf -> 12 * 9.80665 / 4 = 29.42 N
  v_max_rad_s: 733.04          # 7000 rpm: assumed loaded speed of a SunnySky X4112S on a 15x5.5
                               # prop at full thrust (not published); only c_f * v_max^2 matters
  c_f_n_s2_per_rad2: 5.4713e-5 # = f_max_n / v_max_rad_s^2 (checked on load)
  time_constant_s: 0.05        # first-order motor lag: assumed (not published for this unit)
  c_tau_m: 0.016               # drag torque / thrust: assumed typical two-blade ratio (not published)
  # +1 = rotor spins counter-clockwise about its own thrust axis e_i. The two props of one side
  # spin opposite ways, so their drag torques cancel when that side fires both (FL, FR, RL, RR).
  spin_direction: [1, -1, -1, 1]

contact:
  # const uses 0.3 (an OCS2/Gazebo setting, not a measurement). The props push SIDEWAYS, and the
  # feet must hold that with friction: two props of one side at f_max give 58.8 N laterally, but
  # 0.3 x 65.5 N of weight holds only 19.7 N (0.8 holds 52 N), so with 0.3 full thrust would slide
  # the feet sideways. Rubber feet on a floor are ~0.6-1.0: sim default 0.8; the source
  # value 0.3 is kept for transfer studies (E5).
  foot_friction: 0.8
  foot_friction_source: 0.3
  foot_radius_m: 0.02          # the URDF foot sphere (tests check they match)
