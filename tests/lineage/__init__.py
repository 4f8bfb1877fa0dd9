"""Lineage database tests (a package, so that its helpers import as ``lineage.…``)."""
