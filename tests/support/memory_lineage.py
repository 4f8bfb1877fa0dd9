"""An in-memory lineage for coordinator unit tests (the real store has its own contract tests)."""

from __future__ import annotations

from dataclasses import dataclass, field

from evogait.run_state import GenerationSummary, JobResult, Outcome, PlannedRobot


@dataclass
class MemoryLineage:
    results: dict[tuple[int, int], tuple[PlannedRobot, JobResult]] = field(default_factory=dict)
    generations: dict[tuple[int, int], GenerationSummary] = field(default_factory=dict)
    status: dict[int, str] = field(default_factory=dict)
    writes: int = 0

    def record_result(self, run_id: int, robot: PlannedRobot, result: JobResult) -> None:
        self.writes += 1
        self.results.setdefault((run_id, robot.robot_id), (robot, result))

    def recorded_outcomes(
        self, run_id: int, born_generation: int
    ) -> list[tuple[Outcome, float | None]]:
        found = []
        for (rid, _), (robot, result) in sorted(self.results.items()):
            if rid == run_id and robot.generation == born_generation:
                learned = getattr(result, "learned_weights", None)
                outcome = Outcome(
                    robot.robot_id, result.fitness_m_s, None if learned is None else tuple(learned)
                )
                found.append((outcome, getattr(result, "learning_delta_m_s", None)))
        return found

    def commit_generation(self, run_id: int, summary: GenerationSummary) -> None:
        self.generations.setdefault((run_id, summary.generation), summary)

    def latest_checkpoint(self, run_id: int) -> str | None:
        mine = [g for (rid, g) in self.generations if rid == run_id]
        return self.generations[(run_id, max(mine))].checkpoint if mine else None

    def mark_running(self, run_id: int) -> None:
        self.status[run_id] = "running"

    def mark_finished(self, run_id: int) -> None:
        self.status[run_id] = "finished"

    def mark_failed(self, run_id: int, error: str) -> None:
        self.status[run_id] = f"failed: {error}"
