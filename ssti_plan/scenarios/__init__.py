"""Built-in scenario files (YAML); see docs/scenarios.md."""
