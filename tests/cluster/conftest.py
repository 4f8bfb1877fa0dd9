"""The cluster tests use the lineage tests' PostgreSQL fixtures (started if down, never skipped
silently under CI)."""

from lineage.conftest import fresh_url, postgres_url

__all__ = ["fresh_url", "postgres_url"]
