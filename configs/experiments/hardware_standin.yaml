# E5's "hardware stand-in": a sim.domain (shared.config.sim.DomainConfig) away from the nominal
# robot the shipped CRD was trained on; every range is a fixed value, lo == hi.
# docs/decisions.md says where the values come from.
mass_scale: [1.08, 1.08]       # mass and inertia scale
friction: [0.6, 0.6]           # foot friction coefficient (nominal 0.8)
servo_kp_scale: [0.75, 0.75]   # servo stiffness scale
thrust_scale: [0.85, 0.85]     # actual thrust / c_f v^2
latency_ticks: [3, 3]          # command delay [control ticks of 2 ms]
