# E5's "hardware stand-in": the simulator moved away from the nominal robot the shipped CRD
# model was trained on, in the ways a real Husky-beta differs from its model (a sim.domain,
# shared.config.sim.DomainConfig; every range is a fixed value, lo == hi). Chosen a priori from
# REFERENCE.md-style error bars, not tuned to any result:
mass_scale: [1.08, 1.08]       # +8 % mass and inertia: battery, tether clip, cables (~0.5 kg)
friction: [0.6, 0.6]           # foot friction 0.6 instead of 0.8: a hard lab floor
servo_kp_scale: [0.75, 0.75]   # servo stiffness -25 %: Dynamixel gain under load, gear backlash
thrust_scale: [0.85, 0.85]     # actual thrust 15 % below c_f v^2: prop efficiency, battery sag
latency_ticks: [3, 3]          # 6 ms command delay at 500 Hz: serial bus + ESC update
