"""The web dashboard (viser) and the optional rerun bridge: watch the robot, push it, steer it."""
