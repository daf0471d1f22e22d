"""The flight controller over pymavlink: :class:`MavlinkFc` is a FlightController.

* Link: :meth:`connect` waits for the first HEARTBEAT, then asks for ATTITUDE, SCALED_IMU and
  SERVO_OUTPUT_RAW at the configured rates (MAV_CMD_SET_MESSAGE_INTERVAL; asked again when
  the attitude stream stops while heartbeats still come, e.g. after an FC reboot). A receiver
  thread keeps the latest of each; the plant decides what a stale link means.
* Arming: MAV_CMD_COMPONENT_ARM_DISARM(1), then wait for COMMAND_ACK = ACCEPTED and a
  heartbeat with MAV_MODE_FLAG_SAFETY_ARMED, at most ``arm_timeout_s``. Disarming zeroes the
  outputs first and then sends a FORCED disarm (param2 = 21196) without waiting, so an e-stop
  is never held up by the FC's pre-disarm checks.
* ESC outputs: RC_CHANNELS_OVERRIDE with the PWM per prop on ``esc_channels`` (65535 = leave
  a channel alone), at most ``outputs_hz`` except that dropping to the stop value goes out at
  once.

With ``write=False`` (dry run) nothing at all is sent to the FC: it only listens.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import numpy as np
from pymavlink import mavutil

from services.hardware.interfaces import DeviceError, FcSnapshot, IntArray
from shared.config.hardware import FlightControllerConfig
from shared.layout import N_PROPS

log = logging.getLogger(__name__)
_M = mavutil.mavlink
FORCE_DISARM = 21196.0
IGNORE_CHANNEL = 65535
_N_OVERRIDE = 8
_INF = float("inf")


class MavlinkFc:
    """A MAVLink flight controller (see the module docstring)."""

    def __init__(self, cfg: FlightControllerConfig, stop_us: int, *, write: bool = True) -> None:
        """``stop_us``: the ESC command for a stopped motor (also the disarmed value)."""
        self.cfg = cfg
        self.stop_us = stop_us
        self.write_enabled = write
        self._conn: Any = None
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._out_lock = threading.Lock()
        self._ack = threading.Condition(self._lock)
        self._stamp = {"heartbeat": -_INF, "attitude": -_INF, "imu": -_INF, "outputs": -_INF}
        self._rpy = np.zeros(3)
        self._rates = np.zeros(3)
        self._acc: np.ndarray | None = None
        self._outputs: IntArray | None = None
        self._armed = False
        self._acks: dict[int, int] = {}
        self._sent = np.full(N_PROPS, stop_us, dtype=np.int64)
        self._last_send = -_INF
        self._last_request = -_INF
        self.counts = {"sent": 0, "suppressed": 0, "received": 0, "requests": 0, "send_errors": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="mavlink-rx", daemon=True)

    # -- link ------------------------------------------------------------------------------

    def connect(self, timeout_s: float = 5.0) -> None:
        """Open the link, wait for a heartbeat, request the streams, start receiving."""
        c = self.cfg
        self._conn = mavutil.mavlink_connection(
            c.url, source_system=c.source_system, source_component=c.source_component
        )
        beat = self._conn.recv_match(type="HEARTBEAT", blocking=True, timeout=timeout_s)
        if beat is None:
            self._conn.close()
            raise DeviceError(f"flight controller: no heartbeat on {c.url} within {timeout_s} s")
        self._on_message(beat)
        self._request_streams()
        self._thread.start()
        log.info("flight controller: heartbeat on %s (armed=%s)", c.url, self._armed)

    def _request_streams(self) -> None:
        self._last_request = time.monotonic()
        rates = {
            _M.MAVLINK_MSG_ID_ATTITUDE: self.cfg.attitude_hz,
            _M.MAVLINK_MSG_ID_SCALED_IMU: self.cfg.imu_hz,
            _M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self.cfg.outputs_hz,
        }
        for msg_id, hz in rates.items():
            self.counts["requests"] += 1
            self._command(_M.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)

    def _command(self, command: int, p1: float = 0.0, p2: float = 0.0) -> None:
        c = self.cfg
        self._send(
            lambda mav: mav.command_long_send(
                c.target_system, c.target_component, command, 0, p1, p2, 0, 0, 0, 0, 0
            )
        )

    def _send(self, fn: Any) -> None:
        if not self.write_enabled:
            self.counts["suppressed"] += 1
            return
        try:
            with self._send_lock:
                fn(self._conn.mav)
        except OSError as err:  # the link went away: the staleness check faults the plant
            self.counts["send_errors"] += 1
            if self.counts["send_errors"] == 1:
                log.error("flight controller: send failed: %s", err)
            return
        self.counts["sent"] += 1

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.05)
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.05)
                continue
            if msg is not None:
                self._on_message(msg)
            now = time.monotonic()
            with self._lock:
                beat, att = self._stamp["heartbeat"], self._stamp["attitude"]
            alive = now - beat < self.cfg.heartbeat_timeout_s
            if alive and now - att > 1.0 and now - self._last_request > 1.0:
                self._request_streams()

    def _on_message(self, msg: Any) -> None:
        kind = msg.get_type()
        now = time.monotonic()
        with self._lock:
            self.counts["received"] += 1
            if kind == "HEARTBEAT" and msg.get_srcSystem() == self.cfg.target_system:
                self._stamp["heartbeat"] = now
                self._armed = bool(msg.base_mode & _M.MAV_MODE_FLAG_SAFETY_ARMED)
                self._ack.notify_all()
            elif kind == "ATTITUDE":
                self._stamp["attitude"] = now
                self._rpy = np.array([msg.roll, msg.pitch, msg.yaw])
                self._rates = np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed])
            elif kind == "SCALED_IMU":
                self._stamp["imu"] = now
                self._acc = np.array([msg.xacc, msg.yacc, msg.zacc]) * (9.80665 / 1000.0)
            elif kind == "SERVO_OUTPUT_RAW":
                self._stamp["outputs"] = now
                raw = [getattr(msg, f"servo{ch}_raw") for ch in self.cfg.esc_channels]
                self._outputs = np.array(raw, dtype=np.int64)
            elif kind == "COMMAND_ACK":
                self._acks[int(msg.command)] = int(msg.result)
                self._ack.notify_all()

    def snapshot(self) -> FcSnapshot:
        """The latest of everything (non-blocking)."""
        now = time.monotonic()
        with self._lock:
            age = {k: now - v for k, v in self._stamp.items()}
            return FcSnapshot(
                heartbeat_age_s=age["heartbeat"],
                attitude_age_s=age["attitude"],
                imu_age_s=age["imu"],
                outputs_age_s=age["outputs"],
                rpy_rad=self._rpy.copy(),
                rates_rad_s=self._rates.copy(),
                acc_m_s2=None if self._acc is None else self._acc.copy(),
                armed=self._armed,
                outputs_us=None if self._outputs is None else self._outputs.copy(),
            )

    # -- arming ----------------------------------------------------------------------------

    def arm(self) -> tuple[bool, str]:
        """Arm and wait for the ACK and an armed heartbeat (see the module docstring)."""
        if not self.write_enabled:
            return True, "dry run: nothing sent to the flight controller"
        cmd = _M.MAV_CMD_COMPONENT_ARM_DISARM
        with self._lock:
            self._acks.pop(cmd, None)
        self.send_outputs(np.full(N_PROPS, self.stop_us, dtype=np.int64), force=True)
        self._command(cmd, 1.0)
        deadline = time.monotonic() + self.cfg.arm_timeout_s
        with self._lock:
            while True:
                result = self._acks.get(cmd)
                if result is not None and result != _M.MAV_RESULT_ACCEPTED:
                    return False, f"flight controller refused to arm (MAV_RESULT {result})"
                if result == _M.MAV_RESULT_ACCEPTED and self._armed:
                    return True, ""
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return (
                        False,
                        f"flight controller did not confirm arming in {self.cfg.arm_timeout_s} s",
                    )
                self._ack.wait(remaining)

    def disarm(self) -> None:
        """Stop the outputs, then a forced disarm (fire and forget)."""
        self.send_outputs(np.full(N_PROPS, self.stop_us, dtype=np.int64), force=True)
        self._command(_M.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE_DISARM)

    # -- outputs ---------------------------------------------------------------------------

    def send_outputs(self, pwm_us: IntArray, force: bool = False) -> IntArray:
        """RC override of the ESC channels (rate limited; a stop goes out at once)."""
        with self._out_lock:
            return self._send_outputs(np.asarray(pwm_us, dtype=np.int64), force)

    def _send_outputs(self, pwm: IntArray, force: bool) -> IntArray:
        now = time.monotonic()
        stopping = bool(((pwm == self.stop_us) & (self._sent != self.stop_us)).any())
        if not (force or stopping or now - self._last_send >= 1.0 / self.cfg.outputs_hz):
            return self._sent.copy()
        channels = [IGNORE_CHANNEL] * _N_OVERRIDE
        for ch, value in zip(self.cfg.esc_channels, pwm, strict=True):
            channels[ch - 1] = int(value)
        c = self.cfg
        self._send(
            lambda mav: mav.rc_channels_override_send(
                c.target_system, c.target_component, *channels
            )
        )
        self._sent, self._last_send = pwm.copy(), now
        return pwm.copy()

    def gauges(self) -> dict[str, float]:
        """Messages sent / suppressed (dry run) / received, stream requests."""
        return {f"fc.{k}": float(v) for k, v in self.counts.items()}

    def close(self) -> None:
        """Stop the receiver thread and close the link."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)
        if self._conn is not None:
            self._conn.close()
