"""``python -m benchmarks [NAME ...] [--quick] [--json]``."""

import sys

from benchmarks.cli import main

sys.exit(main())
