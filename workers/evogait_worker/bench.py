"""The engine against the physical limit (SPEC §9): raw MuJoCo stepping of the same model.

For one body and K weight vectors (its own brain and K−1 drawn U(−1, 1) from a fixed seed), three
timings of the same K evaluations:

- **ceiling**: pure physics on one core: one ``MjData``, the control arrays prepared beforehand,
  each tick's targets written and ``mj_step(model, data, nstep=steps_per_tick)`` stepped in C,
  nothing else;
- **engine, 1 thread**: the engine end to end, weights → speeds (control generation, rollout,
  fitness), on the caller's thread only;
- **engine, all cores**: the same on every available core.

Each is the best of ``repeats`` runs, interleaved so that a load change on the machine hits all
three alike. Ratios: ceiling ratio = ceiling time / engine 1-thread time (1.0: the engine costs
nothing beyond physics), scaling = engine 1-thread time / engine all-cores time.
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from evogait.core.body import Body
from evogait.simulation import SimulationSettings
from evogait_worker.engine import Engine, FloatArray

BENCH_SEED = 9


@dataclass(frozen=True)
class BodyBench:
    """Timings (s, best of the repeats) of K evaluations of one body, and their ratios."""

    body: str
    modules: int
    hinges: int
    vectors: int
    steps: int
    threads: int
    ceiling_s: float
    engine_1_s: float
    engine_n_s: float

    @property
    def evaluations_per_s_1(self) -> float:
        return self.vectors / self.engine_1_s

    @property
    def evaluations_per_s_n(self) -> float:
        return self.vectors / self.engine_n_s

    @property
    def ceiling_ratio(self) -> float:
        return self.ceiling_s / self.engine_1_s

    @property
    def scaling(self) -> float:
        return self.engine_1_s / self.engine_n_s

    @property
    def us_per_step(self) -> float:
        """Physics cost of one step on one core (µs), from the ceiling."""
        return self.ceiling_s / (self.vectors * self.steps) * 1e6

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out.update(
            evaluations_per_s_1=self.evaluations_per_s_1,
            evaluations_per_s_n=self.evaluations_per_s_n,
            ceiling_ratio=self.ceiling_ratio,
            scaling=self.scaling,
            us_per_step=self.us_per_step,
        )
        return out


def available_cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def machine() -> dict[str, Any]:
    """What the numbers were measured on: CPU model, cores, MuJoCo version, load."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass  # not Linux: keep what platform knows
    # other work on the machine skews the timings, the thread scaling most: report it
    load = round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None
    return {"cpu": cpu, "cores": available_cores(), "mujoco": mujoco.__version__, "load_1min": load}


def bench_weights(body: Body, vectors: int) -> FloatArray:
    """The body's own brain and ``vectors − 1`` random brains (fixed seed)."""
    rng = np.random.default_rng(BENCH_SEED)
    random = rng.uniform(-1.0, 1.0, (vectors - 1, 3 * body.num_hinges))
    return np.vstack([body.brain_weights().reshape(1, -1), random])


def ceiling_seconds(engine: Engine, targets: FloatArray) -> float:
    """Wall time of pure physics for tick targets (K, n_ticks, n) on one core."""
    model = engine.robot.model
    data = mujoco.MjData(model)
    s = engine.settings
    spt = s.steps_per_tick
    # Per tick, the number of physics steps (the last tick may be cut short), as the engine does.
    steps = [min(spt, s.n_steps - tick * spt) for tick in range(s.n_ticks)]
    start = time.perf_counter()
    for k in range(targets.shape[0]):
        mujoco.mj_resetData(model, data)
        mujoco.mj_forward(model, data)
        rows = targets[k]
        for tick, nstep in enumerate(steps):
            data.ctrl[:] = rows[tick]
            mujoco.mj_step(model, data, nstep=nstep)
    return time.perf_counter() - start


def bench_body(
    name: str,
    body: Body,
    settings: SimulationSettings,
    vectors: int = 25,
    threads: int | None = None,
    repeats: int = 5,
) -> BodyBench:
    """Time K evaluations of ``body``: ceiling, engine on 1 thread, engine on ``threads``."""
    threads = threads or available_cores()
    weights = bench_weights(body, vectors)
    one = Engine(body, settings, threads=1)
    many = Engine(body, settings, threads=threads)
    targets = one.controls(weights)
    ceiling, single, multi = [], [], []
    for _ in range(repeats):
        ceiling.append(ceiling_seconds(one, targets))
        started = time.perf_counter()
        one.evaluate(weights)
        single.append(time.perf_counter() - started)
        started = time.perf_counter()
        many.evaluate(weights)
        multi.append(time.perf_counter() - started)
    return BodyBench(
        body=name,
        modules=len(body.modules),
        hinges=body.num_hinges,
        vectors=vectors,
        steps=settings.n_steps,
        threads=threads,
        ceiling_s=min(ceiling),
        engine_1_s=min(single),
        engine_n_s=min(multi),
    )
