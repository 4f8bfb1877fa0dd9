"""The MuJoCo model of a body (SPEC §1, §4), built with ``mujoco.MjSpec`` from its rest layout.

- One MuJoCo body per rigid group (everything between two hinges), the core's with a free joint;
  every module is boxes with the catalogue's sizes and masses (inertia from the boxes).
- One hinge joint per active hinge (range, armature from the catalogue) and one position servo on
  it: kp and kv (velocity damping) from the catalogue, force limited to the hinge's effort,
  control limited to the joint range. Actuator k drives hinge k in decode (brain) order.
- The catalogue's friction (1.0) is the sliding friction of every geom and of the ground; the
  servo's kv is the joint's only damping. MuJoCo has no joint velocity limit, so the catalogue's
  velocity is not enforced (with kp = 5 and this effort the servo stays below it).
- Self-collision between non-adjacent modules: MuJoCo never collides geoms of one body, and its
  parent filter is switched off so that a limb collides with the modules of the body it hangs
  from. Modules mounted on each other never touch within the joint range (the servo's swept
  volume stays clear of the frame and the parent's face), so no contact between adjacent modules
  can arise; tests check it at the joint limits.
- A flat infinite ground plane, gravity −9.81 m/s²; the body starts at rest with its lowest
  point on the ground and the core above the origin.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import mujoco
import numpy as np

from evogait.core.body import Body
from evogait.core.catalogue import HINGE
from evogait.simulation import SimulationSettings
from evogait_worker.layout import Layout, rest_layout, rest_overlaps

GRAVITY: Final = (0.0, 0.0, -9.81)
#: Sliding, torsional and rolling friction of every geom (MuJoCo's defaults but the first).
FRICTION: Final = (HINGE.friction, 0.005, 0.0001)
CORE_BODY: Final = "core"

_INTEGRATORS: Final = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


@dataclass(frozen=True)
class RobotModel:
    """A compiled robot: the MuJoCo model, its layout and whether it is a valid body.

    ``overlaps`` lists the non-adjacent module pairs that interpenetrate at rest; a body with
    any is invalid (SPEC §4) and is never simulated.
    """

    model: mujoco.MjModel
    layout: Layout
    overlaps: tuple[tuple[int, int], ...]
    n_hinges: int

    @property
    def valid(self) -> bool:
        return not self.overlaps


def group_body_name(group: int) -> str:
    return CORE_BODY if group == 0 else f"limb{group}"


def robot_spec(
    body: Body, settings: SimulationSettings, layout: Layout | None = None
) -> mujoco.MjSpec:
    """The MjSpec of ``body`` under ``settings`` (timestep, integrator)."""
    layout = layout or rest_layout(body)
    spec = mujoco.MjSpec()
    spec.modelname = "evogait_robot"
    spec.compiler.degree = False  # joint ranges are in radians, as in the catalogue
    spec.option.timestep = settings.timestep_s
    spec.option.integrator = _INTEGRATORS[settings.integrator]
    spec.option.gravity = GRAVITY
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
    spec.worldbody.add_geom(
        name="ground",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0],  # zero half-sizes: an infinite plane
        friction=FRICTION,
    )

    # Group origins (world): the core's centre for group 0, its joint's anchor for a limb.
    lift = np.array([0.0, 0.0, -layout.lowest_z()])
    origin = {0: lift}
    for hinge in layout.hinges:
        origin[hinge.group] = hinge.anchor + lift
    bodies: dict[int, mujoco.MjsBody] = {}
    for group, parent in enumerate(layout.group_parent):
        if group == 0:
            handle = spec.worldbody.add_body(name=CORE_BODY, pos=origin[0])
            handle.add_freejoint(name="root")
        else:
            handle = bodies[parent].add_body(
                name=group_body_name(group), pos=origin[group] - origin[parent]
            )
        bodies[group] = handle
    for box in layout.boxes:
        bodies[box.group].add_geom(
            name=f"m{box.module}_{box.part}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=box.half,
            pos=box.center + lift - origin[box.group],
            mass=box.mass,
            friction=FRICTION,
        )
    for k, hinge in enumerate(layout.hinges):
        bodies[hinge.group].add_joint(
            name=f"hinge{k}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=hinge.axis,
            pos=[0.0, 0.0, 0.0],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            range=[-HINGE.joint_range, HINGE.joint_range],
            armature=HINGE.armature,
        )
        servo = spec.add_actuator(
            name=f"servo{k}", target=f"hinge{k}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        servo.set_to_position(kp=HINGE.kp, kv=HINGE.kv)
        servo.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        servo.ctrlrange = [-HINGE.joint_range, HINGE.joint_range]
        servo.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        servo.forcerange = [-HINGE.effort, HINGE.effort]
    return spec


def build_robot(body: Body, settings: SimulationSettings) -> RobotModel:
    """Lay out, check and compile ``body``; an invalid body is compiled too, for inspection."""
    layout = rest_layout(body)
    overlaps = tuple(rest_overlaps(body, layout))
    model = robot_spec(body, settings, layout).compile()
    return RobotModel(model, layout, overlaps, len(layout.hinges))
