"""rndf package (see docs/architecture.md)."""
