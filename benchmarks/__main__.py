"""``python -m benchmarks [NAME ...] [--quick] [--json]``; ``python -m benchmarks fuzz ...``
runs the fuzz campaign (benchmarks/fuzz.py)."""

import sys

if sys.argv[1:2] == ["fuzz"]:
    from benchmarks.fuzz import main as fuzz_main

    sys.exit(fuzz_main(sys.argv[2:]))

from benchmarks.cli import main

sys.exit(main())
