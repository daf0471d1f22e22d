"""Device emulators that speak the real protocols: Dynamixel 2.0 on a pty, MAVLink on UDP.

Written for this project (test tooling that also lets ``thrustwalk up --set plant=hardware
--set hardware.emulate=true`` run without a robot). ``python -m services.hardware.emulators``
runs both for a stack config.
"""
