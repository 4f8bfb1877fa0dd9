"""The batched CPG control signal against the plain scalar reference (SPEC §3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from evogait.core.cpg import INITIAL_X, cpg_targets, hold, scalar_cpg_targets, split_weights

RANGE = 1.047197551


@given(
    weights=st.integers(1, 4).flatmap(
        lambda n: arrays(np.float64, (3, 3 * n), elements=st.floats(-1.0, 1.0))
    ),
    n_ticks=st.integers(0, 40),
    tick=st.sampled_from([0.05, 0.1, 0.01]),
)
@settings(max_examples=60, deadline=None)
def test_batched_matches_the_scalar_reference(
    weights: np.ndarray, n_ticks: int, tick: float
) -> None:
    batched = cpg_targets(weights, n_ticks, tick, RANGE)
    assert batched.shape == (weights.shape[0], n_ticks, weights.shape[1] // 3)
    for k, row in enumerate(weights):
        reference = np.array(scalar_cpg_targets(list(row), n_ticks, tick, RANGE))
        np.testing.assert_allclose(
            batched[k], reference.reshape(n_ticks, weights.shape[1] // 3), rtol=1e-13, atol=1e-15
        )


def test_first_tick_is_the_initial_state_output() -> None:
    w = np.array([[0.3, -0.4, 0.7, 1.0, -1.0, -0.5]])
    first = cpg_targets(w, 3, 0.05, RANGE)[0, 0]
    expected = [math.tanh(0.7 * INITIAL_X) * RANGE, math.tanh(-0.5 * INITIAL_X) * RANGE]
    np.testing.assert_allclose(first, expected, rtol=1e-15)


def test_oscillator_follows_the_analytic_solution() -> None:
    # dx/dt = -a·y, dy/dt = a·x is a rotation with angular speed a: after time t the state is
    # the initial one (angle −π/4) turned by a·t, x(t) = cos(a·t − π/4), up to RK4's error
    # (about (a·h)⁵/120 per step).
    a, h, n_ticks = 0.8, 0.05, 400
    w = np.array([[a, -a, 1.0]])
    out = cpg_targets(w, n_ticks, h, 1.0)[0, :, 0]
    t = np.arange(n_ticks) * h
    x = np.cos(a * t - math.pi / 4)
    np.testing.assert_allclose(out, np.tanh(x), atol=1e-6)


def test_targets_stay_within_the_joint_range() -> None:
    w = np.random.default_rng(3).uniform(-1, 1, (20, 12))
    out = cpg_targets(w, 600, 0.05, RANGE)
    assert np.all(np.abs(out) <= RANGE)


def test_zero_hinges_give_an_empty_signal() -> None:
    assert cpg_targets(np.zeros((4, 0)), 10, 0.05, RANGE).shape == (4, 10, 0)


@pytest.mark.parametrize("shape", [(3,), (2, 4), (1, 2, 3)])
def test_bad_weight_shapes_are_rejected(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="weights"):
        split_weights(np.zeros(shape))


def test_bad_tick_and_count_are_rejected() -> None:
    with pytest.raises(ValueError, match="tick_seconds"):
        cpg_targets(np.zeros((1, 3)), 3, 0.0, RANGE)
    with pytest.raises(ValueError, match="n_ticks"):
        cpg_targets(np.zeros((1, 3)), -1, 0.05, RANGE)


def test_hold_repeats_each_tick_and_cuts_the_tail() -> None:
    targets = np.arange(2 * 3 * 2, dtype=np.float64).reshape(2, 3, 2)
    held = hold(targets, 4, 10)
    assert held.shape == (2, 10, 2)
    assert held.flags.c_contiguous
    np.testing.assert_array_equal(held[:, 0:4], np.repeat(targets[:, 0:1], 4, axis=1))
    np.testing.assert_array_equal(held[:, 8:10], np.repeat(targets[:, 2:3], 2, axis=1))
    with pytest.raises(ValueError, match="n_steps"):
        hold(targets, 4, 13)
    with pytest.raises(ValueError, match="steps_per_tick"):
        hold(targets, 0, 0)
