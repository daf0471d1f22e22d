"""An emulated MAVLink flight controller on UDP (ArduPilot-like, only what the plant uses).

It sends HEARTBEAT at 1 Hz (system 1, component 1, armed flag in base_mode), and ATTITUDE,
SCALED_IMU and SERVO_OUTPUT_RAW at the rates requested with MAV_CMD_SET_MESSAGE_INTERVAL
(defaults 50 / 50 / 10 Hz). It answers MAV_CMD_COMPONENT_ARM_DISARM with COMMAND_ACK (arming
can be refused, as failing pre-arm checks would) and takes RC_CHANNELS_OVERRIDE. Its outputs
are the overridden PWM while armed and overridden within ``override_timeout_s``, else the stop
value: what SERVO_OUTPUT_RAW echoes back.

The attitude is the configured one plus a slow roll/pitch sway, given to the driver in the FC's
NED/FRD frames (through the inverse of ``services.hardware.frames``) with a non-zero initial
yaw, so the frame conversion is exercised end to end. ``silence()`` stops every transmission
(link loss); ``on_event`` reports arm state and output changes.
"""

from __future__ import annotations

import math
import select
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from pymavlink import mavutil

from services.hardware.frames import FcFrames
from shared.config.hardware import EmulatorConfig
from shared.rotations import rpy_to_matrix

_M = mavutil.mavlink
G = 9.80665
YAW0_RAD = 0.7  # the FC's heading at start (NED), removed by the driver side
EventSink = Callable[[float, str, str], None]  # (monotonic s, kind, detail)


class FcEmulator:
    """The flight controller end of one MAVLink UDP link (see the module docstring)."""

    def __init__(
        self,
        url: str,
        cfg: EmulatorConfig,
        *,
        esc_channels: tuple[int, ...],
        stop_us: int,
        mount_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0),
        on_event: EventSink | None = None,
    ) -> None:
        """``url``: pymavlink URL towards the driver, e.g. ``udpout:127.0.0.1:14550``."""
        self.conn: Any = mavutil.mavlink_connection(url, source_system=1, source_component=1)
        self.cfg = cfg
        self.channels = esc_channels
        self.stop_us = stop_us
        self.frames = FcFrames(mount_rpy_rad)
        self.on_event = on_event
        self.armed = False
        self.refuse_arm = False
        self.silent = False
        self.override = [0] * 8
        self._override_t = -math.inf
        self.outputs = [stop_us] * len(esc_channels)
        self.period_s = {"ATTITUDE": 0.02, "SCALED_IMU": 0.02, "SERVO_OUTPUT_RAW": 0.1}
        self.counts: dict[str, int] = {}
        self._next = dict.fromkeys((*self.period_s, "HEARTBEAT"), 0.0)
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="fc-emulator", daemon=True)

    def start(self) -> FcEmulator:
        """Start the link."""
        self._thread.start()
        return self

    def silence(self, silent: bool = True) -> None:
        """Stop (or resume) sending anything: the driver sees a dead link."""
        with self._lock:
            self.silent = silent

    def close(self) -> None:
        """Stop and close the socket."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.conn.close()

    # -- the loop --------------------------------------------------------------------------

    def _loop(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            wait = max(0.0, min(self._next.values()) - now)
            ready, _, _ = select.select([self.conn.port.fileno()], [], [], min(wait, 0.01))
            with self._lock:
                if ready:
                    while (msg := self.conn.recv_match(blocking=False)) is not None:
                        self._handle(msg)
                self._update_outputs(time.monotonic())
                if not self.silent:
                    self._transmit(time.monotonic())

    def _event(self, kind: str, detail: str) -> None:
        if self.on_event is not None:
            self.on_event(time.monotonic(), kind, detail)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind == "COMMAND_LONG":
            result = self._command(int(msg.command), msg.param1, msg.param2)
            self.conn.mav.command_ack_send(msg.command, result)
        elif kind == "RC_CHANNELS_OVERRIDE":
            for i in range(8):
                value = int(getattr(msg, f"chan{i + 1}_raw"))
                if value != 65535:
                    self.override[i] = value
            self._override_t = time.monotonic()

    def _command(self, command: int, p1: float, p2: float) -> int:
        if command == _M.MAV_CMD_COMPONENT_ARM_DISARM:
            if p1 >= 0.5 and self.refuse_arm:
                return int(_M.MAV_RESULT_DENIED)
            if self.armed != (p1 >= 0.5):
                self.armed = p1 >= 0.5
                self._event("armed", str(int(self.armed)))
            self._next["HEARTBEAT"] = 0.0  # report the new state at once
            return int(_M.MAV_RESULT_ACCEPTED)
        if command == _M.MAV_CMD_SET_MESSAGE_INTERVAL:
            names = {
                _M.MAVLINK_MSG_ID_ATTITUDE: "ATTITUDE",
                _M.MAVLINK_MSG_ID_SCALED_IMU: "SCALED_IMU",
                _M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: "SERVO_OUTPUT_RAW",
            }
            name = names.get(round(p1))
            if name is None or p2 <= 0:
                return int(_M.MAV_RESULT_UNSUPPORTED)
            self.period_s[name] = p2 / 1e6
            return int(_M.MAV_RESULT_ACCEPTED)
        return int(_M.MAV_RESULT_UNSUPPORTED)

    def _update_outputs(self, now: float) -> None:
        live = self.armed and now - self._override_t < self.cfg.override_timeout_s
        outputs = [
            self.override[ch - 1] if live and self.override[ch - 1] > 0 else self.stop_us
            for ch in self.channels
        ]
        if outputs != self.outputs:
            self.outputs = outputs
            self._event("outputs", ",".join(map(str, outputs)))

    def attitude(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Robot rpy (W) and body rates (B) at ``t_s`` (configured pose + sway)."""
        w = 2.0 * math.pi * self.cfg.wobble_hz
        a = self.cfg.wobble_rad
        rpy = np.asarray(self.cfg.attitude_rpy_rad) + np.array(
            [a * math.sin(w * t_s), 0.5 * a * math.sin(0.5 * w * t_s), 0.0]
        )
        rpy_dot = np.array([a * w * math.cos(w * t_s), 0.25 * a * w * math.cos(0.5 * w * t_s), 0])
        roll, pitch = rpy[0], rpy[1]
        # Z-Y-X Euler rates to body rates (yaw rate is zero here).
        omega = np.array(
            [rpy_dot[0] - math.sin(pitch) * rpy_dot[2], math.cos(roll) * rpy_dot[1], 0.0]
        ) + np.array([0.0, 0.0, -math.sin(roll) * rpy_dot[1]])
        return rpy, omega

    def _transmit(self, now: float) -> None:
        mav = self.conn.mav
        boot_ms = int((now - self._t0) * 1000) & 0xFFFFFFFF
        if now >= self._next["HEARTBEAT"]:
            self._next["HEARTBEAT"] = now + (1.0 if self.counts else 0.1)  # fast until heard
            mode = _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            mode |= _M.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
            mav.heartbeat_send(_M.MAV_TYPE_GROUND_ROVER, _M.MAV_AUTOPILOT_ARDUPILOTMEGA, mode, 0, 4)
        if now < min(self._next[k] for k in self.period_s):
            return
        rpy, omega = self.attitude(now - self._t0)
        if now >= self._next["ATTITUDE"]:
            self._next["ATTITUDE"] = now + self.period_s["ATTITUDE"]
            fc_rpy, fc_rates = self.frames.fc_attitude(rpy, omega, YAW0_RAD)
            mav.attitude_send(boot_ms, *map(float, fc_rpy), *map(float, fc_rates))
        if now >= self._next["SCALED_IMU"]:
            self._next["SCALED_IMU"] = now + self.period_s["SCALED_IMU"]
            f_body = rpy_to_matrix(rpy).T @ np.array([0.0, 0.0, G])  # at rest: -g, in B
            acc_mg = [round(v * 1000.0 / G) for v in self.frames.fc_specific_force(f_body)]
            gyro = [round(v * 1000.0) for v in self.frames.fc_attitude(rpy, omega, 0.0)[1]]
            mav.scaled_imu_send(boot_ms, *acc_mg, *gyro, 0, 0, 0)
        if now >= self._next["SERVO_OUTPUT_RAW"]:
            self._next["SERVO_OUTPUT_RAW"] = now + self.period_s["SERVO_OUTPUT_RAW"]
            servo = [0] * 8
            for ch, value in zip(self.channels, self.outputs, strict=True):
                servo[ch - 1] = value
            mav.servo_output_raw_send(int(now * 1e6) & 0xFFFFFFFF, 0, *servo)
