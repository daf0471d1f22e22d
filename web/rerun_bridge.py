"""Optional rerun view: the dashboard's signals streamed to a rerun web viewer, for scrubbing.

``python -m web.rerun_bridge [config args]`` (process name ``rerun``). rerun 0.41's
``rr.serve_grpc`` / ``rr.serve_web_viewer`` always bind 0.0.0.0 from Python (the web viewer has
no address parameter at all), so the bridge starts the bundled ``rerun`` CLI with
``--serve-web --bind dashboard.host`` (gRPC on ``rerun_grpc_port``, viewer on
``rerun_web_port``, both on loopback by default) and streams to it as a gRPC client.

Logged at ``rerun_hz`` from the newest values (never from the Zenoh thread), each message once,
through :mod:`web.rerun_log` (the module ``thrustwalk export`` writes recordings with), on the
``sim`` timeline: the URDF animated by the joint angles, base pose, thrust arrows, feet coloured
by predicted contact, the push arrow, and the charts' scalars (attitude with the MPC's predicted
roll, thrust, contact probability vs truth, CRD residual, base velocity, MPC solve time).
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import rerun as rr

from shared.config.robot import load_robot_params
from shared.launcher import signal_group, wait_for_tcp, wait_until
from shared.robot import RobotModel
from shared.runtime import ServiceBase, ServiceContext, service_main
from web.rerun_log import RerunLog
from web.signals import Signals

log = logging.getLogger(__name__)


def viewer_argv(host: str, grpc_port: int, web_port: int) -> list[str]:
    """The bundled rerun CLI hosting gRPC + web viewer on ``host`` only."""
    return [
        sys.executable, "-m", "rerun_cli", "--serve-web", "--bind", host,
        "--port", str(grpc_port), "--web-viewer-port", str(web_port),
        "--server-memory-limit", "512MiB", "--hide-welcome-screen",
    ]  # fmt: skip


def require_free(host: str, port: int) -> None:
    """Fail loudly if ``host:port`` is taken (the viewer would fail, or we would talk to another)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind((host, port))
        except OSError as err:
            raise RuntimeError(f"rerun bridge: {host}:{port} is in use ({err})") from None


class RerunBridge(ServiceBase):
    """Stream the newest state, MPC and CRD values to rerun at ``dashboard.rerun_hz``."""

    def __init__(self, ctx: ServiceContext) -> None:
        super().__init__(ctx)
        cfg, d = ctx.cfg, ctx.cfg.dashboard
        self.signals = Signals(ctx.bus, cfg)
        self._dt = cfg.rates.control_dt_s
        urdf = load_robot_params(cfg.path(cfg.robot_model)).urdf_path(Path(cfg.configs_dir))
        for port in (d.rerun_grpc_port, d.rerun_web_port):
            require_free(d.host, port)
        self._viewer = subprocess.Popen(
            viewer_argv(d.host, d.rerun_grpc_port, d.rerun_web_port),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            env={**os.environ, "RUST_LOG": "warn,re_quota_channel=error"},  # no back-pressure spam
            start_new_session=True,
        )
        try:
            wait_for_tcp(f"tcp/{d.host}:{d.rerun_grpc_port}", 60.0)
        except TimeoutError:
            self._stop_viewer(grace_s=0.0)
            raise
        self._rec = rr.RecordingStream(f"thrustwalk_{cfg.robot}")
        self._log = RerunLog(
            self._rec,
            RobotModel.load(urdf),
            urdf,
            thrust_m_per_n=d.thrust_arrow_m_per_n,
            push_m_per_n=d.push_arrow_m_per_n,
        )
        self._rec.connect_grpc(
            f"rerun+http://{d.host}:{d.rerun_grpc_port}/proxy",
            default_blueprint=self._log.blueprint(),
        )
        self._log.log_robot()
        self.logged = 0
        self._last = {"state": -1, "crd": -1, "mpc": -1}  # tick of the newest message logged
        log.info("rerun viewer at http://%s:%d", d.host, d.rerun_web_port)

    def _new(self, kind: str, tick: int) -> bool:
        if tick == self._last[kind]:
            return False
        self._last[kind] = tick
        return True

    def log_frame(self) -> None:
        """Log the newest state, CRD prediction and MPC diagnostics, each once."""
        s = self.signals.state.get()
        if s is not None and self._new("state", s.tick):
            self._log.log_states([s])
            self.logged += 1
        c = self.signals.crd.get()
        if c is not None and self._new("crd", c.tick):
            self._log.log_crd([c], np.array([c.tick * self._dt]))
        m = self.signals.mpc.get()
        if m is not None and self._new("mpc", m.tick):
            self._log.log_mpc([m], np.array([m.tick * self._dt]))

    def run(self) -> None:
        """Log at ``rerun_hz`` until stopped; fail if the viewer process dies."""
        period = 1.0 / self.ctx.cfg.dashboard.rerun_hz
        while not self.ctx.stop.wait(period):
            if self._viewer.poll() is not None:
                raise RuntimeError(f"the rerun viewer exited with code {self._viewer.returncode}")
            self.signals.drain()
            with self.ctx.handling():
                self.log_frame()

    def health_extra(self) -> dict[str, float]:
        """Frames logged so far."""
        return {"logged": float(self.logged)}

    def close(self) -> None:
        """Flush, disconnect, stop the viewer."""
        try:
            self._rec.disconnect()
        finally:
            self._stop_viewer(grace_s=5.0)

    def _stop_viewer(self, grace_s: float) -> None:
        """SIGTERM the viewer's process group; SIGKILL what is left of it after ``grace_s``.

        The group, not the process: ``python -m rerun_cli`` runs the rerun binary as its child,
        and a signal to the wrapper alone left the binary serving (a fresh clone's test suite
        left one per run, holding its ports).
        """
        group = self._viewer.pid  # start_new_session: the wrapper leads its own group
        signal_group(group, signal.SIGTERM)

        def gone() -> bool:
            self._viewer.poll()  # reap the wrapper, or it stays in the group as a zombie
            return not signal_group(group, 0)

        if not wait_until(gone, grace_s):
            signal_group(group, signal.SIGKILL)
        self._viewer.wait(5.0)


def main() -> int:
    """Run the bridge as process ``rerun``."""
    return service_main("rerun", RerunBridge)


if __name__ == "__main__":
    raise SystemExit(main())
