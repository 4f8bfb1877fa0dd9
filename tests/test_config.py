"""Config files, presets and the config hash that guards a resumed run."""

from __future__ import annotations

from pathlib import Path

import pytest

from evogait.config import ConfigError, load_preset, load_study


def test_paper_preset_is_exactly_the_paper() -> None:
    study = load_preset("paper")
    assert study.modes == ["evolution", "evolution+learning"]
    assert study.repetitions == 10
    evo = study.evolution
    assert (evo.population_size, evo.offspring_size, evo.generations) == (50, 25, 30)
    assert (evo.mutation_probability, evo.crossover_probability) == (0.8, 0.8)
    assert evo.robots == 800
    learner = study.learner
    assert (learner.population_size, learner.scaling_factor, learner.crossover_rate) == (
        25,
        0.5,
        0.9,
    )
    assert (learner.neighbours, learner.generations, learner.budget) == (3, 10, 250)
    assert (study.simulation.time_s, study.simulation.control_hz) == (30.0, 20.0)
    assert len(study.runs()) == 20


def test_quick_preset_runs_both_modes_small() -> None:
    study = load_preset("quick")
    runs = study.runs()
    assert [r.mode for r in runs] == ["evolution", "evolution+learning"]
    assert runs[0].seed == runs[1].seed  # paired: the same initial population in both modes
    assert runs[0].evolution.robots < 100


def test_repetitions_get_distinct_seeds() -> None:
    seeds = [r.seed for r in load_preset("paper").runs() if r.mode == "evolution"]
    assert len(set(seeds)) == 10


def test_yaml_and_toml_give_the_same_study(tmp_path: Path) -> None:
    (tmp_path / "s.yaml").write_text(
        "name: s\nmodes: [evolution]\nseed: 3\nevolution:\n  population_size: 6\n"
    )
    (tmp_path / "s.toml").write_text(
        'name = "s"\nmodes = ["evolution"]\nseed = 3\n[evolution]\npopulation_size = 6\n'
    )
    assert load_study(tmp_path / "s.yaml") == load_study(tmp_path / "s.toml")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("evolution:\n  population_size: 1\n", "evolution.population_size"),
        ("evolution:\n  popsize: 10\n", "evolution.popsize: unknown field"),
        ("learner:\n  crossover_rate: 1.5\n", "learner.crossover_rate"),
        ("learner:\n  population_size: 3\n", "learner.population_size"),
        ("modes: [evolution, flying]\n", "modes.1"),
        ("modes: []\n", "modes"),
        ("simulation:\n  time_s: -1\n", "simulation.time_s"),
        ("- a list\n", "mapping"),
        ("evolution: [unclosed\n", "not valid YAML"),
    ],
)
def test_bad_configs_name_the_file_and_field(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_study(path)
    assert str(path) in str(caught.value) and message in str(caught.value)
    assert "\n" not in str(caught.value)


def test_unknown_suffix_and_preset(tmp_path: Path) -> None:
    (tmp_path / "c.json").write_text("{}")
    with pytest.raises(ConfigError, match="yaml"):
        load_study(tmp_path / "c.json")
    with pytest.raises(ConfigError, match="preset"):
        load_preset("huge")


def test_config_hash_ignores_only_safe_changes() -> None:
    base = load_preset("quick").runs()[1]
    more_generations = base.model_copy(
        update={"evolution": base.evolution.model_copy(update={"generations": 99})}
    )
    other_workers = base.model_copy(
        update={"workers": base.workers.model_copy(update={"threads_per_job": 2})}
    )
    other_seed = base.model_copy(update={"seed": base.seed + 1})
    other_learner = base.model_copy(
        update={"learner": base.learner.model_copy(update={"generations": 4})}
    )
    assert base.config_hash() == more_generations.config_hash() == other_workers.config_hash()
    assert base.config_hash() != other_seed.config_hash()
    assert base.config_hash() != other_learner.config_hash()
