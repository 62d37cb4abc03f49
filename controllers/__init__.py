"""controllers package (see docs/architecture.md)."""
