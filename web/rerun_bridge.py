"""Optional rerun view: the dashboard's signals streamed to a rerun web viewer, for scrubbing.

``python -m web.rerun_bridge [config args]`` (process name ``rerun``). rerun 0.41's
``rr.serve_grpc`` / ``rr.serve_web_viewer`` always bind 0.0.0.0 from Python (the web viewer has
no address parameter at all), so the bridge starts the bundled ``rerun`` CLI with
``--serve-web --bind dashboard.host`` (gRPC on ``rerun_grpc_port``, viewer on
``rerun_web_port``, both on loopback by default) and streams to it as a gRPC client.

Logged at ``rerun_hz`` from the newest values (never from the Zenoh thread), on the ``sim``
timeline: the URDF animated by the joint angles, base pose, thrust arrows, feet coloured by
predicted contact, the push arrow, and the charts' scalars (attitude with the MPC's predicted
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
import rerun.urdf as rru

from shared.config.robot import load_robot_params
from shared.launcher import signal_group, wait_for_tcp, wait_until
from shared.layout import JOINT_NAMES, LEGS, N_LEGS
from shared.robot import RobotModel
from shared.runtime import ServiceBase, ServiceContext, service_main
from web.scene import prob_color
from web.signals import DEG, Signals

log = logging.getLogger(__name__)
TIMELINE = "sim"
WORLD, BASE = "world", "base"  # transform frames: the URDF's root link is ``base``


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
        urdf = load_robot_params(cfg.path(cfg.robot_model)).urdf_path(Path(cfg.configs_dir))
        self._model = RobotModel.load(urdf)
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
        rr.init(f"thrustwalk_{cfg.robot}", spawn=False)
        rr.connect_grpc(f"rerun+http://{d.host}:{d.rerun_grpc_port}/proxy")
        rr.log_file_from_path(urdf, static=True)
        tree = rru.UrdfTree.from_file_path(urdf)
        joints = {j.name: j for j in tree.joints()}
        self._joints = [joints[n] for n in JOINT_NAMES]
        rr.log("overlays", rr.CoordinateFrame(BASE), static=True)
        self.logged = 0
        self._last_tick = -1
        log.info("rerun viewer at http://%s:%d", d.host, d.rerun_web_port)

    def log_frame(self) -> None:
        """Log the newest values once (skipped when the state has not changed)."""
        s = self.signals.state.get()
        if s is None or s.tick == self._last_tick:
            return
        self._last_tick = s.tick
        rr.set_time(TIMELINE, duration=s.t_s)
        x, y, z, w = s.base_quat_xyzw
        rr.log(
            "transforms/base",
            rr.Transform3D(
                translation=s.base_pos_m,
                quaternion=rr.Quaternion(xyzw=(x, y, z, w)),
                parent_frame=WORLD,
                child_frame=BASE,
            ),
        )
        for joint, q in zip(self._joints, s.joint_pos_rad, strict=True):
            rr.log(f"transforms/{joint.name}", joint.compute_transform(q, clamp=False))
        kin = self._model.kinematics(np.asarray(s.joint_pos_rad, dtype=np.float64))
        scale = self.ctx.cfg.dashboard.thrust_arrow_m_per_n
        vectors = kin.prop_axes * (np.asarray(s.thrust_n)[:, None] * scale)
        rr.log("overlays/thrust", rr.Arrows3D(origins=kin.props_m, vectors=vectors))
        crd = self.signals.crd.get()
        probs = crd.contact_prob if crd is not None else (0.0,) * N_LEGS
        feet = np.asarray(s.foot_pos_body_m).reshape(N_LEGS, 3)
        colors = [prob_color(p) for p in probs]
        rr.log("overlays/feet", rr.Points3D(feet, radii=0.03, colors=colors, labels=list(LEGS)))
        self._log_scalars(s.base_rpy_rad, s.thrust_n, s.base_lin_vel_m_s, s.foot_contact, probs)
        if any(s.push_force_world_n):
            f = np.asarray(s.push_force_world_n) * self.ctx.cfg.dashboard.push_arrow_m_per_n
            rr.log("push", rr.Arrows3D(origins=[np.asarray(s.base_pos_m) - f], vectors=[f]))
        else:
            rr.log("push", rr.Clear(recursive=False))
        self.logged += 1

    def _log_scalars(
        self,
        rpy: tuple[float, float, float],
        thrust: tuple[float, ...],
        vel: tuple[float, float, float],
        truth: tuple[bool, ...] | None,
        probs: tuple[float, ...],
    ) -> None:
        for name, v in zip(("roll", "pitch", "yaw"), rpy, strict=True):
            rr.log(f"attitude/{name}", rr.Scalars(v * DEG))
        mpc = self.signals.mpc.get()
        if mpc is not None and mpc.pred_roll_rad:
            rr.log("attitude/mpc_pred_roll", rr.Scalars(mpc.pred_roll_rad[0] * DEG))
            rr.log("mpc/solve_us", rr.Scalars(mpc.solve_us))
        crd = self.signals.crd.get()
        if crd is not None:
            for axis, v in zip("xyz", crd.residual_ang_acc_rad_s2, strict=True):
                rr.log(f"crd/residual/{axis}", rr.Scalars(v))
        for i, leg in enumerate(LEGS):
            rr.log(f"thrust/{leg}", rr.Scalars(thrust[i]))
            rr.log(f"contact/{leg}/prob", rr.Scalars(probs[i]))
            if truth is not None:
                rr.log(f"contact/{leg}/truth", rr.Scalars(float(truth[i])))
        rr.log("velocity/vx", rr.Scalars(vel[0]))
        rr.log("velocity/vy", rr.Scalars(vel[1]))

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
            rr.disconnect()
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
