"""What thrustwalk shows in rerun, logged in one place: the live bridge and the recording export.

``web.rerun_bridge`` calls these functions with the newest message of each kind, a few dozen
times a second; ``thrustwalk export`` calls them with every message of a recording, in blocks.
Both write the same entities on the same timeline, so a live view and an exported file look
and query alike. Every time is sim time, in seconds, on the ``sim`` timeline: ``RobotState.t_s``
for the state, and for messages that carry only the tick they answer, the time of that tick
(plus ``horizon_dt_s`` for the MPC's first predicted roll, as the dashboard charts it).

Entities (frames are rerun named transform frames; the URDF's root link is ``base``):

* the robot: the URDF (``rr.log_file_from_path``, static) with its fixed joints;
  ``transforms/base`` (``world`` -> ``base``, the base pose) and ``transforms/<joint>`` (parent
  link -> child link at the joint angle, for the 12 joints of :data:`shared.layout.JOINT_NAMES`).
* in the ``base`` frame: ``overlays/thrust`` one arrow per propeller from its hub
  along its axis (length ``thrust_m_per_n`` per N), ``overlays/feet`` the foot centres coloured
  by the CRD's predicted contact probability (grey 0 to green 1; positions from each state,
  colours from each prediction).
* ``push``: in the ``world`` frame, an arrow that ends at the base and points along the push while
  one acts (no arrow otherwise).
* Scalars (``rr.Scalars``, one series per entity), the dashboard's charts: ``attitude/roll``,
  ``pitch``, ``yaw`` and ``mpc_pred_roll`` [deg], ``thrust/<leg>`` [N], ``contact/<leg>/prob``
  and ``contact/<leg>/truth`` (ground truth, absent on hardware), ``crd/residual/{x,y,z}``
  [rad/s²], ``velocity/{vx,vy}`` [m/s, world], ``mpc/solve_us`` [µs].
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb
import rerun.urdf as rru

from shared.layout import JOINT_NAMES, LEGS, N_LEGS
from shared.messages import CrdPrediction, MpcDiagnostics, RobotState
from shared.robot import RobotModel
from web.scene import prob_color
from web.signals import DEG

FloatArray = npt.NDArray[np.float64]

TIMELINE = "sim"
WORLD, BASE = "world", "base"  # transform frames: the URDF's root link is ``base``
BASE_TRANSFORM = "transforms/base"
OVERLAYS = "overlays"
THRUST = f"{OVERLAYS}/thrust"
FEET = f"{OVERLAYS}/feet"
PUSH = "push"
FOOT_RADIUS_M = 0.03
PUSH_RADIUS_M = 0.012
THRUST_RGB, PUSH_RGB = (255, 120, 20), (220, 30, 200)  # as the dashboard draws them
ATTITUDE = ("attitude/roll", "attitude/pitch", "attitude/yaw")
MPC_PRED_ROLL = "attitude/mpc_pred_roll"
MPC_SOLVE_US = "mpc/solve_us"
VELOCITY = ("velocity/vx", "velocity/vy")
RESIDUAL = ("crd/residual/x", "crd/residual/y", "crd/residual/z")


def sim_ns(t_s: FloatArray) -> npt.NDArray[np.timedelta64]:
    """Seconds as the nearest nanosecond (rerun truncates a float seconds array: 0.006 s would
    become 5 999 999 ns), like ``rr.set_time(duration=...)`` rounds one value."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64).astype("m8[ns]")


def joint_entity(joint: str) -> str:
    """The entity that carries the transform of URDF joint ``joint``."""
    return f"transforms/{joint}"


def thrust_entity(leg: str) -> str:
    """Applied thrust of ``leg``'s propeller [N]."""
    return f"thrust/{leg}"


def contact_entity(leg: str, kind: str) -> str:
    """``prob`` (CRD prediction) or ``truth`` (simulator) of ``leg``'s contact."""
    return f"contact/{leg}/{kind}"


#: Every scalar series this module logs (entity paths).
SCALAR_ENTITIES: tuple[str, ...] = (
    *ATTITUDE,
    MPC_PRED_ROLL,
    MPC_SOLVE_US,
    *VELOCITY,
    *RESIDUAL,
    *(thrust_entity(leg) for leg in LEGS),
    *(contact_entity(leg, k) for leg in LEGS for k in ("prob", "truth")),
)


_LEG_RGB = ((230, 60, 50), (40, 120, 230), (40, 170, 80), (235, 150, 20))  # FL FR RL RR
#: Static names and colours of the series (distinct within each chart).
SERIES: dict[str, tuple[str, tuple[int, int, int]]] = {
    ATTITUDE[0]: ("roll", (230, 60, 50)),
    ATTITUDE[1]: ("pitch", (40, 120, 230)),
    ATTITUDE[2]: ("yaw", (150, 150, 150)),
    MPC_PRED_ROLL: ("MPC predicted roll", (240, 170, 60)),
    VELOCITY[0]: ("vx", (230, 60, 50)),
    VELOCITY[1]: ("vy", (40, 120, 230)),
    **{e: (axis, c) for e, axis, c in zip(RESIDUAL, "xyz", _LEG_RGB, strict=False)},
    **{thrust_entity(leg): (leg, c) for leg, c in zip(LEGS, _LEG_RGB, strict=True)},
    **{contact_entity(leg, "prob"): (f"{leg} p", c) for leg, c in zip(LEGS, _LEG_RGB, strict=True)},
    **{
        contact_entity(leg, "truth"): (f"{leg} truth", (c[0] // 2, c[1] // 2, c[2] // 2))
        for leg, c in zip(LEGS, _LEG_RGB, strict=True)
    },
}


class RerunLog:
    """Logs thrustwalk messages to one rerun recording stream (see the module docstring).

    ``model`` gives the propeller hubs and axes at each state's joint angles; ``urdf`` is the
    file whose joints are animated (the same robot).
    """

    def __init__(
        self,
        rec: rr.RecordingStream,
        model: RobotModel,
        urdf: Path,
        *,
        thrust_m_per_n: float,
        push_m_per_n: float,
    ) -> None:
        self.rec = rec
        self.urdf = urdf
        self._model = model
        self._thrust_scale = thrust_m_per_n
        self._push_scale = push_m_per_n
        self._tree = rru.UrdfTree.from_file_path(urdf)
        joints = {j.name: j for j in self._tree.joints()}
        self._joints = [joints[n] for n in JOINT_NAMES]

    # -- static ------------------------------------------------------------------------------

    def log_robot(self) -> None:
        """The URDF (geometry and fixed joints), the overlays' frame, the feet's labels: static."""
        self._tree.log_urdf_to_recording(self.rec)
        for entity in (THRUST, FEET):  # a frame is per entity: children do not inherit it
            self.rec.log(entity, rr.CoordinateFrame(BASE), static=True)
        self.rec.log(PUSH, rr.CoordinateFrame(WORLD), static=True)
        self.rec.log(THRUST, rr.Arrows3D.from_fields(colors=THRUST_RGB), static=True)
        self.rec.log(
            PUSH, rr.Arrows3D.from_fields(colors=PUSH_RGB, radii=PUSH_RADIUS_M), static=True
        )
        self.rec.log(
            FEET, rr.Points3D.from_fields(radii=FOOT_RADIUS_M, labels=list(LEGS)), static=True
        )
        for entity, (name, color) in SERIES.items():
            self.rec.log(entity, rr.SeriesLines(names=name, colors=color), static=True)

    def blueprint(self) -> rrb.Blueprint:
        """The layout a viewer opens with: the robot (visual geometry) beside the charts."""
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(
                    name="robot",
                    origin="/",
                    contents=["+ /**", f"- /{self._tree.name}/collision_geometries/**"],
                    spatial_information=rrb.archetypes.SpatialInformation(target_frame=WORLD),
                ),
                rrb.Vertical(
                    rrb.TimeSeriesView(name="attitude [deg]", origin="attitude"),
                    rrb.TimeSeriesView(name="thrust [N]", origin="thrust"),
                    rrb.TimeSeriesView(name="contact (CRD prob, truth)", origin="contact"),
                    rrb.Horizontal(
                        rrb.TimeSeriesView(name="CRD residual [rad/s²]", origin="crd"),
                        rrb.TimeSeriesView(name="velocity [m/s]", origin="velocity"),
                    ),
                ),
                column_shares=[3, 2],
            ),
            rrb.BlueprintPanel(state="collapsed"),
            rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(timeline=TIMELINE),
        )

    # -- per message kind, any number at once -----------------------------------------------

    def _send(self, entity: str, times: FloatArray, columns: rr.ComponentColumnList) -> None:
        self.rec.send_columns(
            entity, indexes=[rr.TimeColumn(TIMELINE, duration=sim_ns(times))], columns=columns
        )

    def _scalars(self, entity: str, times: FloatArray, values: FloatArray) -> None:
        self._send(entity, times, rr.Scalars.columns(scalars=values))

    def log_states(self, states: Sequence[RobotState]) -> None:
        """Pose, joint transforms, thrust arrows, feet, push and the state's scalars, at ``t_s``."""
        if not states:
            return
        n = len(states)
        t = np.array([s.t_s for s in states], dtype=np.float64)
        pos = np.array([s.base_pos_m for s in states], dtype=np.float64)
        quat = np.array([s.base_quat_xyzw for s in states], dtype=np.float64)
        self._send(
            BASE_TRANSFORM,
            t,
            rr.Transform3D.columns(
                translation=pos, quaternion=quat, parent_frame=[WORLD] * n, child_frame=[BASE] * n
            ),
        )
        q = np.array([s.joint_pos_rad for s in states], dtype=np.float64)
        for i, joint in enumerate(self._joints):
            self._send(
                joint_entity(joint.name),
                t,
                joint.compute_transform_columns(q[:, i].tolist(), clamp=False),
            )
        hubs = np.empty((n, N_LEGS, 3))
        vectors = np.empty((n, N_LEGS, 3))
        thrust = np.array([s.thrust_n for s in states], dtype=np.float64)
        for k in range(n):
            kin = self._model.kinematics(q[k])
            hubs[k] = kin.props_m
            vectors[k] = kin.prop_axes * (thrust[k][:, None] * self._thrust_scale)
        per_row = [N_LEGS] * n
        self._send(
            THRUST,
            t,
            rr.Arrows3D.columns(
                origins=hubs.reshape(-1, 3), vectors=vectors.reshape(-1, 3)
            ).partition(per_row),
        )
        feet = np.array([s.foot_pos_body_m for s in states], dtype=np.float64).reshape(-1, 3)
        self._send(FEET, t, rr.Points3D.columns(positions=feet).partition(per_row))
        self._log_push(states, t, pos)
        rpy = np.array([s.base_rpy_rad for s in states], dtype=np.float64) * DEG
        for j, entity in enumerate(ATTITUDE):
            self._scalars(entity, t, rpy[:, j])
        vel = np.array([s.base_lin_vel_m_s for s in states], dtype=np.float64)
        for j, entity in enumerate(VELOCITY):
            self._scalars(entity, t, vel[:, j])
        for i, leg in enumerate(LEGS):
            self._scalars(thrust_entity(leg), t, thrust[:, i])
        known = [k for k, s in enumerate(states) if s.foot_contact is not None]
        if known:
            truth = np.array([states[k].foot_contact for k in known], dtype=np.float64)
            for i, leg in enumerate(LEGS):
                self._scalars(contact_entity(leg, "truth"), t[known], truth[:, i])

    def _log_push(self, states: Sequence[RobotState], t: FloatArray, pos: FloatArray) -> None:
        force = np.array([s.push_force_world_n for s in states], dtype=np.float64)
        active = np.any(force != 0.0, axis=1)
        f = force[active] * self._push_scale
        self._send(
            PUSH,
            t,
            rr.Arrows3D.columns(origins=pos[active] - f, vectors=f).partition(
                active.astype(np.int32)
            ),
        )

    def log_crd(self, preds: Sequence[CrdPrediction], times: FloatArray) -> None:
        """Contact probabilities (scalars and the feet's colours) and the residual, at ``times``."""
        if not preds:
            return
        prob = np.array([c.contact_prob for c in preds], dtype=np.float64)
        for i, leg in enumerate(LEGS):
            self._scalars(contact_entity(leg, "prob"), times, prob[:, i])
        res = np.array([c.residual_ang_acc_rad_s2 for c in preds], dtype=np.float64)
        for j, entity in enumerate(RESIDUAL):
            self._scalars(entity, times, res[:, j])
        colors = np.array([prob_color(p) for p in prob.reshape(-1)], dtype=np.uint8)
        self._send(FEET, times, rr.Points3D.columns(colors=colors).partition([N_LEGS] * len(preds)))

    def log_mpc(self, diags: Sequence[MpcDiagnostics], times: FloatArray) -> None:
        """The first predicted roll (at ``times + horizon_dt_s``, when it applies) and solve time."""
        rows = [k for k, m in enumerate(diags) if m.pred_roll_rad]
        if not rows:
            return
        t = np.array([times[k] + diags[k].horizon_dt_s for k in rows], dtype=np.float64)
        pred = np.array([diags[k].pred_roll_rad[0] for k in rows], dtype=np.float64) * DEG
        self._scalars(MPC_PRED_ROLL, t, pred)
        self._scalars(MPC_SOLVE_US, t, np.array([diags[k].solve_us for k in rows]))
