"""The gait service: Raibert foot placement, posture correction and Pinocchio IK.

Pure core modules (no I/O): ``schedule`` (phases), ``placement`` (Raibert, posture),
``swing`` (swing curve), ``ik`` (damped least squares), ``servo_ff`` (servo feedforward),
``command`` (requests, ramps, filters) and ``controller`` (one tick). ``service`` is the shell.
"""
