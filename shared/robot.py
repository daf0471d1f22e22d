"""Robot kinematics and mass properties from the URDF, computed with Pinocchio.

Every quantity here is expressed in the BASE FRAME (the ``base`` link frame: x forward, y left,
z up) and taken relative to the base link origin, for a given 12-vector of joint angles in the
order of :data:`shared.layout.JOINT_NAMES`. The base pose does not enter: the model is evaluated
with the floating base at the identity, so world quantities follow by one rigid transform.

Conventions fixed by ``configs/robot/husky_beta.urdf``:

* ``feet``: origin of the ``L_foot`` link = centre of the foot sphere (the ground contact point
  lies ``contact.foot_radius_m`` below it).
* ``props``: origin of the ``L_prop`` link = rotor hub, the point where thrust acts.
* ``prop_axes``: unit thrust direction e_i = the local +y axis of ``L_prop`` = the knee axis
  pointing outward (+y body for left legs, -y body for right legs). A thrust f along e_i at a
  prop below the CoM gives a roll torque ``(r x f)_x = -r_z f`` > 0 for left props (left side up)
  and < 0 for right props.

One :class:`RobotModel` owns one Pinocchio ``Data``; calls are serialised by a lock, so the
model may be shared between threads (e.g. Zenoh callbacks), but calls do not run in parallel.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from shared.config.robot import RobotParams, load_robot_params
from shared.config.stack import StackConfig
from shared.layout import BASE_LINK, FOOT_LINKS, JOINT_NAMES, JOINTS_PER_LEG, N_JOINTS, PROP_LINKS

FloatArray = npt.NDArray[np.float64]

#: Column of the prop link's rotation matrix that is the thrust axis (local +y).
PROP_AXIS_LOCAL = 1
_N_FF_Q = 7  # free-flyer configuration: position (3) + quaternion (x, y, z, w)
_N_FF_V = 6


def _readonly(a: FloatArray) -> FloatArray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True)
class Kinematics:
    """Kinematic state of the legs and props for one joint configuration, all in the base frame.

    Positions are relative to the base link origin. Arrays are read-only.

    Attributes:
        feet_m: (4, 3) foot sphere centres, leg order FL, FR, RL, RR.
        props_m: (4, 3) rotor hubs (thrust application points).
        prop_axes: (4, 3) unit thrust directions e_i (outward knee axes).
        com_m: (3,) whole-body centre of mass.
        inertia_kg_m2: (3, 3) whole-body rotational inertia about the CoM, base axes.
    """

    feet_m: FloatArray
    props_m: FloatArray
    prop_axes: FloatArray
    com_m: FloatArray
    inertia_kg_m2: FloatArray


class RobotModel:
    """Pinocchio model of the robot with a free-flyer base; see the module docstring for frames."""

    def __init__(self, model: Any, urdf_path: Path) -> None:
        """Wrap a Pinocchio model built with a free-flyer root (use :meth:`load`)."""
        self._model = model
        self._data = model.createData()
        self._lock = threading.Lock()
        self.urdf_path = urdf_path
        joint_ids = [model.getJointId(name) for name in JOINT_NAMES]
        missing = [n for n, j in zip(JOINT_NAMES, joint_ids, strict=True) if j >= model.njoints]
        if missing:
            raise ValueError(f"{urdf_path}: joints missing from the URDF: {missing}")
        for name, jid in zip(JOINT_NAMES, joint_ids, strict=True):
            if model.nqs[jid] != 1 or model.nvs[jid] != 1:
                raise ValueError(f"{urdf_path}: joint {name} is not a 1-DoF revolute joint")
        if model.nq != _N_FF_Q + N_JOINTS or model.nv != _N_FF_V + N_JOINTS:
            raise ValueError(f"{urdf_path}: expected a free-flyer base and {N_JOINTS} joints")
        self._iq = np.array([model.idx_qs[j] for j in joint_ids], dtype=np.intp)
        self._iv = np.array([model.idx_vs[j] for j in joint_ids], dtype=np.intp)
        self._q_contiguous = bool(np.array_equal(self._iq, np.arange(_N_FF_Q, model.nq)))
        self._foot_ids = [self._frame_id(n) for n in FOOT_LINKS]
        self._prop_ids = [self._frame_id(n) for n in PROP_LINKS]
        self._base_id = self._frame_id(BASE_LINK)
        self._q: FloatArray = np.array(pin.neutral(model), dtype=np.float64)  # scratch buffer
        self._v0: FloatArray = np.zeros(model.nv)
        self._total_mass_kg = float(pin.computeTotalMass(model))
        lower = np.asarray(model.lowerPositionLimit, dtype=np.float64)[self._iq]
        upper = np.asarray(model.upperPositionLimit, dtype=np.float64)[self._iq]
        self._lower = _readonly(lower.copy())
        self._upper = _readonly(upper.copy())
        self._effort = _readonly(np.asarray(model.effortLimit, dtype=np.float64)[self._iv].copy())
        self._velocity = _readonly(
            np.asarray(model.velocityLimit, dtype=np.float64)[self._iv].copy()
        )
        n_per_leg = len(JOINTS_PER_LEG)
        hips = [model.jointPlacements[joint_ids[n_per_leg * leg]].translation for leg in range(4)]
        self._hips = _readonly(np.array(hips, dtype=np.float64))

    @classmethod
    def load(cls, urdf_path: Path) -> RobotModel:
        """Build the model from a URDF file, adding a free-flyer root joint for the base."""
        model = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
        return cls(model, urdf_path)

    def _frame_id(self, link: str) -> int:
        if not self._model.existFrame(link, pin.BODY):
            raise ValueError(f"{self.urdf_path}: link {link!r} missing from the URDF")
        return int(self._model.getFrameId(link, pin.BODY))

    # ---------------------------------------------------------------- constant properties

    @property
    def pinocchio_model(self) -> Any:
        """The underlying ``pinocchio.Model`` (free-flyer root), for algorithms not wrapped here."""
        return self._model

    @property
    def total_mass_kg(self) -> float:
        """Sum of all link masses [kg]."""
        return self._total_mass_kg

    @property
    def joint_lower_rad(self) -> FloatArray:
        """(12,) lower joint position limits [rad], layout order."""
        return self._lower

    @property
    def joint_upper_rad(self) -> FloatArray:
        """(12,) upper joint position limits [rad], layout order."""
        return self._upper

    @property
    def joint_effort_limit_nm(self) -> FloatArray:
        """(12,) joint torque limits from the URDF [N·m], layout order."""
        return self._effort

    @property
    def joint_velocity_limit_rad_s(self) -> FloatArray:
        """(12,) joint speed limits from the URDF [rad/s], layout order."""
        return self._velocity

    @property
    def hip_positions_body(self) -> FloatArray:
        """(4, 3) origins of the hip_frontal joints in the base frame [m] (constant)."""
        return self._hips

    # ---------------------------------------------------------------- configuration helpers

    def full_configuration(self, q12: FloatArray) -> FloatArray:
        """Pinocchio configuration (19,) with the base at the identity and joints ``q12``."""
        q = self._q.copy()
        self._set_joints(q, q12)
        return q

    def _set_joints(self, q: FloatArray, q12: FloatArray) -> None:
        if np.shape(q12) != (N_JOINTS,):
            raise ValueError(f"q12 must have shape ({N_JOINTS},), got {np.shape(q12)}")
        if self._q_contiguous:
            q[_N_FF_Q:] = q12
        else:
            q[self._iq] = q12

    # ---------------------------------------------------------------- kinematics

    def kinematics(self, q12: FloatArray) -> Kinematics:
        """Feet, props, prop axes, CoM and composite inertia from ONE kinematic pass.

        Uses ``pinocchio.ccrba`` (which runs forward kinematics and accumulates the composite
        inertia), then updates only the 8 frames needed. Base frame, metres, kg·m². Each
        (4, 3) output is one ``np.array`` of the frames' rows (copies), not four assignments.
        """
        model, data = self._model, self._data
        update = pin.updateFramePlacement
        with self._lock:
            q = self._q
            self._set_joints(q, q12)
            pin.ccrba(model, data, q, self._v0)
            feet = np.array([update(model, data, fid).translation for fid in self._foot_ids])
            placements = [update(model, data, fid) for fid in self._prop_ids]
            props = np.array([pl.translation for pl in placements])
            axes = np.array([pl.rotation[:, PROP_AXIS_LOCAL] for pl in placements])
            com = np.array(data.com[0], dtype=np.float64)
            inertia = np.array(data.Ig.inertia, dtype=np.float64)
        return Kinematics(
            feet_m=_readonly(feet),
            props_m=_readonly(props),
            prop_axes=_readonly(axes),
            com_m=_readonly(com),
            inertia_kg_m2=_readonly(inertia),
        )

    def foot_positions_body(self, q12: FloatArray) -> FloatArray:
        """(4, 3) foot sphere centres in the base frame [m]."""
        return self._frames(q12, self._foot_ids)[0]

    def prop_positions_body(self, q12: FloatArray) -> FloatArray:
        """(4, 3) rotor hubs (thrust application points) in the base frame [m]."""
        return self._frames(q12, self._prop_ids)[0]

    def prop_axes_body(self, q12: FloatArray) -> FloatArray:
        """(4, 3) unit thrust directions e_i in the base frame (outward knee axes)."""
        return self._frames(q12, self._prop_ids)[1]

    def _frames(self, q12: FloatArray, frame_ids: list[int]) -> tuple[FloatArray, FloatArray]:
        """Positions and thrust-axis columns (local +y) of ``frame_ids``, base frame."""
        model, data = self._model, self._data
        pos = np.empty((len(frame_ids), 3))
        axis = np.empty((len(frame_ids), 3))
        with self._lock:
            q = self._q
            self._set_joints(q, q12)
            pin.forwardKinematics(model, data, q)
            for i, fid in enumerate(frame_ids):
                placement = pin.updateFramePlacement(model, data, fid)
                pos[i] = placement.translation
                axis[i] = placement.rotation[:, PROP_AXIS_LOCAL]
        return pos, axis

    def com_body(self, q12: FloatArray) -> FloatArray:
        """(3,) whole-body centre of mass in the base frame [m]."""
        with self._lock:
            q = self._q
            self._set_joints(q, q12)
            com = pin.centerOfMass(self._model, self._data, q, False)
            return np.array(com, dtype=np.float64)

    def inertia_body(self, q12: FloatArray) -> FloatArray:
        """(3, 3) whole-body rotational inertia about the CoM, in base axes [kg·m²].

        This is the rotational block of Pinocchio's centroidal composite rigid-body inertia
        (``ccrba`` → ``data.Ig``), evaluated with the base at the identity.
        """
        with self._lock:
            q = self._q
            self._set_joints(q, q12)
            pin.ccrba(self._model, self._data, q, self._v0)
            return np.array(self._data.Ig.inertia, dtype=np.float64)

    def foot_jacobian_body(self, q12: FloatArray, leg: int) -> FloatArray:
        """(3, 3) d(foot position in base frame)/d(q of ``leg``'s 3 joints) [m/rad].

        Columns in joint order hip_frontal, hip_sagittal, knee. With the base at the identity,
        the LOCAL_WORLD_ALIGNED frame Jacobian is the Jacobian in the base frame.
        """
        if not 0 <= leg < len(self._foot_ids):
            raise ValueError(f"leg must be in 0..{len(self._foot_ids) - 1}, got {leg}")
        n = len(JOINTS_PER_LEG)
        cols = self._iv[n * leg : n * (leg + 1)]
        with self._lock:
            q = self._q
            self._set_joints(q, q12)
            jac = pin.computeFrameJacobian(
                self._model, self._data, q, self._foot_ids[leg], pin.LOCAL_WORLD_ALIGNED
            )
            return np.array(jac[:3, cols], dtype=np.float64)

    def foot_jacobians_body(self, q12: FloatArray) -> FloatArray:
        """(4, 3, 3) :meth:`foot_jacobian_body` for every leg from one Jacobian pass."""
        n = len(JOINTS_PER_LEG)
        out = np.empty((len(self._foot_ids), 3, n))
        with self._lock:
            q = self._q
            self._set_joints(q, q12)
            pin.computeJointJacobians(self._model, self._data, q)
            for leg, fid in enumerate(self._foot_ids):
                jac = pin.getFrameJacobian(self._model, self._data, fid, pin.LOCAL_WORLD_ALIGNED)
                out[leg] = jac[:3, self._iv[n * leg : n * (leg + 1)]]
        return out


def load_robot(cfg: StackConfig) -> tuple[RobotModel, RobotParams]:
    """The Pinocchio model and the parameters of the config's robot."""
    params = load_robot_params(cfg.path(cfg.robot_model))
    return RobotModel.load(params.urdf_path(Path(cfg.configs_dir))), params
