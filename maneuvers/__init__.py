"""maneuvers package (see docs/architecture.md)."""
