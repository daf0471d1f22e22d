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

Cost: everything around ``stepSimulation`` runs on PyBullet's tuples and Python floats (one
batched getter per quantity, no arrays per physics step); numpy is used once per tick for the
two frame rotations of the readout. ``tests/unit/services/sim/test_reference_states.py`` holds
the states bit-identical to reference episodes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pybullet as p

from services.sim.domain import DomainSample, sample_domain
from services.sim.pushes import PushSchedule
from services.sim.readout import ContactReader, base_state, y_axis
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
assert PROP_AXIS_LOCAL == 1, "Plant._apply_thrust assumes the prop axis is local +y"
_ZERO3 = (0.0, 0.0, 0.0)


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
        self._tau_nm: list[float] = [0.0] * len(self.stand_rad)
        self._push_n: tuple[float, float, float] = _ZERO3
        self._omega_body = base_state(self.world).ang_vel_body
        self.step_index = 0  # physics steps since tick 0 (push times are in these)
        w = self.world
        self._joint_ids = list(w.joint_ids)
        self._prop_links = list(w.prop_links)
        self._foot_links = list(w.foot_links)
        settle_ticks = round(self.cfg.sim.settle_s * self.control_hz)
        zeros = np.zeros(N_PROPS)
        forces: list[float] = [0.0] * (3 * N_LEGS)
        touch: list[bool] = [False] * N_LEGS
        omega_start = self._omega_body
        for _ in range(settle_ticks):
            omega_start = base_state(self.world).ang_vel_body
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
        omega_start = self._omega_body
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
    ) -> tuple[list[float], list[bool]]:
        """Run one control period of physics; returns the mean foot forces (12, leg-major)
        and the contact flags."""
        w, cid = self.world, self.client
        robot, joint_ids = w.robot, self._joint_ids
        target = self._joint_delay.push(target_rad).tolist()
        speed = self._thrust_delay.push(speed_cmd_rad_s)
        thrusters, servos, contacts = self.thrusters, self.servos, self._contacts
        thrusters.command(np.zeros(N_PROPS) if estop else speed)
        force_sum = [0.0] * (3 * N_LEGS)
        touch_any = [False] * N_LEGS
        other_max = 0
        for _ in range(self.physics_per_control):
            states = p.getJointStates(robot, joint_ids, physicsClientId=cid)
            tau = servos.torques(target, [s[0] for s in states], [s[1] for s in states])
            p.setJointMotorControlArray(
                robot, joint_ids, p.TORQUE_CONTROL, forces=tau, physicsClientId=cid
            )
            self._tau_nm = tau
            thrusters.step()
            if thrusters.active:
                self._apply_thrust()
            push = self.pushes.active_force(self.step_index) if pushes else None
            if push is None:
                self._push_n = _ZERO3
            else:
                self._push_n = push
                if push[0] or push[1] or push[2]:
                    pos, _ = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
                    p.applyExternalForce(robot, -1, push, pos, p.WORLD_FRAME, cid)
            p.stepSimulation(physicsClientId=cid)
            other = contacts.accumulate(force_sum, touch_any)
            other_max = max(other_max, other)
            if pushes:
                self.step_index += 1
        self.other_contacts = other_max
        n = self.physics_per_control
        return [f / n for f in force_sum], touch_any

    def _apply_thrust(self) -> None:
        """Thrust along each hub's current axis, and the rotor drag torque, in the world frame."""
        w, cid = self.world, self.client
        robot, th = w.robot, self.thrusters
        links = p.getLinkStates(
            robot, self._prop_links, computeForwardKinematics=1, physicsClientId=cid
        )
        for link, f, drag_per_n, ls in zip(
            self._prop_links, th.thrust, th.drag_nm_per_n, links, strict=True
        ):
            if f > 0.0:
                ex, ey, ez = y_axis(ls[5])  # the prop axis is local +y (shared.robot)
                p.applyExternalForce(
                    robot, link, (f * ex, f * ey, f * ez), ls[4], p.WORLD_FRAME, cid
                )
                d = drag_per_n * f
                p.applyExternalTorque(robot, link, (d * ex, d * ey, d * ez), p.WORLD_FRAME, cid)

    def _read(
        self,
        foot_force_n: list[float],
        touch: list[bool],
        omega_start: tuple[float, float, float],
        *,
        ages: tuple[int, int],
        estop: bool,
    ) -> RobotState:
        """Assemble the RobotState at the current tick from PyBullet and the period's sums."""
        w, cid = self.world, self.client
        pos, quat, rot, lin, omega = base_state(w)
        self._omega_body = omega
        states = p.getJointStates(w.robot, self._joint_ids, physicsClientId=cid)
        feet = p.getLinkStates(
            w.robot, self._foot_links, computeForwardKinematics=1, physicsClientId=cid
        )
        feet_w = np.array([s[4] for s in feet], dtype=np.float64)
        feet_b = (feet_w - np.asarray(pos, dtype=np.float64)) @ rot  # rows: R^T (p - p_base)
        hz = self.control_hz
        return RobotState(
            tick=self.tick,
            t_s=self.tick / hz,
            base_pos_m=pos,
            base_quat_xyzw=quat,
            base_rpy_rad=rpy_zyx(quat),
            base_lin_vel_m_s=lin,
            base_ang_vel_rad_s=omega,
            joint_pos_rad=tuple([s[0] for s in states]),
            joint_vel_rad_s=tuple([s[1] for s in states]),
            joint_torque_nm=tuple(self._tau_nm),
            foot_pos_body_m=tuple(feet_b.ravel().tolist()),
            thrust_n=tuple(self.thrusters.thrust),
            prop_speed_rad_s=tuple(self.thrusters.speed),
            push_force_world_n=self._push_n,
            foot_contact=tuple(touch),
            foot_force_world_n=tuple(foot_force_n),
            base_ang_acc_rad_s2=(
                (omega[0] - omega_start[0]) * hz,
                (omega[1] - omega_start[1]) * hz,
                (omega[2] - omega_start[2]) * hz,
            ),
            joint_cmd_age_ticks=ages[0],
            thrust_cmd_age_ticks=ages[1],
            estop=estop,
        )
