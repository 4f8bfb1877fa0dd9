"""SimulationSettings: the physics contract, its defaults, validation and derived counts."""

from __future__ import annotations

import pydantic
import pytest

from evogait.simulation import DEFAULT_TIMESTEP_S, SimulationSettings


def test_defaults_are_the_paper_evaluation() -> None:
    s = SimulationSettings()
    assert (s.time_s, s.control_hz, s.integrator) == (30.0, 20.0, "implicitfast")
    assert s.timestep_s == DEFAULT_TIMESTEP_S
    assert s.steps_per_tick == round(0.05 / DEFAULT_TIMESTEP_S)
    assert s.n_steps == round(30.0 / DEFAULT_TIMESTEP_S)
    assert s.n_ticks == 600
    assert s.simulated_s == pytest.approx(30.0)


def test_a_time_that_is_not_whole_ticks_keeps_whole_steps() -> None:
    s = SimulationSettings(time_s=0.123, timestep_s=0.01)
    assert s.n_steps == 12 and s.steps_per_tick == 5 and s.n_ticks == 3
    assert s.simulated_s == pytest.approx(0.12)


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"time_s": 0.0}, "time_s"),
        ({"time_s": -1.0}, "time_s"),
        ({"time_s": float("nan")}, "time_s"),
        ({"timestep_s": 0.003}, "timestep_s"),  # 0.05 s is not whole steps of 3 ms
        ({"timestep_s": 0.1}, "timestep_s"),  # a step longer than the control period
        ({"control_hz": 0.0}, "control_hz"),
        ({"integrator": "verlet"}, "integrator"),
        ({"steps": 3}, "steps"),
    ],
)
def test_bad_settings_are_refused_naming_the_field(fields: dict[str, object], field: str) -> None:
    with pytest.raises(pydantic.ValidationError, match=field):
        SimulationSettings.model_validate(fields)


def test_settings_are_frozen_and_round_trip() -> None:
    s = SimulationSettings(time_s=5.0, integrator="rk4")
    with pytest.raises(pydantic.ValidationError):
        s.time_s = 3.0  # type: ignore[misc]
    assert SimulationSettings.model_validate_json(s.model_dump_json()) == s
