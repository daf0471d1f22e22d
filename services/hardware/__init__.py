"""The hardware plant: Dynamixel servos and a MAVLink flight controller behind the stack's topics.

``python -m services.hardware`` publishes RobotState at the control rate from the real robot
(or from the emulators in ``services.hardware.emulators``) and applies JointCommand and
ThrustCommand through the safety layer. docs/hardware.md is the operator's page.
"""
