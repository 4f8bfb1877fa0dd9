"""The CPG brain and its open-loop control signal, for many weight vectors at once (SPEC §3).

One CPG per active hinge i, with neurons x_i, y_i and an output:

    dx_i/dt = w_yx,i · y_i        dy_i/dt = w_xy,i · x_i        out_i = tanh(w_xo,i · x_i)

There is no coupling between CPGs. The state starts at x = √2/2, y = −√2/2 and is integrated by
classic RK4, one step per control tick. The hinge's target angle over tick k (the time interval
[k·h, (k+1)·h), h = 1 / control frequency) is ``out_i × joint range`` evaluated at the state of
time k·h, held until the next tick (zero-order hold); tick 0 therefore uses the initial state.

Weights are laid out as the brain of :meth:`evogait.core.body.Body.brain_weights` flattened: a
vector of length 3·n, hinge after hinge in decode order, each ``(w_xy, w_yx, w_xo)``.

Pure numpy: the whole control signal of a batch is a function of the weights and time only, so
it is computed before the physics runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

import numpy as np
import numpy.typing as npt

INITIAL_X: Final = math.sqrt(2.0) / 2.0
INITIAL_Y: Final = -math.sqrt(2.0) / 2.0

FloatArray = npt.NDArray[np.float64]


def split_weights(weights: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Split a (K, 3n) weight batch into its (K, n) columns ``w_xy, w_yx, w_xo``.

    Raises ``ValueError`` when the last axis is not a multiple of 3 or the input is not 2-D.
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] % 3 != 0:
        raise ValueError(f"weights: expected shape (K, 3n), got {w.shape}")
    per_hinge = w.reshape(w.shape[0], -1, 3)
    return per_hinge[:, :, 0], per_hinge[:, :, 1], per_hinge[:, :, 2]


def cpg_targets(
    weights: npt.ArrayLike, n_ticks: int, tick_seconds: float, joint_range: float
) -> FloatArray:
    """Target joint angles (rad) for K weight vectors over ``n_ticks`` control ticks.

    Args:
        weights: (K, 3n) CPG weights, per hinge ``(w_xy, w_yx, w_xo)``.
        n_ticks: number of control ticks (≥ 0).
        tick_seconds: control period h in seconds (> 0), the RK4 step.
        joint_range: the hinge's range in rad; targets are ``out × joint_range``.

    Returns:
        (K, n_ticks, n) float64 targets; row k holds the targets over [k·h, (k+1)·h).
    """
    if n_ticks < 0:
        raise ValueError(f"n_ticks: must be non-negative, got {n_ticks}")
    if not tick_seconds > 0.0:
        raise ValueError(f"tick_seconds: must be positive, got {tick_seconds}")
    w_xy, w_yx, w_xo = split_weights(weights)
    K, n = w_xy.shape
    h = float(tick_seconds)
    half = h / 2.0
    sixth = h / 6.0
    x = np.full((K, n), INITIAL_X)
    y = np.full((K, n), INITIAL_Y)
    targets = np.empty((K, n_ticks, n))
    # One Python iteration per control tick (600 for 30 s at 20 Hz) on (K, n) arrays: a few
    # milliseconds per batch, against seconds of physics; the operation order is exactly the
    # scalar reference's, so both give the same floating-point numbers.
    for tick in range(n_ticks):
        targets[:, tick, :] = np.tanh(w_xo * x) * joint_range
        k1x = w_yx * y
        k1y = w_xy * x
        k2x = w_yx * (y + half * k1y)
        k2y = w_xy * (x + half * k1x)
        k3x = w_yx * (y + half * k2y)
        k3y = w_xy * (x + half * k2x)
        k4x = w_yx * (y + h * k3y)
        k4y = w_xy * (x + h * k3x)
        x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    return targets


def scalar_cpg_targets(
    weights: Sequence[float], n_ticks: int, tick_seconds: float, joint_range: float
) -> list[list[float]]:
    """The plain reference: one weight vector (length 3n), CPG by CPG, tick by tick.

    Returns ``n_ticks`` lists of n targets (rad). Used by the tests to check
    :func:`cpg_targets`; written with Python floats and ``math`` only.
    """
    n = len(weights) // 3
    h = float(tick_seconds)
    out: list[list[float]] = [[0.0] * n for _ in range(n_ticks)]
    for i in range(n):
        w_xy, w_yx, w_xo = (float(v) for v in weights[3 * i : 3 * i + 3])
        x, y = INITIAL_X, INITIAL_Y
        for tick in range(n_ticks):
            out[tick][i] = math.tanh(w_xo * x) * joint_range

            k1x, k1y = w_yx * y, w_xy * x
            k2x, k2y = w_yx * (y + h / 2.0 * k1y), w_xy * (x + h / 2.0 * k1x)
            k3x, k3y = w_yx * (y + h / 2.0 * k2y), w_xy * (x + h / 2.0 * k2x)
            k4x, k4y = w_yx * (y + h * k3y), w_xy * (x + h * k3x)
            x = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y = y + h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    return out


def hold(targets: FloatArray, steps_per_tick: int, n_steps: int) -> FloatArray:
    """Zero-order hold: repeat each tick's targets for its physics steps.

    Args:
        targets: (K, n_ticks, n) tick targets.
        steps_per_tick: physics steps per control tick (≥ 1).
        n_steps: physics steps wanted; at most ``n_ticks · steps_per_tick``.

    Returns:
        (K, n_steps, n) per-step controls, C-contiguous.
    """
    if steps_per_tick < 1:
        raise ValueError(f"steps_per_tick: must be at least 1, got {steps_per_tick}")
    if n_steps > targets.shape[1] * steps_per_tick:
        raise ValueError("n_steps: more steps than the ticks cover")
    return np.ascontiguousarray(np.repeat(targets, steps_per_tick, axis=1)[:, :n_steps, :])
