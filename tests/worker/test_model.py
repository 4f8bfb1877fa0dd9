"""The MuJoCo model of a body: structure, catalogue values, placement, self-collision."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import pytest

from evogait.core.body import Body, decode, develop
from evogait.core.catalogue import BRICK, CORE, HINGE
from evogait.core.genome import SentenceToken, Token, token_from_json
from evogait.references import REFERENCE_BODIES, reference_genotype
from evogait.simulation import SimulationSettings
from evogait_worker.layout import adjacent_pairs, rest_layout, rest_overlaps
from evogait_worker.model import build_robot

SETTINGS = SimulationSettings()


def body_of(sentence: list[Any]) -> Body:
    """Decode a literal sentence after the core (no rewriting): exactly the body it spells."""
    items = [SentenceToken(token_from_json(raw, "test"), None, i) for i, raw in enumerate(sentence)]
    return decode([SentenceToken(Token("C"), None, 0), *items])


def small_body() -> Body:
    """core → AJ1 → brick (front), core → AJ2 → brick (left)."""
    return body_of(
        ["addf", {"AJ1": [0.5, -0.5, 1.0]}, "addf", "B", "moveb", "moveb",
         "addl", {"AJ2": [0.5, -0.5, 1.0]}, "addf", "B", "moveb", "moveb"]
    )  # fmt: skip


def module_of(model: mujoco.MjModel, geom: int) -> int:
    """The module index encoded in a module geom's name ``m{index}_{part}``."""
    return int(model.geom(geom).name.split("_")[0][1:])


def test_small_body_has_the_expected_bodies_joints_and_actuators() -> None:
    body = small_body()
    assert [str(m.kind) for m in body.modules] == ["core", "AJ1", "brick", "AJ2", "brick"]
    robot = build_robot(body, SETTINGS)
    m = robot.model
    assert robot.valid and robot.n_hinges == 2
    # world, the core's rigid group, one group per hinge
    assert m.nbody == 4
    assert m.njnt == 3 and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert list(m.jnt_type[1:]) == [mujoco.mjtJoint.mjJNT_HINGE] * 2
    assert m.nu == 2 and m.nq == 7 + 2 and m.nv == 6 + 2
    # ground + core + 2 bricks + 3 boxes per hinge (frame, servo, plate)
    assert m.ngeom == 1 + 1 + 2 + 3 * 2
    # the frames ride with the core; servo, plate and the brick beyond with the limb
    core_body = m.body("core").id
    assert {
        m.geom(f"m{i}_{p}").bodyid[0] for i, p in [(0, "core"), (1, "frame"), (3, "frame")]
    } == {core_body}
    assert m.geom("m1_servo").bodyid[0] == m.geom("m2_brick").bodyid[0] != core_body
    total = (
        CORE.mass + 2 * BRICK.mass + 2 * (HINGE.frame_mass + HINGE.servo_mass + HINGE.plate_mass)
    )
    assert m.body_subtreemass[core_body] == pytest.approx(total)
    assert m.opt.timestep == SETTINGS.timestep_s
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])


def test_servos_and_joints_carry_the_catalogue_values() -> None:
    m = build_robot(small_body(), SETTINGS).model
    for k in range(m.nu):
        joint = m.actuator_trnid[k, 0]
        assert m.joint(joint).name == f"hinge{k}"
        np.testing.assert_allclose(m.jnt_range[joint], [-HINGE.joint_range, HINGE.joint_range])
        assert m.jnt_limited[joint] == 1
        assert m.dof_armature[m.jnt_dofadr[joint]] == pytest.approx(HINGE.armature)
        assert m.actuator_gainprm[k, 0] == HINGE.kp
        np.testing.assert_allclose(m.actuator_biasprm[k, :3], [0.0, -HINGE.kp, -HINGE.kv])
        np.testing.assert_allclose(m.actuator_forcerange[k], [-HINGE.effort, HINGE.effort])
        np.testing.assert_allclose(m.actuator_ctrlrange[k], [-HINGE.joint_range, HINGE.joint_range])
        assert m.actuator_forcelimited[k] and m.actuator_ctrllimited[k]
    assert np.all(m.geom_friction[:, 0] == HINGE.friction)


def test_hinge_axes_follow_the_variants() -> None:
    m = build_robot(small_body(), SETTINGS).model
    # hinge 0: AJ1 on the core's front (+x): a horizontal axis across the limb (y) lifts it
    np.testing.assert_allclose(np.abs(m.jnt_axis[1]), [0.0, 1.0, 0.0])
    # hinge 1: AJ2 on the core's left: rolled 90° about the limb, its axis is vertical
    np.testing.assert_allclose(np.abs(m.jnt_axis[2]), [0.0, 0.0, 1.0])
    layout = rest_layout(small_body())
    frame = next(b for b in layout.boxes if b.module == 3 and b.part == "frame")
    # an AJ2 frame stands on its side: its 0.053 m width is now its height
    assert frame.half[2] == pytest.approx(HINGE.frame_size[1] / 2)


@pytest.mark.parametrize("name", REFERENCE_BODIES)
def test_bodies_rest_on_the_ground_at_the_origin_without_self_contact(name: str) -> None:
    robot = build_robot(develop(reference_genotype(name)), SETTINGS)
    assert robot.valid
    m = robot.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.xpos[m.body("core").id][:2], [0.0, 0.0], atol=1e-12)
    # every box is axis-aligned at rest: its lowest point is its centre minus its half height
    lowest = min(d.geom_xpos[g][2] - m.geom_size[g][2] for g in range(1, m.ngeom))
    assert lowest == pytest.approx(0.0, abs=1e-12)
    touching = [
        (m.geom(c.geom1).name, m.geom(c.geom2).name)
        for c in d.contact[: d.ncon]
        if c.geom1 != 0 and c.geom2 != 0
    ]
    assert touching == []


def test_adjacent_modules_never_touch_even_at_the_joint_limits() -> None:
    body = develop(reference_genotype("spider"))
    m = build_robot(body, SETTINGS).model
    adjacent = adjacent_pairs(body)
    d = mujoco.MjData(m)
    hinge_qpos = [m.jnt_qposadr[m.actuator_trnid[k, 0]] for k in range(m.nu)]
    for sign in (-1.0, 1.0):
        mujoco.mj_resetData(m, d)
        d.qpos[2] += 0.5  # lift it clear of the ground: only self-contacts remain
        d.qpos[hinge_qpos] = sign * HINGE.joint_range
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:
            a, b = module_of(m, c.geom1), module_of(m, c.geom2)
            assert (min(a, b), max(a, b)) not in adjacent


def test_non_adjacent_modules_collide_across_a_hinge() -> None:
    # An AJ2 on the core's front carries a brick with a brick on its left; swept 60° to the
    # left, that brick must meet the brick on the core's left, in the body the hinge hangs from
    # (MuJoCo's parent filter would drop this contact).
    body = body_of(
        ["addl", "B", "moveb", "addf", {"AJ2": [0.5, -0.5, 1.0]}, "addf", "B", "addl", "B"]
    )
    assert [str(m.kind) for m in body.modules] == ["core", "brick", "AJ2", "brick", "brick"]
    m = build_robot(body, SETTINGS).model
    d = mujoco.MjData(m)
    found: set[tuple[int, int]] = set()
    for sign in (-1.0, 1.0):
        mujoco.mj_resetData(m, d)
        d.qpos[2] += 0.5  # in the air: only self-contacts
        d.qpos[m.jnt_qposadr[m.actuator_trnid[0, 0]]] = sign * HINGE.joint_range
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:
            a, b = module_of(m, c.geom1), module_of(m, c.geom2)
            found.add((min(a, b), max(a, b)))
    assert (1, 4) in found
    assert not found & adjacent_pairs(body)


def test_a_body_overlapping_itself_at_rest_is_invalid() -> None:
    # core → brick (front) → brick (left) → brick (left): the last brick turns back over the
    # core (a hinge is longer than the grid suggests, a brick shorter), so they interpenetrate.
    body = body_of(["addf", "B", "addl", "B", "addl", "B"])
    assert [m.cell for m in body.modules] == [(0, 0), (1, 0), (1, 1), (0, 1)]
    overlaps = rest_overlaps(body)
    assert overlaps == [(0, 3)]
    robot = build_robot(body, SETTINGS)
    assert not robot.valid and robot.overlaps == ((0, 3),)


def test_touching_neighbours_are_not_an_overlap() -> None:
    # core ← brick on each side: faces touch the core, nothing interpenetrates
    body = body_of(["addf", "B", "moveb", "addl", "B", "moveb", "addr", "B", "moveb", "addf", "B"])
    assert len(body.modules) == 5
    assert rest_overlaps(body) == []
