"""The simulated plant: PyBullet DIRECT at ``rates.physics_hz``, advanced one control tick at a time.

``Plant`` is the sim's pure-ish core: no bus, no wall clock, no threads. The service (or a test,
or a bench) calls ``step(joint_target, prop_speed_cmd)`` once per control tick and gets the
RobotState at the new tick. Within a tick, every physics step

1. computes the servo torques from the (delayed) joint targets at the current joint state,
2. advances the rotor lag and applies each unit's thrust at its hub along the CURRENT prop axis
   (local +y of ``L_prop`` from PyBullet's link state) and its drag torque, world frame,
3. applies the active push at the base CoM, world frame,
4. steps PyBullet and accumulates the ground-truth contact forces.

Ground truth over the control period: contact force per foot = MEAN over its physics steps,
contact flag = touched in any of them; body angular acceleration = (omega_B(end) -
omega_B(start)) / period, which is the exact mean of the physics-resolution acceleration.
Joint torques, thrust and push are those of the period's LAST physics step.

Same config + seed + command sequence => bit-identical states: the world is rebuilt on reset and
nothing here reads a clock or an unseeded random source.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pybullet as p

from services.sim.domain import DomainSample, sample_domain
from services.sim.pushes import PushSchedule
from services.sim.readout import ContactReader, base_state, joint_state, link_positions, link_y_axes
from services.sim.servo import DelayLine, ServoBank
from services.sim.thruster import ThrusterBank
from services.sim.world import World, build_world
from shared.config.robot import RobotParams, load_robot_params
from shared.config.stack import StackConfig
from shared.layout import N_LEGS, N_PROPS
from shared.messages import Push, PushAck, RobotState
from shared.robot import PROP_AXIS_LOCAL
from shared.rotations import rpy_zyx

FloatArray = npt.NDArray[np.float64]
assert PROP_AXIS_LOCAL == 1, "readout.link_y_axes assumes the prop axis is local +y"


def _t(a: FloatArray) -> tuple[float, ...]:
    return tuple(a.ravel().tolist())


class Plant:
    """One simulated robot on flat ground (see the module docstring for what a step does)."""

    def __init__(self, cfg: StackConfig, robot_params: RobotParams | None = None) -> None:
        """Connect a PyBullet DIRECT client and reset to ``cfg.sim.seed``."""
        self.cfg = cfg
        self.params = robot_params or load_robot_params(cfg.path(cfg.robot_model))
        self.urdf: Path = self.params.urdf_path(Path(cfg.configs_dir))
        self.physics_hz = cfg.rates.physics_hz
        self.control_hz = cfg.rates.control_hz
        self.physics_per_control = cfg.rates.physics_per_control
        self.stand_rad: FloatArray = np.asarray(
            self.params.stand.joint_angles_rad, dtype=np.float64
        )
        self.pushes = PushSchedule(cfg.sim.push, self.physics_hz)
        self.client: int = p.connect(p.DIRECT)
        self.tick = 0
        self.other_contacts = 0  # most ground contact points on non-foot links in the last tick
        self.reset(cfg.sim.seed)

    # ------------------------------------------------------------------------------ episode

    def reset(self, seed: int, xy_offset_m: tuple[float, float] = (0.0, 0.0)) -> RobotState:
        """Rebuild the world for ``seed`` (domain draw + ``xy_offset_m``), settle, go to tick 0."""
        prm = self.params
        self.tick = 0
        dom = sample_domain(self.cfg.sim.domain, prm, seed, xy_offset_m)
        self.domain: DomainSample = dom
        x, y = dom.init_xy_offset_m
        self.world: World = build_world(
            self.client,
            self.urdf,
            prm,
            self.cfg.sim,
            self.physics_hz,
            mass_scale=dom.mass_scale,
            foot_friction=dom.friction,
            base_xyz_m=(x, y, prm.stand.base_height_m + 1e-3),
        )
        for jid, angle in zip(self.world.joint_ids, self.stand_rad, strict=True):
            p.resetJointState(self.world.robot, jid, float(angle), physicsClientId=self.client)
        self._contacts = ContactReader(self.world)
        self.servos = ServoBank(prm.servo, dom.servo_kp_scale)
        self.thrusters = ThrusterBank(prm.thruster, 1.0 / self.physics_hz, dom.thrust_scale)
        self._joint_delay = DelayLine(dom.latency_ticks, self.stand_rad)
        self._thrust_delay = DelayLine(dom.latency_ticks, np.zeros(N_PROPS))
        self.pushes.clear()
        self.pushes.schedule_scenario(self.cfg.scenario.pushes)
        self._tau_nm: FloatArray = np.zeros(len(self.stand_rad))
        self._push_n: FloatArray = np.zeros(3)
        self._omega_body: FloatArray = base_state(self.world)[4]
        self.step_index = 0  # physics steps since tick 0 (push times are in these)
        settle_ticks = round(self.cfg.sim.settle_s * self.control_hz)
        zeros = np.zeros(N_PROPS)
        forces, touch = np.zeros((N_LEGS, 3)), np.zeros(N_LEGS, dtype=bool)
        omega_start = self._omega_body
        for _ in range(settle_ticks):
            omega_start = base_state(self.world)[4]
            forces, touch = self._advance(self.stand_rad, zeros, pushes=False)
        self.tick = 0
        self._state = self._read(forces, touch, omega_start, ages=(-1, -1), estop=False)
        return self._state

    @property
    def state(self) -> RobotState:
        """The state at the current tick."""
        return self._state

    @property
    def t_s(self) -> float:
        """Sim time of the current tick [s]."""
        return self.tick / self.control_hz

    def request_push(self, push: Push) -> PushAck:
        """Schedule ``push`` (start None = the next physics step) or refuse it with the reason."""
        return self.pushes.request(push, self.step_index)

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self.client >= 0:
            p.disconnect(physicsClientId=self.client)
            self.client = -1

    # ------------------------------------------------------------------------------ stepping

    def step(
        self,
        joint_target_rad: FloatArray,
        prop_speed_cmd_rad_s: FloatArray,
        *,
        ages: tuple[int, int] = (-1, -1),
        estop: bool = False,
    ) -> RobotState:
        """Advance one control tick with these commands (``estop``: thrust 0 now, no delay).

        ``ages`` are the joint/thrust command ages [ticks] the service applied; they are
        published in the resulting state (-1: none applied).
        """
        omega_start = self._omega_body.copy()
        forces, touch = self._advance(joint_target_rad, prop_speed_cmd_rad_s, estop=estop)
        self.tick += 1
        self._state = self._read(forces, touch, omega_start, ages=ages, estop=estop)
        self.pushes.drop_finished(self.step_index)
        return self._state

    def _advance(
        self,
        target_rad: FloatArray,
        speed_cmd_rad_s: FloatArray,
        *,
        estop: bool = False,
        pushes: bool = True,
    ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        """Run one control period of physics; returns the mean foot forces and contact flags."""
        w, cid = self.world, self.client
        target = self._joint_delay.push(target_rad)
        speed = self._thrust_delay.push(speed_cmd_rad_s)
        self.thrusters.command(np.zeros(N_PROPS) if estop else speed)
        force_sum = np.zeros((N_LEGS, 3))
        touch_any = np.zeros(N_LEGS, dtype=bool)
        self.other_contacts = 0
        for _ in range(self.physics_per_control):
            q, qd = joint_state(w)
            self._tau_nm = self.servos.torque_nm(target, q, qd)
            p.setJointMotorControlArray(
                w.robot, w.joint_ids, p.TORQUE_CONTROL, forces=self._tau_nm, physicsClientId=cid
            )
            self.thrusters.step()
            if self.thrusters.any_active():
                self._apply_thrust()
            self._push_n = self.pushes.force_at(self.step_index) if pushes else np.zeros(3)
            if self._push_n.any():
                pos, _ = p.getBasePositionAndOrientation(w.robot, physicsClientId=cid)
                p.applyExternalForce(w.robot, -1, self._push_n, pos, p.WORLD_FRAME, cid)
            p.stepSimulation(physicsClientId=cid)
            forces, touch, other = self._contacts.read()
            force_sum += forces
            touch_any |= touch
            self.other_contacts = max(self.other_contacts, other)
            if pushes:
                self.step_index += 1
        return force_sum / self.physics_per_control, touch_any

    def _apply_thrust(self) -> None:
        """Thrust along each hub's current axis, and the rotor drag torque, in the world frame."""
        w, cid = self.world, self.client
        pos, axes = link_y_axes(w, w.prop_links)  # the prop axis is local +y (shared.robot)
        thrust = self.thrusters.thrust_n()
        drag = self.thrusters.drag_torque_nm(axes, thrust)
        for i, link in enumerate(w.prop_links):
            if thrust[i] > 0.0:
                p.applyExternalForce(w.robot, link, thrust[i] * axes[i], pos[i], p.WORLD_FRAME, cid)
                p.applyExternalTorque(w.robot, link, drag[i], p.WORLD_FRAME, cid)

    def _read(
        self,
        foot_force_n: FloatArray,
        touch: npt.NDArray[np.bool_],
        omega_start: FloatArray,
        *,
        ages: tuple[int, int],
        estop: bool,
    ) -> RobotState:
        """Assemble the RobotState at the current tick from PyBullet and the period's sums."""
        w = self.world
        pos, quat, rot, lin, omega = base_state(w)
        self._omega_body = omega
        q, qd = joint_state(w)
        feet_w = link_positions(w, w.foot_links)
        feet_b = (feet_w - pos) @ rot  # rows: R^T (p - p_base)
        ang_acc = (omega - omega_start) * self.control_hz
        return RobotState(
            tick=self.tick,
            t_s=self.tick / self.control_hz,
            base_pos_m=(float(pos[0]), float(pos[1]), float(pos[2])),
            base_quat_xyzw=(float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
            base_rpy_rad=rpy_zyx(quat),
            base_lin_vel_m_s=(float(lin[0]), float(lin[1]), float(lin[2])),
            base_ang_vel_rad_s=(float(omega[0]), float(omega[1]), float(omega[2])),
            joint_pos_rad=_t(q),
            joint_vel_rad_s=_t(qd),
            joint_torque_nm=_t(self._tau_nm),
            foot_pos_body_m=_t(feet_b),
            thrust_n=_t(self.thrusters.thrust_n()),
            prop_speed_rad_s=_t(self.thrusters.speed_rad_s),
            push_force_world_n=(
                float(self._push_n[0]),
                float(self._push_n[1]),
                float(self._push_n[2]),
            ),
            foot_contact=tuple(bool(t) for t in touch),
            foot_force_world_n=_t(foot_force_n),
            base_ang_acc_rad_s2=(float(ang_acc[0]), float(ang_acc[1]), float(ang_acc[2])),
            joint_cmd_age_ticks=ages[0],
            thrust_cmd_age_ticks=ages[1],
            estop=estop,
        )
