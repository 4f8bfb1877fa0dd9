"""The wheel is self-sufficient: migrations, presets and reference bodies travel inside it."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(REPO), "-w", str(out)],
        check=True,
        capture_output=True,
    )
    (built,) = out.glob("evogait-*.whl")
    return built


def test_the_wheel_ships_migrations_presets_and_reference_bodies(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for expected in (
        "evogait/migrations/env.py",
        "evogait/migrations/script.py.mako",
        "evogait/presets/quick.yaml",
        "evogait/presets/paper.yaml",
        "evogait/reference_bodies/snake.json",
        "evogait_worker/execute.py",
    ):
        assert expected in names
    assert any(n.startswith("evogait/migrations/versions/") for n in names)
    assert not any(n.startswith(("platform/", "workers/", "tests/")) for n in names)


def test_the_installed_wheel_creates_a_database_at_head(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    db = tmp_path / "fresh.db"
    done = subprocess.run(
        [sys.executable, "-m", "evogait", "db", "upgrade", "--db", f"sqlite:///{db}"],
        cwd=tmp_path,  # away from the checkout, so only the installed copy can be imported
        env={**os.environ, "PYTHONPATH": str(target)},
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    where = subprocess.run(
        [sys.executable, "-c", "import evogait.lineage.migrate as m; print(m.migrations_dir())"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(target)},
        capture_output=True,
        text=True,
        check=True,
    )
    assert Path(where.stdout.strip()) == target / "evogait" / "migrations"
    assert db.exists()
