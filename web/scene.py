"""The dashboard's 3D scene: the robot, thrust arrows, foot contact markers, the push arrow.

* Thrust: one arrow per propeller from its hub along its axis e_i, length proportional to the
  applied thrust (``RobotState.thrust_n``); hubs and axes come from the robot model's forward
  kinematics at the current joint angles, in the base frame.
* Feet: a sphere per foot coloured by the CRD's predicted contact probability (grey = 0,
  green = 1), inside a wireframe shell shown while the ground truth says the foot touches;
  the shell turns red (and shows) when prediction (p > 0.5) and ground truth disagree.
* Push: an arrow that ends at the base and points along the applied push, while it acts.
* ``follow``: the world is shifted so the base stays above the origin (the camera follows).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from shared.layout import JOINT_NAMES, N_LEGS
from shared.messages import CrdPrediction, RobotState
from shared.robot import RobotModel
from web.robot_view import RobotView

_GREY = np.array((190.0, 190.0, 190.0))
_GREEN = np.array((30.0, 190.0, 70.0))
_THRUST_RGB = (255, 120, 20)
_PUSH_RGB = (220, 30, 200)
_WHITE = (255, 255, 255)
_RED = (230, 40, 40)
_MIN_ARROW_M = 0.005  # a zero-thrust arrow is a nub, not a degenerate shape


def prob_color(p: float) -> tuple[int, int, int]:
    """Grey (p = 0) to green (p = 1)."""
    c = _GREY + (_GREEN - _GREY) * min(max(p, 0.0), 1.0)
    return (int(c[0]), int(c[1]), int(c[2]))


class DashboardScene:
    """Builds the scene once; ``update`` moves it to a new state (call from the render thread)."""

    def __init__(
        self,
        scene: Any,
        model: RobotModel,
        urdf_path: Path,
        thrust_m_per_n: float,
        push_m_per_n: float,
    ) -> None:
        self._model = model
        self._thrust_scale = thrust_m_per_n
        self._push_scale = push_m_per_n
        self._world = scene.add_frame("/world", show_axes=False)
        scene.add_grid("/world/ground", width=20.0, height=20.0, cell_size=0.25)
        self.robot = RobotView(scene, urdf_path, JOINT_NAMES, "/world/robot")
        zeros = np.zeros((N_LEGS, 2, 3), dtype=np.float32)
        self._thrust = scene.add_arrows(
            "/world/robot/thrust",
            zeros,
            _THRUST_RGB,
            shaft_radius=0.008,
            head_radius=0.02,
            head_length=0.035,
        )
        self._push = scene.add_arrows(
            "/world/push",
            np.zeros((1, 2, 3), dtype=np.float32),
            _PUSH_RGB,
            shaft_radius=0.012,
            head_radius=0.035,
            head_length=0.06,
            visible=False,
        )
        self._feet = [
            scene.add_icosphere(f"/world/robot/foot_{i}", radius=0.03, color=prob_color(0.0))
            for i in range(N_LEGS)
        ]
        self._shells = [
            scene.add_icosphere(
                f"/world/robot/foot_{i}/truth",
                radius=0.045,
                color=_WHITE,
                wireframe=True,
                visible=False,
            )
            for i in range(N_LEGS)
        ]
        self._looks: list[tuple[object, ...]] = [() for _ in range(N_LEGS)]
        self.follow = True

    def update(self, s: RobotState, crd: CrdPrediction | None) -> None:
        """Pose everything for state ``s`` (and the newest CRD prediction, if any)."""
        x, y, z = s.base_pos_m
        self._world.position = (-x, -y, 0.0) if self.follow else (0.0, 0.0, 0.0)
        self.robot.set_pose(s.base_pos_m, s.base_quat_xyzw, s.joint_pos_rad)
        kin = self._model.kinematics(np.asarray(s.joint_pos_rad, dtype=np.float64))
        length = _MIN_ARROW_M + self._thrust_scale * np.asarray(s.thrust_n)[:, None]
        points = np.stack([kin.props_m, kin.props_m + kin.prop_axes * length], axis=1)
        self._thrust.points = points.astype(np.float32)
        self._update_feet(s, crd)
        force = np.asarray(s.push_force_world_n)
        acting = bool(np.any(force != 0.0))
        if acting:
            base = np.array((x, y, z))
            self._push.points = np.array([[base - force * self._push_scale, base]], np.float32)
        if self._push.visible != acting:
            self._push.visible = acting

    def _update_feet(self, s: RobotState, crd: CrdPrediction | None) -> None:
        feet = np.asarray(s.foot_pos_body_m).reshape(N_LEGS, 3)
        for i in range(N_LEGS):
            self._feet[i].position = tuple(feet[i])
            p = crd.contact_prob[i] if crd is not None else 0.0
            truth = s.foot_contact[i] if s.foot_contact is not None else None
            disagree = truth is not None and crd is not None and (p > 0.5) != truth
            shown = bool(truth) or disagree
            look = (prob_color(p), shown, _RED if disagree else _WHITE)
            if look == self._looks[i]:
                continue  # send only what changed
            self._looks[i] = look
            self._feet[i].color = look[0]
            self._shells[i].visible = shown
            self._shells[i].color = look[2]
