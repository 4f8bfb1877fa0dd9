"""Experiment configuration: pydantic models read from YAML or TOML, and the presets.

A *study* file names the modes to compare, the repetitions and every parameter; ``evogait run``
expands it into one *run* per (mode, repetition). Repetition r uses the same seed in every mode,
so the modes start from the same random initial population (a paired comparison).
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Final, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from evogait.core.body import DEFAULT_MAX_MODULES
from evogait.core.evolution import SurvivorSelection, VariationParams
from evogait.jobs import LearnerConfig
from evogait.simulation import SimulationSettings

Mode = Literal["evolution", "evolution+learning", "lamarckian"]
DEFAULT_MODES: Final[tuple[Mode, ...]] = ("evolution", "evolution+learning")
PRESETS: Final = ("quick", "paper")

_STRICT: Final = ConfigDict(extra="forbid", frozen=True)


class ConfigError(ValueError):
    """A configuration file or value is wrong; the message names the file and the field."""


class EvolutionConfig(BaseModel):
    """The outer evolutionary loop (SPEC §6)."""

    model_config = _STRICT

    population_size: int = Field(default=50, ge=2, description="μ, survivors per generation")
    offspring_size: int = Field(default=25, ge=1, description="λ, children per generation")
    generations: int = Field(default=30, ge=0, description="generations after the initial one")
    mutation_probability: float = Field(default=0.8, ge=0.0, le=1.0)
    crossover_probability: float = Field(default=0.8, ge=0.0, le=1.0)
    survivor_selection: SurvivorSelection = "tournament"
    max_modules: int = Field(default=DEFAULT_MAX_MODULES, ge=1)

    @property
    def variation(self) -> VariationParams:
        return VariationParams(self.mutation_probability, self.crossover_probability)

    @property
    def robots(self) -> int:
        """Robots created by a run: μ + λ·generations."""
        return self.population_size + self.offspring_size * self.generations


class WorkerConfig(BaseModel):
    """How jobs are spread over the machine or cluster; never changes a result."""

    model_config = _STRICT

    cpus_per_job: float = Field(default=1.0, gt=0.0, description="Ray num_cpus of each job")
    threads_per_job: int = Field(default=1, ge=1, description="MuJoCo threads inside a job")
    max_in_flight: int | None = Field(
        default=None, ge=1, description="bound on jobs in flight (default: 2 × CPUs / cpus_per_job)"
    )
    max_retries: int = Field(default=3, ge=0, description="retries of a job lost to a dead worker")


class RunConfig(BaseModel):
    """Everything that determines one run's lineage, plus worker settings that do not."""

    model_config = _STRICT

    name: str = Field(default="run", min_length=1)
    mode: Mode = "evolution"
    seed: int = Field(default=0, ge=0, lt=2**63)
    repetition: int = Field(default=0, ge=0)
    evolution: EvolutionConfig = Field(default_factory=EvolutionConfig)
    learner: LearnerConfig = Field(default_factory=LearnerConfig)
    simulation: SimulationSettings = Field(default_factory=SimulationSettings)
    workers: WorkerConfig = Field(default_factory=WorkerConfig)

    @property
    def learns(self) -> bool:
        return self.mode != "evolution"

    def result_fields(self) -> dict[str, Any]:
        """The fields that change the lineage: all but the worker settings and the run length."""
        data = self.model_dump(mode="json", exclude={"workers", "name"})
        data["evolution"].pop("generations")
        if not self.learns:
            data.pop("learner")
        return data

    def unsafe_changes(self, other: RunConfig) -> list[str]:
        """Dotted names of the result-changing fields in which ``other`` differs from this."""
        return sorted(_differences(self.result_fields(), other.result_fields()))

    def config_hash(self) -> str:
        """A digest of :meth:`result_fields`: a resumed run must match it."""
        text = json.dumps(self.result_fields(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


class StudyConfig(BaseModel):
    """A config file: the modes to compare × repetitions, with shared parameters."""

    model_config = _STRICT

    name: str = Field(default="study", min_length=1)
    modes: list[Mode] = Field(default_factory=lambda: list(DEFAULT_MODES))
    repetitions: int = Field(default=1, ge=1)
    seed: int = Field(default=0, ge=0, lt=2**63)
    evolution: EvolutionConfig = Field(default_factory=EvolutionConfig)
    learner: LearnerConfig = Field(default_factory=LearnerConfig)
    simulation: SimulationSettings = Field(default_factory=SimulationSettings)
    workers: WorkerConfig = Field(default_factory=WorkerConfig)

    @model_validator(mode="after")
    def _modes_are_distinct(self) -> StudyConfig:
        if not self.modes:
            raise ValueError("modes: name at least one mode")
        if len(set(self.modes)) != len(self.modes):
            raise ValueError("modes: each mode may appear once")
        return self

    def run_like(self, stored: RunConfig) -> RunConfig:
        """This study's settings for the run ``stored`` (same mode, repetition, seed, name)."""
        shared = self.model_dump(exclude={"name", "modes", "repetitions", "seed"})
        return RunConfig(
            name=stored.name,
            mode=stored.mode,
            seed=stored.seed,
            repetition=stored.repetition,
            **shared,
        )

    def runs(self, repetitions: int | None = None) -> list[RunConfig]:
        """One run per (repetition, mode); repetition r's seed is shared by every mode."""
        count = self.repetitions if repetitions is None else repetitions
        shared = self.model_dump(exclude={"name", "modes", "repetitions", "seed"})
        return [
            RunConfig(
                name=f"{self.name}/{mode}/rep{rep}",
                mode=mode,
                seed=repetition_seed(self.seed, rep),
                repetition=rep,
                **shared,
            )
            for rep in range(count)
            for mode in self.modes
        ]


def _differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        found: list[str] = []
        for key in sorted(set(a) | set(b)):
            found += _differences(a.get(key), b.get(key), f"{prefix}{key}.")
        return found
    return [] if a == b else [prefix.rstrip(".")]


def repetition_seed(study_seed: int, repetition: int) -> int:
    """A run seed derived from the study's seed and the repetition, < 2**63."""
    state = np.random.SeedSequence([study_seed, repetition]).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1]))


def validation_problem(error: ValidationError) -> tuple[str, str]:
    """The first problem of a pydantic error: (dotted field, or "" for the model; message)."""
    first = error.errors()[0]
    where = ".".join(str(p) for p in first["loc"])
    message = str(first["msg"]).removeprefix("Value error, ")
    if first["type"] == "extra_forbidden":
        message = "unknown field"
    return where, message


def _describe(error: ValidationError) -> str:
    where, message = validation_problem(error)
    return f"{where or 'config'}: {message}"


def parse_study(document: Any, source: str) -> StudyConfig:
    """Validate a parsed document; errors name ``source`` and the field."""
    if not isinstance(document, dict):
        raise ConfigError(f"{source}: expected a mapping of settings at the top level")
    try:
        return StudyConfig.model_validate(document)
    except ValidationError as error:
        raise ConfigError(f"{source}: {_describe(error)}") from None


def load_study(path: Path) -> StudyConfig:
    """Read a YAML (``.yaml``/``.yml``) or TOML (``.toml``) study file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"{path}: {error.strerror or error}") from None
    try:
        if path.suffix == ".toml":
            document: Any = tomllib.loads(text)
        elif path.suffix in (".yaml", ".yml"):
            document = yaml.safe_load(text)
        else:
            raise ConfigError(f"{path}: a config is a .yaml, .yml or .toml file")
    except (yaml.YAMLError, tomllib.TOMLDecodeError) as error:
        first = str(error).strip().splitlines()[0]
        raise ConfigError(f"{path}: not valid {path.suffix[1:].upper()}: {first}") from None
    return parse_study(document, str(path))


def load_preset(name: str) -> StudyConfig:
    if name not in PRESETS:
        raise ConfigError(f"--preset: unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    text = resources.files("evogait").joinpath("presets", f"{name}.yaml").read_text("utf-8")
    return parse_study(yaml.safe_load(text), f"preset {name}")
