"""Batched evaluation of one body under many CPG weight vectors: weights (K, 3n) → speeds (K,).

The controller is open-loop (SPEC §3), so the whole control signal of a batch is computed first
(:mod:`evogait.core.cpg`, zero-order hold to physics steps), and the physics then runs in C, off
the GIL, on ``threads`` threads, through :class:`mujoco.batch.Batch` ``rollout``: each weight
vector is one simulation, and the batch is bit-identical to a loop over one ``MjData`` per
simulation at any thread count. Nothing is recorded per step; the final core position is read
from the state rows.

Fitness (SPEC §4) is the planar displacement of the core from start to end over the simulated
time, in m/s. A simulation that raises a MuJoCo warning (bad qpos/qvel/qacc, full contact
buffer…), ends with a non-finite state, or makes MuJoCo raise, is *unstable*: speed 0,
``stable=False``; it never raises. An invalid body (overlapping itself at rest) is never
simulated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import mujoco
import numpy as np
import numpy.typing as npt
from mujoco import batch as mjbatch

from evogait.core.body import Body
from evogait.core.catalogue import HINGE
from evogait.core.cpg import cpg_targets, hold
from evogait.simulation import SimulationSettings
from evogait_worker.model import RobotModel, build_robot

#: Most control values (simulations × steps × hinges) handed to one C call; longer evaluations
#: are split into consecutive calls that continue from the saved state (16 MB of float64).
CONTROL_BUDGET: Final = 1 << 21

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Outcome:
    """One weight vector's evaluation: speed in m/s (0 when unstable) and stability."""

    speed_m_s: float
    stable: bool


@dataclass(frozen=True)
class Evaluation:
    """The evaluation of a batch of K weight vectors on one body.

    ``speeds`` (K,) m/s and ``stable`` (K,) bool, in the order of the weights. An invalid body
    has ``valid=False`` and no results (K = 0): it gets no fitness at all.
    """

    valid: bool
    speeds: FloatArray
    stable: BoolArray
    simulated_s: float
    timestep_s: float

    @property
    def results(self) -> tuple[Outcome, ...]:
        return tuple(
            Outcome(float(s), bool(ok)) for s, ok in zip(self.speeds, self.stable, strict=True)
        )


def check_weights(weights: npt.ArrayLike, n_hinges: int) -> FloatArray:
    """Validate a weight batch for a body with ``n_hinges`` hinges; returns (K, 3n) float64.

    Raises ``ValueError`` naming the problem: wrong shape, non-finite or outside [-1, 1].
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim == 1:
        w = w[None, :]
    if w.ndim != 2 or w.shape[1] != 3 * n_hinges:
        raise ValueError(
            f"weights: expected vectors of {3 * n_hinges} numbers "
            f"(3 per hinge, {n_hinges} hinges), got shape {w.shape}"
        )
    bad = ~np.isfinite(w)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise ValueError(f"weights[{k}][{j}]: not a finite number")
    outside = np.abs(w) > 1.0
    if outside.any():
        k, j = np.argwhere(outside)[0]
        raise ValueError(f"weights[{k}][{j}]: {float(w[k, j])!r} is outside [-1, 1]")
    return w


class Engine:
    """Evaluates one body under ``settings`` on ``threads`` threads (1: the caller's only).

    Build it once per robot and call :meth:`evaluate` for every batch (a RevDE generation): the
    model is compiled once, and the MuJoCo batch is kept while the batch size stays the same.
    An engine is not for several Python threads at once (its batch is reused); use one each.
    """

    def __init__(
        self,
        body: Body,
        settings: SimulationSettings,
        threads: int = 1,
        robot: RobotModel | None = None,
    ) -> None:
        if threads < 1:
            raise ValueError(f"threads: must be at least 1, got {threads}")
        self.body = body
        self.settings = settings
        self.threads = threads
        self.robot = robot or build_robot(body, settings)
        self._batch: mjbatch.Batch | None = None

    @property
    def valid(self) -> bool:
        return self.robot.valid

    @property
    def n_hinges(self) -> int:
        return self.robot.n_hinges

    def controls(self, weights: npt.ArrayLike) -> FloatArray:
        """Target angles per control tick for a weight batch: (K, n_ticks, n) rad."""
        s = self.settings
        w = check_weights(weights, self.n_hinges)
        return cpg_targets(w, s.n_ticks, s.tick_s, HINGE.joint_range)

    def _batch_for(self, nsim: int) -> mjbatch.Batch:
        if self._batch is None or self._batch.nsim != nsim:
            self._batch = mjbatch.Batch(self.robot.model, nsim, self.threads)
        return self._batch

    def evaluate(self, weights: npt.ArrayLike) -> Evaluation:
        """Speeds of the body under each row of ``weights`` (K, 3n), in m/s."""
        s = self.settings
        if not self.valid:
            return Evaluation(False, np.zeros(0), np.zeros(0, dtype=bool), 0.0, s.timestep_s)
        targets = self.controls(weights)
        return self.run_controls(targets)

    def run_controls(self, targets: FloatArray) -> Evaluation:
        """Simulate tick targets (K, n_ticks, n) rad, held per step; the physics of evaluate."""
        s = self.settings
        K = targets.shape[0]
        stable = np.ones(K, dtype=bool)
        if K == 0:
            return Evaluation(True, np.zeros(0), stable, s.simulated_s, s.timestep_s)
        batch = self._batch_for(K)
        batch.reset()
        qpos = batch.bind("qpos")
        start = np.array(qpos[:, 0:2])
        spt = s.steps_per_tick
        n = self.n_hinges
        chunk_ticks = max(1, CONTROL_BUDGET // (K * spt * max(n, 1)))
        warnings_before = np.array(batch.warning[:, :, 1])
        for tick in range(0, s.n_ticks, chunk_ticks):
            alive = np.flatnonzero(stable)
            if alive.size == 0:
                break
            end_tick = min(tick + chunk_ticks, s.n_ticks)
            nstep = min(end_tick * spt, s.n_steps) - tick * spt
            control = hold(targets[alive, tick:end_tick, :], spt, nstep) if n else None
            try:
                batch.rollout(nstep, control, record=(), ids=alive.astype(np.int32))
            except mjbatch.SimulationError as error:
                stable[error.ids] = False  # MuJoCo raised in these: unstable, not a crash
            risen = (batch.warning[:, :, 1] > warnings_before).any(axis=1)
            stable &= ~risen
        state = np.concatenate([batch.bind("qpos"), batch.bind("qvel")], axis=1)
        stable &= np.isfinite(state).all(axis=1)
        displacement = np.asarray(qpos[:, 0:2]) - start
        speeds = np.where(stable, np.hypot(displacement[:, 0], displacement[:, 1]), 0.0)
        speeds = speeds / s.simulated_s
        return Evaluation(True, speeds, stable, s.simulated_s, s.timestep_s)


def evaluate(
    body: Body, weights: npt.ArrayLike, settings: SimulationSettings, threads: int = 1
) -> Evaluation:
    """One-shot :meth:`Engine.evaluate`: build the model of ``body`` and evaluate ``weights``."""
    return Engine(body, settings, threads).evaluate(weights)


def model_of(engine: Engine) -> mujoco.MjModel:
    """The compiled MuJoCo model an engine simulates (for tools and tests)."""
    return engine.robot.model
