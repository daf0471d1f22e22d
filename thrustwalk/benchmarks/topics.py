"""Bench-only topics (RobotState on private keys so a bench never touches a live robot)."""

from shared.messages import RobotState
from shared.topics import Topic

BENCH_PING = Topic("thrustwalk/{robot}/bench/ping", RobotState)
BENCH_PONG = Topic("thrustwalk/{robot}/bench/pong", RobotState)
