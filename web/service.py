"""The dashboard service: a viser page with the live robot, charts, controls and health.

The bus side is ``web.signals``: subscriptions that wait inside Zenoh until drained. The render
loop here runs at ``dashboard.render_hz`` on its own thread, drains them, reads the newest values,
and drops frames when it falls behind (it never catches up by rendering faster); with no browser
connected it only drains, every ``web.signals.IDLE_DRAIN_S`` (the charts' history and the
newest state for Health stay current), and draws nothing.
Charts redraw at the rate chosen in the page (``dashboard.chart_hz`` at start). The process
lowers its own CPU priority (``dashboard.nice``) for the render and web-server threads, which
start after it; Zenoh's receive threads keep theirs and run no Python for the page's topics, so
delivery to the page never back-pressures a controller.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
from pathlib import Path
from typing import Any

import viser

from shared.config.dashboard import controls_shown
from shared.config.robot import load_robot_params
from shared.robot import RobotModel
from shared.runtime import ServiceBase, ServiceContext
from web.charts import Charts
from web.controls import Controls, EngageOnlyEStop
from web.health_panel import HealthPanel
from web.scene import DashboardScene
from web.signals import IDLE_DRAIN_S, Signals

log = logging.getLogger(__name__)
HEALTH_PANEL_PERIOD_S = 0.5
VIEW_ONLY = (
    "**Watch only.** This page is served beyond loopback without authentication, so its only "
    "control is the E-STOP, which engages (`dashboard.controls`); release it, push or command "
    "with operator credentials (`thrustwalk estop --release`, `thrustwalk push`)."
)
CHART_PANEL_WIDTH_PX = 480


def redraw_due(sim_t: float, last_t: float, period_s: float) -> bool:
    """Whether ``period_s`` of sim time passed since ``last_t`` (or time went backwards)."""
    return sim_t - last_t >= period_s * 0.999 or sim_t < last_t


class PortBusyError(RuntimeError):
    """The configured dashboard port is taken (viser would silently have used another)."""


def start_server(host: str, port: int) -> Any:
    """A viser server on exactly ``host:port``; PortBusyError if it had to move."""
    server = viser.ViserServer(host=host, port=port, label="thrustwalk", verbose=False)
    bound = int(server.get_port())
    if bound != port:
        server.stop()
        raise PortBusyError(
            f"dashboard port {port} on {host} is in use (viser moved to {bound}); "
            "stop the other process or set dashboard.port"
        )
    return server


class DashboardService(ServiceBase):
    """Serve the page at http://dashboard.host:dashboard.port until stopped."""

    def __init__(self, ctx: ServiceContext) -> None:
        super().__init__(ctx)
        cfg, d = ctx.cfg, ctx.cfg.dashboard
        if d.nice:
            os.nice(d.nice)  # this thread and the ones started below (viser's, render)
        self.signals = Signals(ctx.bus, cfg)
        threading.Thread(
            target=self.signals.poll_alive, args=(ctx.bus, ctx.stop), name="alive", daemon=True
        ).start()
        params = load_robot_params(cfg.path(cfg.robot_model))
        urdf = params.urdf_path(Path(cfg.configs_dir))
        model = RobotModel.load(urdf)
        self.server = start_server(d.host, d.port)
        try:
            gui = self.server.gui
            gui.configure_theme(control_layout="fixed", control_width="medium", dark_mode=False)
            # shadow maps cost 10x the frame time in software WebGL (headless, VMs, old laptops)
            self.server.scene.configure_default_lights(cast_shadow=False)
            self.server.initial_camera.position = (1.3, -1.5, 0.9)
            self.server.initial_camera.look_at = (0.0, 0.0, 0.3)
            self.scene = DashboardScene(
                self.server.scene, model, urdf, d.thrust_arrow_m_per_n, d.push_arrow_m_per_n
            )
            follow = gui.add_checkbox("camera follows the robot", initial_value=True)
            follow.on_update(lambda _e: setattr(self.scene, "follow", bool(follow.value)))
            self.controls: Controls | None = None
            self.estop_only: EngageOnlyEStop | None = None
            if controls_shown(d):
                self.controls = Controls(gui, ctx.bus, cfg)
            else:
                gui.add_markdown(VIEW_ONLY)
                self.estop_only = EngageOnlyEStop(gui, ctx.bus)
                log.warning("controls off: served on %s without page authentication", d.host)
            self.health = HealthPanel(gui, self.signals)
            panel = gui.add_panel()
            with panel.add_tab("Charts"):
                self.charts = Charts(gui, self.signals, d)
            panel.dock_left()
            panel.set_width(CHART_PANEL_WIDTH_PX)
        except Exception:
            self.server.stop()
            raise
        self.frames = 0
        self.dropped = 0
        self._scene_t = self._chart_t = -math.inf  # sim time of the last scene / chart draw
        self._next_chart = self._next_health = 0.0
        log.info("dashboard at http://%s:%d", d.host, d.port)

    def render(self, now: float) -> None:
        """One frame: the scene and the charts when due, on both clocks; health twice a second.

        Due means ``1 / rate`` has passed on the wall clock (the loop's pacing) AND in sim
        time: when the plant runs slower than real time (a loaded machine in lockstep), the
        page is redrawn at the rate of the sim, not of the wall, and costs less CPU exactly
        when CPU is short. A sim time going backwards (reset, replay restart) redraws at once.
        """
        s = self.signals.state.get()
        sim_t = s.t_s if s is not None else None
        if s is not None and redraw_due(
            s.t_s, self._scene_t, 1.0 / self.ctx.cfg.dashboard.render_hz
        ):
            with self.server.atomic():
                self.scene.update(s, self.signals.crd.get())
            self._scene_t = s.t_s
        chart_period = 1.0 / max(self.charts.refresh_hz, 0.1)
        if now >= self._next_chart and (
            sim_t is None or redraw_due(sim_t, self._chart_t, chart_period)
        ):
            self.charts.update()
            self._next_chart = now + chart_period
            self._chart_t = sim_t if sim_t is not None else self._chart_t
        if now >= self._next_health:
            self.health.update()
            self._next_health = now + HEALTH_PANEL_PERIOD_S
        self.frames += 1

    def run(self) -> None:
        """Render at ``render_hz`` from the newest values; drop frames rather than queue them."""
        period = 1.0 / self.ctx.cfg.dashboard.render_hz
        next_frame = next_drain = time.monotonic()
        while not self.ctx.stop.is_set():
            now = time.monotonic()
            if now < next_frame:
                self.ctx.stop.wait(next_frame - now)
                continue
            late = now - next_frame
            if late > period:
                self.dropped += int(late / period)
                next_frame = now
            next_frame += period
            if not self.server.get_clients():
                if now >= next_drain:  # nobody watching: keep up with the bus, draw nothing
                    self.signals.drain()
                    next_drain = now + IDLE_DRAIN_S
                continue
            with self.ctx.handling():
                self.signals.drain()
                self.render(now)

    def health_extra(self) -> dict[str, float]:
        """Clients connected, chart refresh rate, frames drawn and dropped, newest state tick."""
        s = self.signals.state.get()
        return {
            "clients": float(len(self.server.get_clients())),
            "chart_hz": self.charts.refresh_hz,
            "frames": float(self.frames),
            "dropped_frames": float(self.dropped),
            "state_tick": float(s.tick) if s is not None else -1.0,
        }

    def close(self) -> None:
        """Stop the web server and the query worker."""
        if self.controls is not None:
            self.controls.close()
        self.server.stop()
