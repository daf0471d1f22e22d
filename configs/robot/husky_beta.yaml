# Husky-beta-class robot parameters (shared.config.robot.RobotParams). Geometry, masses and
# inertias are in the URDF; this file holds what a URDF cannot. docs/decisions.md gives each
# value's source.

urdf: robot/husky_beta.urdf  # relative to configs/, like includes

# Sum of the URDF's link masses [kg], a check value (tests/unit/shared/test_robot.py)
total_mass_kg: 6.6825

stand:
  # Leg-major FL, FR, RL, RR x (hip_frontal, hip_sagittal, knee) [rad]: the foot under the hip
  joint_angles_rad: [0.0, 0.6981, -1.0530,
                     0.0, 0.6981, -1.0530,
                     0.0, 0.6981, -1.0530,
                     0.0, 0.6981, -1.0530]
  # Base height above the ground in that pose [m]: foot-sphere centre 0.4501 m below the base
  # origin + the 0.02 m sphere radius
  base_height_m: 0.4701

servo:
  hip_torque_limit_nm: 9.9     # frontal and sagittal hips [N m]
  knee_torque_limit_nm: 10.6   # knees [N m]
  speed_limit_rad_s: 3.0       # all joints [rad/s]
  hip_kp_nm_per_rad: 35.0      # position stiffness, hips [N m/rad]
  hip_kd_nm_s_per_rad: 1.0     # damping, hips [N m s/rad]
  knee_kp_nm_per_rad: 45.0     # position stiffness, knees [N m/rad]
  knee_kd_nm_s_per_rad: 1.5    # damping, knees [N m s/rad]
  armature_kg_m2: 0.01         # rotor inertia at the joint, all joints [kg m^2]
  friction_nm: 0.04            # joint friction, all joints [N m]
  delay_max_s: 0.008           # largest servo command delay [s]

thruster:
  f_max_n: 29.4                # largest thrust per prop [N]
  v_max_rad_s: 733.04          # rotor speed at f_max [rad/s]; only c_f * v_max^2 matters
  c_f_n_s2_per_rad2: 5.4713e-5 # thrust f = c_f v^2 [N s^2/rad^2] (= f_max_n / v_max_rad_s^2, checked on load)
  time_constant_s: 0.05        # first-order motor lag [s]
  c_tau_m: 0.016               # rotor drag torque / thrust [m]
  # +1 = rotor spins counter-clockwise about its own thrust axis e_i (FL, FR, RL, RR). The two
  # props of one side spin opposite ways, so their drag torques cancel when that side fires both.
  spin_direction: [1, -1, -1, 1]

contact:
  foot_friction: 0.8           # foot friction coefficient in the sim
  foot_friction_source: 0.3    # the source model's coefficient, kept for transfer studies (E5)
  foot_radius_m: 0.02          # the URDF foot sphere [m] (tests check they match)
