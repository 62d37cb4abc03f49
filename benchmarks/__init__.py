"""The ssti-plan benchmark suite. Run ``python -m benchmarks`` or ``ssti-plan bench``."""
