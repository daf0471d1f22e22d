"""The dashboard's controls: push, controller mode, gait and velocity, reset, emergency stop.

Each widget sends one bus message: Push -> ``disturbance/push_request`` (the plant answers
accepted or refused, shown under the button), mode -> ``control/mode``, gait and velocity ->
``control/gait``, Reset -> ``control/reset`` (a query), E-stop -> ``control/estop`` (its release
-> ``control/estop/release``). Queries run
on a worker thread, so a plant that does not answer never freezes the page.
"""

from __future__ import annotations

import logging
import math
import uuid
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import msgspec

from shared.bus import Bus
from shared.config import StackConfig
from shared.messages import EStop, GaitCommand, ModeCommand, Push, PushAck, ResetRequest
from shared.topics import (
    CONTROL_ESTOP,
    CONTROL_GAIT,
    CONTROL_MODE,
    PUSH_REQUEST,
    RESET,
    estop_topic,
)

log = logging.getLogger(__name__)
DIRECTIONS = ("+y", "-y", "+x", "-x", "angle")
_UNIT = {"+x": (1.0, 0.0), "-x": (-1.0, 0.0), "+y": (0.0, 1.0), "-y": (0.0, -1.0)}


def push_force(magnitude_n: float, direction: str, angle_deg: float) -> tuple[float, float, float]:
    """The world-frame force for a magnitude and a direction (``angle``: from +x toward +y)."""
    if direction == "angle":
        a = math.radians(angle_deg)
        ux, uy = math.cos(a), math.sin(a)
    else:
        ux, uy = _UNIT[direction]
    fx, fy = magnitude_n * ux, magnitude_n * uy
    return (fx + 0.0, fy + 0.0, 0.0)  # + 0.0 turns -0.0 into 0.0


def describe_ack(ack: PushAck, push: Push) -> str:
    """One line for the page."""
    fx, fy, fz = push.force_world_n
    what = f"({fx:g}, {fy:g}, {fz:g}) N for {push.duration_s:g} s"
    if ack.accepted:
        return f"**accepted** {what} at t = {ack.start_s:.2f} s"
    return f"**refused** {what}: {ack.reason}"


class Controls:
    """Builds the control widgets in ``gui`` and wires them to ``bus``."""

    def __init__(self, gui: Any, bus: Bus, cfg: StackConfig) -> None:
        self._bus = bus
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="dashboard-query")
        self._mode_pub = bus.publisher(CONTROL_MODE)
        self._gait_pub = bus.publisher(CONTROL_GAIT)
        self._estop_pubs = {e: bus.publisher(estop_topic(e)) for e in (True, False)}
        self.estop_engaged = False
        gaits = cfg.gait.names()
        initial_gait = cfg.scenario.gait if cfg.scenario.gait in gaits else gaits[0]
        vx, vy, wz = cfg.scenario.cmd_vel
        with gui.add_folder("Push"):
            self.force = gui.add_number("force (N)", 15.0, min=0.0, max=200.0, step=0.5)
            self.direction = gui.add_dropdown("direction", DIRECTIONS, initial_value="+y")
            self.angle = gui.add_number("angle (deg)", 90.0, min=-180.0, max=180.0, step=1.0)
            self.duration = gui.add_number("duration (s)", 0.5, min=0.01, max=10.0, step=0.05)
            self.push_button = gui.add_button("Push", color="orange")
            self.push_status = gui.add_markdown("no push sent")
        with gui.add_folder("Control"):
            self.mode = gui.add_dropdown(
                "controller", ("none", "nominal", "crd"), initial_value=cfg.mpc.mode
            )
            self.gait = gui.add_dropdown("gait", gaits, initial_value=initial_gait)
            self.vx = gui.add_slider("vx (m/s)", min=-0.5, max=0.5, step=0.05, initial_value=vx)
            self.vy = gui.add_slider("vy (m/s)", min=-0.3, max=0.3, step=0.05, initial_value=vy)
            self.wz = gui.add_slider(
                "yaw rate (rad/s)", min=-1.0, max=1.0, step=0.05, initial_value=wz
            )
            self.reset_button = gui.add_button("Reset")
            self.estop_button = gui.add_button("E-STOP", color="red")
            self.control_status = gui.add_markdown("")
        self.push_button.on_click(lambda _e: self._pool.submit(self.send_push))
        self.reset_button.on_click(lambda _e: self._pool.submit(self.send_reset))
        self.estop_button.on_click(lambda _e: self.toggle_estop())
        self.mode.on_update(lambda _e: self.send_mode())
        for widget in (self.gait, self.vx, self.vy, self.wz):
            widget.on_update(lambda _e: self.send_gait())

    def send_push(self) -> None:
        """Request the push described by the widgets and show the plant's answer."""
        push = Push(
            force_world_n=push_force(
                float(self.force.value), str(self.direction.value), float(self.angle.value)
            ),
            duration_s=max(float(self.duration.value), 1e-3),
            push_id=f"dash-{uuid.uuid4().hex[:8]}",
        )
        self.push_status.content = "sending ..."
        try:
            ack = self._bus.request(PUSH_REQUEST, push, timeout_s=3.0)
        except (TimeoutError, RuntimeError, msgspec.DecodeError) as err:
            self.push_status.content = f"**no answer**: {err}"
            return
        self.push_status.content = describe_ack(ack, push)

    def send_mode(self) -> None:
        """Publish the selected controller mode."""
        self._mode_pub.put(ModeCommand(mode=self.mode.value))
        self.control_status.content = f"controller -> {self.mode.value}"

    def send_gait(self) -> None:
        """Publish the selected gait and velocity command."""
        gait = str(self.gait.value)
        self._gait_pub.put(
            GaitCommand(
                gait=gait,
                vx_m_s=float(self.vx.value),
                vy_m_s=float(self.vy.value),
                yaw_rate_rad_s=float(self.wz.value),
                stand=gait == "stand",
            )
        )
        self.control_status.content = f"gait -> {gait}"

    def send_reset(self) -> None:
        """Ask the plant to reset and show its answer."""
        try:
            reply = self._bus.request(RESET, ResetRequest(), timeout_s=5.0)
        except (TimeoutError, RuntimeError, msgspec.DecodeError) as err:
            self.control_status.content = f"**reset: no answer**: {err}"
            return
        ok = "done" if reply.ok else f"refused: {reply.reason}"
        self.control_status.content = f"reset {ok} (tick {reply.tick})"

    def toggle_estop(self) -> None:
        """Engage or release the emergency stop (zero thrust, hold the pose)."""
        self.estop_engaged = not self.estop_engaged
        msg = EStop(engaged=self.estop_engaged, reason="dashboard")
        self._estop_pubs[self.estop_engaged].put(msg)
        self.estop_button.label = "Release E-STOP" if self.estop_engaged else "E-STOP"
        self.control_status.content = (
            "**E-STOP engaged**" if self.estop_engaged else "e-stop released"
        )

    def close(self) -> None:
        """Stop the query worker."""
        self._pool.shutdown(wait=False, cancel_futures=True)


class EngageOnlyEStop:
    """The watch-only page's one control: an E-STOP that engages and never releases.

    Stopping the robot is everyone's right (a wireless e-stop in an observer's hand); releasing
    it is an operator's, with credentials (``thrustwalk estop --release``), which this page,
    served without authentication, cannot check.
    """

    def __init__(self, gui: Any, bus: Bus) -> None:
        self._pub = bus.publisher(CONTROL_ESTOP)
        with gui.add_folder("Stop"):
            self.button = gui.add_button("E-STOP", color="red")
            self.status = gui.add_markdown("")
        self.button.on_click(lambda _e: self.engage())

    def engage(self) -> None:
        """Engage the emergency stop (repeats change nothing)."""
        self._pub.put(EStop(engaged=True, reason="dashboard (watch-only page)"))
        self.status.content = (
            "**E-STOP engaged.** An operator releases it: `thrustwalk estop --release`."
        )
