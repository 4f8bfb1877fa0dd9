"""The physics settings of one evaluation: the contract between coordinator, learner and engine.

Small and frozen on purpose: every field changes the fitness a robot gets, so the settings travel
with each job and are stored with each run. The worker thread count is not part of them (it
changes only how fast the same numbers come out).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

#: The physics step chosen by the convergence study (scripts/timestep_study.py, docs/engine.md).
DEFAULT_TIMESTEP_S = 0.005

Integrator = Literal["euler", "implicit", "implicitfast", "rk4"]


class SimulationSettings(BaseModel):
    """How a robot is simulated (SPEC §3, §4).

    Attributes:
        time_s: simulated evaluation time in seconds; speed is displacement over this time.
        timestep_s: the physics time step in seconds; the control period must be a whole
            number of steps.
        control_hz: CPG control frequency in Hz: one RK4 step and one new target per tick.
        integrator: MuJoCo's integrator (``implicitfast`` by the convergence study).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    time_s: float = Field(default=30.0, gt=0.0, allow_inf_nan=False)
    timestep_s: float = Field(default=DEFAULT_TIMESTEP_S, gt=0.0, le=0.1, allow_inf_nan=False)
    control_hz: float = Field(default=20.0, gt=0.0, allow_inf_nan=False)
    integrator: Integrator = "implicitfast"

    @model_validator(mode="after")
    def _control_period_is_whole_steps(self) -> SimulationSettings:
        ratio = 1.0 / (self.control_hz * self.timestep_s)
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
            raise ValueError(
                f"timestep_s: the control period 1/{self.control_hz} s must be a whole number "
                f"of physics steps of {self.timestep_s} s"
            )
        return self

    @property
    def steps_per_tick(self) -> int:
        """Physics steps per control tick."""
        return round(1.0 / (self.control_hz * self.timestep_s))

    @property
    def tick_s(self) -> float:
        """The control period in seconds (a whole number of physics steps)."""
        return self.steps_per_tick * self.timestep_s

    @property
    def n_steps(self) -> int:
        """Physics steps of one evaluation (the time rounded to whole steps, at least one)."""
        return max(1, round(self.time_s / self.timestep_s))

    @property
    def n_ticks(self) -> int:
        """Control ticks covering the evaluation (the last may be cut short)."""
        return math.ceil(self.n_steps / self.steps_per_tick)

    @property
    def simulated_s(self) -> float:
        """The time actually simulated: ``n_steps × timestep_s`` seconds."""
        return self.n_steps * self.timestep_s
