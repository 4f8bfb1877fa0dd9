"""The batched evaluation engine: servo tracking, speeds, determinism, instability, validation."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from evogait.core.body import Body, decode, develop
from evogait.core.catalogue import HINGE
from evogait.core.genome import SentenceToken, Token, token_from_json
from evogait.references import reference_genotype
from evogait.simulation import SimulationSettings
from evogait_worker.engine import Engine, check_weights, evaluate
from evogait_worker.model import build_robot

SHORT = SimulationSettings(time_s=2.0)


def body_of(sentence: list[Any]) -> Body:
    items = [SentenceToken(token_from_json(raw, "test"), None, i) for i, raw in enumerate(sentence)]
    return decode([SentenceToken(Token("C"), None, 0), *items])


def reference(name: str) -> Body:
    return develop(reference_genotype(name))


def random_weights(body: Body, k: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (k, 3 * body.num_hinges))


@pytest.mark.parametrize("hinge", ["AJ1", "AJ2"])
def test_a_hinge_tracks_a_slow_target(hinge: str) -> None:
    # core → hinge → brick standing on the ground: the servo lifts (AJ1) or sweeps (AJ2) the
    # brick along a 0.25 Hz sine of 0.5 rad against gravity or friction, and stays close to it.
    body = body_of(["addf", {hinge: [0.5, -0.5, 1.0]}, "addf", "B"])
    robot = build_robot(body, SHORT)
    m, d = robot.model, mujoco.MjData(robot.model)
    joint = m.actuator_trnid[0, 0]
    errors, angles = [], []
    for step in range(SHORT.n_steps):
        t = step * m.opt.timestep
        d.ctrl[0] = 0.5 * np.sin(2 * np.pi * 0.25 * t)
        mujoco.mj_step(m, d)
        angles.append(d.qpos[m.jnt_qposadr[joint]])
        if t > 0.5:
            errors.append(abs(angles[-1] - d.ctrl[0]))
    assert np.ptp(angles) > 0.45  # over 2 s (half a period) it really rises to 0.5 rad and back
    assert max(errors) < 0.06
    assert np.mean(errors) < 0.025


def test_a_robot_with_its_cpg_moves_and_one_with_constant_targets_barely_does() -> None:
    body = reference("spider")
    n = body.num_hinges
    constant = np.tile([0.0, 0.0, 1.0], n)  # w_xy = w_yx = 0: the state never changes
    speeds = Engine(body, SimulationSettings(time_s=3.0)).evaluate(
        np.vstack([body.brain_weights().reshape(-1), constant])
    )
    moving, still = speeds.speeds
    assert speeds.stable.all()
    assert moving > 0.002  # m/s: it walks
    assert still < 0.1 * moving
    assert still < 1e-4


def test_results_are_identical_across_thread_counts_repeats_and_batch_sizes() -> None:
    body = reference("gecko")
    weights = random_weights(body, 5, seed=1)
    one = Engine(body, SHORT, threads=1).evaluate(weights)
    two = Engine(body, SHORT, threads=2).evaluate(weights)
    engine = Engine(body, SHORT, threads=2)
    again = [engine.evaluate(weights) for _ in range(2)]
    alone = Engine(body, SHORT).evaluate(weights[3:4])
    np.testing.assert_array_equal(one.speeds, two.speeds)
    for repeat in again:
        np.testing.assert_array_equal(one.speeds, repeat.speeds)
    assert alone.speeds[0] == one.speeds[3]
    assert len(set(one.speeds.tolist())) == 5  # the vectors really differ


def test_the_engine_equals_plain_mj_step_with_held_controls() -> None:
    # The ceiling's own loop: one MjData, targets held for each tick, mj_step(nstep) in C.
    body = reference("snake")
    weights = random_weights(body, 2, seed=4)
    engine = Engine(body, SHORT)
    speeds = engine.evaluate(weights).speeds
    m = engine.robot.model
    d = mujoco.MjData(m)
    targets = engine.controls(weights)
    for k in range(2):
        mujoco.mj_resetData(m, d)
        mujoco.mj_forward(m, d)
        for tick in range(SHORT.n_ticks):
            d.ctrl[:] = targets[k, tick]
            mujoco.mj_step(m, d, nstep=SHORT.steps_per_tick)
        assert np.hypot(d.qpos[0], d.qpos[1]) / SHORT.simulated_s == speeds[k]


def test_a_chunked_evaluation_equals_one_call(monkeypatch: pytest.MonkeyPatch) -> None:
    body = reference("spider")
    weights = random_weights(body, 3, seed=2)
    whole = Engine(body, SHORT).evaluate(weights).speeds
    # room for only one tick of control per call: 40 consecutive C calls
    monkeypatch.setattr("evogait_worker.engine.CONTROL_BUDGET", 1)
    chunked = Engine(body, SHORT).evaluate(weights).speeds
    np.testing.assert_array_equal(whole, chunked)


def test_instability_is_a_result_not_a_crash(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to MUJOCO_LOG.TXT in the cwd
    body = reference("spider")
    robot = build_robot(body, SHORT)
    # an absurd servo gain and time step injected into the compiled model: the physics blows up
    robot.model.actuator_gainprm[:, 0] = 1e9
    robot.model.actuator_biasprm[:, 1] = -1e9
    robot.model.actuator_forcelimited[:] = 0
    robot.model.opt.timestep = 0.05
    result = Engine(body, SHORT, robot=robot).evaluate(random_weights(body, 3))
    assert result.valid
    assert not result.stable.any()
    assert np.all(result.speeds == 0.0)
    assert [o.stable for o in result.results] == [False] * 3


def test_one_unstable_simulation_leaves_the_others_untouched(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    body = reference("gecko")
    engine = Engine(body, SHORT, threads=2)
    targets = engine.controls(random_weights(body, 3, seed=5))
    baseline = engine.run_controls(targets)
    poisoned = targets.copy()
    poisoned[1, 10:, 0] = np.nan  # MuJoCo warns on a bad control and resets that simulation
    result = engine.run_controls(poisoned)
    assert result.stable.tolist() == [True, False, True]
    assert result.speeds[1] == 0.0
    assert result.speeds[0] == baseline.speeds[0] and result.speeds[2] == baseline.speeds[2]


def test_an_invalid_body_is_not_simulated() -> None:
    body = body_of(["addf", "B", "addl", "B", "addl", "B"])
    result = evaluate(body, np.zeros((2, 0)), SHORT)
    assert not result.valid
    assert result.results == ()


def test_a_body_without_hinges_evaluates_and_stays_put() -> None:
    body = body_of(["addf", "B", "addl", "B"])
    result = evaluate(body, np.zeros((2, 0)), SHORT)
    assert result.valid and result.stable.all()
    assert np.all(result.speeds < 1e-4)  # it only settles onto the ground


def test_speed_is_planar_displacement_over_the_simulated_time() -> None:
    settings = SimulationSettings(time_s=1.01)  # rounded to whole steps: 202 steps of 5 ms
    assert settings.n_steps == 202 and settings.simulated_s == pytest.approx(1.01)
    body = reference("snake")
    engine = Engine(body, settings)
    weights = random_weights(body, 1, seed=3)
    speed = engine.evaluate(weights).speeds[0]
    m = engine.robot.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    controls = engine.controls(weights)[0]
    for step in range(settings.n_steps):
        d.ctrl[:] = controls[step // settings.steps_per_tick]
        mujoco.mj_step(m, d)
    assert speed == pytest.approx(np.hypot(d.qpos[0], d.qpos[1]) / settings.simulated_s)
    assert speed > 0.0


@pytest.mark.parametrize(
    ("weights", "message"),
    [
        (np.zeros((2, 5)), "expected vectors of 6 numbers"),
        (np.zeros((2, 2, 3)), "expected vectors"),
        (np.array([[0.0, np.nan, 0.0, 0.0, 0.0, 0.0]]), r"weights\[0\]\[1\]: not a finite"),
        (np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.5]]), r"weights\[0\]\[5\]: 1.5 is outside"),
    ],
)
def test_bad_weights_are_refused(weights: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_weights(weights, 2)


def test_one_vector_is_accepted_as_a_batch_of_one() -> None:
    assert check_weights(np.zeros(6), 2).shape == (1, 6)
    assert HINGE.joint_range > 0  # the targets are scaled by it (cpg tests check the scaling)
